"""Interactive rendering for the viewer: the renderer's physics, with traced rays reused.

A viewer update changes either the light or the camera. The backward trace
(camera rays through the target or the display) depends only on the camera,
the optics model and the sampling; the light only enters the final
per-pixel integral. :class:`LiveRenderer` uses the renderer's public
trace-once / shade-many API (:func:`passive3d.render.trace`,
:func:`passive3d.render.shade`) and keeps the traced bundles of the last few
cameras in an explicit, bounded :class:`RayCache`, so dragging the light
costs one integral per image and dragging the viewpoint one trace plus one
integral. Once the pointer is released, the ``fine`` image is
``render.image(..., estimator="auto")`` wherever its policy
(:func:`passive3d.render.choose_estimator`) picks the converged hit-plane
estimator, from the renderer's own :class:`~passive3d.render.HitCache` (its
tables depend on the surface only and are built once per side); where the
policy picks the reference, the fine sampling is traced and shaded like the
draft. The numbers are the renderer's own: ``tests/test_viewer_live.py``
checks them against :func:`passive3d.render.image`.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..design.core import Design
from ..errors import ConfigError
from ..grid import Grid
from ..render import HitCache, TracedBundle, choose_estimator, image, layer_grid, shade, trace
from ..render.cameras import Camera, camera_params
from ..render.estimator import Sampling
from ..render.hitimage import focus_pad, table_tangent
from ..render.lights import Light
from ..render.surfaces import display_arrays, target_arrays

SIDES = ("target", "display")
OPTICS = ("paraxial", "exact")

#: Samples per pixel by quality: ``draft`` while dragging (2x2 positions, one
#: camera direction), ``fine`` once the pointer is released (3x3 positions,
#: 2x2 directions over the camera's acceptance disc). For the paraxial optics
#: and the viewer's telecentric camera ``fine`` is instead the converged
#: hit-plane estimator where the renderer's policy picks it
#: (:func:`passive3d.render.choose_estimator`); the sampling here is then
#: only used where it picks the reference (exact optics, targets of wide lobes).
QUALITY = {"draft": Sampling(2, 1), "fine": Sampling(3, 2)}

#: Traced ray bundles kept (per side, optics, quality and camera). Four covers
#: target + display at two qualities for the current camera; each entry of a
#: 192 x 108 fine image holds 0.75 M rays (25 MB).
CACHE_ENTRIES = 4

#: Bands of rows a fine trace is split into when it may be cancelled between them.
TRACE_BANDS = 8

#: Bytes of hit tables the renderer keeps (least recently used dropped first). A
#: target's table of the prototype's 192 x 108 image for views inside the page's
#: discs (1.5 Omega_M) holds under 20 MB (a view of tangent 0.3 widens it to ~65 MB,
#: one of tangent 1 to over 300 MB); a Claim-1 display with folded bumps, sampled
#: finer per dot, about 115 MB (a 4.8 x 6.4 mm plane at 33 mm); an Algorithm-1 display
#: on its back layer's cells (``HitSampling.lattice``), 214 MiB for step-edge-logos and
#: 389 MiB for the 2000 x 2000 layers of synthetic-step. A fine image whose table would
#: not fit is the reference's fine sampling instead (its rays kept in the RayCache).
HIT_CACHE_BYTES = 512 * 2**20

#: A traced bundle (kept under its old name for the cache's callers).
Traced = TracedBundle


class RayCache:
    """A bounded, thread-safe least-recently-used store of :class:`Traced` bundles.

    Parameters
    ----------
    entries : int
        Most bundles kept (at least 1); the least recently used one goes first.
    """

    def __init__(self, entries: int = CACHE_ENTRIES) -> None:
        if entries < 1:
            raise ConfigError("the ray cache needs at least one entry")
        self.entries = int(entries)
        self._items: OrderedDict[tuple, Traced] = OrderedDict()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def get(self, key: tuple) -> Traced | None:
        """The bundle stored under ``key`` (now the most recently used), else None; counts hits and misses."""
        with self._lock:
            item = self._items.get(key)
            if item is None:
                self.misses += 1
                return None
            self._items.move_to_end(key)
            self.hits += 1
            return item

    def put(self, key: tuple, item: Traced) -> None:
        """Store ``item`` under ``key``, dropping the least recently used bundles beyond ``entries``."""
        with self._lock:
            self._items[key] = item
            self._items.move_to_end(key)
            while len(self._items) > self.entries:
                self._items.popitem(last=False)

    def __len__(self) -> int:
        return len(self._items)

    @property
    def nbytes(self) -> int:
        """Memory the stored bundles' rays hold (bytes)."""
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

    Notes
    -----
    The renderer's parallel kernels must not run from two threads at once
    (numba's default threading layer), so tracing and shading hold one lock.
    """

    design: Design
    grid: Grid | None = None
    cache: RayCache = field(default_factory=RayCache)

    def __post_init__(self) -> None:
        self.grid = self.grid or layer_grid(self.design)
        self._lock = threading.Lock()
        # the packed surfaces (slopes of both 1920 x 1080 layers) are built once, not per trace
        self._arrays = {"display": display_arrays(self.design), "target": target_arrays(self.design.scene)}
        # hit tables of the converged estimator (they depend on the surface only)
        self.hits = HitCache(max_bytes=HIT_CACHE_BYTES)

    def _trace(self, side: str, optics: str, camera: Camera, sampling: Sampling) -> TracedBundle:
        paraxial = optics == "paraxial"
        return trace(self.design, camera, side=side, optics=optics, sampling=sampling, grid=self.grid,
                     engine="numba" if paraxial else "numpy", arrays=self._arrays[side] if paraxial else None)

    def _table_fits(self, side: str, camera: Camera) -> bool:
        """Whether the hit table this camera needs is kept, or would fit in the hit cache's bound.

        A wide view (a large tangent) widens the table by ``depth x tangent``
        on every side; one beyond :data:`HIT_CACHE_BYTES` is not built (the
        fine image is then the reference's fine sampling, whose traced rays
        the bounded :class:`RayCache` keeps).
        """
        tangent = table_tangent(self.design, camera, self.hits.cover)
        pad = focus_pad(float(getattr(camera, "focus_depth", 0.0)), tangent, self.grid)
        return self.hits.keeps(self.design, side, self.grid, pad, tangent)

    def _trace_banded(self, side: str, optics: str, camera: Camera, sampling: Sampling,
                      check: Callable[[], None]) -> TracedBundle:
        """:meth:`_trace` in bands of :data:`TRACE_BANDS` rows, calling ``check`` before each band.

        Each pixel's samples depend on that pixel alone, so the bands joined
        are the whole trace (to rounding of the band origins).
        """
        g = self.grid
        step = max(1, -(-g.ny // TRACE_BANDS))
        parts, seconds = [], 0.0
        for r0 in range(0, g.ny, step):
            check()
            r1 = min(r0 + step, g.ny)
            band = Grid((r1 - r0, g.nx), g.pitch, (g.origin[0] + r0 * g.pitch[0], g.origin[1]))
            part = trace(self.design, camera, side=side, optics=optics, sampling=sampling, grid=band,
                         engine="numba" if optics == "paraxial" else "numpy",
                         arrays=self._arrays[side] if optics == "paraxial" else None)
            parts.append(part)
            seconds += part.seconds
        cat = {k: np.concatenate([getattr(p, k) for p in parts], axis=0) for k in ("ex", "ey", "lx", "ly", "alive")}
        return TracedBundle(grid=g, sampling=sampling, side=side, optics=optics, camera=camera, seconds=seconds,
                            **cat)

    def render(self, side: str, light: Light, camera: Camera, optics: str = "paraxial",
               quality: str = "draft", smooth: bool = True, check: Callable[[], None] | None = None) -> LiveImage:
        """Image of ``side`` ("target" or "display") under ``light`` seen by ``camera``.

        Values are the renderer's radiance ratio (1 = a mirror sending the
        whole light disc into the camera); ``lost`` and ``missed`` are the
        fractions of each pixel's rays that left an aperture or missed the light.

        Parameters
        ----------
        side : {"target", "display"}
        light : Light
        camera : Camera
        optics : {"paraxial", "exact"}
        quality : {"draft", "fine"}
        smooth : bool
            Smooth shading over each sample's cell (as :func:`passive3d.render.shade`).
        check : callable() or None
            Called before the render and, for a fine image traced here, between
            its bands of rows; it raises to stop the render (the viewer's queue
            cancels a superseded fine render so).

        Returns
        -------
        LiveImage
        """
        if side not in SIDES:
            raise ConfigError(f"side must be one of {SIDES}, got {side!r}")
        if optics not in OPTICS:
            raise ConfigError(f"optics must be one of {OPTICS}, got {optics!r}")
        if quality not in QUALITY:
            raise ConfigError(f"quality must be one of {tuple(QUALITY)}, got {quality!r}")
        sampling = QUALITY[quality]
        cam = camera_params(camera)
        if check is not None:
            check()
        if quality == "fine" and choose_estimator(self.design, camera, optics, side)[0] != "reference" \
                and self._table_fits(side, camera):
            with self._lock:
                img = image(self.design, light, camera, side=side, optics=optics, grid=self.grid,
                            estimator="auto", cache=self.hits)
            built = img.meta["table_built_seconds"]
            return LiveImage(img.values, img.lost, img.missed, self.grid, side, optics, quality,
                             built, img.seconds - built, built == 0.0)
        key = (side, optics, quality, tuple(float(c) for c in cam))
        with self._lock:
            traced = self.cache.get(key)
            cached = traced is not None
            if traced is None:
                if check is not None and quality == "fine":
                    traced = self._trace_banded(side, optics, camera, sampling, check)
                else:
                    traced = self._trace(side, optics, camera, sampling)
                self.cache.put(key, traced)
            t0 = time.perf_counter()
            img = shade(traced, light, smooth=smooth)
            shade_s = time.perf_counter() - t0
        return LiveImage(img.values, img.lost, img.missed, self.grid, side, optics, quality,
                         0.0 if cached else traced.seconds, shade_s, cached)
