"""Interactive rendering for the viewer: the renderer's physics, with traced rays reused.

A viewer update changes either the light or the camera. The backward trace
(camera rays through the target or the display, :mod:`passive3d.render`)
depends only on the camera, the optics model and the sampling; the light
only enters the final per-pixel integral (``light_eval`` + ``finish_pixel``
of :mod:`passive3d.render.kernels`). :class:`LiveRenderer` therefore keeps
the traced exit rays of the last few cameras in an explicit, bounded
:class:`RayCache`, so dragging the light costs one integral per image and
dragging the viewpoint one trace plus one integral. The numbers are the
renderer's own: ``tests/test_viewer_live.py`` checks them against
:func:`passive3d.render.image.image`.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from ..design.core import Design
from ..errors import ConfigError
from ..grid import Grid
from ..render import kernels as rk
from ..render.cameras import Camera, camera_params
from ..render.estimator import Sampling, camera_samples
from ..render.image import backward_tracer, layer_grid
from ..render.lights import Light, light_params
from ..render.surfaces import display_arrays, target_arrays

SIDES = ("target", "display")
OPTICS = ("paraxial", "exact")

#: Samples per pixel by quality: ``draft`` while dragging (2x2 positions, one
#: camera direction), ``fine`` once the pointer is released (3x3 positions,
#: 2x2 directions over the camera's acceptance disc).
QUALITY = {"draft": Sampling(2, 1), "fine": Sampling(3, 2)}

#: Traced ray bundles kept (per side, optics, quality and camera). Four covers
#: target + display at two qualities for the current camera; each entry of a
#: 192 x 108 fine image holds 0.75 M rays (30 MB).
CACHE_ENTRIES = 4


# Not cached on disk: numba's cache is keyed on this file only, so a cached copy
# would keep stale versions of the renderer's kernels it inlines.
@nb.njit(cache=False, parallel=True)
def _shade(ex, ey, lx, ly, alive, light, npos, ndir, smooth, out_val, out_lost, out_miss):
    """Per-pixel light integral of traced rays shaped ``(ny, nx, S)`` (renderer kernels)."""
    ny, nx, S = ex.shape
    for iy in nb.prange(ny):
        qx = np.empty(S)
        qy = np.empty(S)
        rad = np.empty(S)
        w = np.empty(S)
        for ix in range(nx):
            for s in range(S):
                qx[s], qy[s], rad[s], w[s] = rk.light_eval(light, ex[iy, ix, s], ey[iy, ix, s],
                                                           lx[iy, ix, s], ly[iy, ix, s])
            out_val[iy, ix], out_lost[iy, ix], out_miss[iy, ix] = rk.finish_pixel(
                qx, qy, rad, w, alive[iy, ix], npos, ndir, smooth)


@dataclass(frozen=True)
class Traced:
    """Exit rays of one camera's samples, shaped ``(ny, nx, S)``, and what tracing cost."""

    ex: np.ndarray
    ey: np.ndarray
    lx: np.ndarray
    ly: np.ndarray
    alive: np.ndarray
    seconds: float

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in (self.ex, self.ey, self.lx, self.ly, self.alive))


class RayCache:
    """A bounded, thread-safe least-recently-used store of :class:`Traced` bundles."""

    def __init__(self, entries: int = CACHE_ENTRIES) -> None:
        if entries < 1:
            raise ConfigError("the ray cache needs at least one entry")
        self.entries = int(entries)
        self._items: OrderedDict[tuple, Traced] = OrderedDict()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def get(self, key: tuple) -> Traced | None:
        with self._lock:
            item = self._items.get(key)
            if item is None:
                self.misses += 1
                return None
            self._items.move_to_end(key)
            self.hits += 1
            return item

    def put(self, key: tuple, item: Traced) -> None:
        with self._lock:
            self._items[key] = item
            self._items.move_to_end(key)
            while len(self._items) > self.entries:
                self._items.popitem(last=False)

    def __len__(self) -> int:
        return len(self._items)

    @property
    def nbytes(self) -> int:
        with self._lock:
            return sum(t.nbytes for t in self._items.values())


@dataclass(frozen=True)
class LiveImage:
    """One rendered image (radiance ratio per pixel, as :class:`passive3d.render.image.Image`)."""

    values: np.ndarray
    lost: np.ndarray
    missed: np.ndarray
    grid: Grid
    side: str
    optics: str
    quality: str
    trace_seconds: float
    shade_seconds: float
    cached: bool


@dataclass
class LiveRenderer:
    """Renders target and display images of one design on a fixed pixel grid.

    Parameters
    ----------
    design : Design
        What to show; the target comes from ``design.scene``.
    grid : Grid, optional
        Pixel grid on the front layer; default one pixel per dot over the
        whole layer (192 x 108 on the prototype).
    cache : RayCache, optional
        Where traced bundles are kept (default a new one of
        :data:`CACHE_ENTRIES`).

    The renderer's parallel kernels must not run from two threads at once
    (numba's default threading layer), so tracing and shading hold one lock.
    """

    design: Design
    grid: Grid | None = None
    cache: RayCache = field(default_factory=RayCache)

    def __post_init__(self) -> None:
        self.grid = self.grid or layer_grid(self.design)
        self._display_args = display_arrays(self.design).args()
        self._target_args = target_arrays(self.design.scene).args()
        self._lock = threading.Lock()

    def _trace(self, side: str, optics: str, cam: np.ndarray, sampling: Sampling) -> Traced:
        t0 = time.perf_counter()
        x0, y0, ax, ay = camera_samples(self.grid, cam, sampling, slice(None))
        shape = (self.grid.ny, self.grid.nx, sampling.per_pixel)
        flat = [np.ascontiguousarray(v.reshape(-1)) for v in (x0, y0, -ax, -ay)]
        if optics == "paraxial":
            if side == "display":
                out = rk.trace_display_many(*flat, *self._display_args)
            else:
                out = rk.trace_target_many(*flat, *self._target_args)
        else:
            out = backward_tracer(self.design, side, "exact")(*flat)
        ex, ey, lx, ly, alive = (np.ascontiguousarray(np.asarray(v).reshape(shape)) for v in out)
        return Traced(ex, ey, lx, ly, alive.astype(np.bool_), time.perf_counter() - t0)

    def render(self, side: str, light: Light, camera: Camera, optics: str = "paraxial",
               quality: str = "draft", smooth: bool = True) -> LiveImage:
        """Image of ``side`` ("target" or "display") under ``light`` seen by ``camera``.

        Values are the renderer's radiance ratio (1 = a mirror sending the
        whole light disc into the camera); ``lost`` and ``missed`` are the
        fractions of each pixel's rays that left an aperture or missed the light.
        """
        if side not in SIDES:
            raise ConfigError(f"side must be one of {SIDES}, got {side!r}")
        if optics not in OPTICS:
            raise ConfigError(f"optics must be one of {OPTICS}, got {optics!r}")
        if quality not in QUALITY:
            raise ConfigError(f"quality must be one of {tuple(QUALITY)}, got {quality!r}")
        sampling = QUALITY[quality]
        cam = camera_params(camera)
        lp = light_params(light)
        key = (side, optics, quality, tuple(float(c) for c in cam))
        with self._lock:
            traced = self.cache.get(key)
            cached = traced is not None
            if traced is None:
                traced = self._trace(side, optics, cam, sampling)
                self.cache.put(key, traced)
            t0 = time.perf_counter()
            val = np.zeros(self.grid.shape)
            lost = np.zeros(self.grid.shape)
            miss = np.zeros(self.grid.shape)
            _shade(traced.ex, traced.ey, traced.lx, traced.ly, traced.alive, lp, sampling.n_pos,
                   sampling.n_dir, smooth, val, lost, miss)
            shade_s = time.perf_counter() - t0
        return LiveImage(val, lost, miss, self.grid, side, optics, quality,
                         0.0 if cached else traced.seconds, shade_s, cached)
