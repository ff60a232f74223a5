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
Tolerance against the reference at high sampling: see docs/rendering.md and
tests/test_render_fast.py.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba as nb
import numpy as np

from ..design.core import Design
from ..errors import ConfigError
from ..grid import Grid, bilinear
from ..scene import Scene
from . import kernels as K
from .cameras import KIND_ORTHOGRAPHIC, Camera, OrthographicCamera, camera_params
from .core import Image, default_grid, resolve
from .estimator import Sampling
from .lights import Light, light_params
from .surfaces import display_arrays, grid_params, table_params, target_arrays

_JIT = dict(cache=True, fastmath=False)
#: Lines across the shorter edge of a hit cell's footprint (exact chords along the longer).
BOX_LINES = 4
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
#: Largest slope error (rad) the display's front-layer lookups may take from a
#: coarser resampled copy of the layer (:func:`coarse_front`): 0.6 % of the
#: radius of a 0.5 deg light disc. A smooth lens (Claim 1's parabola) is
#: linear in its slopes, so a coarse copy is exact but along the clipped
#: window's edge; a table 16-64x smaller stays in cache.
FRONT_COARSE_TOL = 5e-5
#: Tangent step of the finite-difference Jacobian of the light's coordinates
#: (relative; the maps are smooth, so round-off and curvature errors are ~1e-6).
_JAC_STEP = 1e-6


#: Default hit samples per dot and side. Target: the table is aligned to the
#: dots and differenced inside each dot, so a uniform lobe (slope linear in
#: the dot) is integrated exactly from 2 samples. Display: the back layer's
#: dots (images of the target's, with their slopes smeared over two SLM
#: cells at every edge) are not on the table's lattice, so it takes 4 and
#: the plain minmod. Convergence of both: tests/test_render_fast.py.
DEFAULT_PER_DOT = {"target": 2, "display": 2}


@dataclass(frozen=True)
class HitSampling:
    """Hit samples per dot along each axis (target dots, or their images on the back layer).

    ``per_dot=None`` takes :data:`DEFAULT_PER_DOT` for the side rendered.
    """

    per_dot: int | None = None

    def __post_init__(self) -> None:
        if self.per_dot is not None and not (
                isinstance(self.per_dot, (int, np.integer)) and 2 <= self.per_dot <= 32):
            raise ConfigError(f"hit sampling per_dot must be an integer in [2, 32], got {self.per_dot!r}")

    def for_side(self, side: str) -> int:
        return int(self.per_dot) if self.per_dot is not None else DEFAULT_PER_DOT[side]


#: Widest lobe (largest micro-bump slope S_BRDF of the scene) for which the
#: estimator renders the *display* of a back layer of Eq. (7)'s parabolic
#: bumps (Claim 1), at :data:`DEFAULT_PER_DOT`. Those bumps, sampled on SLM
#: cells and mapped through the front lens, are validated for narrow lobes
#: (the prototype's scenes, 1-3 % from the reference). Folded bumps
#: (Algorithm 1), narrow or wide: see :data:`WIDE_LOBE_PER_DOT`.
DISPLAY_MAX_LOBE_SLOPE = 0.05
#: Hit samples per back-layer dot for the display of any scene with bumps
#: whose back layer carries the folded bump profile of Algorithm 1
#: (``design.bump_profile == "folded"``, a continuous slope).
#: Against a 400 000-ray Monte Carlo of 10 pixels per view on the Sec. 6.1
#: step (10 um cells): rel. L1 0.10-0.16 at 8 per dot, 0.06-0.10 at 12. The
#: sampled reference at (4, 8) is 2x off on these displays (the bumps are
#: far below its sample spacing), and displays of Eq. (7)'s parabola (slope
#: jumps at every dot edge, Claim 1) stay 6-40 % off at 8-12 per dot: those
#: are refused. Fewer than 8 per dot alias with the fold's quarter-dot kinks.
WIDE_LOBE_PER_DOT = 8


def _display_bumps(obj: Scene | Design | None, side: str) -> str | None:
    """How the display side of ``obj`` must be sampled: ``"folded"`` (a back layer of folded bumps:
    :data:`WIDE_LOBE_PER_DOT`, whatever the lobes' width, since fewer samples alias with the
    fold's kinks), ``"parabola"`` (parabolic bumps of wide lobes: refused), else None."""
    if obj is None or side != "display":
        return None
    lobe = (obj.scene if isinstance(obj, Design) else obj).max_bump_slope()
    if isinstance(obj, Design) and obj.bump_profile == "folded" and lobe > 0:
        return "folded"
    return "parabola" if lobe >= DISPLAY_MAX_LOBE_SLOPE else None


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
    if ok and _display_bumps(obj, side) == "parabola":
        ok = False
    return ok


def _per_dot(obj: Scene | Design, side: str, sampling: HitSampling) -> int:
    """Hit samples per dot for ``side`` of ``obj``: the default, or for a display with folded bumps
    at least :data:`WIDE_LOBE_PER_DOT` (an explicit smaller count is refused)."""
    if _display_bumps(obj, side) != "folded":
        return sampling.for_side(side)
    if sampling.per_dot is not None and sampling.per_dot < WIDE_LOBE_PER_DOT:
        raise ConfigError(f"a display with folded bumps needs at least {WIDE_LOBE_PER_DOT} hit samples "
                          f"per dot, got {sampling.per_dot}")
    return int(sampling.per_dot or WIDE_LOBE_PER_DOT)


# -- tables -------------------------------------------------------------------

@nb.njit(**_JIT)
def _limited(q, alive, i, j, di, dj):
    """Minmod-limited neighbour difference of ``q[i, j]`` along one table axis (NaN-free)."""
    n0, n1 = alive.shape
    if not alive[i, j]:
        return 0.0
    f = math.nan
    b = math.nan
    i1, j1 = i + di, j + dj
    i0, j0 = i - di, j - dj
    if 0 <= i1 < n0 and 0 <= j1 < n1 and alive[i1, j1]:
        f = q[i1, j1] - q[i, j]
    if 0 <= i0 < n0 and 0 <= j0 < n1 and alive[i0, j0]:
        b = q[i, j] - q[i0, j0]
    return K._mm(f, b)


@nb.njit(parallel=True, **_JIT)
def _target_table(ty, tx, depth, gx, gy, gg, mats, dg, brdf, gslope, gheight, z, mx, my, alive):
    """Surface height and mirror slope ``2 s`` at hit samples ``(ty[i], tx[j])``."""
    ny, nx = depth.shape
    for i in nb.prange(ty.shape[0]):
        for j in range(tx.shape[0]):
            zz, sx, sy = K.target_evaluate(tx[j], ty[i], depth, gx, gy, gg, mats, dg, brdf, gslope, gheight)
            z[i, j] = zz
            mx[i, j] = 2.0 * sx
            my[i, j] = 2.0 * sy
            alive[i, j] = K.contains(ny, nx, gg[0], gg[1], gg[2], gg[3], tx[j], ty[i])


@nb.njit(parallel=True, **_JIT)
def _back_table(ty, tx, bsx, bsy, bg, mx, my, alive):
    """Mirror slope ``2 s2`` of the back layer at hit samples."""
    ny, nx = bsx.shape
    for i in nb.prange(ty.shape[0]):
        for j in range(tx.shape[0]):
            mx[i, j] = 2.0 * K.bilinear1(bsx, bg[0], bg[1], bg[2], bg[3], tx[j], ty[i])
            my[i, j] = 2.0 * K.bilinear1(bsy, bg[0], bg[1], bg[2], bg[3], tx[j], ty[i])
            alive[i, j] = K.contains(ny, nx, bg[0], bg[1], bg[2], bg[3], tx[j], ty[i])


@nb.njit(**_JIT)
def _in_dot(q, alive, i, j, di, dj, m, per_dot):
    """Neighbour difference of ``q[i, j]`` taken inside its own dot (sample ``m`` of ``per_dot``).

    The first and last samples of a dot use their one neighbour in the same
    dot; the others the minmod of both. A bump's slope is continuous inside
    a dot and jumps at its edges, so this never differences across a jump
    (the plain minmod of :func:`_limited` returns 0 at every dot-edge sample,
    which collapses those cells' footprints).
    """
    n0, n1 = alive.shape
    if not alive[i, j]:
        return 0.0
    f = math.nan
    b = math.nan
    i1, j1 = i + di, j + dj
    i0, j0 = i - di, j - dj
    if m < per_dot - 1 and 0 <= i1 < n0 and 0 <= j1 < n1 and alive[i1, j1]:
        f = q[i1, j1] - q[i, j]
    if m > 0 and 0 <= i0 < n0 and 0 <= j0 < n1 and alive[i0, j0]:
        b = q[i, j] - q[i0, j0]
    return K._mm(f, b)


@nb.njit(parallel=True, **_JIT)
def _differences(mx, my, alive, d, per_dot, phase0, phase1):
    """``d[i, j] = (dmx/di, dmy/di, dmx/dj, dmy/dj)``: limited differences per table step.

    ``per_dot > 0``: the table is aligned to the dots (``per_dot`` samples
    each, table index ``i`` is sample ``(i + phase0) % per_dot`` of its dot
    along y, likewise ``j`` with ``phase1``) and differences stay inside a
    dot (:func:`_in_dot`); ``per_dot = 0``: minmod of both neighbours.
    """
    for i in nb.prange(mx.shape[0]):
        mi = (i + phase0) % per_dot if per_dot > 0 else 0
        for j in range(mx.shape[1]):
            if per_dot > 0:
                mj = (j + phase1) % per_dot
                d[i, j, 0] = _in_dot(mx, alive, i, j, 1, 0, mi, per_dot)
                d[i, j, 1] = _in_dot(my, alive, i, j, 1, 0, mi, per_dot)
                d[i, j, 2] = _in_dot(mx, alive, i, j, 0, 1, mj, per_dot)
                d[i, j, 3] = _in_dot(my, alive, i, j, 0, 1, mj, per_dot)
            else:
                d[i, j, 0] = _limited(mx, alive, i, j, 1, 0)
                d[i, j, 1] = _limited(my, alive, i, j, 1, 0)
                d[i, j, 2] = _limited(mx, alive, i, j, 0, 1)
                d[i, j, 3] = _limited(my, alive, i, j, 0, 1)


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
    qx, qy, _, _ = K.light_eval(light, ex, ey, lx, ly)
    ax_, ay_, _, _ = K.light_eval(light, ex, ey, lx + t, ly)
    bx_, by_, _, _ = K.light_eval(light, ex, ey, lx, ly + t)
    return (ax_ - qx) / t, (bx_ - qx) / t, (ay_ - qy) / t, (by_ - qy) / t


@nb.njit(**_JIT)
def _camera_only(ax, ay, rc, u0x, u0y, u1x, u1y):
    """Camera fraction of a hit cell whose rays are lost (no light test)."""
    ra = 0.5 * (abs(u0x) + abs(u0y) + abs(u1x) + abs(u1y))
    rr = math.sqrt(ax * ax + ay * ay)
    if rr >= rc + ra:
        return 0.0
    if rr <= rc - ra:
        return 1.0
    cam, _ = box_coverage(ax, ay, rc, u0x, u0y, u1x, u1y, 1e30, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    return cam


def light_frame(lp: np.ndarray) -> np.ndarray:
    """Gnomonic frame ``(t1x, t1z, t2x, t2y, t2z, Lx, Ly, Lz)`` of a collimated light (zeros otherwise).

    The same frame as :func:`passive3d.render.lights._gnomonic`; with it a
    collimated light's coordinates of an exit tangent ``l`` are
    ``q = (t1 · (l, -1), t2 · (l, -1)) / (L · (l, -1))`` — no normalisation
    of the exit direction, no square root (see :func:`_light_q`).
    """
    if int(lp[0]) != 0:
        return np.zeros(8)
    L = np.array([lp[1], lp[2], -1.0]) / math.sqrt(lp[1] ** 2 + lp[2] ** 2 + 1.0)
    n1 = math.hypot(L[2], L[0])
    t1x, t1z = L[2] / n1, -L[0] / n1
    return np.array([t1x, t1z, L[1] * t1z, L[2] * t1x - L[0] * t1z, -L[1] * t1x, L[0], L[1], L[2]])


@nb.njit(**_JIT)
def _light_q(light, frame, ex, ey, lx, ly):
    """:func:`kernels.light_eval`, with a square-root-free path for a collimated light (``frame``)."""
    if light[0] == 0:
        c = frame[5] * lx + frame[6] * ly - frame[7]
        if c > 1e-6:
            return ((frame[0] * lx - frame[1]) / c, (frame[2] * lx + frame[3] * ly - frame[4]) / c,
                    light[3], 1.0)
    return K.light_eval(light, ex, ey, lx, ly)


@nb.njit(**_JIT)
def _pair(light, frame, J, ex, ey, lx, ly, ax, ay, rc, u0x, u0y, u1x, u1y, e0x, e0y, e1x, e1y,
          p0x, p0y, p1x, p1y):
    """(camera fraction, camera-and-light fraction, light weight) of one hit cell for one pixel.

    ``e0, e1`` are the cell's edges in exit-tangent space (mapped to the
    light's coordinates by ``J = dq/dl``), ``u0, u1`` in camera-tangent space,
    ``p0, p1`` the camera-tangent edges of the pixel's own box. Cells wholly
    inside (or outside) a disc skip that disc's chords.
    """
    ra = 0.5 * (abs(u0x) + abs(u0y) + abs(u1x) + abs(u1y))
    rr = math.sqrt(ax * ax + ay * ay)
    if rr >= rc + ra:
        return 0.0, 0.0, 0.0
    qx, qy, rad, w = _light_q(light, frame, ex, ey, lx, ly)
    f0x = J[0] * e0x + J[1] * e0y
    f0y = J[2] * e0x + J[3] * e0y
    f1x = J[0] * e1x + J[1] * e1y
    f1y = J[2] * e1x + J[3] * e1y
    rf = 0.5 * (abs(f0x) + abs(f0y) + abs(f1x) + abs(f1y))
    q2 = qx * qx + qy * qy
    reach = rad + rf
    inside_cam = rr <= rc - ra
    if q2 > reach * reach:
        if inside_cam:
            return 1.0, 0.0, w
        cam, _ = box_coverage(ax, ay, rc, u0x, u0y, u1x, u1y, 1e30, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        return cam, 0.0, w
    if inside_cam and rad > rf and q2 <= (rad - rf) * (rad - rf):
        return 1.0, 1.0, w
    # a footprint wider than the light disc across both edges: the line rule would step over
    # the disc, so take the exact parallelogram/disc area instead
    det = f0x * f1y - f0y * f1x
    wide = abs(det) > WIDE_FOOTPRINT * rad * max(math.hypot(f0x, f0y), math.hypot(f1x, f1y))
    if wide:
        # The light sees a small part of the cell, around the point (a, b) that maps to its
        # centre, and that part hardly moves over the pixel's box; the camera sees it over the
        # pixel's box (in α), which is wider than the cell's own α extent here: its camera
        # fraction is that box's inside the camera disc.
        if inside_cam:
            cam = 1.0
        else:
            cam, _ = box_coverage(ax, ay, rc, u0x, u0y, u1x, u1y, 1e30, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        lit = K.coverage1(qx, qy, rad, f0x, f0y, f1x, f1y)
        if lit <= 0.0:
            return cam, 0.0, w
        a = min(max((-qx * f1y + qy * f1x) / det, -0.5), 0.5)
        b = min(max((-f0x * qy + f0y * qx) / det, -0.5), 0.5)
        seen = _camera_only(ax + a * u0x + b * u1x, ay + a * u0y + b * u1y, rc, p0x, p0y, p1x, p1y)
        return cam, seen * lit, w
    if inside_cam:
        _, both = box_coverage(ax, ay, rc, u0x, u0y, u1x, u1y, qx, qy, rad, f0x, f0y, f1x, f1y, True)
        return 1.0, both, w
    cam, both = box_coverage(ax, ay, rc, u0x, u0y, u1x, u1y, qx, qy, rad, f0x, f0y, f1x, f1y)
    return cam, both, w


@nb.njit(parallel=True, **_JIT)
def _gather_target(pg, cam, light, frame, t0, h, z, mx, my, alive, d, zr, out_val, out_lost, out_miss):
    """Target pixels from the hit table (origin ``t0 = (y0, x0)``, spacing ``h``)."""
    ny = int(pg[0])
    nx = int(pg[1])
    dd = pg[4]
    vx, vy, rc = cam[1], cam[2], cam[3]
    n0, n1 = z.shape
    zlo = max(zr[0], 1e-9)
    zhi = zr[1]
    for p in nb.prange(ny * nx):
        iy = p // nx
        ix = p - iy * nx
        Py = pg[2] + iy * pg[4]
        Px = pg[3] + ix * pg[5]
        # window: hit points y = P - z α over the camera disc (z in [zlo, zhi]) plus the rim ramp
        zm = 0.5 * (zlo + zhi)
        cx = Px - zm * vx
        cy = Py - zm * vy
        R = zhi * rc + 0.5 * (zhi - zlo) * math.sqrt(vx * vx + vy * vy) + math.sqrt(h * h + dd * dd) + h
        i0 = max(int(math.floor((cy - R - t0[0]) / h)), 0)
        i1 = min(int(math.ceil((cy + R - t0[0]) / h)), n0 - 1)
        J = light_jacobian(light, Px, Py, -vx, -vy)
        W = 0.0
        val = 0.0
        lost = 0.0
        miss = 0.0
        for i in range(i0, i1 + 1):
            y = t0[0] + i * h
            half = R * R - (y - cy) ** 2
            if half <= 0.0:
                continue
            half = math.sqrt(half)
            j0 = max(int(math.floor((cx - half - t0[1]) / h)), 0)
            j1 = min(int(math.ceil((cx + half - t0[1]) / h)), n1 - 1)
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
        if W > 0:
            out_val[iy, ix] = val / W
            out_lost[iy, ix] = lost / W
            out_miss[iy, ix] = miss / W
        else:
            out_val[iy, ix] = 0.0
            out_lost[iy, ix] = 1.0
            out_miss[iy, ix] = 0.0


@nb.njit(**_JIT)
def _bilinear2_grad(values, tp, x, y):
    """Both components of an interleaved slope table and their x, y derivatives at one point.

    ``values``: ``(ny, nx, 2)`` table, ``tp``: its
    :func:`~passive3d.render.surfaces.table_params`. Returns
    ``(sx, dsx/dx, dsx/dy, sy, dsy/dx, dsy/dy)``; derivatives are 0 where the
    lookup is clamped at the border.
    """
    ny = values.shape[0]
    nx = values.shape[1]
    fi = (y - tp[0]) * tp[2]
    fj = (x - tp[1]) * tp[3]
    ci = min(max(fi, 0.0), ny - 1.0)
    cj = min(max(fj, 0.0), nx - 1.0)
    i0 = min(int(ci), ny - 2)
    j0 = min(int(cj), nx - 2)
    wi = ci - i0
    wj = cj - j0
    kx = tp[3] if fj == cj else 0.0
    ky = tp[2] if fi == ci else 0.0
    a = values[i0, j0, 0]
    b = values[i0, j0 + 1, 0]
    c = values[i0 + 1, j0, 0]
    e = values[i0 + 1, j0 + 1, 0]
    vx = (a * (1 - wj) + b * wj) * (1 - wi) + (c * (1 - wj) + e * wj) * wi
    gxx = ((b - a) * (1 - wi) + (e - c) * wi) * kx
    gxy = ((c - a) * (1 - wj) + (e - b) * wj) * ky
    a = values[i0, j0, 1]
    b = values[i0, j0 + 1, 1]
    c = values[i0 + 1, j0, 1]
    e = values[i0 + 1, j0 + 1, 1]
    vy = (a * (1 - wj) + b * wj) * (1 - wi) + (c * (1 - wj) + e * wj) * wi
    gyx = ((b - a) * (1 - wi) + (e - c) * wi) * kx
    gyy = ((c - a) * (1 - wj) + (e - b) * wj) * ky
    return vx, gxx, gxy, vy, gyx, gyy


@nb.njit(parallel=True, **_JIT)
def _gather_display(pg, cam, light, frame, t0, h, mx, my, alive, d, fs, fg, D, out_val, out_lost, out_miss):
    """Display pixels from the back-layer hit table (``fs``: interleaved front slopes, ``fg`` its table params)."""
    ny = int(pg[0])
    nx = int(pg[1])
    dd = pg[4]
    vx, vy, rc = cam[1], cam[2], cam[3]
    n0, n1 = mx.shape
    for p in nb.prange(ny * nx):
        iy = p // nx
        ix = p - iy * nx
        Py = pg[2] + iy * pg[4]
        Px = pg[3] + ix * pg[5]
        front_ok = K.inside(fg, Px, Py)
        s1x, gxx, gxy, s1y, gyx, gyy = _bilinear2_grad(fs, fg, Px, Py)
        # pixel box mapped to α by M_f = I + D ∇s1 (its squared norm per axis, for the camera rim)
        mf = ((1 + D * gxx) ** 2 + (D * gyx) ** 2 + (D * gxy) ** 2 + (1 + D * gyy) ** 2) * 0.5
        cx = Px + D * (s1x - vx)
        cy = Py + D * (s1y - vy)
        R = D * rc + math.sqrt(h * h + mf * dd * dd) + h
        i0 = max(int(math.floor((cy - R - t0[0]) / h)), 0)
        i1 = min(int(math.ceil((cy + R - t0[0]) / h)), n0 - 1)
        pa0x = dd * D * gxy / D
        pa0y = dd * (1.0 + D * gyy) / D
        pa1x = dd * (1.0 + D * gxx) / D
        pa1y = dd * D * gyx / D
        J = light_jacobian(light, Px, Py, -vx, -vy)
        hD = h / D
        iD = 1.0 / D
        W = 0.0
        val = 0.0
        lost = 0.0
        miss = 0.0
        for i in range(i0, i1 + 1):
            yb = t0[0] + i * h
            half = R * R - (yb - cy) ** 2
            if half <= 0.0:
                continue
            half = math.sqrt(half)
            j0 = max(int(math.floor((cx - half - t0[1]) / h)), 0)
            j1 = min(int(math.ceil((cx + half - t0[1]) / h)), n1 - 1)
            for j in range(j0, j1 + 1):
                xb = t0[1] + j * h
                ax = (cx - xb) * iD + vx
                ay = (cy - yb) * iD + vy
                wx = mx[i, j]
                wy = my[i, j]
                ox = 2.0 * xb - Px + D * wx
                oy = 2.0 * yb - Py + D * wy
                if not (front_ok and alive[i, j] and K.inside(fg, ox, oy)):
                    cam = _camera_only(ax - vx, ay - vy, rc, 0.0, -hD, -hD, 0.0)
                    W += cam
                    lost += cam
                    continue
                tx, hxx, hxy, ty, hyx, hyy = _bilinear2_grad(fs, fg, ox, oy)
                lx = (xb - Px) * iD + wx + tx
                ly = (yb - Py) * iD + wy + ty
                # per hit-cell step: α moves by -h / D, l by (I + D G) dw + (I / D + 2 G) dx_b
                d0x = d[i, j, 0]
                d0y = d[i, j, 1]
                d1x = d[i, j, 2]
                d1y = d[i, j, 3]
                # axis 0 steps y_b by h, axis 1 steps x_b by h
                e0x = d0x + D * (hxx * d0x + hxy * d0y) + 2.0 * hxy * h
                e0y = d0y + D * (hyx * d0x + hyy * d0y) + hD + 2.0 * hyy * h
                e1x = d1x + D * (hxx * d1x + hxy * d1y) + hD + 2.0 * hxx * h
                e1y = d1y + D * (hyx * d1x + hyy * d1y) + 2.0 * hyx * h
                # the pixel's box: α moves by M_f dx / D, l by -(I / D + G) dx
                f0 = _widen(0.0, -hD, e0x, e0y, pa0x, pa0y, -dd * hxy, -dd * (iD + hyy))
                f1 = _widen(-hD, 0.0, e1x, e1y, pa1x, pa1y, -dd * (iD + hxx), -dd * hyx)
                cam, c, lw = _pair(light, frame, J, ox, oy, lx, ly, ax - vx, ay - vy, rc, 0.0, -f0 * hD, -f1 * hD, 0.0,
                                   f0 * e0x, f0 * e0y, f1 * e1x, f1 * e1y, pa0x, pa0y, pa1x, pa1y)
                if cam <= 0.0:
                    continue
                wgt = cam
                W += wgt
                c = c / cam
                val += wgt * c * lw
                miss += wgt * (1.0 - c)
        if W > 0:
            out_val[iy, ix] = val / W
            out_lost[iy, ix] = lost / W
            out_miss[iy, ix] = miss / W
        else:
            out_val[iy, ix] = 0.0
            out_lost[iy, ix] = 1.0
            out_miss[iy, ix] = 0.0


# -- public --------------------------------------------------------------------

@dataclass(frozen=True)
class HitTable:
    """Slopes of the surface the camera rays hit, tabulated on a regular grid.

    ``origin`` (y0, x0) and ``spacing`` (m); ``mx, my``: mirror slope ``2 s``;
    ``z``: target height (None for the display's back layer); ``alive``: inside
    the surface's aperture; ``diff``: limited differences per table step.
    """

    side: str
    origin: tuple[float, float]
    spacing: float
    mx: np.ndarray
    my: np.ndarray
    z: np.ndarray | None
    alive: np.ndarray
    diff: np.ndarray
    extra: tuple
    seconds: float
    max_tangent: float = 0.0

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in (self.mx, self.my, self.alive, self.diff)) + (
            0 if self.z is None else self.z.nbytes)


def coarse_front(arr, tol: float = FRONT_COARSE_TOL) -> tuple[np.ndarray, np.ndarray]:
    """The front layer's interleaved slope table, resampled as coarsely as ``tol`` allows.

    Tries grids of every 8th, 4th and 2nd node (same footprint, nodes evenly
    spread over the layer's first to last sample) and keeps the coarsest
    whose bilinear interpolation reproduces every fine node's slopes to
    ``tol``; else the layer's own table. Returns ``(table, table_params)``
    with the fine layer's footprint for the aperture test.
    """
    front = arr.front
    g = front.grid
    y, x = g.y, g.x
    FX, FY = np.meshgrid(x, y)
    for k in (8, 4, 2):
        ny, nx = -(-(g.ny - 1) // k) + 1, -(-(g.nx - 1) // k) + 1
        if ny < 2 or nx < 2 or ny >= g.ny or nx >= g.nx:
            continue
        cy = np.linspace(y[0], y[-1], ny)
        cx = np.linspace(x[0], x[-1], nx)
        coarse = Grid((ny, nx), ((y[-1] - y[0]) / (ny - 1), (x[-1] - x[0]) / (nx - 1)), (y[0], x[0]))
        CX, CY = np.meshgrid(cx, cy)
        ok = True
        comps = []
        for comp in (front.sx, front.sy):
            c = bilinear(comp, g, CX, CY)
            if np.abs(bilinear(c, coarse, FX, FY) - comp).max() > tol:
                ok = False
                break
            comps.append(c)
        if ok:
            tp = table_params(coarse)
            tp[4:] = table_params(g)[4:]
            return np.ascontiguousarray(np.stack(comps, axis=-1)), tp
    return arr.front_slopes, table_params(g)


def _axis(lo: float, hi: float, h: float, anchor: float) -> tuple[np.ndarray, int]:
    """Samples ``anchor + (k + 1/2) h`` covering [lo, hi], and the ``k`` of the first."""
    k0 = int(math.floor((lo - anchor) / h)) - 1
    k1 = int(math.ceil((hi - anchor) / h)) + 1
    return anchor + (np.arange(k0, k1 + 1) + 0.5) * h, k0


def hit_table(obj: Scene | Design, side: str, grid: Grid, max_tangent: float,
              sampling: HitSampling | None = None) -> HitTable:
    """Tabulate the surface hit by the rays of ``grid``'s pixels with tangents up to ``max_tangent``."""
    sampling = sampling or HitSampling()
    scene, design = resolve(obj, side)
    t0 = time.perf_counter()
    (gy0, gy1), (gx0, gx1) = (grid.y[0], grid.y[-1]), (grid.x[0], grid.x[-1])
    if side == "target":
        arr = target_arrays(scene)
        per_dot = sampling.for_side(side)
        h = scene.dot_size / per_dot
        zr = arr.zr
        reach = max(abs(zr[0]), abs(zr[1])) * max_tangent + 2 * grid.pitch[0] + 4 * h
        ty, k0y = _axis(gy0 - reach, gy1 + reach, h, scene.dot_origin[0] - scene.dot_size / 2)
        tx, k0x = _axis(gx0 - reach, gx1 + reach, h, scene.dot_origin[1] - scene.dot_size / 2)
        aligned = (per_dot, k0y % per_dot, k0x % per_dot)
        shape = (ty.size, tx.size)
        z, mx, my = (np.empty(shape) for _ in range(3))
        alive = np.empty(shape, dtype=np.bool_)
        _target_table(ty, tx, *arr.args()[:-1], z, mx, my, alive)
        extra = (zr,)
    else:
        arr = display_arrays(design)
        D = arr.layer_distance
        c = design.base_depth
        back_dot = scene.dot_size * (D / c if c else 1.0)
        h = back_dot / _per_dot(obj, side, sampling)
        fsx = np.abs(arr.front.sx).max() if arr.front.sx.size else 0.0
        fsy = np.abs(arr.front.sy).max() if arr.front.sy.size else 0.0
        reach = D * (max_tangent + max(fsx, fsy)) + 3 * grid.pitch[0] + 4 * h
        ty, _ = _axis(gy0 - reach, gy1 + reach, h, arr.back.grid.origin[0])
        tx, _ = _axis(gx0 - reach, gx1 + reach, h, arr.back.grid.origin[1])
        aligned = (0, 0, 0)  # the back layer's dots are not on the table's lattice: plain minmod
        shape = (ty.size, tx.size)
        mx, my = np.empty(shape), np.empty(shape)
        alive = np.empty(shape, dtype=np.bool_)
        _back_table(ty, tx, np.ascontiguousarray(arr.back.sx), np.ascontiguousarray(arr.back.sy),
                    grid_params(arr.back.grid), mx, my, alive)
        z = None
        fs, fg = coarse_front(arr)
        extra = (fs, fg, float(D))
    diff = np.empty(shape + (4,))
    _differences(mx, my, alive, diff, *aligned)
    return HitTable(side, (float(ty[0]), float(tx[0])), float(h), mx, my, z, alive, diff, extra,
                    time.perf_counter() - t0, float(max_tangent))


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
        reuse across lights and cameras (it only depends on the surface).

    Returns
    -------
    Image
        With ``meta["estimator"] = "hitplane"`` and ``sampling`` the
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
    pg = np.array([sub.ny, sub.nx, sub.origin[0], sub.origin[1], sub.pitch[0], sub.pitch[1]])
    val, lost, miss = np.zeros(sub.shape), np.zeros(sub.shape), np.zeros(sub.shape)
    to = np.array(table.origin)
    if side == "target":
        _gather_target(pg, cp, lp, light_frame(lp), to, table.spacing, table.z, table.mx, table.my,
                       table.alive, table.diff, table.extra[0], val, lost, miss)
    else:
        fs, fg, D = table.extra
        _gather_display(pg, cp, lp, light_frame(lp), to, table.spacing, table.mx, table.my,
                        table.alive, table.diff, fs, fg, D, val, lost, miss)
    if k > 1:
        val, lost, miss = (a.reshape(grid.ny, k, grid.nx, k).mean(axis=(1, 3)) for a in (val, lost, miss))
    return Image(val, grid, lost, miss, side, "paraxial", light, camera, Sampling(),
                 time.perf_counter() - t0, {"estimator": "hitplane", "table_seconds": table.seconds,
                                            "subpixels": k})
