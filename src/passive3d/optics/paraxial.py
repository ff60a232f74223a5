"""Vectorised paraxial tracing of ray bundles (DESIGN.md conventions).

Rays are recorded where they cross z = 0: position ``(x, y)`` (m) and
lateral direction tangents ``(ax, ay)``. Free space over depth d adds
``d·α`` going in and coming out; a reflection on a surface of slope ``s``
adds ``2 s``; the front layer adds its slope ``s1`` at each crossing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..grid import Cuts, Grid, bilinear, gradient

#: Fixed-point tolerance of the target intersection (m). Depths are ~cm and
#: we want ray transfer to ~1e-12 relative, so 1e-15 m is at round-off.
HIT_TOLERANCE = 1e-15
#: Fixed-point iterations before the bracketing fallback takes over.
MAX_FIXED_POINT_ITERATIONS = 60
#: Samples of the bracketing scan along each unconverged ray.
BRACKET_SAMPLES = 256


@dataclass(frozen=True)
class Rays:
    """A bundle of paraxial rays at the z = 0 plane.

    All five arrays share one shape (any number of dimensions).

    Parameters
    ----------
    x, y : ndarray of float
        Where each ray crosses z = 0 (m).
    ax, ay : ndarray of float
        Its direction tangents ``dx/dz`` and ``dy/dz``.
    alive : ndarray of bool
        False for rays that left an aperture or missed a surface; such rays
        keep their last values so they can be counted.
    """

    x: np.ndarray
    y: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    alive: np.ndarray

    @classmethod
    def make(cls, x, y, ax, ay) -> "Rays":
        """Live rays from positions (m) and tangents, broadcast to one shape and copied."""
        x, y, ax, ay = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, y, ax, ay)))
        return cls(x.copy(), y.copy(), ax.copy(), ay.copy(), np.ones(x.shape, dtype=bool))


@dataclass(frozen=True)
class SampledSurface:
    """A thin layer sampled on a grid, with its slopes precomputed.

    Parameters
    ----------
    height : ndarray, shape grid.shape
        Layer height at each sample (m).
    grid : Grid
        The sample grid (m).
    sx, sy : ndarray, shape grid.shape
        Slopes ``∂h/∂x`` and ``∂h/∂y`` (:func:`passive3d.grid.gradient`).
    """

    height: np.ndarray
    grid: Grid
    sx: np.ndarray = field(repr=False)
    sy: np.ndarray = field(repr=False)

    def slope(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bilinearly interpolated slopes at points (clamped at the border)."""
        return bilinear(self.sx, self.grid, x, y), bilinear(self.sy, self.grid, x, y)


def sampled_surface(height: np.ndarray, grid: Grid, cuts: Cuts | None = None) -> SampledSurface:
    """Wrap a height field on ``grid`` for tracing.

    Parameters
    ----------
    height : ndarray, shape grid.shape
        Layer height (m).
    grid : Grid
        Its sample grid (m).
    cuts : (cut_x, cut_y), optional
        Edges of a torn layer (:attr:`passive3d.design.core.Layer.cuts`):
        the slopes are read one-sided there (:func:`passive3d.grid.gradient`).

    Returns
    -------
    SampledSurface
        The height with its central-difference slopes.
    """
    sx, sy = gradient(height, grid, cuts)
    return SampledSurface(height, grid, sx, sy)


@dataclass(frozen=True)
class DisplayTrace:
    """Result of tracing rays through the display.

    Parameters
    ----------
    out : Rays
        The rays leaving the display, recorded at z = 0.
    back_x, back_y : ndarray, shape of the rays
        Where each ray met the back layer (m).
    """

    out: Rays
    back_x: np.ndarray
    back_y: np.ndarray


def trace_display(front: SampledSurface, back: SampledSurface, layer_distance: float,
                  rays: Rays) -> DisplayTrace:
    """Trace rays through front layer, back mirror, front layer (Appendix A).

    A ray is dead if it enters or leaves outside the front layer or meets
    the back plane outside the back layer.

    Parameters
    ----------
    front, back : SampledSurface
        The front layer's deflection profile z1 at z = 0 and the back
        layer's height z2 at z = D (m).
    layer_distance : float
        D, the distance between the layers (m).
    rays : Rays
        Incoming rays at z = 0.

    Returns
    -------
    DisplayTrace
        The outgoing rays (same shape) and their back-layer hit points.
    """
    D = layer_distance
    sx, sy = front.slope(rays.x, rays.y)
    ax = rays.ax + sx
    ay = rays.ay + sy
    bx = rays.x + D * ax
    by = rays.y + D * ay
    tx, ty = back.slope(bx, by)
    ax = ax + 2.0 * tx
    ay = ay + 2.0 * ty
    ox = bx + D * ax
    oy = by + D * ay
    sx, sy = front.slope(ox, oy)
    alive = (rays.alive & front.grid.contains(rays.x, rays.y) & back.grid.contains(bx, by)
             & front.grid.contains(ox, oy))
    return DisplayTrace(Rays(ox, oy, ax + sx, ay + sy, alive), bx, by)


@dataclass(frozen=True)
class TargetTrace:
    """Result of tracing rays onto a target height field and back to z = 0.

    Parameters
    ----------
    out : Rays
        The reflected rays, recorded at z = 0.
    hit_x, hit_y, hit_z : ndarray, shape of the rays
        Where each ray met the surface (m).
    used_fallback : ndarray of bool, shape of the rays
        Rays whose intersection needed the bracketing fallback.
    """

    out: Rays
    hit_x: np.ndarray
    hit_y: np.ndarray
    hit_z: np.ndarray
    used_fallback: np.ndarray


def intersect(height_fn, x0: np.ndarray, y0: np.ndarray, ax: np.ndarray, ay: np.ndarray,
              z_min: float, z_max: float) -> tuple[np.ndarray, np.ndarray]:
    """First hit depth ``t`` with ``t = z(x0 + t α)`` for each ray.

    A fixed-point iteration ``t <- z(x0 + t α)`` converges when
    ``|∇z · α| < 1`` (always within the paraxial range of gentle surfaces).
    Rays that do not converge — steep flanks such as step edges, where the
    iteration oscillates — fall back to a scan of ``g(t) = t - z(x0 + tα)``
    over ``[z_min, z_max]`` for its first sign change, refined by bisection,
    which returns the *first* surface crossing (the visible one).

    All arrays are 1D.

    Returns
    -------
    t : ndarray
        Hit depth (m).
    fallback : ndarray of bool
        Which rays needed the bracketing fallback.
    """
    t = height_fn(x0, y0)
    todo = np.ones(t.shape, dtype=bool)
    for _ in range(MAX_FIXED_POINT_ITERATIONS):
        idx = np.nonzero(todo)[0]
        tn = height_fn(x0[idx] + t[idx] * ax[idx], y0[idx] + t[idx] * ay[idx])
        done = np.abs(tn - t[idx]) <= HIT_TOLERANCE + 1e-13 * np.abs(tn)
        t[idx] = tn
        todo[idx[done]] = False
        if not todo.any():
            break
    fallback = todo.copy()
    if todo.any():
        idx = np.nonzero(todo)[0]
        t[idx] = _bracket(height_fn, x0[idx], y0[idx], ax[idx], ay[idx], z_min, z_max)
    return t, fallback


def _bracket(height_fn, x0, y0, ax, ay, z_min, z_max) -> np.ndarray:
    lo_t = np.full(x0.shape, z_min)
    span = max(z_max - z_min, 1e-12)
    ts = z_min + span * np.linspace(0.0, 1.0, BRACKET_SAMPLES)
    found = np.zeros(x0.shape, dtype=bool)
    hi_t = np.full(x0.shape, z_max)
    prev = ts[0]
    for tk in ts[1:]:
        g = tk - height_fn(x0 + tk * ax, y0 + tk * ay)
        new = (~found) & (g >= 0)
        lo_t[new] = prev
        hi_t[new] = tk
        found |= new
        prev = tk
        if found.all():
            break
    for _ in range(60):
        mid = 0.5 * (lo_t + hi_t)
        g = mid - height_fn(x0 + mid * ax, y0 + mid * ay)
        up = g >= 0
        hi_t = np.where(up, mid, hi_t)
        lo_t = np.where(up, lo_t, mid)
    return 0.5 * (lo_t + hi_t)


def surface_z_range(surface) -> tuple[float, float]:
    """Bounds of a target surface's height: the scene's depth range widened by its bumps.

    Parameters
    ----------
    surface : object with a ``scene`` attribute
        E.g. :class:`passive3d.scene.TargetSurface`.

    Returns
    -------
    (z_min, z_max) : tuple of float
        Depths (m) that bracket every hit point, bumps included.
    """
    scene = surface.scene
    lo, hi = scene.depth_range
    pad = scene.max_bump_slope() * scene.dot_size + 1e-12
    return (lo - pad, hi + pad)


def trace_target(surface, rays: Rays, z_range: tuple[float, float] | None = None) -> TargetTrace:
    """Trace rays from z = 0 to a target surface, reflect, and back to z = 0.

    Parameters
    ----------
    surface : object with ``height(x, y)`` and ``evaluate(x, y) -> (z, sx, sy)``
        E.g. :class:`passive3d.scene.TargetSurface`.
    rays : Rays
        Incoming rays at z = 0.
    z_range : (z_min, z_max), optional
        Bounds of the surface height for the bracketing fallback (m); by
        default :func:`surface_z_range`.

    Returns
    -------
    TargetTrace
        The reflected rays (same shape), their hit points and which needed the fallback.
    """
    shape = rays.x.shape
    x0, y0 = rays.x.ravel(), rays.y.ravel()
    ax, ay = rays.ax.ravel(), rays.ay.ravel()
    if z_range is None:
        z_range = surface_z_range(surface)
    t, fb = intersect(surface.height, x0.copy(), y0.copy(), ax, ay, *z_range)
    hx, hy = x0 + t * ax, y0 + t * ay
    z, sx, sy = surface.evaluate(hx, hy)
    rax = ax + 2.0 * sx
    ray_ = ay + 2.0 * sy
    ox, oy = hx + z * rax, hy + z * ray_
    inside = surface.scene.grid.contains(hx, hy)
    alive = rays.alive.ravel() & inside
    out = Rays(ox.reshape(shape), oy.reshape(shape), rax.reshape(shape), ray_.reshape(shape),
               alive.reshape(shape))
    return TargetTrace(out, hx.reshape(shape), hy.reshape(shape), z.reshape(shape), fb.reshape(shape))
