"""Exact (non-paraxial) 3D ray tracing of the target and of the display (Appendix B).

Rays use unit direction vectors; reflection is ``r = d - 2 (d·n) n``, refraction
is Snell's law in vector form. Ray/surface intersections are solved exactly on
the (interpolated) height fields by root finding. Rays are *recorded* on the
plane z = 0 exactly like paraxial rays, so results compare one to one: a ray
is ``(x, y)`` where its line crosses z = 0 and its direction tangents
``(dx/dz, dy/dz)`` going in, or ``(dx/d(-z), dy/d(-z))`` coming out.

The front layer is a thin glass plate of index η (air on both sides): a flat
face at z = 0 and a profiled face at ``z = -T(x, y)``, with the thickness
``T = (z1 - min z1) / (η - 1)`` chosen so that its paraxial deflection is the
design's deflection profile z1 (DESIGN.md folds η - 1 into z1, Eq. 23). The
back layer is a mirror at ``z = D + z2(x, y)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..grid import bilinear
from .paraxial import Rays, SampledSurface, intersect, surface_z_range


def unit(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The vectors ``(x, y, z)`` scaled to unit length (component arrays of one shape)."""
    n = np.sqrt(x * x + y * y + z * z)
    return x / n, y / n, z / n


def reflect(d: tuple, n: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Law of reflection ``r = d - 2 (d·n) n`` (``n`` unit, either orientation)."""
    dn = d[0] * n[0] + d[1] * n[1] + d[2] * n[2]
    return d[0] - 2 * dn * n[0], d[1] - 2 * dn * n[1], d[2] - 2 * dn * n[2]


def refract(d: tuple, n: tuple, n1: float, n2: float) -> tuple[tuple, np.ndarray]:
    """Snell's law from index ``n1`` into ``n2``; returns the direction and a total-internal-reflection mask.

    ``d`` and ``n`` are unit vectors; ``n`` may point either way.
    """
    dn = d[0] * n[0] + d[1] * n[1] + d[2] * n[2]
    sgn = np.where(dn > 0, -1.0, 1.0)
    nx, ny, nz = n[0] * sgn, n[1] * sgn, n[2] * sgn
    cosi = -(d[0] * nx + d[1] * ny + d[2] * nz)
    r = n1 / n2
    k = 1.0 - r * r * (1.0 - cosi * cosi)
    tir = k < 0
    sk = np.sqrt(np.maximum(k, 0.0))
    f = r * cosi - sk
    return (r * d[0] + f * nx, r * d[1] + f * ny, r * d[2] + f * nz), tir


def _normal(sx: np.ndarray, sy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit normal of the surface ``z = h(x, y)`` with slopes ``(sx, sy)``."""
    return unit(-sx, -sy, np.ones_like(sx))


@dataclass(frozen=True)
class ExactTrace:
    """Rays after an exact trace, recorded at z = 0, plus the surface hit points.

    Parameters
    ----------
    out : Rays
        The outgoing rays, recorded at z = 0.
    hit_x, hit_y, hit_z : ndarray, shape of the rays
        Where each ray met the reflecting surface (the target, or the back
        mirror of a display) (m).
    """

    out: Rays
    hit_x: np.ndarray
    hit_y: np.ndarray
    hit_z: np.ndarray


def trace_target_exact(surface, rays: Rays, z_range: tuple[float, float] | None = None) -> ExactTrace:
    """Exact reflection of rays on a target height field (law of reflection, exact hit).

    Parameters
    ----------
    surface : TargetSurface
        A :class:`passive3d.scene.TargetSurface` (height and slopes, bumps included).
    rays : Rays
        Incoming rays ``(x, y, dx/dz, dy/dz)`` at z = 0.
    z_range : (z_min, z_max), optional
        Bounds of the surface height for the intersection's bracketing
        fallback (m); by default :func:`passive3d.optics.paraxial.surface_z_range`.

    Returns
    -------
    ExactTrace
        The reflected rays (same shape), dead where they leave the scene's
        grid or go deeper, and their hit points.
    """
    shape = rays.x.shape
    x0, y0, ax, ay = (np.ravel(v) for v in (rays.x, rays.y, rays.ax, rays.ay))
    if z_range is None:
        z_range = surface_z_range(surface)
    t, _ = intersect(surface.height, x0.copy(), y0.copy(), ax, ay, *z_range)
    hx, hy = x0 + t * ax, y0 + t * ay
    z, sx, sy = surface.evaluate(hx, hy)
    d = unit(ax, ay, np.ones_like(ax))
    r = reflect(d, _normal(sx, sy))
    rz = np.where(r[2] < 0, r[2], -1e-300)
    lx, ly = r[0] / -rz, r[1] / -rz
    ok = (r[2] < 0) & surface.scene.grid.contains(hx, hy) & np.ravel(rays.alive)
    ox, oy = hx + z * lx, hy + z * ly
    out = Rays(ox.reshape(shape), oy.reshape(shape), lx.reshape(shape), ly.reshape(shape), ok.reshape(shape))
    return ExactTrace(out, hx.reshape(shape), hy.reshape(shape), z.reshape(shape))


class _Front:
    """The front plate's profiled face ``z = -T(x, y)`` from a deflection profile."""

    def __init__(self, front: SampledSurface, eta: float):
        self.s = front
        self.k = 1.0 / (eta - 1.0)
        self.zmin = float(front.height.min())
        self.depth = float(front.height.max() - self.zmin) * self.k

    def height(self, x, y):
        return -(bilinear(self.s.height, self.s.grid, x, y) - self.zmin) * self.k

    def slope(self, x, y):
        sx, sy = self.s.slope(x, y)
        return -sx * self.k, -sy * self.k


def _hit_front(front: _Front, x, y, tx, ty, z0):
    """Where the line through ``(x, y, z0)`` with tangents ``(tx, ty)`` = d(x, y)/dz meets the profiled face."""
    # line: X(z) = x + (z - z0) tx; foundation's intersect solves t = h(X0 + t α) with X0 = X(0)
    X0, Y0 = x - z0 * tx, y - z0 * ty
    lo = -front.depth - 1e-12
    t, _ = intersect(front.height, X0.copy(), Y0.copy(), tx, ty, lo, 1e-12)
    return X0 + t * tx, Y0 + t * ty, t


def trace_display_exact(front: SampledSurface, back: SampledSurface, layer_distance: float,
                        refractive_index: float, rays: Rays) -> ExactTrace:
    """Exact trace through the front plate (Snell, η), to the back mirror (reflection) and out.

    Rays die when they meet the plate or the mirror outside its grid, or
    undergo total internal reflection.

    Parameters
    ----------
    front : SampledSurface
        The front layer's deflection profile z1 (m); the plate's profiled
        face is ``-(z1 - min z1) / (η - 1)``.
    back : SampledSurface
        The back mirror's height z2 (m) about z = D.
    layer_distance : float
        D (m).
    refractive_index : float
        η of the front plate.
    rays : Rays
        Incoming rays at z = 0.

    Returns
    -------
    ExactTrace
        The outgoing rays (same shape) and their hit points on the back mirror.
    """
    shape = rays.x.shape
    eta = float(refractive_index)
    D = float(layer_distance)
    x0, y0, ax, ay = (np.ravel(v).astype(float) for v in (rays.x, rays.y, rays.ax, rays.ay))
    alive = np.ravel(rays.alive).copy()
    fr = _Front(front, eta)
    # 1. profiled face (entering glass)
    hx, hy, hz = _hit_front(fr, x0, y0, ax, ay, 0.0)
    alive &= front.grid.contains(hx, hy)
    sx, sy = fr.slope(hx, hy)
    d = unit(ax, ay, np.ones_like(ax))
    d, tir = refract(d, _normal(sx, sy), 1.0, eta)
    alive &= ~tir
    # 2. flat face z = 0 (leaving glass)
    fx = hx + (0.0 - hz) * d[0] / d[2]
    fy = hy + (0.0 - hz) * d[1] / d[2]
    zero = np.zeros_like(fx)
    flat = (zero, zero, np.ones_like(fx))
    d, tir = refract(d, flat, eta, 1.0)
    alive &= ~tir
    # 3. back mirror z = D + z2(x, y)
    tx, ty = d[0] / d[2], d[1] / d[2]

    def back_height(x, y):
        return D + bilinear(back.height, back.grid, x, y)

    zlo = D + float(back.height.min()) - 1e-12
    zhi = D + float(back.height.max()) + 1e-12
    t, _ = intersect(back_height, fx.copy(), fy.copy(), tx, ty, zlo, zhi)
    bx, by = fx + t * tx, fy + t * ty
    alive &= back.grid.contains(bx, by)
    bsx, bsy = back.slope(bx, by)
    d = reflect(d, _normal(bsx, bsy))
    alive &= d[2] < 0
    dz = np.where(d[2] < 0, d[2], -1e-300)
    # 4. flat face z = 0 (entering glass)
    gx = bx + (0.0 - t) * d[0] / dz
    gy = by + (0.0 - t) * d[1] / dz
    d, tir = refract(d, flat, 1.0, eta)
    alive &= ~tir
    dz = np.where(d[2] < 0, d[2], -1e-300)
    # 5. profiled face (leaving glass)
    ex, ey, ez = _hit_front(fr, gx, gy, d[0] / dz, d[1] / dz, 0.0)
    alive &= front.grid.contains(ex, ey)
    sx, sy = fr.slope(ex, ey)
    d, tir = refract(d, _normal(sx, sy), eta, 1.0)
    alive &= ~tir & (d[2] < 0)
    dz = np.where(d[2] < 0, d[2], -1e-300)
    lx, ly = d[0] / -dz, d[1] / -dz
    # record on z = 0
    ox, oy = ex + ez * lx, ey + ez * ly
    out = Rays(ox.reshape(shape), oy.reshape(shape), lx.reshape(shape), ly.reshape(shape),
               alive.reshape(shape))
    return ExactTrace(out, bx.reshape(shape), by.reshape(shape), t.reshape(shape))
