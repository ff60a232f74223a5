"""What every estimator of the renderer shares: the image type, the sides and what to trace.

The estimators (the sampled reference of :mod:`passive3d.render.image`, the
hit-plane estimator of :mod:`passive3d.render.hitplane`, the traced bundles
of :mod:`passive3d.render.bundle`) import this module at module level, so
none of them needs another to get: :class:`Image`, :data:`SIDES`,
:func:`resolve` (a scene or design and a side -> the scene and design to
trace), :func:`backward_tracer` (their vectorised trace for the numpy
engine), :class:`RenderRequest` (what :func:`passive3d.render.image` hands
every estimator), and the pixel grids :func:`default_grid`,
:func:`layer_grid`, :func:`pad_grid`, :func:`shift_grid`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..design.core import Design
from ..errors import ConfigError
from ..grid import Grid
from ..optics.exact import trace_display_exact, trace_target_exact
from ..optics.paraxial import Rays, trace_display, trace_target
from ..pictures import degrees, mm_image, new_figure, png
from ..scene import Scene, target_surface
from .cameras import Camera
from .estimator import Sampling
from .lights import Light
from .surfaces import display_arrays

#: The two things rendered: the target (the scene's relief) and the display (the design's two layers).
SIDES = ("target", "display")
#: Ray models: the paraxial one of the compiled kernels and the exact refraction of ``optics.exact``.
OPTICS = ("paraxial", "exact")
#: Implementations of the reference estimator's trace.
ENGINES = ("numba", "numpy")


@dataclass(frozen=True)
class Image:
    """A rendered image at dot resolution, with its energy accounting.

    Parameters
    ----------
    values : ndarray, shape grid.shape
        Radiance toward the camera relative to the light's radiance, averaged
        over the pixel and the camera's acceptance (1 = a perfect mirror that
        sends the whole light disc into the camera).
    grid : Grid
        Pixel centres on the camera's focus plane (m).
    lost : ndarray
        Fraction of each pixel's camera rays that left an aperture (the
        display layers, the target's footprint): counted, not dropped.
    missed : ndarray
        Fraction of each pixel's camera rays that survived but do not reach
        the light. ``hit = 1 - lost - missed`` (before the light's weight).
    side : {"target", "display"}
        What was rendered.
    optics : {"paraxial", "exact"}
        The ray model used.
    light : CollimatedLight or PointLight or AreaLight
        The light.
    camera : OrthographicCamera or PerspectiveCamera
        The camera.
    sampling : Sampling or None
        The reference's samples per pixel (the hit-plane estimator's images
        carry the sampling they were asked for).
    seconds : float
        Time the render took (s).
    meta : dict
        What made the image: ``"estimator"`` and ``"estimator_reason"``
        (set by :func:`passive3d.render.image`), and the estimator's own
        entries (the hit-plane estimator's ``"subpixels"``,
        ``"focus_emulated"``, ``"table_built_seconds"``...).
    """

    values: np.ndarray
    grid: Grid
    lost: np.ndarray
    missed: np.ndarray
    side: str
    optics: str
    light: Light
    camera: Camera
    sampling: Sampling
    seconds: float = 0.0
    meta: dict = field(default_factory=dict)

    @property
    def hit(self) -> np.ndarray:
        """Fraction of each pixel's camera rays that reach the light, ``1 - lost - missed``."""
        return 1.0 - self.lost - self.missed

    @property
    def rays(self) -> int:
        """Number of camera rays the sampling stands for (pixels x samples per pixel)."""
        return int(self.values.size * self.sampling.per_pixel)

    def __repr__(self) -> str:
        """One line: side, size, mean, estimator, light and camera."""
        ny, nx = self.values.shape
        return (f"Image({self.side}, {nx}x{ny} px at {self.grid.pitch[1] * 1e6:.0f} um, "
                f"mean {float(np.mean(self.values)):.4g}, estimator "
                f"{self.meta.get('estimator', 'unknown')}, {describe_light(self.light)}, "
                f"{describe_camera(self.camera)}, {self.seconds:.2f} s)")

    def plot(self, reference: Image | None = None):
        """A labelled figure of the image, or of ``reference`` | this image | their difference.

        Parameters
        ----------
        reference : Image, optional
            The image to compare with (e.g. the target of this display image):
            three panels on one grey scale, the difference on a diverging one.

        Returns
        -------
        matplotlib.figure.Figure
            The figure (pyplot-free; :func:`passive3d.io.save_figure` writes it).
        """
        label = "radiance (1 = mirror)"
        if reference is None:
            fig, (ax,) = new_figure(1)
            mm_image(ax, self.values, self.grid, label, self._title(), vmin=0.0)
        else:
            if reference.values.shape != self.values.shape:
                raise ConfigError(f"cannot compare a {reference.values.shape} image with a "
                                  f"{self.values.shape} one; render both on one grid")
            fig, axes = new_figure(3)
            top = max(float(self.values.max()), float(reference.values.max()), 1e-12)
            mm_image(axes[0], reference.values, reference.grid, label, reference._title(),
                     vmin=0.0, vmax=top)
            mm_image(axes[1], self.values, self.grid, label, self._title(), vmin=0.0, vmax=top)
            diff = self.values - reference.values
            lim = max(float(np.abs(diff).max()), 1e-12)
            ref_sum = float(np.abs(reference.values).sum())
            err = float(np.abs(diff).sum()) / ref_sum if ref_sum > 0 else float("nan")
            mm_image(axes[2], diff, self.grid, "difference (1 = mirror)",
                     f"{self.side} - {reference.side}: rel. L1 {err:.3f}", cmap="RdBu_r",
                     vmin=-lim, vmax=lim)
        fig.suptitle(f"{describe_light(self.light)}; {describe_camera(self.camera)}", fontsize=9)
        return fig

    def save(self, path, reference: Image | None = None):
        """Write :meth:`plot`'s figure atomically (format from the suffix).

        Parameters
        ----------
        path : str or path-like
            Output file (``.png``, ``.svg``, ``.pdf``).
        reference : Image, optional
            As in :meth:`plot`.

        Returns
        -------
        pathlib.Path
            The path written.
        """
        from ..io import save_figure

        return save_figure(self.plot(reference), path)

    def _repr_png_(self) -> bytes:
        """The notebook picture: :meth:`plot` as PNG."""
        return png(self.plot())

    def _title(self) -> str:
        return f"{self.side}, mean {float(np.mean(self.values)):.3g} ({self.meta.get('estimator', '?')})"


def describe_light(light) -> str:
    """A light in words, angles in degrees and positions in mm.

    Parameters
    ----------
    light : CollimatedLight or PointLight or AreaLight
        The light.

    Returns
    -------
    str
        E.g. ``"collimated light (2.00 deg, 0.00 deg), 1.00 deg wide"``.
    """
    if hasattr(light, "direction"):
        tx, ty = light.direction
        return (f"collimated light ({degrees(tx):.2f} deg, {degrees(ty):.2f} deg), "
                f"{np.degrees(light.angular_size):.2f} deg wide")
    x, y, z = (v * 1e3 for v in light.position)
    kind = type(light).__name__.replace("Light", "").lower()
    return f"{kind} light at ({x:.1f}, {y:.1f}, {z:.1f}) mm, radius {light.radius * 1e3:.2f} mm"


def describe_camera(camera) -> str:
    """A camera in words, angles in degrees and positions in mm.

    Parameters
    ----------
    camera : OrthographicCamera or PerspectiveCamera
        The camera.

    Returns
    -------
    str
        E.g. ``"telecentric view (0.00 deg, 0.00 deg), focus 0.0 mm"``.
    """
    if hasattr(camera, "direction"):
        tx, ty = camera.direction
        return (f"telecentric view ({degrees(tx):.2f} deg, {degrees(ty):.2f} deg), "
                f"focus {camera.focus_depth * 1e3:.1f} mm")
    x, y, z = (v * 1e3 for v in camera.position)
    return f"camera at ({x:.1f}, {y:.1f}, {z:.1f}) mm, focus {camera.focus_depth * 1e3:.1f} mm"


@dataclass(frozen=True)
class RenderRequest:
    """The arguments of :func:`passive3d.render.image` past ``(obj, light, camera)``, as every estimator gets them.

    An estimator is a function ``(obj, light, camera, request) -> Image``; it
    reads the fields it uses and ignores the others.

    Attributes
    ----------
    side : {"target", "display"}
    optics : {"paraxial", "exact"}
    sampling : Sampling or None
        The sampled reference's samples per pixel (None: its default).
    grid : Grid or None
        Pixel grid on the focus plane (None: :func:`default_grid`).
    engine : {"numba", "numpy"}
    smooth : bool
        Footprint-smoothed light test of the sampled reference.
    progress : callable(done, total) or None
        Told the pixel rows finished (:mod:`passive3d.progress`).
    hit_sampling : HitSampling or None
        Hit samples per dot of the hit-plane estimator (None: its default).
    cache : HitCache or None
        Hit tables kept across images (:class:`passive3d.render.hitimage.HitCache`).
    wave : WaveSettings or None
        The wave estimator's settings (:class:`passive3d.wave.WaveSettings`; None: its defaults).
    """

    side: str = "display"
    optics: str = "paraxial"
    sampling: Sampling | None = None
    grid: Grid | None = None
    engine: str = "numba"
    smooth: bool = True
    progress: Callable[[int, int], Any] | None = None
    hit_sampling: Any = None
    cache: Any = None
    wave: Any = None


def resolve(obj: Scene | Design, side: str) -> tuple[Scene, Design | None]:
    """The scene and the design to trace for ``side`` of ``obj``.

    Parameters
    ----------
    obj : Scene or Design
        A design (either side) or a bare scene (target only).
    side : {"target", "display"}

    Returns
    -------
    (Scene, Design or None)
        The scene (the design's own for a design) and the design (None for a bare scene).

    Raises
    ------
    ConfigError
        An unknown side, a display asked of a bare scene, or an object that is neither.
    """
    if side not in SIDES:
        raise ConfigError(f"side must be one of {SIDES}, got {side!r}")
    if isinstance(obj, Design):
        return obj.scene, obj
    if isinstance(obj, Scene):
        if side == "display":
            raise ConfigError("a display image needs a Design, got a bare Scene")
        return obj, None
    raise ConfigError(f"render needs a Scene or a Design, got {type(obj).__name__}")


def backward_tracer(obj: Scene | Design, side: str, optics: str):
    """A vectorised ``(x0, y0, ax, ay) -> (ex, ey, lx, ly, alive)`` for the numpy engine.

    Parameters
    ----------
    obj : Scene or Design
    side : {"target", "display"}
    optics : {"paraxial", "exact"}

    Returns
    -------
    callable
        Takes rays entering at z = 0 (positions m and direction tangents,
        1-D arrays of one length) and returns their exit points on z = 0,
        exit tangents toward the light and whether each stayed in every aperture.
    """
    scene, design = resolve(obj, side)
    if optics not in OPTICS:
        raise ConfigError(f"optics must be one of {OPTICS}, got {optics!r}")
    if side == "target":
        surf = target_surface(scene)

        def tr(x0, y0, ax, ay):
            rays = Rays.make(x0, y0, ax, ay)
            o = (trace_target if optics == "paraxial" else trace_target_exact)(surf, rays).out
            return o.x, o.y, o.ax, o.ay, o.alive
        return tr
    arr = display_arrays(design)

    def tr(x0, y0, ax, ay):
        rays = Rays.make(x0, y0, ax, ay)
        if optics == "paraxial":
            o = trace_display(arr.front, arr.back, arr.layer_distance, rays).out
        else:
            o = trace_display_exact(arr.front, arr.back, arr.layer_distance,
                                    design.geometry.refractive_index, rays).out
        return o.x, o.y, o.ax, o.ay, o.alive
    return tr


def default_grid(obj: Scene | Design) -> Grid:
    """The scene's dot grid: one pixel per dot.

    Parameters
    ----------
    obj : Scene or Design

    Returns
    -------
    Grid
        ``scene.dot_grid`` (pitch one dot, m).
    """
    scene = obj.scene if isinstance(obj, Design) else obj
    return scene.dot_grid


def layer_grid(design: Design, dot: float | None = None) -> Grid:
    """A dot-pitch grid covering the whole front layer (e.g. 192 x 108 dots on the prototype).

    Parameters
    ----------
    design : Design
    dot : float, optional
        Pixel pitch (m); default the scene's dot size.

    Returns
    -------
    Grid
        Centred on the axis, ``round(layer size / dot)`` pixels per axis.
    """
    dot = dot or design.scene.dot_size
    h, w = design.front.grid.size
    return Grid.centered((int(round(h / dot)), int(round(w / dot))), dot)


def pad_grid(grid: Grid, pad: int) -> Grid:
    """``grid`` grown by ``pad`` pixels on every side (same pitch, same pixel centres).

    Parameters
    ----------
    grid : Grid
    pad : int
        Pixels added before the first and after the last row and column.

    Returns
    -------
    Grid
        Shape ``(ny + 2 pad, nx + 2 pad)``.
    """
    (dy, dx), (y0, x0) = grid.pitch, grid.origin
    return Grid((grid.ny + 2 * pad, grid.nx + 2 * pad), grid.pitch, (y0 - pad * dy, x0 - pad * dx))


def shift_grid(grid: Grid, dx: float, dy: float) -> Grid:
    """``grid`` moved by ``(dx, dy)`` metres (same shape and pitch).

    Parameters
    ----------
    grid : Grid
    dx, dy : float
        Shift along x and y (m).

    Returns
    -------
    Grid
        Origin ``(y0 + dy, x0 + dx)``.
    """
    return Grid(grid.shape, grid.pitch, (grid.origin[0] + dy, grid.origin[1] + dx))
