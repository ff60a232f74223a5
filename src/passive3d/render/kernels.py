"""Compiled (numba) kernels of the paraxial renderer.

They reproduce, ray for ray, the vectorised reference path (the foundation's
:func:`passive3d.optics.paraxial.trace_display` / ``trace_target`` followed by
:mod:`passive3d.render.estimator`), but per pixel and in parallel over
pixels, so no ray bundle is ever materialised in memory. ``fastmath`` is off
so results agree with the reference to round-off.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .estimator import AREA_SWITCH, BOX_LINES

_JIT = dict(cache=True, fastmath=False)
HIT_TOLERANCE = 1e-15
MAX_FIXED_POINT_ITERATIONS = 60
BRACKET_SAMPLES = 256


@nb.njit(**_JIT)
def bilinear1(values, oy, ox, py, px, x, y):
    """Bilinear interpolation with edge clamping (same as :func:`passive3d.grid.bilinear`)."""
    ny, nx = values.shape
    fi = (y - oy) / py
    fj = (x - ox) / px
    fi = min(max(fi, 0.0), ny - 1.0)
    fj = min(max(fj, 0.0), nx - 1.0)
    i0 = min(int(fi), max(ny - 2, 0))
    j0 = min(int(fj), max(nx - 2, 0))
    wi = fi - i0
    wj = fj - j0
    i1 = min(i0 + 1, ny - 1)
    j1 = min(j0 + 1, nx - 1)
    return ((values[i0, j0] * (1 - wj) + values[i0, j1] * wj) * (1 - wi)
            + (values[i1, j0] * (1 - wj) + values[i1, j1] * wj) * wi)


@nb.njit(**_JIT)
def bilinear2(values, tp, x, y):
    """:func:`bilinear1` of both components of an interleaved ``(ny, nx, 2)`` table at once.

    ``tp`` is the table's :func:`passive3d.render.surfaces.table_params`
    (origin, inverse pitch, footprint): multiplying by the inverse pitch
    instead of dividing is most of the speed of the display trace (the
    difference is round-off, ~1e-16 relative).
    """
    ny = values.shape[0]
    nx = values.shape[1]
    fi = min(max((y - tp[0]) * tp[2], 0.0), ny - 1.0)
    fj = min(max((x - tp[1]) * tp[3], 0.0), nx - 1.0)
    i0 = min(int(fi), ny - 2)  # tables have at least 2 x 2 cells (surfaces.interleaved)
    j0 = min(int(fj), nx - 2)
    wi = fi - i0
    wj = fj - j0
    a00 = values[i0, j0, 0]
    a01 = values[i0, j0 + 1, 0]
    a10 = values[i0 + 1, j0, 0]
    a11 = values[i0 + 1, j0 + 1, 0]
    b00 = values[i0, j0, 1]
    b01 = values[i0, j0 + 1, 1]
    b10 = values[i0 + 1, j0, 1]
    b11 = values[i0 + 1, j0 + 1, 1]
    a = (a00 * (1 - wj) + a01 * wj) * (1 - wi) + (a10 * (1 - wj) + a11 * wj) * wi
    b = (b00 * (1 - wj) + b01 * wj) * (1 - wi) + (b10 * (1 - wj) + b11 * wj) * wi
    return a, b


@nb.njit(**_JIT)
def inside(tp, x, y):
    """Whether ``(x, y)`` lies in a table's footprint (``tp[4:8]`` = left, right, top, bottom)."""
    return (x >= tp[4]) and (x <= tp[5]) and (y >= tp[6]) and (y <= tp[7])


@nb.njit(**_JIT)
def contains(ny, nx, oy, ox, py, px, x, y):
    """Whether ``(x, y)`` lies in the grid's footprint (same as :meth:`Grid.contains`)."""
    l = ox - px / 2
    r = ox + (nx - 1) * px + px / 2
    t = oy - py / 2
    b = oy + (ny - 1) * py + py / 2
    return (x >= l) and (x <= r) and (y >= t) and (y <= b)


@nb.njit(**_JIT)
def _table(tab, t):
    n = tab.shape[0]
    f = (t + 0.5) * (n - 1)
    f = min(max(f, 0.0), n - 1.0)
    i = min(int(f), n - 2)
    w = f - i
    return tab[i] * (1 - w) + tab[i + 1] * w


@nb.njit(**_JIT)
def bump1(u, beta, dot, lobe, gslope, gheight):
    """Height and slope of a 1D bump at local coordinate ``u`` (see :mod:`passive3d.brdf`)."""
    if beta == 0.0:
        return 0.0, 0.0
    if lobe == 0:
        q = min(max(u / dot + 0.5, 0.0), 1.0)
        return (beta / dot) * (u * u - dot * dot / 12.0), beta * (2.0 * q - 1.0)
    t = u / dot
    return beta * dot * _table(gheight, t), beta * _table(gslope, t)


@nb.njit(**_JIT)
def bump2(x, y, mats, dy0, dx0, dot, bx, by, lobe, gslope, gheight):
    fj = (x - dx0) / dot + 0.5
    fi = (y - dy0) / dot + 0.5
    j = int(math.floor(fj))
    i = int(math.floor(fi))
    u = (fj - j - 0.5) * dot
    v = (fi - i - 0.5) * dot
    i = min(max(i, 0), mats.shape[0] - 1)
    j = min(max(j, 0), mats.shape[1] - 1)
    m = mats[i, j]
    lb = int(lobe[m])
    hx, sx = bump1(u, bx[m], dot, lb, gslope, gheight)
    hy, sy = bump1(v, by[m], dot, lb, gslope, gheight)
    return hx + hy, sx, sy


@nb.njit(**_JIT)
def target_height(x, y, depth, gg, mats, dg, brdf, gslope, gheight):
    """Target height z^v + bump at a point; ``gg = (oy, ox, py, px)``, ``dg = (dot_oy, dot_ox, dot)``."""
    h, _, _ = bump2(x, y, mats, dg[0], dg[1], dg[2], brdf[0], brdf[1], brdf[2],
                    gslope, gheight)
    return bilinear1(depth, gg[0], gg[1], gg[2], gg[3], x, y) + h


@nb.njit(**_JIT)
def target_evaluate(x, y, depth, gx, gy, gg, mats, dg, brdf, gslope, gheight):
    h, bx, by = bump2(x, y, mats, dg[0], dg[1], dg[2], brdf[0], brdf[1], brdf[2],
                      gslope, gheight)
    z = bilinear1(depth, gg[0], gg[1], gg[2], gg[3], x, y) + h
    sx = bilinear1(gx, gg[0], gg[1], gg[2], gg[3], x, y) + bx
    sy = bilinear1(gy, gg[0], gg[1], gg[2], gg[3], x, y) + by
    return z, sx, sy


@nb.njit(**_JIT)
def intersect1(x0, y0, ax, ay, depth, gg, mats, dg, brdf, gslope, gheight, zmin, zmax):
    """First ``t`` with ``t = z(x0 + t α)``: fixed point, bracketing fallback (as the reference)."""
    t = target_height(x0, y0, depth, gg, mats, dg, brdf, gslope, gheight)
    for _ in range(MAX_FIXED_POINT_ITERATIONS):
        tn = target_height(x0 + t * ax, y0 + t * ay, depth, gg, mats, dg, brdf, gslope, gheight)
        done = abs(tn - t) <= HIT_TOLERANCE + 1e-13 * abs(tn)
        t = tn
        if done:
            return t
    span = max(zmax - zmin, 1e-12)
    lo = zmin
    hi = zmax
    prev = zmin
    for k in range(1, BRACKET_SAMPLES):
        tk = zmin + span * k / (BRACKET_SAMPLES - 1)
        g = tk - target_height(x0 + tk * ax, y0 + tk * ay, depth, gg, mats, dg, brdf, gslope, gheight)
        if g >= 0:
            lo = prev
            hi = tk
            break
        prev = tk
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        g = mid - target_height(x0 + mid * ax, y0 + mid * ay, depth, gg, mats, dg, brdf, gslope, gheight)
        if g >= 0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


@nb.njit(**_JIT)
def concentric(a, b):
    if a == 0.0 and b == 0.0:
        return 0.0, 0.0
    if abs(a) > abs(b):
        r = a
        phi = (math.pi / 4) * b / a
    else:
        r = b
        phi = math.pi / 2 - (math.pi / 4) * a / b
    return r * math.cos(phi), r * math.sin(phi)


@nb.njit(**_JIT)
def outgoing(cam, fx, fy, dxs, dys):
    zf = cam[5]
    if cam[0] == 0:
        ax = cam[1] + cam[3] * dxs
        ay = cam[2] + cam[3] * dys
    else:
        h = zf - cam[3]
        ax = (cam[1] + cam[4] * dxs - fx) / h
        ay = (cam[2] + cam[4] * dys - fy) / h
    return fx + zf * ax, fy + zf * ay, ax, ay


@nb.njit(**_JIT)
def _gnomonic(Lx, Ly, Lz, wx, wy, wz):
    n1 = math.sqrt(Lz * Lz + Lx * Lx)
    t1x = Lz / n1
    t1z = -Lx / n1
    t2x = Ly * t1z
    t2y = Lz * t1x - Lx * t1z
    t2z = -Ly * t1x
    c = Lx * wx + Ly * wy + Lz * wz
    if not c > 1e-12:
        c = 1e-12
    return (t1x * wx + t1z * wz) / c, (t2x * wx + t2y * wy + t2z * wz) / c


@nb.njit(**_JIT)
def light_eval(light, ex, ey, lx, ly):
    """Per-ray version of :func:`passive3d.render.lights.evaluate_light`."""
    n = math.sqrt(lx * lx + ly * ly + 1.0)
    wx = lx / n
    wy = ly / n
    wz = -1.0 / n
    kind = light[0]
    if kind == 0:
        m = math.sqrt(light[1] * light[1] + light[2] * light[2] + 1.0)
        qx, qy = _gnomonic(light[1] / m, light[2] / m, -1.0 / m, wx, wy, wz)
        return qx, qy, light[3], 1.0
    dx = light[1] - ex
    dy = light[2] - ey
    dz = light[3]
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    weight = (dz / dist) ** 4
    if kind == 1:
        qx, qy = _gnomonic(dx / dist, dy / dist, dz / dist, wx, wy, wz)
        s = min(light[4] / dist, 1.0)
        return qx, qy, s / math.sqrt(max(1.0 - s * s, 1e-300)), weight
    h = -light[3]
    s = h / (-wz)
    return (ex + s * wx - light[1]) / h, (ey + s * wy - light[2]) / h, light[4] / h, weight


@nb.njit(**_JIT)
def _sector_or_triangle(ax, ay, bx, by, r):
    """Signed area of the disc ``|q| <= r`` inside the triangle (0, A, B) (as the estimator's)."""
    dx = bx - ax
    dy = by - ay
    a = dx * dx + dy * dy
    a_safe = a if a > 0 else 1.0
    bq = ax * dx + ay * dy
    c = ax * ax + ay * ay - r * r
    disc = bq * bq - a * c
    s = math.sqrt(max(disc, 0.0))
    t0 = min(max((-bq - s) / a_safe, 0.0), 1.0)
    t1 = min(max((-bq + s) / a_safe, 0.0), 1.0)
    if not (a > 0 and disc > 0 and t1 > t0):
        t0 = 1.0
        t1 = 1.0
    px = ax + t0 * dx
    py = ay + t0 * dy
    qx = ax + t1 * dx
    qy = ay + t1 * dy
    rr = 0.5 * r * r
    return (rr * math.atan2(ax * py - ay * px, ax * px + ay * py)
            + 0.5 * (px * qy - py * qx)
            + rr * math.atan2(qx * by - qy * bx, qx * bx + qy * by))


@nb.njit(**_JIT)
def _lines(qx, qy, r, e0x, e0y, e1x, e1y):
    """Disc fraction of a thin footprint: exact chords along ``e0``, midpoint lines across."""
    L2 = e0x * e0x + e0y * e0y
    if not L2 > 0.0:
        return 1.0 if qx * qx + qy * qy <= r * r else 0.0
    L = math.sqrt(L2)
    ux = e0x / L
    uy = e0y / L
    acc = 0.0
    for k in range(BOX_LINES):
        b = (k + 0.5) / BOX_LINES - 0.5
        px = qx + b * e1x
        py = qy + b * e1y
        perp = px * uy - py * ux
        h2 = r * r - perp * perp
        h = math.sqrt(max(h2, 0.0))
        along = px * ux + py * uy
        lo = max((-along - h) / L, -0.5)
        hi = min((-along + h) / L, 0.5)
        if h2 > 0 and hi > lo:
            acc = acc + (hi - lo)
    return acc / BOX_LINES


@nb.njit(**_JIT)
def coverage1(qx, qy, r, e0x, e0y, e1x, e1y):
    """Per-sample version of :func:`passive3d.render.estimator.coverage` (parallelogram footprint)."""
    if e1x * e1x + e1y * e1y > e0x * e0x + e0y * e0y:
        e0x, e1x = e1x, e0x
        e0y, e1y = e1y, e0y
    if not (math.isfinite(e0x * e0x + e0y * e0y) and math.isfinite(e1x) and math.isfinite(e1y)):
        # a footprint spread over everything (steep flank): its light is diluted to nothing
        return 0.0
    # the footprint lies within its half-diagonal of q: wholly outside or inside the disc
    half_diag = 0.5 * math.sqrt(max((e0x + e1x) ** 2 + (e0y + e1y) ** 2, (e0x - e1x) ** 2 + (e0y - e1y) ** 2))
    dist = math.sqrt(qx * qx + qy * qy)
    if half_diag > 0.0 and dist >= r + half_diag:
        return 0.0
    if half_diag > 0.0 and dist + half_diag <= r:
        return 1.0
    det = e0x * e1y - e0y * e1x
    if not abs(det) >= AREA_SWITCH * r * r:
        return _lines(qx, qy, r, e0x, e0y, e1x, e1y)
    hx = 0.5 * e0x
    hy = 0.5 * e0y
    kx = 0.5 * e1x
    ky = 0.5 * e1y
    v0x = qx - hx - kx
    v0y = qy - hy - ky
    v1x = qx + hx - kx
    v1y = qy + hy - ky
    v2x = qx + hx + kx
    v2y = qy + hy + ky
    v3x = qx - hx + kx
    v3y = qy - hy + ky
    area = 0.0
    area = area + _sector_or_triangle(v0x, v0y, v1x, v1y, r)
    area = area + _sector_or_triangle(v1x, v1y, v2x, v2y, r)
    area = area + _sector_or_triangle(v2x, v2y, v3x, v3y, r)
    area = area + _sector_or_triangle(v3x, v3y, v0x, v0y, r)
    return min(max(area / det, 0.0), 1.0)


@nb.njit(**_JIT)
def _minmod(f, b):
    if f * b <= 0:
        return 0.0
    return f if abs(f) < abs(b) else b


@nb.njit(**_JIT)
def _diff(q, alive, s0, s1):
    """``q[s1] - q[s0]`` if both samples are alive, else NaN."""
    if alive[s0] and alive[s1]:
        return q[s1] - q[s0]
    return math.nan


@nb.njit(**_JIT)
def _mm(f, b):
    """Minmod that treats NaN (a dead neighbour) as absent."""
    if math.isnan(f):
        return 0.0 if math.isnan(b) else b
    if math.isnan(b):
        return f
    return _minmod(f, b)


@nb.njit(**_JIT)
def _limit(f, b):
    """The smaller in magnitude of two one-sided differences; NaN (a dead neighbour) is absent."""
    if math.isnan(f):
        return 0.0 if math.isnan(b) else b
    if math.isnan(b):
        return f
    return f if abs(f) < abs(b) else b


@nb.njit(**_JIT)
def _cell_edge(q, alive, s, stride, idx, n):
    """Edge of sample ``s``'s cell image along one position axis (see :func:`estimator.cell_edges`).

    Interior samples: the smaller of the forward and backward differences
    (the smooth side of a dot-edge slope jump). Border samples: the smaller
    of their one difference and the next one inward.
    """
    if n == 1 or not alive[s]:
        return 0.0
    if idx == 0:
        f = _diff(q, alive, s, s + stride)
        g = _diff(q, alive, s + stride, s + 2 * stride) if n > 2 else math.nan
        return _limit(f, g)
    if idx == n - 1:
        b = _diff(q, alive, s - stride, s)
        g = _diff(q, alive, s - 2 * stride, s - stride) if n > 2 else math.nan
        return _limit(b, g)
    return _limit(_diff(q, alive, s, s + stride), _diff(q, alive, s - stride, s))


@nb.njit(**_JIT)
def finish_pixel(qx, qy, rad, w, alive, npos, ndir, smooth):
    """Value, lost and missed fractions of one pixel from its samples (grid order i, j, a, b)."""
    S = qx.shape[0]
    strides = (ndir * ndir * npos, ndir * ndir, ndir, 1)
    val = 0.0
    lost = 0.0
    miss = 0.0
    for s in range(S):
        if not alive[s]:
            lost += 1.0
            continue
        if smooth:
            i = s // strides[0]
            j = (s - i * strides[0]) // strides[1]
            # footprint edges along the pixel's x (j) and y (i) position axes
            e0x = _cell_edge(qx, alive, s, strides[1], j, npos)
            e0y = _cell_edge(qy, alive, s, strides[1], j, npos)
            e1x = _cell_edge(qx, alive, s, strides[0], i, npos)
            e1y = _cell_edge(qy, alive, s, strides[0], i, npos)
            c = coverage1(qx[s], qy[s], rad[s], e0x, e0y, e1x, e1y)
        else:
            c = 1.0 if qx[s] * qx[s] + qy[s] * qy[s] <= rad[s] * rad[s] else 0.0
        val += c * w[s]
        miss += 1.0 - c
    return val / S, lost / S, miss / S


@nb.njit(**_JIT)
def _trace_display1(x, y, ax, ay, fs, fg, bs, bg, D):
    """One paraxial ray through front, back, front (as :func:`trace_display`).

    ``fs``, ``bs``: interleaved slope tables, ``fg``, ``bg`` their
    :func:`~passive3d.render.surfaces.table_params` (see
    :class:`passive3d.render.surfaces.DisplayArrays`).
    """
    alive = inside(fg, x, y)
    sx, sy = bilinear2(fs, fg, x, y)
    ax = ax + sx
    ay = ay + sy
    bx = x + D * ax
    by = y + D * ay
    alive = alive and inside(bg, bx, by)
    sx, sy = bilinear2(bs, bg, bx, by)
    ax = ax + 2.0 * sx
    ay = ay + 2.0 * sy
    ox = bx + D * ax
    oy = by + D * ay
    alive = alive and inside(fg, ox, oy)
    sx, sy = bilinear2(fs, fg, ox, oy)
    return ox, oy, ax + sx, ay + sy, alive


@nb.njit(**_JIT)
def _trace_target1(x, y, ax, ay, depth, gx, gy, gg, mats, dg, brdf, gslope, gheight, zr):
    t = intersect1(x, y, ax, ay, depth, gg, mats, dg, brdf, gslope, gheight, zr[0], zr[1])
    hx = x + t * ax
    hy = y + t * ay
    z, sx, sy = target_evaluate(hx, hy, depth, gx, gy, gg, mats, dg, brdf, gslope, gheight)
    rax = ax + 2.0 * sx
    ray = ay + 2.0 * sy
    ny, nx = depth.shape
    alive = contains(ny, nx, gg[0], gg[1], gg[2], gg[3], hx, hy)
    return hx + z * rax, hy + z * ray, rax, ray, alive


@nb.njit(parallel=True, **_JIT)
def trace_display_many(x, y, ax, ay, fs, fg, bs, bg, D):
    """Trace a flat bundle of paraxial rays through the display (parallel)."""
    n = x.shape[0]
    ox = np.empty(n)
    oy = np.empty(n)
    oax = np.empty(n)
    oay = np.empty(n)
    alive = np.empty(n, dtype=np.bool_)
    for i in nb.prange(n):
        ox[i], oy[i], oax[i], oay[i], alive[i] = _trace_display1(x[i], y[i], ax[i], ay[i], fs, fg, bs,
                                                                 bg, D)
    return ox, oy, oax, oay, alive


@nb.njit(parallel=True, **_JIT)
def trace_target_many(x, y, ax, ay, depth, gx, gy, gg, mats, dg, brdf, gslope, gheight, zr):
    """Trace a flat bundle of paraxial rays onto the target and back (parallel)."""
    n = x.shape[0]
    ox = np.empty(n)
    oy = np.empty(n)
    oax = np.empty(n)
    oay = np.empty(n)
    alive = np.empty(n, dtype=np.bool_)
    for i in nb.prange(n):
        ox[i], oy[i], oax[i], oay[i], alive[i] = _trace_target1(x[i], y[i], ax[i], ay[i], depth, gx, gy, gg,
                                                                mats, dg, brdf, gslope, gheight, zr)
    return ox, oy, oax, oay, alive


@nb.njit(parallel=True, **_JIT)
def render_display(pg, u, v, a, b, cam, light, fs, fg, bs, bg, D, smooth,
                   out_val, out_lost, out_miss):
    """Render display pixels of grid ``pg = (ny, nx, oy, ox, py, px)`` into the output arrays."""
    ny = int(pg[0])
    nx = int(pg[1])
    npos = u.shape[0]
    ndir = a.shape[0]
    S = npos * npos * ndir * ndir
    for p in nb.prange(ny * nx):
        iy = p // nx
        ix = p - iy * nx
        cy = pg[2] + iy * pg[4]
        cx = pg[3] + ix * pg[5]
        qx = np.empty(S)
        qy = np.empty(S)
        rad = np.empty(S)
        w = np.empty(S)
        alive = np.empty(S, dtype=np.bool_)
        s = 0
        for i in range(npos):
            fy = cy + pg[4] * v[i]
            for j in range(npos):
                fx = cx + pg[5] * u[j]
                for ia in range(ndir):
                    for ib in range(ndir):
                        dxs, dys = concentric(b[ib], a[ia])
                        x0, y0, oax, oay = outgoing(cam, fx, fy, dxs, dys)
                        ex, ey, lx, ly, al = _trace_display1(x0, y0, -oax, -oay, fs, fg, bs, bg, D)
                        qx[s], qy[s], rad[s], w[s] = light_eval(light, ex, ey, lx, ly)
                        alive[s] = al
                        s += 1
        out_val[iy, ix], out_lost[iy, ix], out_miss[iy, ix] = finish_pixel(qx, qy, rad, w, alive, npos,
                                                                           ndir, smooth)


@nb.njit(parallel=True, **_JIT)
def render_target(pg, u, v, a, b, cam, light, depth, gx, gy, gg, mats, dg, brdf, gslope, gheight, zr,
                  smooth, out_val, out_lost, out_miss):
    """Render target pixels (see :func:`render_display`)."""
    ny = int(pg[0])
    nx = int(pg[1])
    npos = u.shape[0]
    ndir = a.shape[0]
    S = npos * npos * ndir * ndir
    for p in nb.prange(ny * nx):
        iy = p // nx
        ix = p - iy * nx
        cy = pg[2] + iy * pg[4]
        cx = pg[3] + ix * pg[5]
        qx = np.empty(S)
        qy = np.empty(S)
        rad = np.empty(S)
        w = np.empty(S)
        alive = np.empty(S, dtype=np.bool_)
        s = 0
        for i in range(npos):
            fy = cy + pg[4] * v[i]
            for j in range(npos):
                fx = cx + pg[5] * u[j]
                for ia in range(ndir):
                    for ib in range(ndir):
                        dxs, dys = concentric(b[ib], a[ia])
                        x0, y0, oax, oay = outgoing(cam, fx, fy, dxs, dys)
                        ex, ey, lx, ly, al = _trace_target1(x0, y0, -oax, -oay, depth, gx, gy, gg, mats, dg,
                                                            brdf, gslope, gheight, zr)
                        qx[s], qy[s], rad[s], w[s] = light_eval(light, ex, ey, lx, ly)
                        alive[s] = al
                        s += 1
        out_val[iy, ix], out_lost[iy, ix], out_miss[iy, ix] = finish_pixel(qx, qy, rad, w, alive, npos,
                                                                           ndir, smooth)


@nb.njit(parallel=True, **_JIT)
def shade_traced(ex, ey, lx, ly, alive, light, npos, ndir, smooth, out_val, out_lost, out_miss):
    """Per-pixel light integral of traced exit rays shaped ``(ny, nx, S)`` (same as the render kernels)."""
    ny, nx, S = ex.shape
    for iy in nb.prange(ny):
        qx = np.empty(S)
        qy = np.empty(S)
        rad = np.empty(S)
        w = np.empty(S)
        for ix in range(nx):
            for s in range(S):
                qx[s], qy[s], rad[s], w[s] = light_eval(light, ex[iy, ix, s], ey[iy, ix, s],
                                                        lx[iy, ix, s], ly[iy, ix, s])
            out_val[iy, ix], out_lost[iy, ix], out_miss[iy, ix] = finish_pixel(
                qx, qy, rad, w, alive[iy, ix], npos, ndir, smooth)


@nb.njit(parallel=True, **_JIT)
def trace_display_pixels(pg, u, v, a, b, cam, fs, fg, bs, bg, D, ex, ey, lx, ly, alive):
    """Backward-trace every pixel's camera samples through the display into ``(ny, nx, S)`` arrays."""
    ny = int(pg[0])
    nx = int(pg[1])
    npos = u.shape[0]
    ndir = a.shape[0]
    for p in nb.prange(ny * nx):
        iy = p // nx
        ix = p - iy * nx
        cy = pg[2] + iy * pg[4]
        cx = pg[3] + ix * pg[5]
        s = 0
        for i in range(npos):
            fy = cy + pg[4] * v[i]
            for j in range(npos):
                fx = cx + pg[5] * u[j]
                for ia in range(ndir):
                    for ib in range(ndir):
                        dxs, dys = concentric(b[ib], a[ia])
                        x0, y0, oax, oay = outgoing(cam, fx, fy, dxs, dys)
                        (ex[iy, ix, s], ey[iy, ix, s], lx[iy, ix, s], ly[iy, ix, s],
                         alive[iy, ix, s]) = _trace_display1(x0, y0, -oax, -oay, fs, fg, bs, bg, D)
                        s += 1


@nb.njit(parallel=True, **_JIT)
def trace_target_pixels(pg, u, v, a, b, cam, depth, gx, gy, gg, mats, dg, brdf, gslope, gheight, zr,
                        ex, ey, lx, ly, alive):
    """Backward-trace every pixel's camera samples onto the target into ``(ny, nx, S)`` arrays."""
    ny = int(pg[0])
    nx = int(pg[1])
    npos = u.shape[0]
    ndir = a.shape[0]
    for p in nb.prange(ny * nx):
        iy = p // nx
        ix = p - iy * nx
        cy = pg[2] + iy * pg[4]
        cx = pg[3] + ix * pg[5]
        s = 0
        for i in range(npos):
            fy = cy + pg[4] * v[i]
            for j in range(npos):
                fx = cx + pg[5] * u[j]
                for ia in range(ndir):
                    for ib in range(ndir):
                        dxs, dys = concentric(b[ib], a[ia])
                        x0, y0, oax, oay = outgoing(cam, fx, fy, dxs, dys)
                        (ex[iy, ix, s], ey[iy, ix, s], lx[iy, ix, s], ly[iy, ix, s],
                         alive[iy, ix, s]) = _trace_target1(x0, y0, -oax, -oay, depth, gx, gy, gg, mats, dg,
                                                            brdf, gslope, gheight, zr)
                        s += 1
