"""Design a sequence of scenes frame by frame and pack its SLM frames into one file set.

* :func:`design_frame` designs one frame: Claim 1 (closed form, nothing to
  carry) or Algorithm 1, whose front-layer QP starts from the previous
  frame's :class:`~passive3d.design.qp.FrontSolution` (its heights and ADMM
  state) instead of the coarse-to-fine ladder.
* :func:`design_sequence` walks any iterable of scenes (a generator such as
  :func:`passive3d.dynamic.motion.scene_sequence`), warm-starting each frame
  from the last; by default its back layer is incremental too
  (:class:`~passive3d.design.backlayer.BackLayerCache`: kept where the
  slopes did not change, else refined from the last frame's heights), and a
  frame whose target is the previous frame's is the previous frame.
* :func:`sequence_files` encodes every frame's layers for the SLM and returns
  the whole set (numbered 8-bit PNG frames per layer, the wrapped-phase stack
  per layer, one JSON sidecar per frame with its display time, and a
  ``sequence.json`` index); :func:`passive3d.io.atomic_write_set` writes it
  as one transaction.
"""

from __future__ import annotations

import io
import json
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, replace

import numpy as np

from .. import __version__
from ..design.algorithm1 import assemble_design, front_problem
from ..design.backlayer import BackLayerCache
from ..design.basrelief import claim1
from ..design.core import Design
from ..design.qp import FrontSolution, solve, solve_coarse_to_fine
from ..errors import ConfigError
from ..geometry import DisplayGeometry
from ..scene import Scene
from ..slm.frames import LAYERS, SlmSettings, encode_design
from ..slm.png import encode_png

#: Design methods a sequence can use.
SEQUENCE_METHODS = ("claim1", "algorithm1")
#: What a warm start carries from the previous frame (:func:`carried_state`).
CARRY = ("heights", "state")
SEQUENCE_SCHEMA = "passive3d.slm-sequence"
SEQUENCE_VERSION = 1


@dataclass(frozen=True)
class FrameDesign:
    """One designed frame of a sequence.

    Parameters
    ----------
    index : int
        Frame number.
    design : Design
        Both layers of the frame.
    front : FrontSolution or None
        Algorithm 1's solved front layer (the next frame's warm start); None for Claim 1.
    seconds : float
        Wall time the frame's design took (s).
    warm : bool
        Whether the front-layer QP started from the previous frame.
    """

    index: int
    design: Design
    front: FrontSolution | None
    seconds: float
    warm: bool


def design_frame(scene: Scene, geometry: DisplayGeometry, method: str = "claim1",
                 warm: FrontSolution | None = None, front_shape: tuple[int, int] | None = None,
                 workers: int | None = None, back_cache: BackLayerCache | None = None,
                 **solver_options) -> tuple[Design, FrontSolution | None]:
    """Design one frame; Algorithm 1 warm-started from ``warm`` where given.

    Without ``warm`` this is :func:`passive3d.design.algorithm1` (same
    problem, same coarse-to-fine start, same result); with it the finest QP
    starts from ``warm``'s heights and ADMM state and is solved to the same
    tolerance, so a warm frame differs from the cold one by no more than two
    solutions both within the solver's stopping tolerance.

    Parameters
    ----------
    scene : Scene
        The frame's target.
    geometry : DisplayGeometry
        The display.
    method : {"claim1", "algorithm1"}
        Closed form (bas-relief) or the QP design.
    warm : FrontSolution, optional
        The previous frame's front layer on the same grid (Algorithm 1 only).
    front_shape : (ny, nx), optional
        Algorithm 1's front grid (default one node per dot).
    workers : int, optional
        Threads of the solvers' FFTs.
    back_cache : BackLayerCache, optional
        Algorithm 1: the previous frame's back layer (updated in place), from
        which this frame's is kept or refined
        (:class:`~passive3d.design.backlayer.BackLayerCache`).
    **solver_options
        Passed to :func:`passive3d.design.qp.solve` (e.g. ``tol``).

    Returns
    -------
    design : Design
        The frame's two layers.
    front : FrontSolution or None
        The solved front layer (None for Claim 1).

    Raises
    ------
    ConfigError
        For an unknown method.
    """
    if method == "claim1":
        return claim1(scene, geometry), None
    if method != "algorithm1":
        raise ConfigError(f"sequence method {method!r}; choose one of {SEQUENCE_METHODS}")
    timings: dict = {}
    problem, facets = front_problem(scene, geometry, front_shape, timings)
    t0 = time.perf_counter()
    opts = dict(solver_options)
    opts.setdefault("workers", workers)
    levels = None
    if warm is not None and warm.height.shape == problem.shape:
        sol = solve(problem, warm=warm, **opts)
    else:
        sol, levels = solve_coarse_to_fine(scene, geometry, problem, facets=facets, **opts)
    timings["front_qp_s"] = time.perf_counter() - t0
    extra = {"front_levels": levels} if levels is not None else {"front_warm_start": True}
    design = assemble_design(scene, geometry, sol, None, "algorithm1", timings, extra=extra, workers=workers,
                             back_cache=back_cache)
    return design, sol


def design_sequence(scenes: Iterable[Scene], geometry: DisplayGeometry, method: str = "claim1",
                    warm_start: bool = True, front_shape: tuple[int, int] | None = None,
                    workers: int | None = None, carry: str = "state",
                    incremental: bool | None = None, **solver_options) -> Iterator[FrameDesign]:
    """Design every scene of ``scenes`` in order, each warm-started from the previous frame.

    Parameters
    ----------
    scenes : iterable of Scene
        The frames' targets (a list or a generator).
    geometry : DisplayGeometry
        The display.
    method : {"claim1", "algorithm1"}
        Design method of every frame.
    warm_start : bool
        Start Algorithm 1's QP from the previous frame (default); False designs
        each frame from scratch (the one-frame-at-a-time path).
    front_shape : (ny, nx), optional
        Algorithm 1's front grid.
    workers : int, optional
        Solver threads.
    carry : {"heights", "state"}
        What a warm start carries (:func:`carried_state`).
    incremental : bool, optional
        Incremental frames (default: as ``warm_start``): a frame whose target is
        the previous frame's (:meth:`passive3d.scene.Scene.same_target`) is the
        previous frame (its design and front solution, nothing solved), and
        Algorithm 1's back layer is kept or refined from the previous frame's
        (:class:`~passive3d.design.backlayer.BackLayerCache`). ``False`` designs
        every back layer from scratch.
    **solver_options
        Passed to the front-layer solver.

    Yields
    ------
    FrameDesign
        One per scene, in order.
    """
    if carry not in CARRY:
        raise ConfigError(f"carry {carry!r}; choose one of {CARRY}")
    incremental = warm_start if incremental is None else bool(incremental)
    back_cache = BackLayerCache() if incremental and method == "algorithm1" else None
    prev: FrontSolution | None = None
    last: tuple[Scene, Design] | None = None
    for i, scene in enumerate(scenes):
        t0 = time.perf_counter()
        if incremental and last is not None and last[0].same_target(scene):
            design = last[1] if last[0] is scene else replace(last[1], scene=scene)
            yield FrameDesign(i, design, prev, time.perf_counter() - t0, True)
            continue
        warm = carried_state(prev, carry) if warm_start else None
        design, sol = design_frame(scene, geometry, method, warm, front_shape, workers,
                                   back_cache=back_cache, **solver_options)
        yield FrameDesign(i, design, sol, time.perf_counter() - t0, warm is not None)
        prev = sol
        last = (scene, design)


def carried_state(prev: FrontSolution | None, carry: str = "state") -> FrontSolution | None:
    """The warm start a frame gets from the previous one: its whole ADMM state, or its heights alone.

    The heights alone (duals from zero, ρ from its default) cost as many ADMM
    iterations as a cold finest level whatever they are: measured on the step-edge
    logos at 108 x 192 front nodes, 230 per frame against 220 at the finest level of a
    cold coarse-to-fine solve, even for the same QP started from its own solution,
    because the iterations rebuild the duals and ρ. The whole state (heights,
    splitting variables, duals, ρ) converges at the first check for the same QP (10)
    and in 80 / 100-110 per frame for drifts of 0.04 / 0.08 mm; where the carried
    state is far off (a depth change, a mode change between the hard and softened
    QP) the solver falls back to its heights alone
    (:data:`~passive3d.design.qp.WARM_STATE_BUDGET`, :data:`~passive3d.design.qp.WARM_STATE_FAR`):
    240-250 per frame for depth steps of 0.05-0.1 mm. Hence the default.

    Parameters
    ----------
    prev : FrontSolution or None
        The previous frame's front layer.
    carry : {"heights", "state"}
        What is carried.

    Returns
    -------
    FrontSolution or None
    """
    if prev is None or carry == "state":
        return prev
    return replace(prev, duals=None)


def frame_name(layer: str, index: int) -> str:
    """File name of frame ``index`` of ``layer``'s grey levels (``front_0003.png``).

    Parameters
    ----------
    layer : {"front", "back"}
    index : int

    Returns
    -------
    str
    """
    return f"{layer}_{index:04d}.png"


def _npy(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, a, allow_pickle=False)
    return buf.getvalue()


def encode_frame(fd: FrameDesign, fps: float, settings: SlmSettings | None = None,
                 pose: dict | None = None) -> tuple[dict[str, bytes], dict, dict[str, np.ndarray]]:
    """One frame's SLM files, its index entry and its wrapped phases (nothing written).

    Parameters
    ----------
    fd : FrameDesign
        The designed frame.
    fps : float
        Display rate (frames/s); the frame is shown at ``index / fps`` for ``1 / fps``.
    settings : SlmSettings, optional
        The SLM; default the design's own display.
    pose : dict, optional
        The frame's pose (JSON) for its sidecar.

    Returns
    -------
    files : dict of str to bytes
        ``<layer>_NNNN.png`` (8-bit grey levels as the SLM shows them) and
        ``frame_NNNN.json`` (time, duration, pose, design and encoding
        seconds, both layers' SLM sidecars).
    entry : dict
        The frame's entry of ``sequence.json``.
    wrapped : dict of str to ndarray
        Wrapped phase (rad, float32) per layer.
    """
    if not (fps > 0):
        raise ConfigError(f"fps must be positive, got {fps}")
    s = settings or SlmSettings.from_design(fd.design)
    t0 = time.perf_counter()
    encoded = encode_design(fd.design, s)
    encode_s = time.perf_counter() - t0
    i = fd.index
    files: dict[str, bytes] = {}
    side: dict = {}
    wrapped: dict[str, np.ndarray] = {}
    for fr in encoded:
        files[frame_name(fr.layer, i)] = encode_png(fr.grey)
        wrapped[fr.layer] = fr.wrapped
        side[fr.layer] = fr.sidecar
    entry = {"index": i, "time_s": i / fps, "duration_s": 1.0 / fps,
             "scene": fd.design.scene.name, "method": fd.design.method, "warm_start": fd.warm,
             "design_seconds": fd.seconds, "encode_seconds": encode_s, "pose": pose,
             "files": {layer: frame_name(layer, i) for layer in LAYERS}}
    files[f"frame_{i:04d}.json"] = (json.dumps({**entry, "slm": side}, indent=1) + "\n").encode()
    return files, entry, wrapped


def assemble_sequence(parts: Iterable[tuple[dict[str, bytes], dict, dict[str, np.ndarray]]], fps: float,
                      frame_shape: tuple[int, int] | None, phase_stack: bool = True,
                      extra: dict | None = None) -> tuple[dict[str, bytes], dict]:
    """The file set of a sequence from its frames' :func:`encode_frame` results, in frame order.

    Parameters
    ----------
    parts : iterable of (files, entry, wrapped)
        One per frame, in order.
    fps : float
        Display rate (frames/s).
    frame_shape : (ny, nx) or None
        SLM frame shape recorded in the index.
    phase_stack : bool
        Add ``front_phase.npy`` / ``back_phase.npy`` (rad, float32, ``(frames, ny, nx)``).
    extra : dict, optional
        More entries for ``sequence.json``.

    Returns
    -------
    files : dict of str to bytes
        Every file of the set, ``sequence.json`` last.
    index : dict
        The content of ``sequence.json``.
    """
    files: dict[str, bytes] = {}
    stacks: dict[str, list[np.ndarray]] = {layer: [] for layer in LAYERS}
    entries = []
    for f, entry, wrapped in parts:
        files.update(f)
        entries.append(entry)
        if phase_stack:
            for layer in LAYERS:
                stacks[layer].append(wrapped[layer])
    if phase_stack and entries:
        for layer in LAYERS:
            files[f"{layer}_phase.npy"] = _npy(np.stack(stacks[layer]))
    index = {"schema": SEQUENCE_SCHEMA, "schema_version": SEQUENCE_VERSION, "fps": fps,
             "frames": len(entries), "duration_s": len(entries) / fps,
             "frame_shape": list(frame_shape) if frame_shape else None,
             "phase_stacks": {layer: f"{layer}_phase.npy" for layer in LAYERS} if phase_stack else None,
             "entries": entries, "passive3d_version": __version__, **(extra or {})}
    files["sequence.json"] = (json.dumps(index, indent=1) + "\n").encode()
    return files, index


def sequence_files(frames: Iterable[FrameDesign], fps: float, settings: SlmSettings | None = None,
                   poses: list[dict] | None = None, phase_stack: bool = True,
                   extra: dict | None = None) -> tuple[dict[str, bytes], dict]:
    """Encode every frame's layers and return the file set of the sequence (nothing written).

    Parameters
    ----------
    frames : iterable of FrameDesign
        The designed frames, in order.
    fps : float
        Display rate (frames per second); frame ``i`` is shown at ``i / fps`` for ``1 / fps``.
    settings : SlmSettings, optional
        The SLM; default the first design's own display.
    poses : list of dict, optional
        Per-frame pose (JSON) recorded in the sidecars.
    phase_stack : bool
        Add ``front_phase.npy`` / ``back_phase.npy``: the wrapped phases (rad,
        float32) of all frames, shape ``(frames, ny, nx)``.
    extra : dict, optional
        More entries for ``sequence.json``.

    Returns
    -------
    files : dict of str to bytes
        ``<layer>_NNNN.png``, ``frame_NNNN.json`` (see :func:`encode_frame`),
        the phase stacks and ``sequence.json``.
    index : dict
        The content of ``sequence.json``.
    """
    shape: list = []

    def parts():
        s = settings
        for fd in frames:
            s = s or SlmSettings.from_design(fd.design)
            shape[:] = [s.shape]
            pose = poses[fd.index] if poses is not None and fd.index < len(poses) else None
            yield encode_frame(fd, fps, s, pose)

    collected = list(parts())
    return assemble_sequence(collected, fps, shape[0] if shape else None, phase_stack, extra)
