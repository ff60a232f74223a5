"""Compiled (numba) kernels of the paraxial renderer.

They reproduce, ray for ray, the vectorised reference path (the foundation's
:func:`passive3d.optics.paraxial.trace_display` / ``trace_target`` followed by
:mod:`passive3d.render.estimator`), but per pixel and in parallel over
pixels, so no ray bundle is ever materialised in memory. ``fastmath`` is off
so results agree with the reference to round-off.

One pixel walk serves both sides: :func:`_walk_pixel` visits a pixel's
camera samples (grid order i, j, a, b) and traces each through ``_trace``,
a global name that :func:`passive3d.jit.specialise` binds to
:func:`_trace_display1` or :func:`_trace_target1`. From it come the image
kernels (:func:`render_display`, :func:`render_target`: trace and shade per
pixel), the bundle kernels (:func:`trace_display_pixels`,
:func:`trace_target_pixels`: keep the exit rays) and the flat-bundle traces
(:func:`trace_display_many`, :func:`trace_target_many`). Grids arrive as
grid packs, slope tables with table packs (:mod:`passive3d.gridkernels`).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..gridkernels import NX, NY, PX, PY, bilinear, bilinear2, contains, inside, pixel
from ..jit import KERNEL_OPTIONS, specialise
from .cameras import KIND_ORTHOGRAPHIC
from .estimator import AREA_SWITCH, BOX_LINES, line_chord
from .lights import light_eval

_JIT = KERNEL_OPTIONS
#: Rays per parallel work item of the flat-bundle traces.
RAY_BLOCK = 256
HIT_TOLERANCE = 1e-15
MAX_FIXED_POINT_ITERATIONS = 60
BRACKET_SAMPLES = 256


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
    """Height and slopes ``(h, sx, sy)`` of the separable bump of the dot under ``(x, y)``.

    ``mats``: material per dot on the lattice of origin ``(dy0, dx0)`` and
    pitch ``dot`` (m); ``bx, by, lobe``: per material (:func:`bump1`).
    """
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
    """Target height z^v + bump at a point; ``gg``: the depth's grid pack, ``dg = (dot_oy, dot_ox, dot)``."""
    h, _, _ = bump2(x, y, mats, dg[0], dg[1], dg[2], brdf[0], brdf[1], brdf[2],
                    gslope, gheight)
    return bilinear(depth, gg, x, y) + h


@nb.njit(**_JIT)
def target_evaluate(x, y, depth, gx, gy, gg, mats, dg, brdf, gslope, gheight):
    """Target height and slopes ``(z, sx, sy)`` at a point, bumps included (``gx, gy``: the depth's slopes; the rest as :func:`target_height`)."""
    h, bx, by = bump2(x, y, mats, dg[0], dg[1], dg[2], brdf[0], brdf[1], brdf[2],
                      gslope, gheight)
    z = bilinear(depth, gg, x, y) + h
    sx = bilinear(gx, gg, x, y) + bx
    sy = bilinear(gy, gg, x, y) + by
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
    """Shirley-Chiu map of a point of the square ``[-1, 1]^2`` onto the unit disc (as :mod:`.cameras`)."""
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
    """The camera ray through focus point ``(fx, fy)`` and unit-disc sample ``(dxs, dys)``.

    ``cam``: :func:`passive3d.render.cameras.camera_params`. Returns its
    crossing of z = 0 and its tangents, ``(x, y, ax, ay)``.
    """
    zf = cam[5]
    if cam[0] == KIND_ORTHOGRAPHIC:
        ax = cam[1] + cam[3] * dxs
        ay = cam[2] + cam[3] * dys
    else:
        h = zf - cam[3]
        ax = (cam[1] + cam[4] * dxs - fx) / h
        ay = (cam[2] + cam[4] * dys - fy) / h
    return fx + zf * ax, fy + zf * ay, ax, ay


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


_line_chord = nb.njit(**_JIT)(line_chord)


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
        h2, along = _line_chord(qx, qy, r, ux, uy, e1x, e1y, k)
        h = math.sqrt(max(h2, 0.0))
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
def _diff(q, alive, s0, s1):
    """``q[s1] - q[s0]`` if both samples are alive, else NaN."""
    if alive[s0] and alive[s1]:
        return q[s1] - q[s0]
    return math.nan


@nb.njit(**_JIT)
def limit(f, b, minmod):
    """The smaller in magnitude of two one-sided differences; NaN (a dead neighbour) is absent.

    Parameters
    ----------
    f, b : float
        Forward and backward differences (NaN: not available).
    minmod : bool
        Return 0 where the two differ in sign (or one is 0): the minmod limiter.

    Returns
    -------
    float
        0 if both are NaN.
    """
    if math.isnan(f):
        return 0.0 if math.isnan(b) else b
    if math.isnan(b):
        return f
    if minmod and f * b <= 0:
        return 0.0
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
        return limit(f, g, False)
    if idx == n - 1:
        b = _diff(q, alive, s - stride, s)
        g = _diff(q, alive, s - 2 * stride, s - stride) if n > 2 else math.nan
        return limit(b, g, False)
    return limit(_diff(q, alive, s, s + stride), _diff(q, alive, s - stride, s), False)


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

    ``fs``, ``bs``: interleaved slope tables, ``fg``, ``bg`` their table
    packs (:func:`passive3d.gridkernels.pack_table`; see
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
    """One paraxial ray onto the target and back (as :func:`trace_target`; arguments: :class:`TargetArrays`)."""
    t = intersect1(x, y, ax, ay, depth, gg, mats, dg, brdf, gslope, gheight, zr[0], zr[1])
    hx = x + t * ax
    hy = y + t * ay
    z, sx, sy = target_evaluate(hx, hy, depth, gx, gy, gg, mats, dg, brdf, gslope, gheight)
    rax = ax + 2.0 * sx
    ray = ay + 2.0 * sy
    return hx + z * rax, hy + z * ray, rax, ray, contains(gg, hx, hy)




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


# -- one pixel walk, specialised per trace (module docstring) ---------------------------

def _walk_pixel(pg, cy, cx, u, v, a, b, cam, args, ex, ey, lx, ly, alive):
    """Exit rays of the camera samples of the pixel centred at ``(cx, cy)`` (grid order i, j, a, b).

    Template: ``_trace`` is bound per side. ``pg``: the pixel grid pack;
    ``u, v, a, b``: :meth:`Sampling.cell_centres`; ``args``: the trace's
    surface arrays; outputs of length ``S``.
    """
    npos = u.shape[0]
    ndir = a.shape[0]
    s = 0
    for i in range(npos):
        fy = cy + pg[PY] * v[i]
        for j in range(npos):
            fx = cx + pg[PX] * u[j]
            for ia in range(ndir):
                for ib in range(ndir):
                    dxs, dys = concentric(b[ib], a[ia])
                    x0, y0, oax, oay = outgoing(cam, fx, fy, dxs, dys)
                    ex[s], ey[s], lx[s], ly[s], alive[s] = _trace(x0, y0, -oax, -oay, *args)  # noqa: F821
                    s += 1


def _render_pixels(pg, u, v, a, b, cam, light, args, smooth, out_val, out_lost, out_miss):
    """Trace and shade every pixel of ``pg`` (template: ``_walk`` bound per side)."""
    npos = u.shape[0]
    ndir = a.shape[0]
    S = npos * npos * ndir * ndir
    for p in nb.prange(int(pg[NY]) * int(pg[NX])):
        iy, ix, cy, cx = pixel(pg, p)
        qx = np.empty(S)
        qy = np.empty(S)
        rad = np.empty(S)
        w = np.empty(S)
        alive = np.empty(S, dtype=np.bool_)
        # exit rays into the scratch, then (in place) their light coordinates
        _walk(pg, cy, cx, u, v, a, b, cam, args, qx, qy, rad, w, alive)  # noqa: F821
        for s in range(S):
            qx[s], qy[s], rad[s], w[s] = light_eval(light, qx[s], qy[s], rad[s], w[s])
        out_val[iy, ix], out_lost[iy, ix], out_miss[iy, ix] = finish_pixel(qx, qy, rad, w, alive, npos, ndir,
                                                                           smooth)


def _trace_pixels(pg, u, v, a, b, cam, args, ex, ey, lx, ly, alive):
    """Exit rays of every pixel of ``pg`` into ``(ny, nx, S)`` arrays (template: ``_walk`` bound per side)."""
    for p in nb.prange(int(pg[NY]) * int(pg[NX])):
        iy, ix, cy, cx = pixel(pg, p)
        _walk(pg, cy, cx, u, v, a, b, cam, args, ex[iy, ix], ey[iy, ix], lx[iy, ix], ly[iy, ix],  # noqa: F821
              alive[iy, ix])


def _trace_rays(lo, hi, x, y, ax, ay, args, ox, oy, oax, oay, alive):
    """Rays ``lo .. hi - 1`` of a flat bundle (template: ``_trace`` bound per side)."""
    for i in range(lo, hi):
        ox[i], oy[i], oax[i], oay[i], alive[i] = _trace(x[i], y[i], ax[i], ay[i], *args)  # noqa: F821


def _trace_many(x, y, ax, ay, args):
    """Trace a flat bundle of rays, in parallel over blocks (template: ``_rays`` bound per side).

    Each block is a call of ``_rays``, compiled without reference counting
    (it allocates nothing; see :func:`passive3d.jit.specialise`), so the
    trace's arrays are not counted in and out for every ray.
    """
    n = x.shape[0]
    ox = np.empty(n)
    oy = np.empty(n)
    oax = np.empty(n)
    oay = np.empty(n)
    alive = np.empty(n, dtype=np.bool_)
    for k in nb.prange((n + RAY_BLOCK - 1) // RAY_BLOCK):
        _rays(k * RAY_BLOCK, min((k + 1) * RAY_BLOCK, n), x, y, ax, ay, args, ox, oy, oax, oay, alive)  # noqa: F821
    return ox, oy, oax, oay, alive


def _side_kernels(trace, side: str) -> tuple:
    """(render, trace_pixels, trace_many) kernels of one side: the templates with ``trace`` bound."""
    walk = specialise(_walk_pixel, f"walk_{side}", nrt=False, _trace=trace)
    rays = specialise(_trace_rays, f"trace_{side}_rays", nrt=False, _trace=trace)
    return (specialise(_render_pixels, f"render_{side}_kernel", parallel=True, _walk=walk),
            specialise(_trace_pixels, f"trace_{side}_pixels_kernel", parallel=True, _walk=walk),
            specialise(_trace_many, f"trace_{side}_many_kernel", parallel=True, _rays=rays))


_DISPLAY = _side_kernels(_trace_display1, "display")
_TARGET = _side_kernels(_trace_target1, "target")


def render_display(pg, u, v, a, b, cam, light, fs, fg, bs, bg, D, smooth, out_val, out_lost, out_miss) -> None:
    """Render the display pixels of grid pack ``pg`` into ``out_val, out_lost, out_miss`` (shape (ny, nx)).

    Parameters
    ----------
    pg : ndarray, shape (6,)
        Pixel grid pack (:func:`passive3d.gridkernels.pack_grid`).
    u, v, a, b : ndarray
        Sample cell centres (:meth:`Sampling.cell_centres`).
    cam, light : ndarray
        :func:`camera_params`, :func:`light_params`.
    fs, fg, bs, bg, D
        :meth:`DisplayArrays.args`.
    smooth : bool
        Footprint-smoothed light test, else plain hits.
    out_val, out_lost, out_miss : ndarray, shape (ny, nx)
        Filled in place.
    """
    _DISPLAY[0](pg, u, v, a, b, cam, light, (fs, fg, bs, bg, D), smooth, out_val, out_lost, out_miss)


def render_target(pg, u, v, a, b, cam, light, depth, gx, gy, gg, mats, dg, brdf, gslope, gheight, zr,
                  smooth, out_val, out_lost, out_miss) -> None:
    """Render target pixels (as :func:`render_display`; ``depth .. zr``: :meth:`TargetArrays.args`)."""
    _TARGET[0](pg, u, v, a, b, cam, light, (depth, gx, gy, gg, mats, dg, brdf, gslope, gheight, zr), smooth,
               out_val, out_lost, out_miss)


def trace_display_pixels(pg, u, v, a, b, cam, fs, fg, bs, bg, D, ex, ey, lx, ly, alive) -> None:
    """Backward-trace every pixel's camera samples through the display into ``(ny, nx, S)`` arrays.

    Arguments as :func:`render_display`; ``ex, ey`` (exit points, m),
    ``lx, ly`` (exit tangents toward the light side) and ``alive`` are filled in place.
    """
    _DISPLAY[1](pg, u, v, a, b, cam, (fs, fg, bs, bg, D), ex, ey, lx, ly, alive)


def trace_target_pixels(pg, u, v, a, b, cam, depth, gx, gy, gg, mats, dg, brdf, gslope, gheight, zr,
                        ex, ey, lx, ly, alive) -> None:
    """Backward-trace every pixel's camera samples onto the target (as :func:`trace_display_pixels`)."""
    _TARGET[1](pg, u, v, a, b, cam, (depth, gx, gy, gg, mats, dg, brdf, gslope, gheight, zr), ex, ey, lx, ly,
               alive)


def trace_display_many(x, y, ax, ay, fs, fg, bs, bg, D) -> tuple:
    """Trace a flat bundle of paraxial rays through the display (parallel).

    Parameters
    ----------
    x, y : ndarray, shape (n,)
        Where the rays cross z = 0 (m).
    ax, ay : ndarray, shape (n,)
        Their incoming direction tangents.
    fs, fg, bs, bg, D
        :meth:`DisplayArrays.args`.

    Returns
    -------
    ox, oy, oax, oay : ndarray, shape (n,)
        Exit points (m) and tangents.
    alive : ndarray of bool, shape (n,)
    """
    return _DISPLAY[2](x, y, ax, ay, (fs, fg, bs, bg, D))


def trace_target_many(x, y, ax, ay, depth, gx, gy, gg, mats, dg, brdf, gslope, gheight, zr) -> tuple:
    """Trace a flat bundle of paraxial rays onto the target and back (as :func:`trace_display_many`)."""
    return _TARGET[2](x, y, ax, ay, (depth, gx, gy, gg, mats, dg, brdf, gslope, gheight, zr))
