"""Fast converged estimator: integrate over hit points instead of camera directions.

The reference estimator (:mod:`passive3d.render.estimator`) samples each
pixel on a grid of positions x camera directions. With a telecentric camera
focused on z = 0 the camera's acceptance disc of tangent radius ``r_c`` spreads
a pixel's rays over a disc of radius ``z r_c`` on the surface they hit (0.3 mm,
~45 dots at 35 mm), and resolving the bumps of all those dots takes 16 x 16
directions per position.

Here the integral is taken over the *hit plane* instead. For the target a
ray of the pixel through ``x`` (on z = 0) with outgoing tangent ``α`` hits
``y = x - z(y) α``; for the display it meets the back layer at
``x_b = x + D (s1(x) - α)``. For a fixed hit point the map pixel position ->
α is smooth and (to first order) affine, so the pixel value

    I = 1/(A Ω_c) ∫_pixel dx ∫_camera dα 1[exit ray hits the light]

becomes, after the change of variables ``(x, α) -> (y, α)`` (Jacobian
``det(I + α ∇z^T)`` for the target; the front lens's Jacobian cancels for the
display), a sum over hit samples ``y`` on a regular grid (spacing ``h``):

    I ≈ Σ_y (h² / z²) J_y C_y · F_y / Σ_y (h² / z²) J_y C_y

over the hit cells ``y`` inside the pixel's camera disc (``J_y = 1 + α·∇z``
for the target, 1 for the display). Each cell is a parallelogram in the
camera's tangents (edges ``u_k``: ``-h/z`` per step) and in the light's
coordinates (edges ``e_k``: the minmod-limited neighbour difference of the
mirror slope ``2 s`` plus the geometric ``h/z``, mapped by the local
Jacobian; minmod so dot-edge jumps are not blurred). ``C_y`` is the fraction
of the cell inside the camera disc and ``C_y F_y`` the fraction inside both
the camera and the light discs, both from the same chords
(:func:`box_coverage`). The pixel's own box moves ``(α, q)`` along (nearly)
the same line as a cell edge (exactly for a mirror) and is folded into that
edge as one box of the summed variance (:func:`_widen`).

The normalisation by the sum of camera weights makes ``hit + missed + lost = 1``
per pixel exactly and removes the lattice ripple of the camera disc.

The hit table (surface slopes and their limited differences, one evaluation
per hit sample) is built once per object and reused by every pixel whose
camera disc covers it (~700 pixels per sample), which is where the speed
comes from: no ray is traced per (pixel, direction) pair, only the exit
direction is formed from tabulated slopes (plus one front-layer lookup for
the display).

Scope: :class:`OrthographicCamera` focused on z = 0, paraxial optics, any
light (collimated, point, area). Everything else falls back to the reference.
The hit table and the sampling per dot live in :mod:`passive3d.render.hittable`
(re-exported here); this module holds the per-cell coverage and the gathers.
Tolerance against the reference at high sampling: see docs/rendering.md and
tests/test_render_fast.py.
"""

from __future__ import annotations

import math
import time

import numba as nb
import numpy as np

from ..design.core import Design
from ..errors import ConfigError
from ..grid import Grid
from ..gridkernels import NX, NY, PY, bilinear2, bilinear2_grad, inside, pack_grid, pixel
from ..jit import KERNEL_OPTIONS
from ..scene import Scene
from .cameras import KIND_ORTHOGRAPHIC, Camera, OrthographicCamera, camera_params
from .core import Image, default_grid, resolve
from .estimator import BOX_LINES, Sampling
from .hittable import (
    DEFAULT_PER_DOT,
    DISPLAY_MAX_LOBE_SLOPE,
    FRONT_COARSE_TOL,
    SEGMENT,
    WIDE_LOBE_PER_DOT,
    HitSampling,
    HitTable,
    camera_bands,
    coarse_front,
    display_bumps,
    front_slope_rate,
    hit_table,
    row_segments,
)
from .kernels import coverage1
from .lights import LIGHT_COLLIMATED, Light, light_eval, light_eval_framed, light_frame, light_params

__all__ = ["DEFAULT_PER_DOT", "DISPLAY_MAX_LOBE_SLOPE", "FRONT_COARSE_TOL", "WIDE_LOBE_PER_DOT", "HitSampling",
           "HitTable", "box_coverage", "coarse_front", "fast_image", "hit_table", "light_jacobian",
           "subpixels", "supported"]

_JIT = KERNEL_OPTIONS

#: A hit cell's footprint in the light's coordinates counts as wide when it is
#: wider than this many light radii across its longer edge: the 4-line rule of
#: :func:`box_coverage` would then space its lines by more than half the
#: disc's radius, so the exact parallelogram/disc area is used
#: (:func:`passive3d.render.kernels.coverage1`). Wide lobes (matte dots,
#: β = 0.2) have footprints ~50 light radii across.
WIDE_FOOTPRINT = 2.0
#: Largest width of a (sub-)pixel's box in the camera's tangent space, in camera
#: radii (see :func:`subpixels`). Measured on uniform lobes (β = 0.007-0.2) of a
#: plane at 15 mm with 100 um dots (a box of 0.77 camera radii): one sample
#: per pixel 4-12 % from the reference at (8, 24), 3 x 3 sub-pixels 0.4-1.6 %
#: (β <= 0.05) and 5.6 % (β = 0.2); the prototype's bunnies (0.28) need none.
SUBPIXEL_BOX = 0.3
#: Most sub-pixels per axis.
MAX_SUBPIXELS = 6
#: Cameras (with their pixel grids) whose per-pixel weights a display table keeps
#: (:attr:`HitTable.camera_sums`; 2 x 8 bytes per pixel each): a new light under
#: one of them integrates only the cells that can reach it (:func:`_gather_display_lit`).
CAMERA_SUMS_KEPT = 4
#: Tangent step of the finite-difference Jacobian of the light's coordinates
#: (relative; the maps are smooth, so round-off and curvature errors are ~1e-6).
_JAC_STEP = 1e-6


def supported(camera: Camera, optics: str = "paraxial", obj: Scene | Design | None = None,
              side: str = "display") -> bool:
    """Whether the hit-plane estimator applies.

    A telecentric camera focused on z = 0 with paraxial optics; for the
    display side of ``obj`` (when given) also either a scene whose lobes are
    narrower than :data:`DISPLAY_MAX_LOBE_SLOPE` or a back layer with folded
    bumps (rendered at :data:`WIDE_LOBE_PER_DOT` samples per dot).
    """
    ok = (isinstance(camera, OrthographicCamera) and camera.focus_depth == 0.0 and optics == "paraxial"
          and camera.acceptance > 0.0)
    if ok and display_bumps(obj, side) == "parabola":
        ok = False
    return ok


# -- per-pixel gathers ---------------------------------------------------------

@nb.njit(**_JIT)
def _chord(px, py, ex, ey, r):
    """Parameter interval ``[lo, hi]`` of the line ``p + a e`` inside the disc ``|.| <= r`` (clipped to a cell)."""
    n = ex * ex + ey * ey
    C = px * px + py * py - r * r
    if n <= 0.0:
        return (-0.5, 0.5) if C <= 0.0 else (0.0, 0.0)
    B = px * ex + py * ey
    disc = B * B - n * C
    if disc <= 0.0:
        return 0.0, 0.0
    sq = math.sqrt(disc)
    return max((-B - sq) / n, -0.5), min((-B + sq) / n, 0.5)


@nb.njit(**_JIT)
def box_coverage(ax, ay, rc, u0x, u0y, u1x, u1y, qx, qy, r, e0x, e0y, e1x, e1y, camera_inside=False):
    """Fractions of a hit cell's footprint inside the camera disc, and inside camera and light discs.

    The footprint is the parallelogram ``a, b in [-1/2, 1/2]`` with camera
    tangent ``α = (ax, ay) + a u0 + b u1`` (disc ``|α| <= rc`` about the view
    direction, already subtracted) and light coordinates
    ``q = (qx, qy) + a e0 + b e1`` (disc ``|q| <= r``). Both tests are exact
    chords along ``a`` (the edge with the longer light-side image) and a
    midpoint rule with :data:`BOX_LINES` lines along ``b``. Taking both discs
    on the same lines keeps a mirror whose camera and light discs coincide
    exact (the two rims cross each cell together). ``camera_inside``: the
    caller knows the cell lies wholly inside the camera disc, so every camera
    chord is the full ``[-1/2, 1/2]`` and is not solved.
    """
    if e1x * e1x + e1y * e1y > e0x * e0x + e0y * e0y:
        u0x, u0y, u1x, u1y = u1x, u1y, u0x, u0y
        e0x, e0y, e1x, e1y = e1x, e1y, e0x, e0y
    cam = 0.0
    both = 0.0
    for k in range(BOX_LINES):
        b = (k + 0.5) / BOX_LINES - 0.5
        if camera_inside:
            c0, c1 = -0.5, 0.5
        else:
            c0, c1 = _chord(ax + b * u1x, ay + b * u1y, u0x, u0y, rc)
        if c1 <= c0:
            continue
        cam += c1 - c0
        l0, l1 = _chord(qx + b * e1x, qy + b * e1y, e0x, e0y, r)
        lo = max(c0, l0)
        hi = min(c1, l1)
        if hi > lo:
            both += hi - lo
    return cam / BOX_LINES, both / BOX_LINES


@nb.njit(**_JIT)
def _widen(u0x, u0y, e0x, e0y, p0x, p0y, p1x, p1y):
    """Factor that lengthens a hit cell's edge ``(u, e)`` to add the variance of the pixel's box ``(p_α, p_q)``.

    The pixel's own area integral moves ``(α, q)`` by a uniform offset along
    (nearly) the same line as the cell's edge (exactly for a mirror); one box
    of the summed variance stands for the two.
    """
    n = u0x * u0x + u0y * u0y + e0x * e0x + e0y * e0y
    if n <= 0.0:
        return 1.0
    return math.sqrt(1.0 + (p0x * p0x + p0y * p0y + p1x * p1x + p1y * p1y) / n)


@nb.njit(**_JIT)
def light_jacobian(light, ex, ey, lx, ly):
    """``dq/dl`` of the light's coordinates at an exit ray (finite differences, 2x2 as a 4-tuple).

    The maps are smooth and near-orthogonal (a gnomonic frame, or a scaled
    projection for the disc emitter), so one Jacobian per pixel, at the
    pixel's centre, serves all its hit cells (its change across the camera
    and light discs is second order in the angles, ~1e-3).
    """
    t = _JAC_STEP * (1.0 + math.sqrt(lx * lx + ly * ly))
    qx, qy, _, _ = light_eval(light, ex, ey, lx, ly)
    ax_, ay_, _, _ = light_eval(light, ex, ey, lx + t, ly)
    bx_, by_, _, _ = light_eval(light, ex, ey, lx, ly + t)
    return (ax_ - qx) / t, (bx_ - qx) / t, (ay_ - qy) / t, (by_ - qy) / t


@nb.njit(**_JIT)
def _camera_only(ax, ay, rc, u0x, u0y, u1x, u1y):
    """Camera fraction of a hit cell (no light test): a lost cell's, and every live cell's weight."""
    ra = 0.5 * (abs(u0x) + abs(u0y) + abs(u1x) + abs(u1y))
    rr = math.sqrt(ax * ax + ay * ay)
    if rr >= rc + ra:
        return 0.0
    if rr <= rc - ra:
        return 1.0
    cam, _ = box_coverage(ax, ay, rc, u0x, u0y, u1x, u1y, 1e30, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    return cam


@nb.njit(inline="always", **_JIT)
def _footprint(J, e0x, e0y, e1x, e1y):
    """A hit cell's edges in the light's coordinates (``J`` applied to ``e0, e1``) and their reach ``rf``."""
    f0x = J[0] * e0x + J[1] * e0y
    f0y = J[2] * e0x + J[3] * e0y
    f1x = J[0] * e1x + J[1] * e1y
    f1y = J[2] * e1x + J[3] * e1y
    return f0x, f0y, f1x, f1y, 0.5 * (abs(f0x) + abs(f0y) + abs(f1x) + abs(f1y))


@nb.njit(**_JIT)
def _pair(light, frame, J, ex, ey, lx, ly, ax, ay, rc, u0x, u0y, u1x, u1y, e0x, e0y, e1x, e1y,
          p0x, p0y, p1x, p1y):
    """(camera fraction, camera-and-light fraction, light weight) of one hit cell for one pixel.

    ``e0, e1`` are the cell's edges in exit-tangent space (mapped to the
    light's coordinates by ``J = dq/dl``), ``u0, u1`` in camera-tangent space,
    ``p0, p1`` the camera-tangent edges of the pixel's own box. Cells wholly
    inside (or outside) a disc skip that disc's chords. The camera fraction
    does not depend on the light (:func:`_camera_only` of the cell), so a
    pixel's camera weights can be kept across lights.
    """
    ra = 0.5 * (abs(u0x) + abs(u0y) + abs(u1x) + abs(u1y))
    rr = math.sqrt(ax * ax + ay * ay)
    if rr >= rc + ra:
        return 0.0, 0.0, 0.0
    qx, qy, rad, w = light_eval_framed(light, frame, ex, ey, lx, ly)
    return _pair_lit(qx, qy, rad, w, J, rr, ra, ax, ay, rc, u0x, u0y, u1x, u1y, e0x, e0y, e1x, e1y,
                     p0x, p0y, p1x, p1y)


@nb.njit(**_JIT)
def _pair_lit(qx, qy, rad, w, J, rr, ra, ax, ay, rc, u0x, u0y, u1x, u1y, e0x, e0y, e1x, e1y,
              p0x, p0y, p1x, p1y):
    """:func:`_pair` past its camera-reach test, from the cell's light coordinates.

    ``q``, the disc radius and weight as :func:`light_eval_framed` gives them;
    ``rr``: the cell's distance from the camera disc's centre, ``ra`` its half-size.
    """
    f0x, f0y, f1x, f1y, rf = _footprint(J, e0x, e0y, e1x, e1y)
    q2 = qx * qx + qy * qy
    reach = rad + rf
    inside_cam = rr <= rc - ra
    # the cell's weight: its camera-only fraction, whatever the light (so it can be kept across lights)
    cam = 1.0 if inside_cam else _camera_only(ax, ay, rc, u0x, u0y, u1x, u1y)
    if q2 > reach * reach:
        return cam, 0.0, w
    if inside_cam and rad > rf and q2 <= (rad - rf) * (rad - rf):
        return 1.0, 1.0, w
    # a footprint wider than the light disc across both edges: the line rule would step over
    # the disc, so take the exact parallelogram/disc area instead
    det = f0x * f1y - f0y * f1x
    wide = abs(det) > WIDE_FOOTPRINT * rad * math.sqrt(max(f0x * f0x + f0y * f0y, f1x * f1x + f1y * f1y))
    if wide:
        # The light sees a small part of the cell, around the point (a, b) that maps to its
        # centre, and that part hardly moves over the pixel's box; the camera sees it over the
        # pixel's box (in α), which is wider than the cell's own α extent here: its camera
        # fraction is that box's inside the camera disc.
        lit = coverage1(qx, qy, rad, f0x, f0y, f1x, f1y)
        if lit <= 0.0:
            return cam, 0.0, w
        a = min(max((-qx * f1y + qy * f1x) / det, -0.5), 0.5)
        b = min(max((-f0x * qy + f0y * qx) / det, -0.5), 0.5)
        seen = _camera_only(ax + a * u0x + b * u1x, ay + a * u0y + b * u1y, rc, p0x, p0y, p1x, p1y)
        return cam, seen * lit, w
    if inside_cam:
        _, both = box_coverage(ax, ay, rc, u0x, u0y, u1x, u1y, qx, qy, rad, f0x, f0y, f1x, f1y, True)
        return 1.0, both, w
    on_lines, both = box_coverage(ax, ay, rc, u0x, u0y, u1x, u1y, qx, qy, rad, f0x, f0y, f1x, f1y)
    # the lines run along the footprint's longer edge in the light's coordinates, so their camera
    # fraction depends on the light; the weight stays the camera-only one, and the lit share of it
    # is the one found on the lines
    return cam, (both * (cam / on_lines) if on_lines > 0.0 else 0.0), w


@nb.njit(**_JIT)
def _window_rows(t0, h, cy, R, n0):
    """Rows ``i0 .. i1`` of a table (origin ``t0``, spacing ``h``, ``n0`` rows) under a window disc."""
    return max(int(math.floor((cy - R - t0[0]) / h)), 0), min(int(math.ceil((cy + R - t0[0]) / h)), n0 - 1)


@nb.njit(**_JIT)
def _window_row(t0, h, i, cx, cy, R, n1):
    """``y`` of table row ``i`` and its columns ``j0 .. j1`` inside the window disc (``j1 < j0``: none)."""
    y = t0[0] + i * h
    half = R * R - (y - cy) ** 2
    if half <= 0.0:
        return y, 0, -1
    half = math.sqrt(half)
    return y, max(int(math.floor((cx - half - t0[1]) / h)), 0), min(int(math.ceil((cx + half - t0[1]) / h)), n1 - 1)


@nb.njit(**_JIT)
def _normalised(W, val, lost, miss):
    """A pixel's value, lost and missed fractions from its camera-weighted sums (all lost if no weight)."""
    if W > 0:
        return val / W, lost / W, miss / W
    return 0.0, 1.0, 0.0


@nb.njit(parallel=True, **_JIT)
def _gather_target(pg, cam, light, frame, t0, h, z, mx, my, alive, d, zr, out_val, out_lost, out_miss):
    """Target pixels from the hit table (origin ``t0 = (y0, x0)``, spacing ``h``)."""
    dd = pg[PY]
    vx, vy, rc = cam[1], cam[2], cam[3]
    n0, n1 = z.shape
    zlo = max(zr[0], 1e-9)
    zhi = zr[1]
    for p in nb.prange(int(pg[NY]) * int(pg[NX])):
        iy, ix, Py, Px = pixel(pg, p)
        # window: hit points y = P - z α over the camera disc (z in [zlo, zhi]) plus the rim ramp
        zm = 0.5 * (zlo + zhi)
        cx = Px - zm * vx
        cy = Py - zm * vy
        R = zhi * rc + 0.5 * (zhi - zlo) * math.sqrt(vx * vx + vy * vy) + math.sqrt(h * h + dd * dd) + h
        i0, i1 = _window_rows(t0, h, cy, R, n0)
        J = light_jacobian(light, Px, Py, -vx, -vy)
        W = 0.0
        val = 0.0
        lost = 0.0
        miss = 0.0
        for i in range(i0, i1 + 1):
            y, j0, j1 = _window_row(t0, h, i, cx, cy, R, n1)
            for j in range(j0, j1 + 1):
                x = t0[1] + j * h
                zz = z[i, j]
                ax = (Px - x) / zz
                ay = (Py - y) / zz
                if not alive[i, j]:
                    # a lost ray still counts against the camera: its camera fraction only
                    cam = _camera_only(ax - vx, ay - vy, rc, 0.0, -h / zz, -h / zz, 0.0)
                    wgt = cam * (h * h) / (zz * zz)
                    W += wgt
                    lost += wgt
                    continue
                lx = -ax + mx[i, j]
                ly = -ay + my[i, j]
                # hit-cell edges: α moves by -h / z per step, q by the limited slope difference + h / z
                e0x = d[i, j, 0]
                e0y = d[i, j, 1] + h / zz
                e1x = d[i, j, 2] + h / zz
                e1y = d[i, j, 3]
                b = dd / zz
                f0 = _widen(0.0, -h / zz, e0x, e0y, 0.0, b, 0.0, -b)
                f1 = _widen(-h / zz, 0.0, e1x, e1y, b, 0.0, -b, 0.0)
                cam, c, lw = _pair(light, frame, J, x + zz * lx, y + zz * ly, lx, ly, ax - vx, ay - vy, rc,
                                   0.0, -f0 * h / zz, -f1 * h / zz, 0.0,
                                   f0 * e0x, f0 * e0y, f1 * e1x, f1 * e1y, 0.0, b, b, 0.0)
                if cam <= 0.0:
                    continue
                wgt = cam * (h * h) / (zz * zz) * (1.0 + 0.5 * (ax * mx[i, j] + ay * my[i, j]))
                W += wgt
                c = c / cam
                val += wgt * c * lw
                miss += wgt * (1.0 - c)
        out_val[iy, ix], out_lost[iy, ix], out_miss[iy, ix] = _normalised(W, val, lost, miss)


@nb.njit(inline="always", **_JIT)
def _display_pixel(pg, p, cam, light, fs, fg, D, h):
    """A display pixel's centre, its window on the back layer and its pixel box (shared by both gathers)."""
    dd = pg[PY]
    vx, vy, rc = cam[1], cam[2], cam[3]
    iy, ix, Py, Px = pixel(pg, p)
    front_ok = inside(fg, Px, Py)
    s1x, gxx, gxy, s1y, gyx, gyy = bilinear2_grad(fs, fg, Px, Py)
    # pixel box mapped to α by M_f = I + D ∇s1 (its squared norm per axis, for the camera rim)
    mf = ((1 + D * gxx) ** 2 + (D * gyx) ** 2 + (D * gxy) ** 2 + (1 + D * gyy) ** 2) * 0.5
    cx = Px + D * (s1x - vx)
    cy = Py + D * (s1y - vy)
    R = D * rc + math.sqrt(h * h + mf * dd * dd) + h
    pa0x = dd * D * gxy / D
    pa0y = dd * (1.0 + D * gyy) / D
    pa1x = dd * (1.0 + D * gxx) / D
    pa1y = dd * D * gyx / D
    J = light_jacobian(light, Px, Py, -vx, -vy)
    return iy, ix, Py, Px, front_ok, cx, cy, R, pa0x, pa0y, pa1x, pa1y, J


@nb.njit(inline="always", **_JIT)
def _edges_at(tx, hxx, hxy, ty, hyx, hyy, D, h, dd, d0x, d0y, d1x, d1y, xb, yb, Px, Py, wx, wy,
              pa0x, pa0y, pa1x, pa1y):
    """Exit direction ``l`` of a live back-layer cell (``d0, d1``: its differences) and its footprint.

    From the front slopes ``t`` and their derivatives at the cell's exit
    point. Returns ``(lx, ly, e0x, e0y, e1x, e1y, u0y, u1x)``: the cell's edges
    in exit-tangent space and in camera tangents, each lengthened by the
    pixel's box (:func:`_widen`).
    """
    hD = h / D
    iD = 1.0 / D
    lx = (xb - Px) * iD + wx + tx
    ly = (yb - Py) * iD + wy + ty
    # per hit-cell step: α moves by -h / D, l by (I + D G) dw + (I / D + 2 G) dx_b
    # axis 0 steps y_b by h, axis 1 steps x_b by h
    e0x = d0x + D * (hxx * d0x + hxy * d0y) + 2.0 * hxy * h
    e0y = d0y + D * (hyx * d0x + hyy * d0y) + hD + 2.0 * hyy * h
    e1x = d1x + D * (hxx * d1x + hxy * d1y) + hD + 2.0 * hxx * h
    e1y = d1y + D * (hyx * d1x + hyy * d1y) + 2.0 * hyx * h
    # the pixel's box: α moves by M_f dx / D, l by -(I / D + G) dx
    f0 = _widen(0.0, -hD, e0x, e0y, pa0x, pa0y, -dd * hxy, -dd * (iD + hyy))
    f1 = _widen(-hD, 0.0, e1x, e1y, pa1x, pa1y, -dd * (iD + hxx), -dd * hyx)
    return lx, ly, f0 * e0x, f0 * e0y, f1 * e1x, f1 * e1y, -f0 * hD, -f1 * hD


@nb.njit(inline="always", **_JIT)
def _reach(d, i, j, rad, scale, grow, base):
    """Light disc radius grown by the bound of cell ``(i, j)``'s footprint reach (:func:`_reach_bound`)."""
    return rad + scale * ((abs(d[i, j, 0]) + abs(d[i, j, 1]) + abs(d[i, j, 2]) + abs(d[i, j, 3])) * grow + base)


@nb.njit(inline="always", **_JIT)
def _reach_bound(J, D, h, dd, hm, pa0x, pa0y, pa1x, pa1y):
    """A pixel's constants of the rigorous bound on its cells' footprint reach ``rf`` (:func:`_pair`).

    ``rf <= scale * (|d|_1 * grow + base)`` for a cell with differences ``d``
    (four-component sum ``|d|_1``), from the front layer's largest slope
    derivative ``hm``: ``|e_k|_1 <= |d_k|_1 (1 + 2 D hm) + h / D + 4 h hm`` and
    ``|p_k|^2 <= |pa_k|^2 + pb``, ``pb = dd^2 (hm^2 + (1/D + hm)^2)``.
    Returns ``(scale, grow, base, pb)``.
    """
    iD = 1.0 / D
    jn = max(abs(J[0]) + abs(J[2]), abs(J[1]) + abs(J[3]))
    pb = dd * dd * (hm * hm + (iD + hm) ** 2)
    scale = 0.5 * jn * math.sqrt(2.0) * (1.0 + 1e-9)
    grow = 1.0 + 2.0 * D * hm
    base = (2.0 * (h / D) + 8.0 * h * hm + math.sqrt(pa0x * pa0x + pa0y * pa0y + pb)
            + math.sqrt(pa1x * pa1x + pa1y * pa1y + pb))
    return scale, grow, base, pb


@nb.njit(parallel=True, **_JIT)
def _gather_display(pg, cam, light, frame, t0, h, mx, my, alive, d, fs, fg, D, hm, runs, seg, out_val,
                    out_lost, out_miss, out_sums):
    """Display pixels from the back-layer hit table (``fs``: interleaved front slopes, ``fg`` its table pack).

    ``out_sums[iy, ix]`` gets the pixel's camera weight and its lost part
    (unnormalised), which depend on the camera and not on the light.

    Every cell of a pixel's window adds its camera fraction to the weight, so
    each is visited; but a live cell needs its footprint (the front slope
    derivatives at its exit point, :func:`_edges_at`) only where the camera
    rim or the light can cut it. Two rigorous bounds say where they cannot:
    a bound of the cell's camera half-size (from its run's differences,
    ``runs``: :func:`camera_bands`) puts it wholly inside (weight 1) or outside
    (weight 0) the camera disc, and the
    reach bound of :func:`_gather_display_lit` puts a cell inside the disc
    beyond the light's reach. Under a collimated light a whole run of live
    cells inside the disc is counted at once where :func:`_segment_dark`
    shows it dark (its bounds: ``runs`` and ``seg``, :func:`row_segments`). The sums are those of integrating every cell with
    :func:`_pair`, to round-off (the same order and arithmetic but for the
    runs counted at once).
    """
    dd = pg[PY]
    vx, vy, rc = cam[1], cam[2], cam[3]
    n0, n1 = mx.shape
    for p in nb.prange(int(pg[NY]) * int(pg[NX])):
        iy, ix, Py, Px, front_ok, cx, cy, R, pa0x, pa0y, pa1x, pa1y, J = _display_pixel(pg, p, cam, light, fs,
                                                                                       fg, D, h)
        i0, i1 = _window_rows(t0, h, cy, R, n0)
        hD = h / D
        iD = 1.0 / D
        scale, grow, base, pb = _reach_bound(J, D, h, dd, hm, pa0x, pa0y, pa1x, pa1y)
        # a live cell's camera half-size ra = (f0 + f1) h / (2 D) (:func:`_widen`) has
        # ra^2 <= (h/D)^2 (f0^2 + f1^2) / 2, f_k^2 <= 1 + A_k m_k (the run's bound, :func:`camera_bands`)
        A0 = (pa0x * pa0x + pa0y * pa0y + pb) * (1.0 + 1e-9)
        A1 = (pa1x * pa1x + pa1y * pa1y + pb) * (1.0 + 1e-9)
        hD2 = 0.5 * hD * hD * (1.0 + 1e-9)
        W = 0.0
        val = 0.0
        lost = 0.0
        miss = 0.0
        skip_to = -1
        collimated = light[0] == LIGHT_COLLIMATED
        for i in range(i0, i1 + 1):
            yb, j0, j1 = _window_row(t0, h, i, cx, cy, R, n1)
            ry = (cy - yb) * iD
            for j in range(j0, j1 + 1):
                xb = t0[1] + j * h
                if collimated and front_ok and (j == j0 or j % SEGMENT == 0):
                    # a run of live cells wholly inside the camera disc that cannot reach the light:
                    # weight 1 each, all missed
                    b = j // SEGMENT
                    jb = min(j1, b * SEGMENT + SEGMENT - 1)
                    xe = t0[1] + jb * h
                    if runs[i, b, 0] == 0.0 and seg[i, b, 0] <= seg[i, b, 1]:
                        rre = math.sqrt(max(((cx - xb) * iD) ** 2, ((cx - xe) * iD) ** 2) + ry * ry)
                        ra2r = hD2 * (2.0 + A0 * runs[i, b, 1] + A1 * runs[i, b, 2]) * (1.0 + 1e-6)
                        if (rre < rc and (rc - rre) ** 2 >= ra2r
                                and inside(fg, 2.0 * xb - Px + D * seg[i, b, 0], 2.0 * yb - Py + D * seg[i, b, 2])
                                and inside(fg, 2.0 * xe - Px + D * seg[i, b, 1], 2.0 * yb - Py + D * seg[i, b, 3])
                                and _segment_dark(light, frame, seg[i, b, 0], seg[i, b, 1], seg[i, b, 2], seg[i, b, 3],
                                                  seg[i, b, 4], xb, xe, yb, Px, Py, D, iD, fs, fg, hm, scale, grow,
                                                  base)):
                            W += jb - j + 1.0
                            miss += jb - j + 1.0
                            skip_to = jb
                        else:
                            skip_to = -1
                    else:
                        skip_to = -1
                if j <= skip_to:
                    continue
                ax = (cx - xb) * iD + vx
                ay = (cy - yb) * iD + vy
                wx = mx[i, j]
                wy = my[i, j]
                ox = 2.0 * xb - Px + D * wx
                oy = 2.0 * yb - Py + D * wy
                if not (front_ok and alive[i, j] and inside(fg, ox, oy)):
                    cam_ = _camera_only(ax - vx, ay - vy, rc, 0.0, -hD, -hD, 0.0)
                    W += cam_
                    lost += cam_
                    continue
                arx = ax - vx
                ary = ay - vy
                rr = math.sqrt(arx * arx + ary * ary)
                b = j // SEGMENT
                ra2 = hD2 * (2.0 + A0 * runs[i, b, 1] + A1 * runs[i, b, 2])
                if rr >= rc and (rr - rc) ** 2 >= ra2:  # wholly outside the camera disc: no weight
                    continue
                tx, hxx, hxy, ty, hyx, hyy = bilinear2_grad(fs, fg, ox, oy)
                qx, qy, rad, lw = light_eval_framed(light, frame, ox, oy, (xb - Px) * iD + wx + tx,
                                                    (yb - Py) * iD + wy + ty)
                if rr <= rc and (rc - rr) ** 2 >= ra2:
                    reach = _reach(d, i, j, rad, scale, grow, base)
                    if qx * qx + qy * qy > reach * reach:
                        # wholly inside the camera disc, beyond the light: weight 1, all missed
                        W += 1.0
                        miss += 1.0
                        continue
                lx, ly, e0x, e0y, e1x, e1y, u0y, u1x = _edges_at(
                    tx, hxx, hxy, ty, hyx, hyy, D, h, dd, d[i, j, 0], d[i, j, 1], d[i, j, 2], d[i, j, 3], xb, yb,
                    Px, Py, wx, wy, pa0x, pa0y, pa1x, pa1y)
                ra = 0.5 * (abs(u0y) + abs(u1x))
                if rr >= rc + ra:
                    continue
                c_cam, c, lw = _pair_lit(qx, qy, rad, lw, J, rr, ra, arx, ary, rc, 0.0, u0y, u1x, 0.0,
                                         e0x, e0y, e1x, e1y, pa0x, pa0y, pa1x, pa1y)
                if c_cam <= 0.0:
                    continue
                wgt = c_cam
                W += wgt
                c = c / c_cam
                val += wgt * c * lw
                miss += wgt * (1.0 - c)
        out_sums[iy, ix, 0] = W
        out_sums[iy, ix, 1] = lost
        out_val[iy, ix], out_lost[iy, ix], out_miss[iy, ix] = _normalised(W, val, lost, miss)


@nb.njit(inline="always", **_JIT)
def _segment_dark(light, frame, wxl, wxh, wyl, wyh, dmax, xa, xb, yb, Px, Py, D, iD, fs, fg, hm, scale, grow, base):
    """Whether no live cell of a row run ``x_b in [xa, xb]`` can reach a collimated light's disc (conservative).

    Over the run the mirror slopes lie in ``[wxl, wxh] x [wyl, wyh]`` and the
    differences' sums are at most ``dmax`` (:func:`row_segments`). The exit
    points ``o = 2 x_b - P + D w`` fill a box; the front slope there is
    within ``hm`` times the box's half-widths of its value at the centre (a
    bilinear table's derivatives are bounded by ``hm``), so the exit
    directions ``l`` fill a box too. A collimated light's coordinates are a
    projective map of ``l`` (:func:`~passive3d.render.lights.light_eval_framed`):
    while its denominator stays positive the box maps into the convex hull of
    its corners' images, and if that lies beyond the largest reach of the
    run's cells (:func:`_gather_display_lit`'s bound with ``dmax``) on one
    side, every cell's test fails as well.
    """
    ox0 = 2.0 * xa - Px + D * wxl
    ox1 = 2.0 * xb - Px + D * wxh
    oy0 = 2.0 * yb - Py + D * wyl
    oy1 = 2.0 * yb - Py + D * wyh
    tx, ty = bilinear2(fs, fg, 0.5 * (ox0 + ox1), 0.5 * (oy0 + oy1))
    tr = hm * 0.5 * ((ox1 - ox0) + (oy1 - oy0))
    lx0 = (xa - Px) * iD + wxl + tx - tr
    lx1 = (xb - Px) * iD + wxh + tx + tr
    ly0 = (yb - Py) * iD + wyl + ty - tr
    ly1 = (yb - Py) * iD + wyh + ty + tr
    reach = (light[3] + scale * (dmax * grow + base)) * (1.0 + 1e-9) + 1e-12
    left = right = below = above = 0
    for k in range(4):
        lx = lx0 if k % 2 == 0 else lx1
        ly = ly0 if k < 2 else ly1
        c = frame[5] * lx + frame[6] * ly - frame[7]
        if not c > 1e-6:
            return False
        qx = (frame[0] * lx - frame[1]) / c
        qy = (frame[2] * lx + frame[3] * ly - frame[4]) / c
        left += qx < -reach
        right += qx > reach
        below += qy < -reach
        above += qy > reach
    return left == 4 or right == 4 or below == 4 or above == 4


@nb.njit(parallel=True, **_JIT)
def _gather_display_lit(pg, cam, light, frame, t0, h, mx, my, alive, d, fs, fg, D, hm, sums, seg,
                        out_val, out_lost, out_miss):
    """:func:`_gather_display` for a camera whose weights ``sums`` are known: only lit cells are integrated.

    A live cell adds to the image only if its exit ray can reach the light
    disc. Its light coordinates ``q`` (one front-slope lookup, whose
    derivatives serve the cells that pass) are tested against the disc grown by a bound of the cell's footprint
    reach ``rf`` (:func:`_pair`), from the cell's own differences, the
    front layer's largest slope derivative ``hm`` and the pixel's box: a cell
    outside it has no lit fraction in :func:`_pair` either, and its camera
    weight is already in ``sums``. The cells left are integrated exactly as
    in :func:`_gather_display` (same helpers, same order of sums: ``value``
    and ``lost`` are bit-equal, ``miss = W - lost - hit`` to round-off).
    Under a collimated light whole runs of a row are skipped first
    (:func:`_segment_dark`, bounds from ``seg``: :func:`row_segments`).
    """
    dd = pg[PY]
    vx, vy, rc = cam[1], cam[2], cam[3]
    n0, n1 = mx.shape
    for p in nb.prange(int(pg[NY]) * int(pg[NX])):
        iy, ix, Py, Px, front_ok, cx, cy, R, pa0x, pa0y, pa1x, pa1y, J = _display_pixel(pg, p, cam, light, fs,
                                                                                       fg, D, h)
        W = sums[iy, ix, 0]
        lost = sums[iy, ix, 1]
        if not front_ok or W <= 0.0:
            out_val[iy, ix], out_lost[iy, ix], out_miss[iy, ix] = _normalised(W, 0.0, lost, W - lost)
            continue
        i0, i1 = _window_rows(t0, h, cy, R, n0)
        iD = 1.0 / D
        # reach bound: rf <= 0.5 |J|_1 sqrt(2) (|e0|_1 + |e1|_1 + |p0| + |p1|)
        scale, grow, base, _ = _reach_bound(J, D, h, dd, hm, pa0x, pa0y, pa1x, pa1y)
        collimated = light[0] == LIGHT_COLLIMATED
        val = 0.0
        hit = 0.0
        for i in range(i0, i1 + 1):
            yb, j0, j1 = _window_row(t0, h, i, cx, cy, R, n1)
            if j1 < j0:
                continue
            for b in range(j0 // SEGMENT, j1 // SEGMENT + 1):
                if seg[i, b, 0] > seg[i, b, 1]:  # no live cell in this run
                    continue
                ja = max(j0, b * SEGMENT)
                jb = min(j1, b * SEGMENT + SEGMENT - 1)
                if collimated and _segment_dark(light, frame, seg[i, b, 0], seg[i, b, 1], seg[i, b, 2],
                                                seg[i, b, 3], seg[i, b, 4], t0[1] + ja * h, t0[1] + jb * h, yb,
                                                Px, Py, D, iD, fs, fg, hm, scale, grow, base):
                    continue
                for j in range(ja, jb + 1):
                    if not alive[i, j]:
                        continue
                    xb = t0[1] + j * h
                    wx = mx[i, j]
                    wy = my[i, j]
                    ox = 2.0 * xb - Px + D * wx
                    oy = 2.0 * yb - Py + D * wy
                    if not inside(fg, ox, oy):
                        continue
                    tx, hxx, hxy, ty, hyx, hyy = bilinear2_grad(fs, fg, ox, oy)
                    qx, qy, rad, lw = light_eval_framed(light, frame, ox, oy, (xb - Px) * iD + wx + tx,
                                                        (yb - Py) * iD + wy + ty)
                    if qx * qx + qy * qy > _reach(d, i, j, rad, scale, grow, base) ** 2:
                        continue
                    lx, ly, e0x, e0y, e1x, e1y, u0y, u1x = _edges_at(
                        tx, hxx, hxy, ty, hyx, hyy, D, h, dd, d[i, j, 0], d[i, j, 1], d[i, j, 2], d[i, j, 3], xb, yb,
                        Px, Py, wx, wy, pa0x, pa0y, pa1x, pa1y)
                    # the exact reach of :func:`_pair` (same arithmetic): cells beyond it have no lit part
                    rf = _footprint(J, e0x, e0y, e1x, e1y)[4]
                    if qx * qx + qy * qy > (rad + rf) * (rad + rf):
                        continue
                    # the camera tangent relative to the view, as the full gather forms it (to the bit)
                    ax = ((cx - xb) * iD + vx) - vx
                    ay = ((cy - yb) * iD + vy) - vy
                    # :func:`_pair`'s camera-reach test, then the rest of it from this q
                    ra = 0.5 * (abs(u0y) + abs(u1x))
                    rr = math.sqrt(ax * ax + ay * ay)
                    if rr >= rc + ra:
                        continue
                    c_cam, c, lw = _pair_lit(qx, qy, rad, lw, J, rr, ra, ax, ay, rc, 0.0, u0y, u1x, 0.0,
                                             e0x, e0y, e1x, e1y, pa0x, pa0y, pa1x, pa1y)
                    if c_cam <= 0.0:
                        continue
                    wgt = c_cam
                    c = c / c_cam
                    val += wgt * c * lw
                    hit += wgt * c
        out_val[iy, ix], out_lost[iy, ix], out_miss[iy, ix] = _normalised(W, val, lost, W - lost - hit)


def subpixels(table: HitTable, grid: Grid, camera_radius: float) -> int:
    """Sub-pixels per pixel axis so that each one's box spans at most :data:`SUBPIXEL_BOX` camera radii.

    A pixel's box moves the camera tangent by its width over the depth of
    the surface hit (the target's nearest depth, or D for the display). The
    per-cell footprints fold that motion into each cell's edge as one longer
    box (:func:`_widen`), which holds while the box is small beside the camera
    disc; a pixel as wide as a sizeable part of the disc (a shallow target,
    a large dot) is split into ``k x k`` sub-pixels whose results are averaged.
    """
    depth = max(table.extra[0][0], 1e-9) if table.side == "target" else table.extra[2]
    ratio = max(grid.pitch) / depth / max(camera_radius, 1e-12)
    return max(1, min(MAX_SUBPIXELS, int(math.ceil(ratio / SUBPIXEL_BOX))))


def fast_image(obj: Scene | Design, light: Light, camera: Camera, *, side: str = "display",
               grid: Grid | None = None, sampling: HitSampling | None = None,
               table: HitTable | None = None):
    """Converged image by the hit-plane estimator (same meaning as :func:`passive3d.render.image`).

    Parameters
    ----------
    obj, light, camera, side, grid
        As :func:`passive3d.render.image`; the camera must be an
        :class:`OrthographicCamera` focused on z = 0 (see :func:`supported`).
    sampling : HitSampling
        Hit samples per dot (default :data:`DEFAULT_PER_DOT` of the side).
    table : HitTable, optional
        A table from :func:`hit_table` for the same object, side and grid, to
        reuse across lights and cameras (it only depends on the surface). A
        display table also keeps the per-pixel camera weights of its last
        :data:`CAMERA_SUMS_KEPT` cameras, so the next light under one of them
        integrates only the cells that can reach it (the same image: value
        and lost fractions bit-equal, missed to round-off).

    Returns
    -------
    Image
        With ``meta["estimator"] = "hitplane"``, ``meta["camera_kept"]``
        (whether kept camera weights were used) and ``sampling`` the
        reference :class:`Sampling` it is validated against.
    """
    if not supported(camera):
        raise ConfigError("the fast estimator needs an OrthographicCamera focused on z = 0 with a "
                          "positive acceptance; use the reference estimator")
    resolve(obj, side)
    if not supported(camera, "paraxial", obj, side):
        raise ConfigError(f"the hit-plane estimator renders displays only for lobes narrower than "
                          f"S_BRDF = {DISPLAY_MAX_LOBE_SLOPE} (this scene: "
                          f"{(obj.scene if isinstance(obj, Design) else obj).max_bump_slope():.3g}) "
                          "or for back layers with folded bumps (Algorithm 1); "
                          "use the reference estimator")
    grid = grid or default_grid(obj)
    lp = light_params(light)
    cp = camera_params(camera)
    assert int(cp[0]) == KIND_ORTHOGRAPHIC
    t0 = time.perf_counter()
    max_tan = math.hypot(cp[1], cp[2]) + cp[3]
    if table is None or table.side != side:
        table = hit_table(obj, side, grid, max(max_tan, 0.05), sampling)
    k = subpixels(table, grid, cp[3])
    sub = grid if k == 1 else Grid((grid.ny * k, grid.nx * k), (grid.pitch[0] / k, grid.pitch[1] / k),
                                   (grid.origin[0] - grid.pitch[0] * (k - 1) / (2 * k),
                                    grid.origin[1] - grid.pitch[1] * (k - 1) / (2 * k)))
    pg = pack_grid(sub)
    val, lost, miss = np.zeros(sub.shape), np.zeros(sub.shape), np.zeros(sub.shape)
    to = np.array(table.origin)
    # the light's parameters go in as tuples: an array passed to a compiled callee is
    # reference-counted at every call, per hit cell, and both threads' counts hit one
    # cache line (measured: 1.6x on one thread, images bit-equal; benchmarks/bench_viewer_pair.py)
    lt = tuple(float(v) for v in lp)
    fr = tuple(float(v) for v in light_frame(lp))
    kept = False
    if side == "target":
        _gather_target(pg, cp, lt, fr, to, table.spacing, table.z, table.mx, table.my,
                       table.alive, table.diff, table.extra[0], val, lost, miss)
    else:
        fs, fg, D = table.extra
        key = (tuple(float(v) for v in cp), tuple(float(v) for v in pg))
        sums = table.camera_sums.get(key)
        if sums is not None:
            # the camera's weights are kept: only the cells that can reach the light are integrated
            table.camera_sums.move_to_end(key)
            kept = True
            _gather_display_lit(pg, cp, lt, fr, to, table.spacing, table.mx, table.my, table.alive,
                                table.diff, fs, fg, D, front_slope_rate(fs, fg), sums, row_segments(table),
                                val, lost, miss)
        else:
            sums = np.zeros(sub.shape + (2,))
            _gather_display(pg, cp, lt, fr, to, table.spacing, table.mx, table.my, table.alive, table.diff,
                            fs, fg, D, front_slope_rate(fs, fg), camera_bands(table), row_segments(table), val,
                            lost, miss, sums)
            table.camera_sums[key] = sums
            while len(table.camera_sums) > CAMERA_SUMS_KEPT:
                table.camera_sums.popitem(last=False)
    if k > 1:
        val, lost, miss = (a.reshape(grid.ny, k, grid.nx, k).mean(axis=(1, 3)) for a in (val, lost, miss))
    return Image(val, grid, lost, miss, side, "paraxial", light, camera, Sampling(),
                 time.perf_counter() - t0, {"estimator": "hitplane", "table_seconds": table.seconds,
                                            "subpixels": k, "camera_kept": kept})
