"""Scenes that move: keyframed poses of a scene and the generator of its frames.

A :class:`Pose` moves a scene's relief: a depth offset (m, added to every
depth), an amplitude (the relief ``z^v - z_ref`` scaled about the scene's
backdrop ``z_ref = max z^v``) and a lateral shift ``(x, y)`` (m) of the
depth field and of the material map (to the nearest dot; beyond the scene's
border both continue their edge). A :class:`Motion` is a list of keyframes
``(at, Pose)`` with ``at`` the fraction of the sequence in ``[0, 1]``,
interpolated linearly or with a smoothstep ease. :func:`scene_sequence`
is the generator of the frames' scenes; any other iterable of
:class:`~passive3d.scene.Scene` drives :func:`passive3d.dynamic.sequence.design_sequence`
as well.

In a scene file the keyframes are a ``[motion]`` table (docs/animation.md)::

    [motion]
    base = "bunny-front"      # optional: a gallery scene instead of the file's own tables
    easing = "smooth"         # or "linear"
    [[motion.key]]
    at = 0.0
    depth_offset = "0 mm"
    amplitude = 1.0
    shift = ["0 mm", "0 mm"]  # [x, y]
    [[motion.key]]
    at = 1.0
    amplitude = 0.4
    shift = ["1 mm", "0 mm"]
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError, Passive3DError, SceneError
from ..geometry import DisplayGeometry
from ..grid import bilinear
from ..scene import Scene, checks, gallery
from ..scene.config import build_scene, parse_scene_config

#: Interpolations between keyframes.
EASINGS = ("linear", "smooth")
_MOTION_KEYS = ("base", "easing", "key")
_KEY_KEYS = ("at", "depth_offset", "amplitude", "shift")
#: Largest |depth offset| and |shift| a keyframe may ask for (m).
MAX_MOTION = 0.1


@dataclass(frozen=True)
class Pose:
    """Where a scene's relief is in one frame.

    Parameters
    ----------
    depth_offset : float
        Added to every depth (m); positive moves the scene away from the viewer.
    amplitude : float
        Scale of the relief about the backdrop (1 = as built, 0 = flat at the backdrop).
    shift : (x, y)
        Lateral displacement of the relief and its materials (m).
    """

    depth_offset: float = 0.0
    amplitude: float = 1.0
    shift: tuple[float, float] = (0.0, 0.0)

    def to_json(self) -> dict:
        """The pose as JSON numbers (m)."""
        return {"depth_offset_m": self.depth_offset, "amplitude": self.amplitude,
                "shift_m": [self.shift[0], self.shift[1]]}


@dataclass(frozen=True)
class Motion:
    """Keyframed poses over a sequence.

    Parameters
    ----------
    keys : tuple of (float, Pose)
        Keyframes ``(at, pose)``, ``at`` in ``[0, 1]`` strictly increasing.
    easing : {"linear", "smooth"}
        Interpolation between neighbouring keyframes (smooth: ``3t^2 - 2t^3``).
    """

    keys: tuple[tuple[float, Pose], ...]
    easing: str = "linear"

    def __post_init__(self) -> None:
        if not self.keys:
            raise ConfigError("motion: at least one keyframe is needed")
        ats = [a for a, _ in self.keys]
        if any(not (0.0 <= a <= 1.0) for a in ats) or any(b <= a for a, b in zip(ats, ats[1:])):
            raise ConfigError(f"motion: keyframe times must rise strictly within [0, 1], got {ats}")
        if self.easing not in EASINGS:
            raise ConfigError(f"motion: easing {self.easing!r}; choose one of {EASINGS}")

    def pose(self, t: float) -> Pose:
        """The pose at fraction ``t`` of the sequence (clamped to the first and last keyframes).

        Parameters
        ----------
        t : float
            Fraction of the sequence in ``[0, 1]``.

        Returns
        -------
        Pose
        """
        keys = self.keys
        if t <= keys[0][0]:
            return keys[0][1]
        if t >= keys[-1][0]:
            return keys[-1][1]
        k = next(i for i in range(1, len(keys)) if keys[i][0] >= t)
        (a0, p0), (a1, p1) = keys[k - 1], keys[k]
        s = (t - a0) / (a1 - a0)
        if self.easing == "smooth":
            s = s * s * (3.0 - 2.0 * s)

        def mix(u: float, v: float) -> float:
            return u + (v - u) * s

        return Pose(mix(p0.depth_offset, p1.depth_offset), mix(p0.amplitude, p1.amplitude),
                    (mix(p0.shift[0], p1.shift[0]), mix(p0.shift[1], p1.shift[1])))

    def poses(self, frames: int) -> list[Pose]:
        """The pose of each of ``frames`` frames (frame ``i`` at ``t = i / (frames - 1)``).

        Parameters
        ----------
        frames : int
            Number of frames (>= 1).

        Returns
        -------
        list of Pose
        """
        if frames < 1:
            raise ConfigError(f"a sequence needs at least one frame, got {frames}")
        return [self.pose(i / (frames - 1) if frames > 1 else 0.0) for i in range(frames)]


def posed_scene(scene: Scene, pose: Pose, index: int | None = None) -> Scene:
    """``scene`` moved to ``pose`` (the identity pose returns an equal scene).

    Parameters
    ----------
    scene : Scene
        The scene as built (pose 0).
    pose : Pose
        Offset, amplitude and shift.
    index : int, optional
        Frame number appended to the name (``name#0003``).

    Returns
    -------
    Scene
        Same grid, dots and BRDF table; new depth and material map.

    Raises
    ------
    SceneError
        If the pose puts some depth at or in front of the front layer.
    """
    depth = scene.depth
    materials = scene.materials
    sx, sy = pose.shift
    if sx != 0.0 or sy != 0.0:
        X, Y = scene.grid.mesh()
        depth = bilinear(depth, scene.grid, X - sx, Y - sy)  # clamped: the border continues
        dots = scene.dot_grid
        di = np.clip(np.arange(dots.ny) - int(round(sy / dots.pitch[0])), 0, dots.ny - 1)
        dj = np.clip(np.arange(dots.nx) - int(round(sx / dots.pitch[1])), 0, dots.nx - 1)
        materials = materials[np.ix_(di, dj)]
    if pose.amplitude != 1.0:
        ref = float(scene.depth.max())
        depth = ref + pose.amplitude * (depth - ref)
    if pose.depth_offset != 0.0:
        depth = depth + pose.depth_offset
    if np.any(depth <= 0) or not np.all(np.isfinite(depth)):
        raise SceneError(f"scene {scene.name!r}: pose {pose} puts depths at or before the front layer")
    name = scene.name if index is None else f"{scene.name}#{index:04d}"
    return replace(scene, name=name, depth=np.asarray(depth, dtype=float), materials=materials)


def scene_sequence(scene: Scene, motion: Motion, frames: int) -> Iterator[Scene]:
    """The scenes of ``frames`` frames of ``motion`` applied to ``scene`` (a generator).

    Parameters
    ----------
    scene : Scene
        The scene at pose 0.
    motion : Motion
        Its keyframes.
    frames : int
        Number of frames.

    Yields
    ------
    Scene
        Frame ``i``'s scene, named ``name#i``.
    """
    for i, pose in enumerate(motion.poses(frames)):
        yield posed_scene(scene, pose, i)


# -- scene files -----------------------------------------------------------------


def _length(value: Any, path: str) -> float:
    v = checks.length(value, path)
    if abs(v) > MAX_MOTION:
        raise checks.fail(path, f"{value!r} is beyond {MAX_MOTION * 1e3:g} mm; check the unit")
    return v


def parse_motion(raw: Any, path: str = "motion") -> Motion:
    """Check a ``[motion]`` table and return its :class:`Motion`.

    Parameters
    ----------
    raw : Any
        The table as read from TOML.
    path : str
        Its key path (for messages).

    Returns
    -------
    Motion

    Raises
    ------
    ConfigError
        On unknown keys, missing units, times out of order.
    """
    t = checks.table(raw, path)
    checks.reject_unknown(t, _MOTION_KEYS, path)
    easing = checks.choice(t["easing"], EASINGS, f"{path}.easing") if "easing" in t else "linear"
    keys_raw = checks.require(t, "key", path, '[{at = 0.0, amplitude = 1.0}, {at = 1.0, amplitude = 0.5}]')
    if not isinstance(keys_raw, list) or not keys_raw:
        raise checks.fail(f"{path}.key", "must be a list of keyframes ([[motion.key]] tables)")
    keys = []
    for n, k in enumerate(keys_raw):
        kp = f"{path}.key[{n}]"
        k = checks.table(k, kp)
        checks.reject_unknown(k, _KEY_KEYS, kp)
        at = checks.number(checks.require(k, "at", kp, "0.5"), f"{kp}.at")
        off = _length(k["depth_offset"], f"{kp}.depth_offset") if "depth_offset" in k else 0.0
        amp = checks.number(k["amplitude"], f"{kp}.amplitude") if "amplitude" in k else 1.0
        if not (0.0 <= amp <= 10.0):
            raise checks.fail(f"{kp}.amplitude", f"must lie in [0, 10], got {amp}")
        shift = (0.0, 0.0)
        if "shift" in k:
            pair = checks.items(k["shift"], 2, f"{kp}.shift", '["0.5 mm", "0 mm"]')
            shift = (_length(pair[0], f"{kp}.shift[0]"), _length(pair[1], f"{kp}.shift[1]"))
        keys.append((at, Pose(off, amp, shift)))
    try:
        return Motion(tuple(keys), easing)
    except ConfigError as exc:
        raise ConfigError(f"{path}.key: {str(exc).removeprefix('motion: ')}") from None


def load_animated_scene(path: str | Path) -> tuple[Scene, DisplayGeometry, Motion | None]:
    """A scene file with an optional ``[motion]`` table: ``(scene, display, motion)``.

    With ``motion.base`` naming a gallery scene the file holds only the
    ``[motion]`` table and the scene is the gallery's.

    Parameters
    ----------
    path : str or Path
        The TOML file.

    Returns
    -------
    scene : Scene
    geometry : DisplayGeometry
    motion : Motion or None
        None when the file has no ``[motion]`` table.

    Raises
    ------
    ConfigError
        On a bad file (message prefixed with the file name).
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such scene file")
    try:
        cfg = tomllib.loads(path.read_bytes().decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{path.name}: not a valid TOML scene file: {str(exc)[:200]}") from None
    raw = cfg.pop("motion", None)
    try:
        motion = parse_motion(raw) if raw is not None else None
        base = raw.get("base") if isinstance(raw, dict) else None
        if base is not None:
            if cfg:
                raise ConfigError(f"motion.base: a file naming a gallery scene holds only [motion]; "
                                  f"remove {', '.join(sorted(cfg))}")
            scene, geometry = gallery.load(checks.string(base, "motion.base"))
        else:
            loaded = build_scene(parse_scene_config(cfg, path.parent, path.name))
            scene, geometry = loaded.scene, loaded.geometry
    except Passive3DError as exc:
        msg = str(exc)
        if not msg.startswith(path.name):
            raise type(exc)(f"{path.name}: {msg}") from None
        raise
    return scene, geometry, motion


def sequence_times(frames: int, fps: float) -> list[float]:
    """Display time of each frame (s): frame ``i`` at ``i / fps``.

    Parameters
    ----------
    frames : int
    fps : float
        Frames per second (> 0).

    Returns
    -------
    list of float
    """
    if not (math.isfinite(fps) and fps > 0):
        raise ConfigError(f"--fps must be positive, got {fps}")
    return [i / fps for i in range(frames)]
