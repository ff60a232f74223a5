"""Claim 1: the closed-form design for bas-relief scenes, in 2D.

For a target ``z^v(x) = c + ζ(x)`` with small ``ζ`` (bumps included):

* front layer, a parabolic lens (Eq. 3): ``z1 = -p1/2 |x|^2 - t1·x``
* back layer, a parabolic mirror plus the relief copied through the mapping
  ``f(x) = (c/D) x + c t1`` (Eqs. 4, 33): ``z2 = -p2/2 |x|^2 - t2·x + ζ(f(x))``

with ``p1 = (c - D)/(D c)``, ``p2 = (D - c)/D^2`` and ``t2 = -(c/D) t1``
(Eq. 5; ERRATA 1: Eq. 35's sign is wrong).

The micro-bumps in ``ζ`` are laid out *folded* on the back layer by default
(``bump_profile="folded"``, :func:`folded_height_on_cells`): the same slope
distribution as Eq. (7)'s parabola (the lobe), but a continuous slope. The
parabola's slope jump of 2β at every dot edge cannot be sampled by SLM cells
a few per dot: central differences smear it, the lobe narrows to ~0.8 β and
its light piles up at the centre (a glossy plane at 10.6 cells per dot is 43 %
too bright at its mirror pair, by Monte Carlo through the sampled layers; the
wave judge sees the same, and more: a bump of ``β Δd/4`` is only ~2.8 rad of
phase, whose zero order keeps half the light, 30 % when folded). The folded
profile's two kinks are restored at gain :data:`RESTORE_PEAKS` for the cells'
reading, never beyond the back layer's slope bound.

Outside the windows that must reproduce the target the front parabola is
continued with its slope clipped to the layer's bound, and the back layer
beyond the footprint's image is a dark facet (:func:`back_axes`: the target
has nothing there), so every SLM cell stays showable; inside the windows nothing is clipped and the slope report
says whether the design is feasible. The front window is every cell a ray
within the angular range crosses on its way to or from the target: the
footprint grown by ``z_max Ω_M`` (:func:`passive3d.design.feasibility.reach_window`, up to the
layer's edge),
and the front layer's bound is the front SLM's own ``2 S_M = λ/(2Δo)``; the
back window is the footprint's image on the back layer (Eq. 33).
"""

from __future__ import annotations

import math
import time

import numba
import numpy as np

from ..brdf import bump_height_1d, display_bump_height_1d, display_bump_slope_1d, local_coordinates
from ..geometry import DisplayGeometry
from ..grid import Grid
from ..jit import KERNEL_OPTIONS
from ..scene import Scene
from .backlayer_kernels import OUTSIDE_SATURATION
from .core import Design, Layer
from .feasibility import front_window


@numba.njit(parallel=True, **KERNEL_OPTIONS)
def _assemble_back(py, px, depth, iy0, wy, ix0, wx, materials, di, dj, hy, hx, c):  # pragma: no cover
    ny, nx = py.shape[0], px.shape[0]
    out = np.empty((ny, nx))
    dny, dnx = depth.shape
    for i in numba.prange(ny):
        a0 = iy0[i]
        a1 = min(a0 + 1, dny - 1)
        w = wy[i]
        for j in range(nx):
            b0 = ix0[j]
            b1 = min(b0 + 1, dnx - 1)
            v = wx[j]
            z = ((depth[a0, b0] * (1 - v) + depth[a0, b1] * v) * (1 - w)
                 + (depth[a1, b0] * (1 - v) + depth[a1, b1] * v) * w)
            m = materials[di[i], dj[j]]
            out[i, j] = py[i] + px[j] + (z - c) + hx[m, j] + hy[m, i]
    return out


@numba.njit(parallel=True, **KERNEL_OPTIONS)
def _outer_sum(hy, hx):  # pragma: no cover
    """``hy[:, None] + hx[None, :]`` written in one parallel pass."""
    out = np.empty((hy.shape[0], hx.shape[0]))
    for i in numba.prange(hy.shape[0]):
        for j in range(hx.shape[0]):
            out[i, j] = hy[i] + hx[j]
    return out


def _axis_lookup(coords: np.ndarray, origin: float, pitch: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Clamped bilinear indices and weights along one axis (matches :func:`passive3d.grid.bilinear`)."""
    f = np.clip((coords - origin) / pitch, 0.0, n - 1.0)
    i0 = np.minimum(f.astype(np.intp), max(n - 2, 0))
    return i0, f - i0


#: Default gain of the folded bumps' kink restoration on Claim 1's back cells. Claim 1
#: samples the continuous profile at the cells, and rays read the cells' central
#: differences, bilinear in between; on 10.6 cells per dot (the prototype's bunny) that
#: reading reproduces a uniform lobe's density at its centre at gain 1/2 (1D, 1.000;
#: 1.044 at 0, 0.957 at 1) and its spread within 1 % (0.989). On bunny-front's mirror
#: pair a brute-force Monte Carlo through the sampled layers and the wave judge (16
#: directions) agree: mean ratio to the target 1.04 / 1.08 at gain 0, 0.97 / 0.98 at 1/2,
#: 0.91 / 0.88 at 1 (benchmarks/claim1_bumps.py).
RESTORE_PEAKS = 0.5
#: Largest cell, in dots of the target seen through the mapping, for which the folded
#: bumps' kinks are restored (as :data:`passive3d.design.backlayer.PEAK_MAX_CELL`): with
#: fewer than 4 cells per dot the restoration would be as large as the lobe.
PEAK_MAX_CELL = 0.25


def _ramp_integral(x: np.ndarray, delta: float) -> np.ndarray:
    """``∫_{-∞}^{x} max(0, 1 - |t|/δ) dt``: the integral of a unit triangle of half-width ``δ``."""
    x = np.asarray(x, dtype=float)
    return np.where(x <= -delta, 0.0,
                    np.where(x <= 0.0, (x + delta) ** 2 / (2 * delta),
                             np.where(x <= delta, delta - (delta - x) ** 2 / (2 * delta), delta)))


def folded_height_on_cells(u: np.ndarray, beta: float, dot: float, lobe: str, delta: float,
                           restore: float = 1.0, max_slope: float = math.inf) -> np.ndarray:
    """Height of the folded bump (:func:`passive3d.brdf.display_bump_height_1d`) with its kinks restored.

    A layer sampled on cells ``delta`` dots wide is read by central
    differences, which average the slope over two cells and lower the fold's
    two kinks (the lobe's extremes, at dot fractions 1/4 and 3/4) by about
    half a cell's slope change: the lobe loses its outer slopes. A triangle
    of that change, one cell wide on each side of each kink, is added to the
    slope (as :func:`passive3d.design.backlayer_kernels._peak_spike` does for
    Algorithm 1); its integral raises the dot's middle half by
    ``A δ Δd`` (``A = s(1/4) - s(1/4 - δ)``).

    The result has zero mean over the dot, like Eq. (7)'s: a 2D bump is
    ``g_x(u) + g_y(v)``, so where dots of different materials meet along x
    the layer steps by the difference of their ``g_y(v)``; about zero mean
    that step is at most ``β Δd/8`` (uniform lobe), against ``β Δd/4`` for
    the folded profile that is 0 at the dot edges (and ``β Δd/6`` for the
    parabola). Dots of one material still join without a step; dots of
    lobes β1, β2 step by ``|β1 - β2| Δd/8`` at their shared edge.

    Parameters
    ----------
    u : ndarray
        Local coordinate in the dot, ``[-Δd/2, Δd/2]`` (m).
    beta : float
        Half-width of the slope lobe (tangent).
    dot : float
        Dot size Δd (m), in the coordinates of ``u``.
    lobe : {"uniform", "gaussian"}
        Lobe shape.
    delta : float
        The cell, in dots (cell pitch / Δd); no restoration beyond :data:`PEAK_MAX_CELL`.
    restore : float
        Gain of the restoration (0: the plain folded profile).
    max_slope : float
        Largest slope the cells can show, in the coordinates of ``u``: the
        gain is lowered so that the restored kink ``β + gain A`` stays within
        it (no restoration for a lobe already at the bound).

    Returns
    -------
    ndarray
        Height (m), same shape as ``u``.
    """
    if beta == 0.0:
        return np.zeros_like(np.asarray(u, dtype=float))
    restore = restore if 0.0 < delta <= PEAK_MAX_CELL else 0.0
    amp = float(display_bump_slope_1d(np.array(-0.25 * dot), beta, dot, lobe)
                - display_bump_slope_1d(np.array((-0.25 - delta) * dot), beta, dot, lobe))
    if restore and amp > 0.0:
        restore = min(restore, max(0.0, (max_slope - beta) / amp))

    def height(x: np.ndarray) -> np.ndarray:
        q = np.clip(np.asarray(x, dtype=float) / dot + 0.5, 0.0, 1.0)
        spikes = _ramp_integral(q - 0.25, delta) - _ramp_integral(q - 0.75, delta) if restore else 0.0
        return display_bump_height_1d(x, beta, dot, lobe) + restore * amp * dot * spikes

    fine = np.linspace(-dot / 2, dot / 2, 4097)
    return height(u) - np.trapezoid(height(fine), fine) / dot


def relief_tables(scene: Scene, fx: np.ndarray, fy: np.ndarray, bump_profile: str = "parabola",
                  cell: float | None = None, restore_peaks: float = 1.0, max_slope: float = math.inf):
    """The separable lookups of :func:`relief_on_back` on the mapped axes ``fy x fx``.

    Parameters
    ----------
    scene : Scene
        The target.
    fx, fy : ndarray
        Mapped target coordinates of the back layer's columns and rows (m).
    bump_profile, cell, restore_peaks, max_slope
        As :func:`relief_on_back`.

    Returns
    -------
    iy0, wy, ix0, wx : ndarray
        Bilinear depth lookups along y and x (indices and weights).
    di, dj : ndarray of int
        The dot row of each mapped row and the dot column of each mapped column.
    hy, hx : ndarray, (n_materials, len(fy)), (n_materials, len(fx))
        Each material's 1D bump heights along y and x (m).
    """
    g, dots = scene.grid, scene.dot_grid
    iy0, wy = _axis_lookup(fy, g.origin[0], g.pitch[0], g.ny)
    ix0, wx = _axis_lookup(fx, g.origin[1], g.pitch[1], g.nx)
    di, _, _, v = local_coordinates(np.zeros_like(fy), fy, scene.dot_origin, scene.dot_size)
    _, dj, u, _ = local_coordinates(fx, np.zeros_like(fx), scene.dot_origin, scene.dot_size)
    di = np.clip(di, 0, dots.ny - 1)
    dj = np.clip(dj, 0, dots.nx - 1)
    dot = scene.dot_size
    if bump_profile == "folded":
        delta = 0.0 if cell is None else cell / dot
        hx = np.stack([folded_height_on_cells(u, b.beta_x, dot, b.lobe, delta, restore_peaks, max_slope)
                       for b in scene.brdfs])
        hy = np.stack([folded_height_on_cells(v, b.beta_y, dot, b.lobe, delta, restore_peaks, max_slope)
                       for b in scene.brdfs])
    else:
        hx = np.stack([bump_height_1d(u, b.beta_x, dot, b.lobe) for b in scene.brdfs])
        hy = np.stack([bump_height_1d(v, b.beta_y, dot, b.lobe) for b in scene.brdfs])
    return iy0, wy, ix0, wx, di, dj, hy, hx


def relief_on_back(scene: Scene, fx: np.ndarray, fy: np.ndarray, c: float,
                   add_y: np.ndarray | None = None, add_x: np.ndarray | None = None,
                   bump_profile: str = "parabola", cell: float | None = None,
                   restore_peaks: float = 1.0, max_slope: float = math.inf) -> np.ndarray:
    """``z^v(f(x)) - c`` on the separable grid ``fy x fx`` of mapped points (bumps included).

    ``add_y[i] + add_x[j]`` (e.g. the separable mirror parabola) is added in
    the same pass.

    With ``bump_profile="parabola"`` the same values as
    ``target_surface(scene).height(FX, FY) - c`` on the mesh of ``fx, fy``,
    computed separably: bilinear depth plus per-material 1D bump profiles
    (each bump is ``g_x(u) + g_y(v)``). ``"folded"`` lays each dot's bump out
    folded instead (same slope distribution, continuous slope, 0 at the dot
    edges, :func:`folded_height_on_cells`), its kinks restored for cells of
    ``cell`` (m, in target coordinates: the back pitch times c/D) by
    ``restore_peaks``, never beyond ``max_slope`` (target coordinates: S_M D/c).
    """
    iy0, wy, ix0, wx, di, dj, hy, hx = relief_tables(scene, fx, fy, bump_profile, cell, restore_peaks,
                                                     max_slope)
    add_y = np.zeros(fy.shape) if add_y is None else add_y
    add_x = np.zeros(fx.shape) if add_x is None else add_x
    return _assemble_back(add_y, add_x, scene.depth, iy0, wy, ix0, wx, scene.materials.astype(np.intp),
                          di, dj, hy, hx, c)


def powers(c: float, D: float) -> tuple[float, float]:
    """``(p1, p2)`` of Eq. (5) for a plane at depth ``c`` and layer distance ``D`` (1/m)."""
    return (c - D) / (D * c), (D - c) / (D * D)


def shift2(c: float, D: float, t1: np.ndarray) -> np.ndarray:
    """``t2 = -(c/D) t1`` (Eq. 5, ERRATA 1)."""
    return -(c / D) * np.asarray(t1, dtype=float)


def mapping_f(c: float, D: float, t1, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Back-layer point to target point, ``f(x) = (c/D) x + c t1`` (Eq. 33)."""
    return (c / D) * x + c * t1[0], (c / D) * y + c * t1[1]


def mapping_g(c: float, D: float, t1, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Target point to back-layer point, the inverse of :func:`mapping_f`."""
    return (D / c) * (x - c * t1[0]), (D / c) * (y - c * t1[1])


def _clipped_parabola_1d(u: np.ndarray, p: float, t: float, lo: float, hi: float,
                         bound: float) -> np.ndarray:
    """Height of ``-p/2 u^2 - t u`` inside ``[lo, hi]``, continued outside with slope clipped to ±bound.

    The result is continuous; its slope is ``-p u - t`` inside and
    ``clip(-p u - t, -bound, bound)`` outside.
    """
    h = -0.5 * p * u * u - t * u
    out = (u < lo) | (u > hi)
    if not np.any(out):
        return h
    # integrate the clipped slope from the window edge outward, in closed form:
    # with v = -p u - t, ∫ clip(v, -S, S) du = -H(v)/p, H(v) = v²/2 (|v| <= S), S|v| - S²/2 (else)
    def H(v: np.ndarray) -> np.ndarray:
        a = np.abs(v)
        return np.where(a <= bound, 0.5 * v * v, bound * a - 0.5 * bound * bound)

    def integral(a: float, b: np.ndarray) -> np.ndarray:
        if p == 0.0:
            return (b - a) * float(np.clip(-t, -bound, bound))
        return (H(-p * b - t) - H(np.asarray(-p * a - t))) / (-p)

    res = h.copy()
    left = u < lo
    if np.any(left):
        h_lo = -0.5 * p * lo * lo - t * lo
        res[left] = h_lo + integral(lo, u[left])
    right = u > hi
    if np.any(right):
        h_hi = -0.5 * p * hi * hi - t * hi
        res[right] = h_hi + integral(hi, u[right])
    return res


def _dark_parabola_1d(u: np.ndarray, p: float, t: float, lo: float, hi: float,
                      slope: float) -> np.ndarray:
    """Height of ``-p/2 u^2 - t u`` inside ``[lo, hi]``, continued outside at slope ±``slope``.

    Continuous at the window's edges. Beyond each edge the slope is
    ``slope`` with the sign opposite to the parabola's slope at that edge (a
    continued parabola would go on reflecting like the target's border; the
    opposite sign turns every reflection farthest from it); where the
    parabola is flat at the edge, rising outward.
    """
    h = -0.5 * p * u * u - t * u
    h_lo = -0.5 * p * lo * lo - t * lo
    h_hi = -0.5 * p * hi * hi - t * hi
    s_lo = slope if -p * lo - t < 0.0 else -slope
    s_hi = -slope if -p * hi - t > 0.0 else slope
    h = np.where(u < lo, h_lo + s_lo * (u - lo), h)
    return np.where(u > hi, h_hi + s_hi * (u - hi), h)


def back_axes(scene: Scene, geometry: DisplayGeometry, c: float, t1: np.ndarray, grid: Grid,
              window: tuple[float, float, float, float], clip_outside: bool = True,
              dark_outside: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The separable parts of Claim 1's back layer: mirror parabola and mapped axes.

    Parameters
    ----------
    scene : Scene
        The target.
    geometry : DisplayGeometry
        The display (layer distance, slope bound).
    c : float
        Base depth (m).
    t1 : ndarray, shape (2,)
        The front lens shift (tangents).
    grid : Grid
        The back layer's grid.
    window : (xlo, xhi, ylo, yhi)
        The footprint's image on the back layer (m).
    clip_outside : bool
        Continue the parabola beyond ``window`` with its slope clipped to S_M
        (else unclipped and not darkened: the paper's unbounded layers).
    dark_outside : bool
        Beyond ``window`` (where the target shows nothing) the back layer is
        a facet at :data:`~passive3d.design.backlayer_kernels.OUTSIDE_SATURATION`
        times S_M on each axis beyond the window, its sign opposite to the
        mirror parabola's slope at the window's edge (:func:`_dark_parabola_1d`),
        and the relief is the border's, so the light of the angular range is
        turned away from where the target's border would send it (like
        Algorithm 1's ``dark_outside``). ``False``
        continues the target's border: the display is lit where the target
        is dark.

    Returns
    -------
    py, px : ndarray, shapes (ny,), (nx,)
        The mirror parabola's separable heights (m) along y and x.
    fy, fx : ndarray, shapes (ny,), (nx,)
        The target coordinates (m) whose relief each row and column shows.
    """
    D, S = geometry.layer_distance, geometry.slope_bound
    p2 = powers(c, D)[1]
    t2 = shift2(c, D, t1)
    fx, fy = mapping_f(c, D, t1, grid.x, grid.y)
    if dark_outside and clip_outside:
        so = OUTSIDE_SATURATION * S
        px = _dark_parabola_1d(grid.x, p2, t2[0], window[0], window[1], so)
        py = _dark_parabola_1d(grid.y, p2, t2[1], window[2], window[3], so)
        xmin, xmax, ymin, ymax = scene.footprint
        fx = np.clip(fx, min(xmin, xmax), max(xmin, xmax))
        fy = np.clip(fy, min(ymin, ymax), max(ymin, ymax))
    elif clip_outside:
        px = _clipped_parabola_1d(grid.x, p2, t2[0], window[0], window[1], S)
        py = _clipped_parabola_1d(grid.y, p2, t2[1], window[2], window[3], S)
    else:
        px = -0.5 * p2 * grid.x ** 2 - t2[0] * grid.x
        py = -0.5 * p2 * grid.y ** 2 - t2[1] * grid.y
    return py, px, fy, fx


def claim1(scene: Scene, geometry: DisplayGeometry, c: float | None = None,
           t1: tuple[float, float] = (0.0, 0.0), front_grid: Grid | None = None,
           back_grid: Grid | None = None, clip_outside: bool = True,
           bump_profile: str = "folded", restore_peaks: float = RESTORE_PEAKS,
           dark_outside: bool = True) -> Design:
    """Design both layers for a bas-relief scene by Claim 1 (in 2D).

    Parameters
    ----------
    scene : Scene
        The target; ``z^v - c`` is the relief ζ copied to the back layer.
    geometry : DisplayGeometry
        The display (D, SLM grid, slope bound).
    c : float, optional
        Base-plane depth c^v (m). Default: the median depth of the scene
        (the plane a relief stands on).
    t1 : (t1x, t1y)
        The free lens shift of Eq. (3) (dimensionless tangents).
    front_grid, back_grid : Grid, optional
        Layer sampling; default the SLM grid of ``geometry``.
    clip_outside : bool
        Continue the parabolas outside the active windows with their slopes
        clipped to each layer's bound (front ``2 S_M``, back ``S_M``).
    bump_profile : {"parabola", "folded"}
        Layout of each dot's micro-bump on the back layer: Eq. (7)'s parabola
        copied through the mapping, or the folded profile with the same slope
        distribution (:func:`folded_height_on_cells`).
    restore_peaks : float
        Gain of the folded profile's kink restoration on the back cells.
    dark_outside : bool
        Turn the back layer beyond the footprint's image into a dark facet
        (:func:`back_axes`; fully dark for a view cone of width Ω_M while the
        turn 2ΔD/c exceeds Ω_M, true for c up to about D); ``False`` continues
        the border. Only with ``clip_outside``.

    Returns
    -------
    Design
    """
    t_start = time.perf_counter()
    D = geometry.layer_distance
    if c is None:
        c = float(np.median(scene.depth))
    t1v = np.asarray(t1, dtype=float)
    p1, p2 = powers(c, D)
    t2v = shift2(c, D, t1v)
    fg = front_grid or geometry.slm_grid()
    bg = back_grid or geometry.slm_grid()
    S = geometry.slope_bound
    S_front = geometry.front_slope_bound

    xmin, xmax, ymin, ymax = scene.footprint
    active_front = front_window(scene, geometry, fg)
    gx0, gy0 = mapping_g(c, D, t1v, np.array(xmin), np.array(ymin))
    gx1, gy1 = mapping_g(c, D, t1v, np.array(xmax), np.array(ymax))
    active_back = (float(min(gx0, gx1)), float(max(gx0, gx1)), float(min(gy0, gy1)), float(max(gy0, gy1)))

    def parabola(grid: Grid, p: float, t: np.ndarray, win, bound: float) -> tuple[np.ndarray, np.ndarray]:
        # separable: -p/2 (x^2 + y^2) - t.x = h_y(y) + h_x(x)
        if not clip_outside:
            hx = -0.5 * p * grid.x ** 2 - t[0] * grid.x
            hy = -0.5 * p * grid.y ** 2 - t[1] * grid.y
        else:
            hx = _clipped_parabola_1d(grid.x, p, t[0], win[0], win[1], bound)
            hy = _clipped_parabola_1d(grid.y, p, t[1], win[2], win[3], bound)
        return hy, hx

    fy1, fx1 = parabola(fg, p1, t1v, active_front, S_front)  # Eq. (3)
    front = _outer_sum(fy1, fx1)
    # Eq. (4): the parabolic part and the relief copied through f (Eq. 33);
    # beyond the footprint's image a dark facet (or the border continued)
    by2, bx2, fy, fx = back_axes(scene, geometry, c, t1v, bg, active_back, clip_outside, dark_outside)
    # the back cells seen in target coordinates (Eq. 33 scales by c/D)
    cell = (c / D) * float(min(bg.pitch))
    back = relief_on_back(scene, fx, fy, c, by2, bx2, bump_profile=bump_profile, cell=cell,
                          restore_peaks=restore_peaks, max_slope=S * D / c)
    elapsed = time.perf_counter() - t_start
    return Design(
        front=Layer(front, fg),
        back=Layer(back, bg),
        geometry=geometry,
        scene=scene,
        method="claim1",
        params={"c_m": c, "t1": [float(t1v[0]), float(t1v[1])], "p1_per_m": p1, "p2_per_m": p2,
                "t2": [float(t2v[0]), float(t2v[1])], "clip_outside": clip_outside,
                "dark_outside": bool(dark_outside and clip_outside),
                "restore_peaks": float(restore_peaks) if bump_profile == "folded" else 0.0},
        active_front=active_front,
        active_back=active_back,
        provenance={"design_seconds": elapsed},
        base_depth=c,
        shift=(float(t1v[0]), float(t1v[1])),
        bump_profile=bump_profile,
    )
