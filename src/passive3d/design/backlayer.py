"""The back layer of Algorithm 1 (paper Sec. 4.2, Eqs. 14-17).

Given the front layer ``z1`` (a smooth lens profile on a coarse grid):

1. **Mapping.** The ray leaving target point ``X`` straight toward the
   viewer (α = 0 at z = 0, the centre of its bundle within [-Ω_M, Ω_M]) is
   deflected by the front layer and meets the back layer at
   ``g(X) = X + D s1(X)``. ``g`` depends on the front layer only and is a
   smooth bijection (``1 + D ∂s1 > 0`` for every lens of Eq. 11); its
   inverse ``f = g^{-1}`` maps back-layer points to target points. It is
   found by Newton's method on a coarse set of back-layer points and
   interpolated to the back-layer grid (f is smooth). For Claim 1's lens,
   ``f(x) = (c/D) x + c t1`` (Eq. 33).
2. **Slopes.** Eq. (15): ``s2(x) = z^v(f(x)) s^v(f(x)) / D - s1(f(x))``, for
   the smooth target (outside the target footprint ``z^v s^v`` is taken as 0;
   target slopes beyond ±Ω_M, never seen in the angular range, are cropped).
3. **Heights.** The smooth part is integrated by least squares,
   ``min |∇h - s2|^2`` with forward differences and Neumann boundaries,
   solved exactly by a DCT-II Poisson solve. The non-integrable residual
   ``∇h - s2`` is reported (it vanishes when the slope field is a gradient,
   e.g. for Claim 1).
4. **Micro-bumps** are carried through the mapping: each axis' bump profile
   ``ζ_a`` of the dot containing ``f(x)`` is copied as
   ``(z^v/D)/J_aa · ζ_a(f(x))``, with ``J = ∂f/∂x``, so its slopes are
   ``(z^v/D) ζ_a'`` as Eq. (15) asks (for Claim 1, ``J = c/D`` and this is
   Eq. 4's ``ζ(f(x))``). Bumps are cropped to Ω_M (Fig. 5b).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.fft as sfft

from ..brdf import bump_height_1d, local_coordinates
from ..geometry import DisplayGeometry
from ..grid import Grid, bilinear, gradient
from ..scene import Scene

#: Newton iterations for the inverse mapping; the lens is smooth and the
#: iteration converges quadratically from x to round-off in a few steps.
MAPPING_ITERATIONS = 12


@dataclass(frozen=True)
class BackLayer:
    """The designed back layer and its report.

    Attributes
    ----------
    height : ndarray
        ``z2`` on ``grid`` (m): integrated smooth part plus carried bumps.
    grid : Grid
    smooth : ndarray
        The integrated smooth part alone (m).
    map_x, map_y : ndarray
        ``f`` on ``grid``: the target point each back-layer point shows (m).
    residual_rms, residual_max : float
        Non-integrable part of the Eq. (15) slope field inside the active
        window (slope units).
    slope_max : float
        Largest |slope| of ``height`` inside the active window.
    slope_excess_fraction : float
        Fraction of active back-layer cells whose slope exceeds S_M.
    active : (x_min, x_max, y_min, y_max)
        Image of the target footprint on the back layer, ``g(footprint)``.
    """

    height: np.ndarray
    grid: Grid
    smooth: np.ndarray = field(repr=False)
    map_x: np.ndarray = field(repr=False)
    map_y: np.ndarray = field(repr=False)
    residual_rms: float = 0.0
    residual_max: float = 0.0
    slope_max: float = 0.0
    slope_excess_fraction: float = 0.0
    active: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def report(self) -> dict:
        return {
            "nonintegrable_residual_rms": self.residual_rms,
            "nonintegrable_residual_max": self.residual_max,
            "back_slope_max": self.slope_max,
            "back_slope_excess_fraction": self.slope_excess_fraction,
        }


def forward_map(front: np.ndarray, front_grid: Grid, D: float, x: np.ndarray, y: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """``g(X) = X + D s1(X)``: where the central ray of target point X meets the back layer (m)."""
    sx, sy = gradient(front, front_grid)
    return x + D * bilinear(sx, front_grid, x, y), y + D * bilinear(sy, front_grid, x, y)


def inverse_map(front: np.ndarray, front_grid: Grid, D: float, xb: np.ndarray, yb: np.ndarray,
                iterations: int = MAPPING_ITERATIONS) -> tuple[np.ndarray, np.ndarray]:
    """``f = g^{-1}``: the target point shown at back-layer points ``(xb, yb)`` (m).

    Newton's method with the Jacobian ``I + D ∇∇z1`` of the front layer.
    """
    sx, sy = gradient(front, front_grid)
    hxx, hxy = gradient(sx, front_grid)
    hyx, hyy = gradient(sy, front_grid)
    hxy = 0.5 * (hxy + hyx)
    X, Y = xb.copy(), yb.copy()
    for _ in range(iterations):
        rx = X + D * bilinear(sx, front_grid, X, Y) - xb
        ry = Y + D * bilinear(sy, front_grid, X, Y) - yb
        a = 1.0 + D * bilinear(hxx, front_grid, X, Y)
        d = 1.0 + D * bilinear(hyy, front_grid, X, Y)
        b = D * bilinear(hxy, front_grid, X, Y)
        det = a * d - b * b
        X = X - (d * rx - b * ry) / det
        Y = Y - (a * ry - b * rx) / det
    return X, Y


def integrate_slopes(sx: np.ndarray, sy: np.ndarray, grid: Grid, workers: int | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares height from a slope field (DCT-II Poisson solve, Neumann).

    Minimises ``Σ (Dx h - ŝx)^2 + Σ (Dy h - ŝy)^2`` with forward differences
    and ŝ the node slopes averaged onto the edges; the normal equations are
    diagonal in the DCT-II basis. Returns ``(h, rx, ry)`` with the edge
    residuals ``Dx h - ŝx`` (shape (ny, nx-1)) and ``Dy h - ŝy`` ((ny-1, nx)).
    """
    dy, dx = grid.pitch
    ny, nx = sx.shape
    ex = 0.5 * (sx[:, 1:] + sx[:, :-1])
    ey = 0.5 * (sy[1:, :] + sy[:-1, :])
    # divergence: Dx' ex + Dy' ey
    div = np.zeros((ny, nx))
    div[:, :-1] -= ex / dx
    div[:, 1:] += ex / dx
    div[:-1, :] -= ey / dy
    div[1:, :] += ey / dy
    lx = 4.0 * np.sin(np.pi * np.arange(nx) / (2 * nx)) ** 2 / dx ** 2
    ly = 4.0 * np.sin(np.pi * np.arange(ny) / (2 * ny)) ** 2 / dy ** 2
    den = ly[:, None] + lx[None, :]
    den[0, 0] = 1.0
    w = workers or -1
    hh = sfft.dctn(div, type=2, norm="ortho", workers=w) / den
    hh[0, 0] = 0.0
    h = sfft.idctn(hh, type=2, norm="ortho", workers=w)
    rx = (h[:, 1:] - h[:, :-1]) / dx - ex
    ry = (h[1:, :] - h[:-1, :]) / dy - ey
    return h, rx, ry


def carried_bumps(scene: Scene, fx: np.ndarray, fy: np.ndarray, scale_x: np.ndarray,
                  scale_y: np.ndarray, angular_range: float) -> np.ndarray:
    """Bump heights of the target dots at ``f``, each axis scaled (m); BRDFs cropped to Ω_M."""
    i, j, u, v = local_coordinates(fx, fy, scene.dot_origin, scene.dot_size)
    inside = (i >= 0) & (i < scene.materials.shape[0]) & (j >= 0) & (j < scene.materials.shape[1])
    i = np.clip(i, 0, scene.materials.shape[0] - 1)
    j = np.clip(j, 0, scene.materials.shape[1] - 1)
    m = scene.materials[i, j]
    out = np.zeros(fx.shape)
    for k, b in enumerate(scene.brdfs):
        b = b.cropped(angular_range)
        if b.is_mirror:
            continue
        sel = (m == k) & inside
        if not np.any(sel):
            continue
        out[sel] = (scale_x[sel] * bump_height_1d(u[sel], b.beta_x, scene.dot_size, b.lobe)
                    + scale_y[sel] * bump_height_1d(v[sel], b.beta_y, scene.dot_size, b.lobe))
    return out


def design_back_layer(scene: Scene, geometry: DisplayGeometry, front: np.ndarray, front_grid: Grid,
                      back_grid: Grid | None = None, bumps: bool = True,
                      workers: int | None = None) -> BackLayer:
    """Design the back layer for a given front layer (Algorithm 1, steps 2-3).

    Parameters
    ----------
    scene : Scene
    geometry : DisplayGeometry
    front : ndarray
        Front-layer profile ``z1`` (m) on ``front_grid``.
    back_grid : Grid, optional
        Default: the SLM grid.
    bumps : bool
        Carry the micro-bumps through the mapping (Sec. 3.2, Fig. 4b).
    """
    D = geometry.layer_distance
    S = geometry.slope_bound
    bg = back_grid or geometry.slm_grid()
    # 1. mapping f on a coarse copy of the back grid, then interpolated
    ny_c = max(8, min(bg.ny, front_grid.ny * 2))
    nx_c = max(8, min(bg.nx, front_grid.nx * 2))
    h, w = bg.size
    cg = Grid.centered((ny_c, nx_c), (h / ny_c, w / nx_c))
    cX, cY = cg.mesh()
    fxc, fyc = inverse_map(front, front_grid, D, cX, cY)
    jxx, _ = gradient(fxc, cg)
    _, jyy = gradient(fyc, cg)
    BX, BY = bg.mesh()
    fx = bilinear(fxc, cg, BX, BY)
    fy = bilinear(fyc, cg, BX, BY)
    # 2. Eq. (15) slopes of the smooth part
    gx, gy = gradient(scene.depth, scene.grid)
    inside = scene.grid.contains(fx, fy)
    z = bilinear(scene.depth, scene.grid, fx, fy)
    # facets steeper than Ω_M are never seen (Fig. 5b); their slope is cropped
    Om = geometry.angular_range
    mx = np.where(inside, z * np.clip(bilinear(gx, scene.grid, fx, fy), -Om, Om), 0.0)
    my = np.where(inside, z * np.clip(bilinear(gy, scene.grid, fx, fy), -Om, Om), 0.0)
    s1x, s1y = gradient(front, front_grid)
    s2x = mx / D - bilinear(s1x, front_grid, fx, fy)  # Eq. (15)
    s2y = my / D - bilinear(s1y, front_grid, fx, fy)
    # 3. least-squares heights
    smooth, rx, ry = integrate_slopes(s2x, s2y, bg, workers)
    # 4. bumps through the mapping
    height = smooth
    if bumps:
        kx = (z / D) / bilinear(jxx, cg, BX, BY)
        ky = (z / D) / bilinear(jyy, cg, BX, BY)
        height = smooth + carried_bumps(scene, fx, fy, kx, ky, geometry.angular_range)
    # active window = g(footprint)
    x0, x1, y0, y1 = scene.footprint
    ex = np.array([x0, x1, x1, x0])
    ey = np.array([y0, y0, y1, y1])
    gxp, gyp = forward_map(front, front_grid, D, ex, ey)
    active = (float(gxp.min()), float(gxp.max()), float(gyp.min()), float(gyp.max()))
    act = (BX >= active[0]) & (BX <= active[1]) & (BY >= active[2]) & (BY <= active[3])
    act_x = act[:, 1:] & act[:, :-1]
    act_y = act[1:, :] & act[:-1, :]
    res = np.concatenate([rx[act_x], ry[act_y]]) if act.any() else np.zeros(1)
    tx, ty = gradient(height, bg)
    slope = np.maximum(np.abs(tx), np.abs(ty))[act] if act.any() else np.zeros(1)
    return BackLayer(height, bg, smooth, fx, fy,
                     residual_rms=float(np.sqrt(np.mean(res ** 2))),
                     residual_max=float(np.max(np.abs(res))),
                     slope_max=float(slope.max()),
                     slope_excess_fraction=float(np.mean(slope > S * (1 + 1e-9))),
                     active=active)
