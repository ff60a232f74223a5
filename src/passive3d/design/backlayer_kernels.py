"""Compiled (numba, parallel) per-pixel kernels of the back layer (:mod:`passive3d.design.backlayer`).

The Newton inverse of the mapping, the bump
profiles with their kink restoration, the Eq. (15) slope pass (steps 1-3 of
the back layer's design) and the report's statistics pass. Grid lookups are
:mod:`passive3d.gridkernels`' bilinear ones; grids come in as the
``(oy, ox, py, px)`` tail of its grid pack.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..gridkernels import bilinear_at, bilinear_index
from ..jit import KERNEL_OPTIONS

#: Newton stops a point when its step falls below this fraction of the front
#: grid pitch (8e-17 m on the prototype's 80 um front grid: round-off of the positions).
NEWTON_STEP_TOL = 1e-12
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

#: Largest cell (in dots) for which :func:`_peak_spike` restores the folded
#: bump's kinks: with fewer than 4 cells per dot the correction would be as
#: large as the lobe.
PEAK_MAX_CELL = 0.25


@nb.njit(**KERNEL_OPTIONS, parallel=True)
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
            i0, i1, j0, j1, wi, wj = bilinear_index(ny, nx, y0, x0, dy, dx, x, y)
            rx = x + D * bilinear_at(sx, i0, i1, j0, j1, wi, wj) - xb[k]
            ry = y + D * bilinear_at(sy, i0, i1, j0, j1, wi, wj) - yb[k]
            a = 1.0 + D * bilinear_at(hxx, i0, i1, j0, j1, wi, wj)
            d = 1.0 + D * bilinear_at(hyy, i0, i1, j0, j1, wi, wj)
            b = D * bilinear_at(hxy, i0, i1, j0, j1, wi, wj)
            det = a * d - b * b
            ddx = (d * rx - b * ry) / det
            ddy = (a * ry - b * rx) / det
            x = x - ddx
            y = y - ddy
            if abs(ddx) + abs(ddy) <= step_tol:
                break  # converged (quadratically) to round-off
        X[k] = x
        Y[k] = y


@nb.njit(**KERNEL_OPTIONS, inline="always")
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


@nb.njit(**KERNEL_OPTIONS, inline="always")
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


@nb.njit(**KERNEL_OPTIONS, inline="always")
def _snap_fraction(q, delta):
    """The dot fraction a cell centre takes when the folded bump's kinks are snapped onto cell edges.

    ``q`` is the node's own dot fraction in [0, 1), ``delta`` a cell's width in
    dots (the mapping's Jacobian). The kinks (q = -1/4, 1/4, 3/4, 5/4: those of
    this dot and the neighbours' nearest ones) enclosing the node, at ``q_L <=
    q < q_L + 1/2``, lie ``d_L = (q - q_L) / delta`` cells to its left and
    ``d_R`` to its right; each moves onto the cell edge beside it (a kink
    between two nodes to the edge between them, one on a node to that node's
    left edge), so every node stays in its own half-dot segment and its
    neighbours agree where the kink is. The segment then holds a whole number
    ``n = floor(d_L) + ceil(d_R)`` of cells and the node is its ``k =
    floor(d_L)``-th: it takes the fraction ``q_L + (k + 1/2) / (2 n)``, on which
    the fold is linear. Returns ``q`` unchanged where a cell is wider than
    :data:`PEAK_MAX_CELL` dots. The result may leave [0, 1) by less than 1/4
    (the neighbouring dot's side of a segment across a dot edge).
    """
    if delta <= 0.0 or delta > PEAK_MAX_CELL:
        return q
    if q < 0.25:
        ql = -0.25
    elif q < 0.75:
        ql = 0.25
    else:
        ql = 0.75
    k = math.floor((q - ql) / delta)  # cells between the node and its left kink
    n = k + math.ceil((ql + 0.5 - q) / delta)  # cells of the segment
    return ql + 0.5 * (k + 0.5) / n


@nb.njit(**KERNEL_OPTIONS, inline="always")
def _snapped(q, delta, k):
    """:func:`_snap_fraction` of dot ``k``'s fraction ``q``, in the dot it then lies in: ``(fraction, dot)``."""
    q = _snap_fraction(q, delta)
    if q < 0.0:
        return q + 1.0, k - 1
    if q >= 1.0:
        return q - 1.0, k + 1
    return q, k


@nb.njit(**KERNEL_OPTIONS, parallel=True)
def _k_back_slopes(bg, fxc, fyc, cgp, depth, gx, gy, sgp, s1x, s1y, fgp, materials, dotp,
                   beta_x, beta_y, gauss, table, fold, peaks, jxc, jyc, dark, D, Om, S, fx, fy, s2x, s2y,
                   kind, snap=False):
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
            i0, i1, j0, j1, wi, wj = bilinear_index(cny, cnx, cy0, cx0, cdy, cdx, x, y)
            X = bilinear_at(fxc, i0, i1, j0, j1, wi, wj)
            Y = bilinear_at(fyc, i0, i1, j0, j1, wi, wj)
            # a back cell's width in dots per axis, from the mapping's Jacobian
            ddx = abs(bdx * bilinear_at(jxc, i0, i1, j0, j1, wi, wj)) / dot
            ddy = abs(bdy * bilinear_at(jyc, i0, i1, j0, j1, wi, wj)) / dot
            fx[i, j] = X
            fy[i, j] = Y
            i0, i1, j0, j1, wi, wj = bilinear_index(fny, fnx, fy0, fx0, fdy, fdx, X, Y)
            a1x = bilinear_at(s1x, i0, i1, j0, j1, wi, wj)
            a1y = bilinear_at(s1y, i0, i1, j0, j1, wi, wj)
            # outside the footprint the target is continued from its edge
            # (clamped samples; darkened below when ``dark``): no curl at the edge
            outside = not (X >= xlo and X <= xhi and Y >= ylo and Y <= yhi)
            i0, i1, j0, j1, wi, wj = bilinear_index(sny, snx, sy0, sx0, sdy, sdx, X, Y)
            z = bilinear_at(depth, i0, i1, j0, j1, wi, wj)
            tx = bilinear_at(gx, i0, i1, j0, j1, wi, wj)
            ty = bilinear_at(gy, i0, i1, j0, j1, wi, wj)
            fj = (X - dot_x0) / dot + 0.5
            fi = (Y - dot_y0) / dot + 0.5
            dj = int(math.floor(fj))
            di = int(math.floor(fi))
            qx = fj - dj
            qy = fi - di
            if fold and snap:
                # kinks on cell edges: the node reads its segment's midpoint
                # quantile, from the dot that side of the segment belongs to
                qx, dj = _snapped(qx, ddx, dj)
                qy, di = _snapped(qy, ddy, di)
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


@nb.njit(**KERNEL_OPTIONS, inline="always")
def _add_edge(s, s_nodes, bound, r2, rmax, smax, n, over):
    """Row statistics of :func:`_k_report` with one more edge of slope ``s`` (node average ``s_nodes``)."""
    r = s - s_nodes
    r2 += r * r
    rmax = max(rmax, abs(r))
    smax = max(smax, abs(s))
    n += 1.0
    if abs(s) > bound:
        over += 1.0
    return r2, rmax, smax, n, over


@nb.njit(**KERNEL_OPTIONS, parallel=True)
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
                r2, rmax, smax, n, over = _add_edge(s, 0.5 * (sx[i, j] + sx[i, j + 1]), bound,
                                                    r2, rmax, smax, n, over)
            if i < i1:
                s = (h[i + 1, j] - h[i, j]) / dy
                r2, rmax, smax, n, over = _add_edge(s, 0.5 * (sy[i, j] + sy[i + 1, j]), bound,
                                                    r2, rmax, smax, n, over)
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



@nb.njit(**KERNEL_OPTIONS, parallel=True)
def _k_changed_tiles(ax, ay, bx, by, tile, out):
    """``out[ti, tj]``: whether ``(ax, ay)`` differs from ``(bx, by)`` anywhere on tile ``(ti, tj)``.

    Tiles are ``tile`` x ``tile`` cells (the last row and column of tiles may be
    smaller); values are compared exactly.
    """
    ny, nx = ax.shape
    nty, ntx = out.shape
    for ti in nb.prange(nty):
        i0 = ti * tile
        i1 = min(i0 + tile, ny)
        for tj in range(ntx):
            j0 = tj * tile
            j1 = min(j0 + tile, nx)
            changed = False
            for i in range(i0, i1):
                for j in range(j0, j1):
                    if ax[i, j] != bx[i, j] or ay[i, j] != by[i, j]:
                        changed = True
                        break
                if changed:
                    break
            out[ti, tj] = changed
