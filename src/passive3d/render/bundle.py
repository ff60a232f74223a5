"""Trace once, shade many: a camera's traced ray bundle, re-lit by any light.

The backward trace of a camera's samples through the target or the display
(:mod:`passive3d.render.core`) does not depend on the light: the light only
enters the per-pixel integral over the exit rays. :func:`trace` keeps those
exit rays (``(ny, nx, S)`` arrays, float64, 33 bytes per ray) and
:func:`shade` integrates them against a light, giving exactly the
:class:`~passive3d.render.image.Image` that :func:`~passive3d.render.image.image`
returns for the same inputs (the same compiled functions on the same rays).
Interactive tools trace when the viewpoint moves and shade when the light
moves. Memory grows with ``pixels x sampling.per_pixel``: a 192 x 108 image
at (2, 1) holds 83 k rays (2.7 MB); at the default (4, 16) 85 M rays (2.8 GB),
so pass a small sampling for interactive use.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..design.core import Design
from ..errors import ConfigError
from ..grid import Grid
from ..gridkernels import pack_grid
from ..scene import Scene
from . import kernels
from .cameras import Camera, camera_params
from .core import ENGINES, OPTICS, Image, backward_tracer, default_grid, resolve
from .estimator import Sampling, camera_samples
from .lights import Light, light_params
from .surfaces import DisplayArrays, TargetArrays, display_arrays, target_arrays

#: Largest bundle :func:`trace` builds (rays); beyond it, render with :func:`image` instead.
MAX_BUNDLE_RAYS = 64_000_000


@dataclass(frozen=True)
class TracedBundle:
    """Exit rays of a camera's samples, shaped ``(ny, nx, S)``, ``S = sampling.per_pixel``.

    Parameters
    ----------
    ex, ey : ndarray, shape (ny, nx, S)
        Exit points on z = 0 (m).
    lx, ly : ndarray, shape (ny, nx, S)
        Exit direction tangents toward the light side.
    alive : ndarray of bool, shape (ny, nx, S)
        Whether the ray stayed inside every aperture.
    grid : Grid
        The pixel grid on the camera's focus plane (m), shape ``(ny, nx)``.
    sampling : Sampling
        The samples per pixel that were traced.
    side : {"target", "display"}
        What was traced.
    optics : {"paraxial", "exact"}
        The ray model used.
    camera : OrthographicCamera or PerspectiveCamera
        The camera whose samples these are.
    seconds : float
        Time the trace took (s).
    """

    ex: np.ndarray
    ey: np.ndarray
    lx: np.ndarray
    ly: np.ndarray
    alive: np.ndarray
    grid: Grid
    sampling: Sampling
    side: str
    optics: str
    camera: Camera
    seconds: float

    @property
    def rays(self) -> int:
        """Number of traced rays, ``ny nx S``."""
        return int(self.ex.size)

    @property
    def nbytes(self) -> int:
        """Memory the ray arrays hold (bytes)."""
        return sum(a.nbytes for a in (self.ex, self.ey, self.lx, self.ly, self.alive))


def trace(obj: Scene | Design, camera: Camera, *, side: str = "display", optics: str = "paraxial",
          sampling: Sampling | None = None, grid: Grid | None = None, engine: str = "numba",
          arrays: DisplayArrays | TargetArrays | None = None) -> TracedBundle:
    """Trace ``camera``'s samples through one side of ``obj`` once, to be lit by :func:`shade`.

    Parameters
    ----------
    obj : Scene or Design
        A design (either side) or a bare scene (target only).
    camera : OrthographicCamera or PerspectiveCamera
        Whose pixel samples are traced.
    side : {"display", "target"}
        What is traced.
    optics : {"paraxial", "exact"}
        Exact optics always run on the numpy engine.
    sampling : Sampling, optional
        Samples per pixel (default ``Sampling()``).
    grid : Grid, optional
        Pixel grid on the focus plane (m); default one pixel per dot of the scene.
    engine : {"numba", "numpy"}
        Implementation of the paraxial trace.
    arrays : DisplayArrays or TargetArrays, optional
        The packed surfaces of that side (:func:`display_arrays` of the
        design, :func:`target_arrays` of its scene) when the caller traces the
        same object many times (an interactive viewer); built here otherwise.

    Returns
    -------
    TracedBundle
        The exit rays, shape ``(ny, nx, sampling.per_pixel)``.

    Raises
    ------
    ConfigError
        For an unknown optics or engine, or more than :data:`MAX_BUNDLE_RAYS` rays.
    """
    sampling = sampling or Sampling()
    grid = grid or default_grid(obj)
    scene, design = resolve(obj, side)
    if optics not in OPTICS:
        raise ConfigError(f"optics must be one of {OPTICS}, got {optics!r}")
    if engine not in ENGINES:
        raise ConfigError(f"engine must be one of {ENGINES}, got {engine!r}")
    n = grid.ny * grid.nx * sampling.per_pixel
    if n > MAX_BUNDLE_RAYS:
        raise ConfigError(f"a traced bundle of {n} rays is too large (limit {MAX_BUNDLE_RAYS}); "
                          "use a smaller sampling or grid, or render with image()")
    cp = camera_params(camera)
    shape = (grid.ny, grid.nx, sampling.per_pixel)
    t0 = time.perf_counter()
    if engine == "numba" and optics == "paraxial":
        ex, ey, lx, ly = (np.empty(shape) for _ in range(4))
        alive = np.empty(shape, dtype=np.bool_)
        u, v, a, b = sampling.cell_centres()
        pg = pack_grid(grid)
        if side == "display":
            if not isinstance(arrays, DisplayArrays):
                arrays = display_arrays(design)
            kernels.trace_display_pixels(pg, u, v, a, b, cp, *arrays.args(), ex, ey, lx, ly, alive)
        else:
            if not isinstance(arrays, TargetArrays):
                arrays = target_arrays(scene)
            kernels.trace_target_pixels(pg, u, v, a, b, cp, *arrays.args(), ex, ey, lx, ly, alive)
    else:
        x0, y0, ax, ay = camera_samples(grid, cp, sampling, slice(None))
        flat = [np.ascontiguousarray(t.reshape(-1)) for t in (x0, y0, -ax, -ay)]
        out = backward_tracer(obj, side, optics)(*flat)
        ex, ey, lx, ly, alive = (np.ascontiguousarray(np.asarray(t).reshape(shape)) for t in out)
        alive = alive.astype(np.bool_)
    return TracedBundle(ex, ey, lx, ly, alive, grid, sampling, side, optics, camera,
                        time.perf_counter() - t0)


def shade(bundle: TracedBundle, light: Light, *, smooth: bool = True) -> Image:
    """The image of a traced bundle under ``light`` (the same numbers as :func:`passive3d.render.image`).

    Parameters
    ----------
    bundle : TracedBundle
        Rays from :func:`trace`.
    light : CollimatedLight or PointLight or AreaLight
        The light tested against every exit ray.
    smooth : bool
        Footprint-smoothed light test (default) or plain hit counting.

    Returns
    -------
    Image
        On ``bundle.grid``; ``seconds`` is the shading time alone.
    """
    if not isinstance(bundle, TracedBundle):
        raise ConfigError(f"shade needs a TracedBundle from trace(), got {type(bundle).__name__}")
    lp = light_params(light)
    g = bundle.grid
    val, lost, miss = np.zeros(g.shape), np.zeros(g.shape), np.zeros(g.shape)
    t0 = time.perf_counter()
    kernels.shade_traced(bundle.ex, bundle.ey, bundle.lx, bundle.ly, bundle.alive, lp, bundle.sampling.n_pos,
                         bundle.sampling.n_dir, bool(smooth), val, lost, miss)
    return Image(val, g, lost, miss, bundle.side, bundle.optics, light, bundle.camera, bundle.sampling,
                 time.perf_counter() - t0)
