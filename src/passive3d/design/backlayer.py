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
2. **Slopes.** Eq. (15) with the target's *total* facet slope (smooth slope
   plus the micro-bump slope of the dot at ``f(x)``, Eq. 17):
   ``s2(x) = z^v(f(x)) t(f(x)) / D - s1(f(x))``. Outside the target
   footprint the target shows nothing, so by default (``dark_outside``)
   the out-of-footprint axes are saturated at ``±0.9 S_M`` pointing outward
   (:data:`OUTSIDE_SATURATION`), like an invisible facet (step 3); otherwise the target is
   continued from its edge (a zero continuation would put a curl into the
   field at the footprint's edge and bend the least-squares heights inside).
   The bump of each dot is laid out *folded* by default
   (:func:`passive3d.brdf.display_bump_slope_1d`): a lobe depends only on
   the distribution of facet slopes over a dot, which is below the viewer's
   resolution, so the display may reorder them. Eq. (7)'s parabola has a
   slope jump of 2β at every dot edge; on SLM cells a few per dot the
   cell-sized slope differences smear it, which narrows the lobe and
   concentrates its light (a matte plane's in-range lobe at 13 cells per
   dot: 1.4-1.6x too dense with the parabola, within 7 % folded). The folded profile is
   continuous, 0 at the dot edges, and its height is 0 there for every
   material, so it is also integrable across material boundaries (the
   non-integrable residual of the Sec. 6.1 step fell from rms 0.0126 to 0.007).
   The renderer reads central differences of the heights, the node slopes
   smoothed by ``[1, 2, 1]/4``, which lowers the fold's two kinks (the lobe's
   extremes) by half a cell's slope change; by default (``restore_peaks``) a
   one-cell triangle on each kink puts them back (:func:`_peak_spike`).
3. **Invisible facets.** A target facet whose slope is beyond the angular
   range on either axis (``|t_a| > Ω_M``: step flanks, stage edges, the
   cropped tails of wide lobes, Fig. 5b) reflects every incident direction
   of the range out of the range: it is dark in the target whatever its
   slope. Its Eq. (15) slope often exceeds S_M and is unshowable. The back
   layer *saturates* it instead: on each out-of-range axis
   ``s2 = sign(t_a) S_M``, the showable slope that deflects light farthest
   toward where the target facet sends it (the in-range axis keeps Eq. 15,
   clipped to ±S_M). The display facet then has half-vector
   ``≈ s1 + s2`` with ``|s1 + s2| <= 2 S_M``: where ``2 S_M < Ω_M + |h_min|``
   it cannot be made fully dark — it is lit only for the light/view pairs
   whose half-vector equals its own, a narrow glint toward the edge of the
   range (a mirror facet has no lobe) instead of the target's darkness.
   Visible facets whose Eq. (15) slope exceeds S_M (a softened
   Eq. 18) are clipped too and counted separately: that is what the design
   gave up.
4. **Heights.** The slope field is integrated by least squares,
   ``min |∇h - s2|^2`` with forward differences and Neumann boundaries,
   solved exactly by a DCT-II Poisson solve. Micro-bumps are integrated with
   the smooth part, so they are carried through the mapping with slopes
   ``(z^v/D) ζ'(f(x))`` as Eq. (15) asks (for Claim 1 that is Eq. 4's
   ``ζ(f(x))``), and a change of material between dots costs a small
   least-squares residual instead of a height jump. The non-integrable
   residual ``∇h - s2`` is reported.

The per-pixel stages run as compiled, parallel kernels (one pass over the
back layer for steps 1-3, sampling each source grid once per pixel for all the
arrays on it; one DCT pair for step 4 and one single-precision pair per
slope-bound pass, with the DCT denominators computed once; one pass for the
report).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba as nb
import numpy as np
import scipy.fft as sfft

from ..brdf import bump_slope_1d
from ..geometry import DisplayGeometry
from ..grid import Grid, bilinear, gradient
from ..scene import Scene

#: Newton iterations for the inverse mapping; the lens is smooth and the
#: iteration converges quadratically from x to round-off in a few steps.
MAPPING_ITERATIONS = 12
#: Newton stops a point when its step falls below this fraction of the front
#: grid pitch (8e-17 m on the prototype's 80 um front grid: round-off of the positions).
NEWTON_STEP_TOL = 1e-12
#: Samples of the truncated-Gaussian quantile table used for Gaussian lobes
#: (linear interpolation; the profile's slope error is below 1e-6 β).
GAUSS_TABLE = 4097
#: Saturated and clipped slopes are set to S_M times (1 - this): the
#: least-squares integration of a non-integrable field overshoots a clipped
#: slope by a little; measured on the gallery scenes the overshoot is below
#: 0.1 % of S_M, which is the slope report's tolerance.
SATURATION_MARGIN = 1e-3
#: Slope of the darkened points beyond the footprint, as a fraction of S_M
#: (``dark_outside``). Where the footprint's image on the back layer is not
#: aligned with the cells the jump to the saturated band curls, and the
#: least-squares heights overshoot it; a band 10 % inside the bound absorbs
#: that without extra slope-bound passes (prototype logo step: 5 passes, 19
#: at S_M), at a small cost in darkness.
OUTSIDE_SATURATION = 0.9
#: Relative slack of the slope count in the report (the feasibility report's tolerance).
SLOPE_REPORT_TOLERANCE = 1e-3
#: Most alternating-projection passes of :func:`enforce_slope_bound` (each one
#: DCT pair over the back layer).
ENFORCE_PASSES = 32
#: Over-correction of the excess per pass (1 = plain alternating projections).
ENFORCE_OVER = 3.0

#: Largest cell (in dots) for which :func:`_peak_spike` restores the folded
#: bump's kinks: with fewer than 4 cells per dot the correction would be as
#: large as the lobe.
PEAK_MAX_CELL = 0.25

#: Pixel classes of :attr:`BackLayer.kind`.
OUTSIDE, VISIBLE, INVISIBLE, GIVEN_UP = 0, 1, 2, 3


@dataclass(frozen=True)
class BackLayer:
    """The designed back layer and its report.

    Attributes
    ----------
    height : ndarray
        ``z2`` on ``grid`` (m): integrated Eq. (15) slopes, bumps included.
    grid : Grid
    map_x, map_y : ndarray
        ``f`` on ``grid``: the target point each back-layer point shows (m).
    kind : ndarray of int8
        Per pixel: :data:`OUTSIDE` the footprint, a :data:`VISIBLE` facet
        copied by Eq. (15), an :data:`INVISIBLE` facet saturated at ±S_M, or a
        visible facet clipped to ±S_M (:data:`GIVEN_UP`).
    residual_rms, residual_max : float
        Non-integrable part of the slope field inside the active window (slope units).
    slope_max : float
        Largest |forward-difference slope| of ``height`` inside the active window.
    slope_excess_fraction : float
        Fraction of active back-layer edges whose slope exceeds S_M (0.1 % tolerance).
    invisible_fraction, given_up_fraction : float
        Fractions of the active window saturated (invisible target facets) and
        clipped (visible facets the display cannot copy).
    bound_passes : int
        Passes :func:`enforce_slope_bound` needed to remove the least-squares overshoot.
    bump_profile : {"folded", "parabola"}
        Layout of the micro-bumps (``fold_bumps`` of :func:`design_back_layer`).
    dark_outside : bool
        Whether points showing the target beyond its footprint were darkened.
    restore_peaks : float
        Gain of the restoration of the folded bumps' kinks (0: none; ``restore_peaks`` of
        :func:`design_back_layer`).
    active : (x_min, x_max, y_min, y_max)
        Image of the target footprint on the back layer, ``g(footprint)``.
    """

    height: np.ndarray
    grid: Grid
    map_x: np.ndarray = field(repr=False)
    map_y: np.ndarray = field(repr=False)
    kind: np.ndarray = field(repr=False)
    residual_rms: float = 0.0
    residual_max: float = 0.0
    slope_max: float = 0.0
    slope_excess_fraction: float = 0.0
    invisible_fraction: float = 0.0
    given_up_fraction: float = 0.0
    bound_passes: int = 0
    active: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    bump_profile: str = "folded"
    dark_outside: bool = True
    restore_peaks: float = 1.0

    def report(self) -> dict:
        return {
            "nonintegrable_residual_rms": self.residual_rms,
            "nonintegrable_residual_max": self.residual_max,
            "back_slope_max": self.slope_max,
            "back_slope_excess_fraction": self.slope_excess_fraction,
            "invisible_saturated_fraction": self.invisible_fraction,
            "visible_clipped_fraction": self.given_up_fraction,
            "slope_bound_passes": self.bound_passes,
            "bump_profile": self.bump_profile,
            "dark_outside": self.dark_outside,
            "restore_peaks": self.restore_peaks,
        }


# ---------------------------------------------------------------------------
# compiled kernels
# ---------------------------------------------------------------------------

@nb.njit(cache=True, inline="always")
def _bil(v, y0, x0, dy, dx, x, y):
    """Bilinear sample of ``v`` (origin (y0, x0), pitch (dy, dx)), clamped like :func:`grid.bilinear`."""
    ny, nx = v.shape
    fi = (y - y0) / dy
    fj = (x - x0) / dx
    fi = min(max(fi, 0.0), ny - 1.0)
    fj = min(max(fj, 0.0), nx - 1.0)
    i0 = min(int(fi), max(ny - 2, 0))
    j0 = min(int(fj), max(nx - 2, 0))
    wi = fi - i0
    wj = fj - j0
    i1 = min(i0 + 1, ny - 1)
    j1 = min(j0 + 1, nx - 1)
    return ((v[i0, j0] * (1 - wj) + v[i0, j1] * wj) * (1 - wi)
            + (v[i1, j0] * (1 - wj) + v[i1, j1] * wj) * wi)


@nb.njit(cache=True, inline="always")
def _bil_index(ny, nx, y0, x0, dy, dx, x, y):
    """Corner indices and weights of :func:`_bil` (``(i0, i1, j0, j1, wi, wj)``), to sample
    several arrays on one grid at the same point for the price of one index computation."""
    fi = min(max((y - y0) / dy, 0.0), ny - 1.0)
    fj = min(max((x - x0) / dx, 0.0), nx - 1.0)
    i0 = min(int(fi), max(ny - 2, 0))
    j0 = min(int(fj), max(nx - 2, 0))
    return i0, min(i0 + 1, ny - 1), j0, min(j0 + 1, nx - 1), fi - i0, fj - j0


@nb.njit(cache=True, inline="always")
def _bil_at(v, i0, i1, j0, j1, wi, wj):
    """Bilinear sample of ``v`` at the corners and weights from :func:`_bil_index`."""
    return ((v[i0, j0] * (1 - wj) + v[i0, j1] * wj) * (1 - wi)
            + (v[i1, j0] * (1 - wj) + v[i1, j1] * wj) * wi)


@nb.njit(cache=True, parallel=True)
def _k_inverse_map(sx, sy, hxx, hxy, hyy, fg, D, xb, yb, iterations, X, Y):
    """Newton's method for ``X + D s1(X) = xb`` per point (flattened arrays).

    Stops a point once its step is below :data:`NEWTON_STEP_TOL` of the grid
    pitch (round-off for a converged quadratic iteration), at most ``iterations``.
    """
    y0, x0, dy, dx = fg[0], fg[1], fg[2], fg[3]
    ny, nx = sx.shape
    step_tol = NEWTON_STEP_TOL * min(dx, dy)
    for k in nb.prange(xb.size):
        x = xb[k]
        y = yb[k]
        for _ in range(iterations):
            i0, i1, j0, j1, wi, wj = _bil_index(ny, nx, y0, x0, dy, dx, x, y)
            rx = x + D * _bil_at(sx, i0, i1, j0, j1, wi, wj) - xb[k]
            ry = y + D * _bil_at(sy, i0, i1, j0, j1, wi, wj) - yb[k]
            a = 1.0 + D * _bil_at(hxx, i0, i1, j0, j1, wi, wj)
            d = 1.0 + D * _bil_at(hyy, i0, i1, j0, j1, wi, wj)
            b = D * _bil_at(hxy, i0, i1, j0, j1, wi, wj)
            det = a * d - b * b
            ddx = (d * rx - b * ry) / det
            ddy = (a * ry - b * rx) / det
            x = x - ddx
            y = y - ddy
            if abs(ddx) + abs(ddy) <= step_tol:
                break  # converged (quadratically) to round-off
        X[k] = x
        Y[k] = y


@nb.njit(cache=True, inline="always")
def _bump_slope(q, beta, gauss, table, fold):
    """Slope of a 1D bump at dot fraction ``q ∈ [0, 1]`` (uniform or table-driven Gaussian).

    ``fold``: the display's profile, the lobe's quantile of the folded fraction
    (:func:`passive3d.brdf.fold_fraction`, :func:`passive3d.brdf.display_bump_slope_1d`);
    otherwise Eq. (7)'s, the quantile of ``q`` itself (:func:`passive3d.brdf.bump_slope_1d`).
    """
    if beta == 0.0:
        return 0.0
    q = min(max(q, 0.0), 1.0)
    if fold:
        if q < 0.25:
            q = 0.5 + 2.0 * q
        elif q < 0.75:
            q = 1.5 - 2.0 * q
        else:
            q = 2.0 * q - 1.5
    if not gauss:
        return beta * (2.0 * q - 1.0)
    n = table.size
    f = q * (n - 1)
    i = min(int(f), n - 2)
    w = f - i
    return beta * (table[i] * (1.0 - w) + table[i + 1] * w)


@nb.njit(cache=True, inline="always")
def _peak_spike(q, delta, beta, gauss, table):
    """Peak restoration of the folded bump at dot fraction ``q`` for cells ``delta`` dots wide.

    The renderer reads an SLM's slopes as central differences of the
    least-squares heights, i.e. the node slopes smoothed by ``[1, 2, 1]/4``,
    which leaves the folded profile's linear parts alone but lowers its two
    kinks (the lobe's extremes, at q = 1/4 and 3/4) by half the slope change
    over one cell: the lobe loses its outer cell's worth of slopes and piles
    them up just inside (a uniform lobe on 10 cells per dot keeps 80 % of its
    width). A triangle of that change, one cell wide on each side of the kink,
    restores the kink after smoothing. 0 beyond :data:`PEAK_MAX_CELL` dots per cell.
    """
    if beta == 0.0 or delta <= 0.0 or delta > PEAK_MAX_CELL:
        return 0.0
    out = 0.0
    for qp in (0.25, 0.75):
        w = 1.0 - abs(q - qp) / delta
        if w > 0.0:
            out += w * (_bump_slope(qp, beta, gauss, table, True)
                        - _bump_slope(qp - delta, beta, gauss, table, True))
    return out


@nb.njit(cache=True, parallel=True)
def _k_back_slopes(bg, fxc, fyc, cgp, depth, gx, gy, sgp, s1x, s1y, fgp, materials, dotp,
                   beta_x, beta_y, gauss, table, fold, peaks, jxc, jyc, dark, D, Om, S, fx, fy, s2x, s2y,
                   kind):
    """Eq. (15) slopes per back pixel, invisible facets saturated (module docstring, steps 1-3)."""
    ny, nx = s2x.shape
    by0, bx0, bdy, bdx = bg[0], bg[1], bg[2], bg[3]
    cy0, cx0, cdy, cdx = cgp[0], cgp[1], cgp[2], cgp[3]
    sy0, sx0, sdy, sdx = sgp[0], sgp[1], sgp[2], sgp[3]
    fy0, fx0, fdy, fdx = fgp[0], fgp[1], fgp[2], fgp[3]
    sny, snx = depth.shape
    cny, cnx = fxc.shape
    fny, fnx = s1x.shape
    ylo = sy0 - 0.5 * sdy
    yhi = sy0 + (sny - 0.5) * sdy
    xlo = sx0 - 0.5 * sdx
    xhi = sx0 + (snx - 0.5) * sdx
    dot_y0, dot_x0, dot = dotp[0], dotp[1], dotp[2]
    mny, mnx = materials.shape
    Sc = S * (1.0 - SATURATION_MARGIN)
    So = S * OUTSIDE_SATURATION
    for i in nb.prange(ny):
        y = by0 + i * bdy
        for j in range(nx):
            x = bx0 + j * bdx
            i0, i1, j0, j1, wi, wj = _bil_index(cny, cnx, cy0, cx0, cdy, cdx, x, y)
            X = _bil_at(fxc, i0, i1, j0, j1, wi, wj)
            Y = _bil_at(fyc, i0, i1, j0, j1, wi, wj)
            # a back cell's width in dots per axis, from the mapping's Jacobian
            ddx = abs(bdx * _bil_at(jxc, i0, i1, j0, j1, wi, wj)) / dot
            ddy = abs(bdy * _bil_at(jyc, i0, i1, j0, j1, wi, wj)) / dot
            fx[i, j] = X
            fy[i, j] = Y
            i0, i1, j0, j1, wi, wj = _bil_index(fny, fnx, fy0, fx0, fdy, fdx, X, Y)
            a1x = _bil_at(s1x, i0, i1, j0, j1, wi, wj)
            a1y = _bil_at(s1y, i0, i1, j0, j1, wi, wj)
            # outside the footprint the target is continued from its edge
            # (clamped samples; darkened below when ``dark``): no curl at the edge
            outside = not (X >= xlo and X <= xhi and Y >= ylo and Y <= yhi)
            i0, i1, j0, j1, wi, wj = _bil_index(sny, snx, sy0, sx0, sdy, sdx, X, Y)
            z = _bil_at(depth, i0, i1, j0, j1, wi, wj)
            tx = _bil_at(gx, i0, i1, j0, j1, wi, wj)
            ty = _bil_at(gy, i0, i1, j0, j1, wi, wj)
            fj = (X - dot_x0) / dot + 0.5
            fi = (Y - dot_y0) / dot + 0.5
            dj = int(math.floor(fj))
            di = int(math.floor(fi))
            qx = fj - dj
            qy = fi - di
            m = materials[min(max(di, 0), mny - 1), min(max(dj, 0), mnx - 1)]
            tx += _bump_slope(qx, beta_x[m], gauss[m], table, fold)
            ty += _bump_slope(qy, beta_y[m], gauss[m], table, fold)
            ex = z * tx / D - a1x  # Eq. (15)
            ey = z * ty / D - a1y
            # the kinks restored for the renderer's reading (not part of the
            # target's slope: it neither makes a facet invisible nor given up)
            px = 0.0
            py = 0.0
            if fold and peaks > 0.0:
                px = peaks * z * _peak_spike(qx, ddx, beta_x[m], gauss[m], table) / D
                py = peaks * z * _peak_spike(qy, ddy, beta_y[m], gauss[m], table) / D
            out_x = abs(tx) > Om
            out_y = abs(ty) > Om
            if out_x or out_y:
                # invisible facet: saturate the out-of-range axes toward the facet
                k = 2
                ex = (Sc if tx > 0 else -Sc) if out_x else ex + px
                ey = (Sc if ty > 0 else -Sc) if out_y else ey + py
            else:
                k = 3 if abs(ex) > Sc or abs(ey) > Sc else 1
                ex += px
                ey += py
            ex = min(max(ex, -Sc), Sc)
            ey = min(max(ey, -Sc), Sc)
            if outside and dark:
                # beyond the footprint the target shows nothing: saturate the
                # out-of-footprint axes outward (constant along each band: no curl)
                if not (X >= xlo and X <= xhi):
                    ex = So if X > xhi else -So
                if not (Y >= ylo and Y <= yhi):
                    ey = So if Y > yhi else -So
            s2x[i, j] = ex
            s2y[i, j] = ey
            kind[i, j] = 0 if outside else k


@nb.njit(cache=True, parallel=True)
def _k_divergence(sx, sy, dx, dy, div):
    """``Dx' ex + Dy' ey`` with the node slopes averaged onto the edges."""
    ny, nx = sx.shape
    for i in nb.prange(ny):
        for j in range(nx):
            acc = 0.0
            if j < nx - 1:
                acc -= 0.5 * (sx[i, j] + sx[i, j + 1]) / dx
            if j > 0:
                acc += 0.5 * (sx[i, j - 1] + sx[i, j]) / dx
            if i < ny - 1:
                acc -= 0.5 * (sy[i, j] + sy[i + 1, j]) / dy
            if i > 0:
                acc += 0.5 * (sy[i - 1, j] + sy[i, j]) / dy
            div[i, j] = acc


@nb.njit(cache=True, parallel=True)
def _k_clip_divergence(h, dx, dy, clip_to, over, div):
    """Divergence of the slope *changes* that pull edges beyond ``±clip_to`` back; returns max |slope|.

    An edge slope ``s`` beyond the clip is to become
    ``sign(s) (clip_to - over (|s| - clip_to))``: the projection onto the
    slope box, over-corrected by ``over`` times the excess (one step of
    over-relaxed alternating projections, see :func:`enforce_slope_bound`).
    Edges inside the box do not change.
    """
    ny, nx = h.shape
    worst = np.zeros(ny)
    k = 1.0 + over
    for i in nb.prange(ny):
        w = 0.0
        up = i > 0
        down = i < ny - 1
        left = 0.0  # pull of the edge (j-1, j), carried along the row
        for j in range(nx):
            acc = left / dx
            if j < nx - 1:
                s = (h[i, j + 1] - h[i, j]) / dx
                w = max(w, abs(s))
                left = _pull(s, clip_to, k)
                acc -= left / dx
            if down:
                s = (h[i + 1, j] - h[i, j]) / dy
                w = max(w, abs(s))
                acc -= _pull(s, clip_to, k) / dy
            if up:
                acc += _pull((h[i, j] - h[i - 1, j]) / dy, clip_to, k) / dy
            div[i, j] = acc
        worst[i] = w
    return worst.max()


@nb.njit(cache=True, inline="always")
def _pull(s, c, k):
    """Change of edge slope ``s``: 0 inside ``±c``, else back past the clip by ``k - 1`` x the
    excess (``k = 1 + over``; branch-free)."""
    return -k * (max(s - c, 0.0) - max(-c - s, 0.0))


@nb.njit(cache=True, parallel=True)
def _k_report(h, sx, sy, dx, dy, i0, i1, j0, j1, bound, stats):
    """Residual and slope statistics over edges inside rows [i0, i1], cols [j0, j1].

    ``stats`` = [Σ r^2, max |r|, n edges, max |slope|, n over bound].
    """
    rows = np.zeros((i1 - i0 + 1, 5))
    for ii in nb.prange(i1 - i0 + 1):
        i = i0 + ii
        r2 = 0.0
        rmax = 0.0
        n = 0.0
        smax = 0.0
        over = 0.0
        for j in range(j0, j1 + 1):
            if j < j1:
                s = (h[i, j + 1] - h[i, j]) / dx
                r = s - 0.5 * (sx[i, j] + sx[i, j + 1])
                r2 += r * r
                rmax = max(rmax, abs(r))
                smax = max(smax, abs(s))
                n += 1.0
                if abs(s) > bound:
                    over += 1.0
            if i < i1:
                s = (h[i + 1, j] - h[i, j]) / dy
                r = s - 0.5 * (sy[i, j] + sy[i + 1, j])
                r2 += r * r
                rmax = max(rmax, abs(r))
                smax = max(smax, abs(s))
                n += 1.0
                if abs(s) > bound:
                    over += 1.0
        rows[ii, 0] = r2
        rows[ii, 1] = rmax
        rows[ii, 2] = n
        rows[ii, 3] = smax
        rows[ii, 4] = over
    stats[0] = rows[:, 0].sum()
    stats[1] = rows[:, 1].max()
    stats[2] = rows[:, 2].sum()
    stats[3] = rows[:, 3].max()
    stats[4] = rows[:, 4].sum()


# ---------------------------------------------------------------------------
# public functions
# ---------------------------------------------------------------------------

def _gp(grid: Grid) -> np.ndarray:
    return np.array([grid.origin[0], grid.origin[1], grid.pitch[0], grid.pitch[1]])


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
    xb = np.asarray(xb, dtype=float)
    yb = np.asarray(yb, dtype=float)
    shape = np.broadcast(xb, yb).shape
    xf = np.ascontiguousarray(np.broadcast_to(xb, shape)).ravel()
    yf = np.ascontiguousarray(np.broadcast_to(yb, shape)).ravel()
    X = np.empty_like(xf)
    Y = np.empty_like(yf)
    _k_inverse_map(sx, sy, hxx, hxy, hyy, _gp(front_grid), float(D), xf, yf, int(iterations), X, Y)
    return X.reshape(shape), Y.reshape(shape)


def _poisson_inverse(grid: Grid, dtype=np.float64) -> np.ndarray:
    """Reciprocal eigenvalues of ``Dx'Dx + Dy'Dy`` (Neumann) in the DCT-II basis; 0 for the mean."""
    dy, dx = grid.pitch
    ny, nx = grid.shape
    lx = 4.0 * np.sin(np.pi * np.arange(nx) / (2 * nx)) ** 2 / dx ** 2
    ly = 4.0 * np.sin(np.pi * np.arange(ny) / (2 * ny)) ** 2 / dy ** 2
    inv = np.add.outer(ly.astype(dtype), lx.astype(dtype))
    inv[0, 0] = 1.0
    np.reciprocal(inv, out=inv)
    inv[0, 0] = 0.0
    return inv


def _poisson(div: np.ndarray, grid: Grid, workers: int | None,
             inv_den: np.ndarray | None = None) -> np.ndarray:
    """Solve ``(Dx'Dx + Dy'Dy) h = div`` (Neumann, mean zero) by DCT-II, in ``div``'s precision.

    ``div`` may be overwritten. ``inv_den`` is :func:`_poisson_inverse` of the
    grid (computed when not given).
    """
    if inv_den is None:
        inv_den = _poisson_inverse(grid, div.dtype)
    w = workers or -1
    hh = sfft.dctn(div, type=2, norm="ortho", workers=w, overwrite_x=True)
    hh *= inv_den
    return sfft.idctn(hh, type=2, norm="ortho", workers=w, overwrite_x=True)


def integrate_slopes(sx: np.ndarray, sy: np.ndarray, grid: Grid, workers: int | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares height from a slope field (DCT-II Poisson solve, Neumann).

    Minimises ``Σ (Dx h - ŝx)^2 + Σ (Dy h - ŝy)^2`` with forward differences
    and ŝ the node slopes averaged onto the edges; the normal equations are
    diagonal in the DCT-II basis. Returns ``(h, rx, ry)`` with the edge
    residuals ``Dx h - ŝx`` (shape (ny, nx-1)) and ``Dy h - ŝy`` ((ny-1, nx)).
    """
    dy, dx = grid.pitch
    sx = np.ascontiguousarray(sx, dtype=float)
    sy = np.ascontiguousarray(sy, dtype=float)
    div = np.empty(sx.shape)
    _k_divergence(sx, sy, dx, dy, div)
    h = _poisson(div, grid, workers)
    rx = (h[:, 1:] - h[:, :-1]) / dx - 0.5 * (sx[:, 1:] + sx[:, :-1])
    ry = (h[1:, :] - h[:-1, :]) / dy - 0.5 * (sy[1:, :] + sy[:-1, :])
    return h, rx, ry


def enforce_slope_bound(h: np.ndarray, grid: Grid, bound: float, clip_to: float,
                        max_passes: int = ENFORCE_PASSES, over: float = ENFORCE_OVER,
                        workers: int | None = None
                        ) -> tuple[np.ndarray, int, float]:
    """Bring every forward-difference slope of ``h`` within ``bound`` (alternating projections).

    The least-squares height of a clipped but non-integrable slope field
    overshoots the clip a little where the field curls (material boundaries
    at the edge of an invisible region). Each pass clips the height's own
    edge slopes to ``±clip_to`` (over-relaxed by ``over``) and integrates the
    change (one DCT pair, in single precision: the change is a small
    correction, so its relative round-off of 1e-7 is far below the slope
    tolerance); edges already inside keep their slopes up to the spread of
    the correction. Returns ``(h, passes, max |slope|)``.
    """
    dy, dx = grid.pitch
    div = np.empty(h.shape, dtype=np.float32)  # the kernel rounds on store
    inv_den = None
    worst = 0.0
    h = h.copy()
    for k in range(max_passes + 1):
        worst = float(_k_clip_divergence(h, dx, dy, clip_to, over, div))
        if worst <= bound or k == max_passes:
            return h, k, worst
        if inv_den is None:
            inv_den = _poisson_inverse(grid, np.float32)
        h += _poisson(div, grid, workers, inv_den)
    return h, max_passes, worst


def _gauss_table() -> np.ndarray:
    """Slope of a unit Gaussian bump (β = 1) at dot fractions ``linspace(0, 1, GAUSS_TABLE)``."""
    q = np.linspace(0.0, 1.0, GAUSS_TABLE)
    return bump_slope_1d(q - 0.5, 1.0, 1.0, "gaussian")


def design_back_layer(scene: Scene, geometry: DisplayGeometry, front: np.ndarray, front_grid: Grid,
                      back_grid: Grid | None = None, bumps: bool = True,
                      workers: int | None = None, fold_bumps: bool = True,
                      dark_outside: bool = True, restore_peaks: float = 1.0) -> BackLayer:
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
    fold_bumps : bool
        Lay each dot's bump out as the display profile of
        :func:`passive3d.brdf.display_bump_slope_1d` (default): the same slope
        distribution, hence the same lobe, as the target's Eq. (7) parabola,
        but with a continuous slope that is 0 at every dot edge, so the SLM
        cells keep the lobe's tails and dots of different lobes join without
        a slope or height step (module docstring, step 2). ``False`` copies
        the parabola itself, as Eq. (15) reads literally.
    restore_peaks : float
        Gain of the kink restoration of folded bumps (:func:`_peak_spike`):
        1 (default) restores the smoothed kinks, 0 leaves the profile as sampled.
    dark_outside : bool
        Where a back-layer point shows a target point beyond the footprint,
        set its slope on the out-of-footprint axes to ``±S_M`` pointing
        outward (default). The facet's half-vector ``≈ s1 + s2`` is then at
        least ``S_M - |s1|``: beyond Ω_M (dark for every in-range pair) where
        the front slope is small or leans outward too, toward the range's edge
        otherwise (always on the prototype, ``S_M = Ω_M / 2``). Leaning with
        the front slope instead would be darker, but the front slope changes
        sign across a depth step and the flip's curl makes the heights
        overshoot S_M several-fold. The target shows nothing there;
        ``False`` continues the target's border instead, so the display shows
        the scene running on past its edge.
    workers : int, optional
        Threads for the DCTs (default all cores).
    """
    D = float(geometry.layer_distance)
    S = float(geometry.slope_bound)
    Om = float(geometry.angular_range)
    bg = back_grid or geometry.slm_grid()
    # 1. mapping f on a coarse copy of the back grid (f is smooth), then interpolated
    ny_c = max(8, min(bg.ny, front_grid.ny * 2))
    nx_c = max(8, min(bg.nx, front_grid.nx * 2))
    cg = Grid((ny_c, nx_c), (bg.size[0] / ny_c, bg.size[1] / nx_c),
              (bg.origin[0] - 0.5 * bg.pitch[0] + 0.5 * bg.size[0] / ny_c,
               bg.origin[1] - 0.5 * bg.pitch[1] + 0.5 * bg.size[1] / nx_c))
    cX, cY = cg.mesh()
    fxc, fyc = inverse_map(front, front_grid, D, cX, cY)
    jxc = np.ascontiguousarray(gradient(fxc, cg)[0])  # ∂f_x/∂x, ∂f_y/∂y: cells per dot
    jyc = np.ascontiguousarray(gradient(fyc, cg)[1])
    # 2-3. Eq. (15) slopes with invisible facets saturated
    gx, gy = gradient(scene.depth, scene.grid)
    s1x, s1y = gradient(front, front_grid)
    beta_x = np.array([b.beta_x if bumps else 0.0 for b in scene.brdfs])
    beta_y = np.array([b.beta_y if bumps else 0.0 for b in scene.brdfs])
    gauss = np.array([b.lobe == "gaussian" for b in scene.brdfs], dtype=np.bool_)
    dotp = np.array([scene.dot_origin[0], scene.dot_origin[1], scene.dot_size])
    fx = np.empty(bg.shape)
    fy = np.empty(bg.shape)
    s2x = np.empty(bg.shape)
    s2y = np.empty(bg.shape)
    kind = np.empty(bg.shape, dtype=np.int8)
    _k_back_slopes(_gp(bg), fxc, fyc, _gp(cg), np.ascontiguousarray(scene.depth, dtype=float),
                   gx, gy, _gp(scene.grid), s1x, s1y, _gp(front_grid),
                   np.ascontiguousarray(scene.materials), dotp, beta_x, beta_y, gauss, _gauss_table(),
                   bool(fold_bumps), float(restore_peaks), jxc, jyc, bool(dark_outside), D, Om, S,
                   fx, fy, s2x, s2y, kind)
    # 4. least-squares heights (bumps included)
    dy, dx = bg.pitch
    div = np.empty(bg.shape)
    _k_divergence(s2x, s2y, dx, dy, div)
    height = _poisson(div, bg, workers)
    height, passes, _ = enforce_slope_bound(height, bg, S * (1.0 + SLOPE_REPORT_TOLERANCE),
                                            S * (1.0 - SATURATION_MARGIN), workers=workers)
    # the enforcement changes slopes slightly: the residual is measured on the final height
    # active window = g(footprint)
    x0, x1, y0, y1 = scene.footprint
    ex = np.array([x0, x1, x1, x0])
    ey = np.array([y0, y0, y1, y1])
    gxp, gyp = forward_map(front, front_grid, D, ex, ey)
    active = (float(gxp.min()), float(gxp.max()), float(gyp.min()), float(gyp.max()))
    bx, byv = bg.x, bg.y
    cols = np.nonzero((bx >= active[0]) & (bx <= active[1]))[0]
    rows = np.nonzero((byv >= active[2]) & (byv <= active[3]))[0]
    stats = np.zeros(5)
    inv = given = 0.0
    if cols.size >= 2 and rows.size >= 2:
        i0, i1, j0, j1 = int(rows[0]), int(rows[-1]), int(cols[0]), int(cols[-1])
        _k_report(height, s2x, s2y, dx, dy, i0, i1, j0, j1, S * (1.0 + SLOPE_REPORT_TOLERANCE), stats)
        win = kind[i0:i1 + 1, j0:j1 + 1]
        inv = float(np.mean(win == INVISIBLE))
        given = float(np.mean(win == GIVEN_UP))
    n = max(stats[2], 1.0)
    return BackLayer(height, bg, fx, fy, kind,
                     residual_rms=float(math.sqrt(stats[0] / n)),
                     residual_max=float(stats[1]),
                     slope_max=float(stats[3]),
                     slope_excess_fraction=float(stats[4] / n),
                     invisible_fraction=inv,
                     given_up_fraction=given,
                     bound_passes=passes,
                     active=active,
                     bump_profile="folded" if fold_bumps else "parabola",
                     dark_outside=bool(dark_outside),
                     restore_peaks=float(restore_peaks) if fold_bumps else 0.0)

