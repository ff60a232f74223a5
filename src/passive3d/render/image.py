"""Images of the target or of the display under one light and one camera.

:func:`image` is the entry point. The paraxial path runs compiled kernels
(:mod:`passive3d.render.kernels`); ``engine="numpy"`` runs the same trace
with the foundation's vectorised functions, and ``optics="exact"`` uses
:mod:`passive3d.optics.exact` (vectorised).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..design.core import Design
from ..errors import ConfigError
from ..grid import Grid
from ..optics.exact import trace_display_exact, trace_target_exact
from ..optics.paraxial import Rays, trace_display, trace_target
from ..scene import Scene, target_surface
from . import kernels
from .cameras import Camera, camera_params
from .estimator import Sampling, render_numpy
from .lights import Light, light_params
from .surfaces import display_arrays, target_arrays

SIDES = ("target", "display")
#: Pixel estimators: the sampled reference (positions x camera directions) and the
#: hit-plane estimator of :mod:`passive3d.render.hitplane` (telecentric cameras only).
ESTIMATORS = ("reference", "hitplane")
OPTICS = ("paraxial", "exact")
ENGINES = ("numba", "numpy")
#: Bands of rows a compiled render is split into when a progress callback is given.
PROGRESS_BANDS = 20


@dataclass(frozen=True)
class Image:
    """A rendered image at dot resolution, with its energy accounting.

    Attributes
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
        return 1.0 - self.lost - self.missed

    @property
    def rays(self) -> int:
        return int(self.values.size * self.sampling.per_pixel)


def default_grid(obj: Scene | Design) -> Grid:
    """The scene's dot grid: one pixel per dot."""
    scene = obj.scene if isinstance(obj, Design) else obj
    return scene.dot_grid


def layer_grid(design: Design, dot: float | None = None) -> Grid:
    """A dot-pitch grid covering the whole front layer (e.g. 192 x 108 dots on the prototype)."""
    dot = dot or design.scene.dot_size
    h, w = design.front.grid.size
    return Grid.centered((int(round(h / dot)), int(round(w / dot))), dot)


def _resolve(obj, side: str) -> tuple[Scene | None, Design | None]:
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
    """A vectorised ``(x0, y0, ax, ay) -> (ex, ey, lx, ly, alive)`` for the numpy engine."""
    scene, design = _resolve(obj, side)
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


def image(obj: Scene | Design, light: Light, camera: Camera, *, side: str = "display",
          optics: str = "paraxial", sampling: Sampling | None = None, grid: Grid | None = None,
          engine: str = "numba", smooth: bool = True, progress=None, estimator: str = "reference") -> Image:
    """Render the target or the display of ``obj`` as seen by ``camera`` under ``light``.

    Parameters
    ----------
    obj : Scene or Design
        A design (either side) or a bare scene (target only).
    light, camera
        From :mod:`passive3d.render.lights` / :mod:`passive3d.render.cameras`.
    side : {"display", "target"}
    optics : {"paraxial", "exact"}
        Exact optics always run on the numpy engine.
    sampling : Sampling
        Samples per pixel (default 4x4 positions x 16x16 directions).
    grid : Grid
        Pixel grid on the focus plane; default one pixel per dot of the scene.
    engine : {"numba", "numpy"}
    smooth : bool
        Footprint-smoothed light test (default) or plain hit counting.
    progress : callable(int), optional
        Called with the number of finished pixel rows (numpy engine).
    estimator : {"reference", "hitplane"}
        ``"hitplane"`` integrates over hit points instead (converged without
        a ``sampling``; an :class:`OrthographicCamera` focused on z = 0 and
        paraxial optics only, see :mod:`passive3d.render.hitplane`).
    """
    if estimator not in ESTIMATORS:
        raise ConfigError(f"estimator must be one of {ESTIMATORS}, got {estimator!r}")
    if estimator == "hitplane":
        from .hitplane import fast_image, supported

        if optics != "paraxial" or not supported(camera):
            raise ConfigError("the hitplane estimator needs paraxial optics and an OrthographicCamera "
                              "focused on z = 0 with a positive acceptance")
        # (fast_image also refuses displays of wide-lobe scenes, with its own message)
        im = fast_image(obj, light, camera, side=side, grid=grid)
        if progress is not None:
            progress(im.grid.ny)
        return im
    sampling = sampling or Sampling()
    grid = grid or default_grid(obj)
    scene, design = _resolve(obj, side)
    if engine not in ENGINES:
        raise ConfigError(f"engine must be one of {ENGINES}, got {engine!r}")
    if optics not in OPTICS:
        raise ConfigError(f"optics must be one of {OPTICS}, got {optics!r}")
    lp = light_params(light)
    cp = camera_params(camera)
    t0 = time.perf_counter()
    if engine == "numba" and optics == "paraxial":
        val = np.zeros(grid.shape)
        lost = np.zeros(grid.shape)
        miss = np.zeros(grid.shape)
        u, v, a, b = sampling.cell_centres()
        args = display_arrays(design).args() if side == "display" else target_arrays(scene).args()
        kernel = kernels.render_display if side == "display" else kernels.render_target
        # one call for the whole image, or bands of rows when someone watches the progress
        step = grid.ny if progress is None else max(1, -(-grid.ny // PROGRESS_BANDS))
        for r0 in range(0, grid.ny, step):
            r1 = min(r0 + step, grid.ny)
            pg = np.array([r1 - r0, grid.nx, grid.origin[0] + r0 * grid.pitch[0], grid.origin[1],
                           grid.pitch[0], grid.pitch[1]])
            kernel(pg, u, v, a, b, cp, lp, *args, smooth, val[r0:r1], lost[r0:r1], miss[r0:r1])
            if progress is not None:
                progress(r1 - r0)
    else:
        tr = backward_tracer(obj, side, optics)
        val, lost, miss = render_numpy(tr, grid, lp, cp, sampling, smooth=smooth, progress=progress)
    return Image(val, grid, lost, miss, side, optics, light, camera, sampling,
                 time.perf_counter() - t0)


def pair(design: Design, light: Light, camera: Camera, **kw) -> tuple[Image, Image]:
    """``(target, display)`` images of a design under the same light and camera."""
    return (image(design, light, camera, side="target", **kw),
            image(design, light, camera, side="display", **kw))
