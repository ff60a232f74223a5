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
   extremes) by half a cell's slope change; a one-cell triangle on each kink
   puts them back (:func:`~passive3d.design.backlayer_kernels._peak_spike`),
   by default at Claim 1's gain 1/2 (:data:`RESTORE_PEAKS`): at gain 1 the
   triangles widen the lobe in wave optics and in rays through the sampled
   layers alike, and step-edge-logos' mirror pair was 0.74 (wave) and 0.88
   (geometric) of its target's brightness, 0.85 and 0.97 at 1/2
   (``benchmarks/wave_energy.py``, docs/wave-display.md).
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

The per-pixel stages run as compiled, parallel kernels
(:mod:`passive3d.design.backlayer_kernels`: one pass over the back layer for
steps 1-3, sampling each source grid once per pixel for all the arrays on it;
one pass for the report); step 4 is :mod:`passive3d.design.poisson` (one DCT
pair, and one single-precision pair per slope-bound pass, with the DCT
denominators computed once).

Frames of a sequence (:class:`BackLayerCache`): a frame whose inputs are the
previous frame's is the previous back layer; one whose Eq. (15) slopes equal
the previous frame's on every tile keeps its heights; otherwise its
least-squares heights are refined from the previous frame's
(:func:`passive3d.design.poisson.refine_height`, half the transform cost of a
solve) and the slope bound is enforced as from scratch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..brdf import bump_slope_1d
from ..errors import ConfigError
from ..geometry import DisplayGeometry
from ..grid import Cuts, Grid, bilinear, gradient
from ..gridkernels import OY, pack_grid
from ..scene import Scene
from .backlayer_kernels import (
    NEWTON_STEP_TOL,
    OUTSIDE_SATURATION,
    PEAK_MAX_CELL,
    SATURATION_MARGIN,
    _k_back_slopes,
    _k_changed_tiles,
    _k_inverse_map,
    _k_report,
)
from .basrelief import RESTORE_PEAKS
from .poisson import (
    ENFORCE_OVER,
    ENFORCE_PASSES,
    PoissonPlan,
    enforce_slope_bound,
    integrate_slopes,
    least_squares_height,
    poisson_plan,
    refine_height,
)

__all__ = [
    "CHANGE_TILE", "BackLayerCache", "ENFORCE_OVER", "ENFORCE_PASSES", "GAUSS_TABLE", "GIVEN_UP", "INVISIBLE", "MAPPING_ITERATIONS",
    "NEWTON_STEP_TOL", "OUTSIDE", "OUTSIDE_SATURATION", "PEAK_MAX_CELL", "SATURATION_MARGIN",
    "SLOPE_REPORT_TOLERANCE", "VISIBLE", "BackLayer", "design_back_layer", "enforce_slope_bound",
    "forward_map", "integrate_slopes", "inverse_map",
]

#: Newton iterations for the inverse mapping; the lens is smooth and the
#: iteration converges quadratically from x to round-off in a few steps.
MAPPING_ITERATIONS = 12
#: Samples of the truncated-Gaussian quantile table used for Gaussian lobes
#: (linear interpolation; the profile's slope error is below 1e-6 β).
GAUSS_TABLE = 4097
#: Relative slack of the slope count in the report (the feasibility report's tolerance).
SLOPE_REPORT_TOLERANCE = 1e-3

#: Side (back-layer cells) of the square tiles on which :class:`BackLayerCache`
#: compares a frame's Eq. (15) slopes with the previous frame's.
CHANGE_TILE = 64

#: Pixel classes of :attr:`BackLayer.kind`.
OUTSIDE, VISIBLE, INVISIBLE, GIVEN_UP = 0, 1, 2, 3


@dataclass(frozen=True)
class BackLayer:
    """The designed back layer and its report.

    Parameters
    ----------
    height : ndarray, shape grid.shape
        ``z2`` on ``grid`` (m): integrated Eq. (15) slopes, bumps included.
    grid : Grid
        The back layer's sample grid (m).
    map_x, map_y : ndarray, shape grid.shape
        ``f`` on ``grid``: the target point each back-layer point shows (m).
    kind : ndarray of int8, shape grid.shape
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
    snap_kinks : bool
        Whether the folded bumps' kinks were snapped onto cell edges (``snap_kinks`` of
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
    restore_peaks: float = RESTORE_PEAKS
    snap_kinks: bool = False

    def report(self) -> dict:
        """The scalar report of the back layer as JSON-ready ``Design.params["back"]`` entries."""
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
            "snap_kinks": self.snap_kinks,
        }


def _gp(grid: Grid) -> np.ndarray:
    """``(oy, ox, py, px)``: the tail of :func:`passive3d.gridkernels.pack_grid` the kernels read."""
    return pack_grid(grid)[OY:]


def forward_map(front: np.ndarray, front_grid: Grid, D: float, x: np.ndarray, y: np.ndarray,
                cuts: Cuts | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``g(X) = X + D s1(X)``: where the central ray of target point X meets the back layer (m).

    Parameters
    ----------
    front : ndarray
        Front-layer heights ``z1`` (m) on ``front_grid``.
    front_grid : Grid
        Their grid.
    D : float
        Layer distance (m).
    x, y : ndarray
        Target points (m), broadcastable.
    cuts : (cut_x, cut_y), optional
        The front layer's tear (:attr:`passive3d.design.core.Layer.cuts`),
        its slopes read one-sided.

    Returns
    -------
    gx, gy : ndarray
        Back-layer points (m), shape of ``x + y``.
    """
    sx, sy = gradient(front, front_grid, cuts)
    return x + D * bilinear(sx, front_grid, x, y), y + D * bilinear(sy, front_grid, x, y)


def inverse_map(front: np.ndarray, front_grid: Grid, D: float, xb: np.ndarray, yb: np.ndarray,
                iterations: int = MAPPING_ITERATIONS, cuts: Cuts | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``f = g^{-1}``: the target point shown at back-layer points ``(xb, yb)`` (m).

    Newton's method with the Jacobian ``I + D ∇∇z1`` of the front layer.

    Parameters
    ----------
    front : ndarray
        Front-layer heights ``z1`` (m) on ``front_grid``.
    front_grid : Grid
        Their grid.
    D : float
        Layer distance (m).
    xb, yb : array_like
        Back-layer points (m), broadcastable.
    iterations : int
        Most Newton steps per point.
    cuts : (cut_x, cut_y), optional
        The front layer's tear (:attr:`passive3d.design.core.Layer.cuts`):
        its slopes and their derivatives read one-sided.

    Returns
    -------
    X, Y : ndarray
        Target points (m), the broadcast shape of ``xb`` and ``yb``.
    """
    sx, sy = gradient(front, front_grid, cuts)
    hxx, hxy = gradient(sx, front_grid, cuts)
    hyx, hyy = gradient(sy, front_grid, cuts)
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


def _gauss_table() -> np.ndarray:
    """Slope of a unit Gaussian bump (β = 1) at dot fractions ``linspace(0, 1, GAUSS_TABLE)``."""
    q = np.linspace(0.0, 1.0, GAUSS_TABLE)
    return bump_slope_1d(q - 0.5, 1.0, 1.0, "gaussian")


@dataclass(frozen=True)
class _CoarseMap:
    """The mapping ``f`` on a coarse copy ``grid`` of the back grid, with its diagonal Jacobian."""

    grid: Grid
    fx: np.ndarray
    fy: np.ndarray
    jx: np.ndarray  # ∂f_x/∂x
    jy: np.ndarray  # ∂f_y/∂y


def _coarse_map(front: np.ndarray, front_grid: Grid, D: float, bg: Grid, cuts: Cuts | None = None) -> _CoarseMap:
    """Step 1: ``f`` on a coarse copy of the back grid (f is smooth; the kernel interpolates it)."""
    ny_c = max(8, min(bg.ny, front_grid.ny * 2))
    nx_c = max(8, min(bg.nx, front_grid.nx * 2))
    cg = Grid((ny_c, nx_c), (bg.size[0] / ny_c, bg.size[1] / nx_c),
              (bg.origin[0] - 0.5 * bg.pitch[0] + 0.5 * bg.size[0] / ny_c,
               bg.origin[1] - 0.5 * bg.pitch[1] + 0.5 * bg.size[1] / nx_c))
    cX, cY = cg.mesh()
    fxc, fyc = inverse_map(front, front_grid, D, cX, cY, cuts=cuts)
    jxc = np.ascontiguousarray(gradient(fxc, cg)[0])  # ∂f_x/∂x, ∂f_y/∂y: cells per dot
    jyc = np.ascontiguousarray(gradient(fyc, cg)[1])
    return _CoarseMap(cg, fxc, fyc, jxc, jyc)


def _back_slopes(scene: Scene, front: np.ndarray, front_grid: Grid, bg: Grid, cmap: _CoarseMap,
                 geometry: DisplayGeometry, bumps: bool, fold_bumps: bool, restore_peaks: float,
                 dark_outside: bool, out: tuple[np.ndarray, np.ndarray] | None = None,
                 cuts: Cuts | None = None, snap_kinks: bool = False) -> tuple[np.ndarray, ...]:
    """Steps 2-3: Eq. (15) slopes with invisible facets saturated; ``(fx, fy, s2x, s2y, kind)``.

    ``out``: arrays ``(s2x, s2y)`` to write the slopes into (reused buffers).
    """
    D = float(geometry.layer_distance)
    S = float(geometry.slope_bound)
    Om = float(geometry.angular_range)
    gx, gy = gradient(scene.depth, scene.grid)
    s1x, s1y = gradient(front, front_grid, cuts)
    beta_x = np.array([b.beta_x if bumps else 0.0 for b in scene.brdfs])
    beta_y = np.array([b.beta_y if bumps else 0.0 for b in scene.brdfs])
    gauss = np.array([b.lobe == "gaussian" for b in scene.brdfs], dtype=np.bool_)
    dotp = np.array([scene.dot_origin[0], scene.dot_origin[1], scene.dot_size])
    fx = np.empty(bg.shape)
    fy = np.empty(bg.shape)
    s2x, s2y = out if out is not None else (np.empty(bg.shape), np.empty(bg.shape))
    kind = np.empty(bg.shape, dtype=np.int8)
    _k_back_slopes(_gp(bg), cmap.fx, cmap.fy, _gp(cmap.grid),
                   np.ascontiguousarray(scene.depth, dtype=float),
                   gx, gy, _gp(scene.grid), s1x, s1y, _gp(front_grid),
                   np.ascontiguousarray(scene.materials), dotp, beta_x, beta_y, gauss, _gauss_table(),
                   bool(fold_bumps), float(restore_peaks), cmap.jx, cmap.jy, bool(dark_outside),
                   D, Om, S, fx, fy, s2x, s2y, kind, bool(snap_kinks))
    return fx, fy, s2x, s2y, kind


def _bounded(lsq: np.ndarray, bg: Grid, S: float, plan: PoissonPlan) -> tuple[np.ndarray, int]:
    """Step 4's second half: the least-squares heights ``lsq`` within the slope bound; ``(h, passes)``."""
    height, passes, _ = enforce_slope_bound(lsq, bg, S * (1.0 + SLOPE_REPORT_TOLERANCE),
                                            S * (1.0 - SATURATION_MARGIN), plan=plan)
    return height, passes


def _active_window(scene: Scene, front: np.ndarray, front_grid: Grid, D: float, cuts: Cuts | None = None
                   ) -> tuple[float, float, float, float]:
    """The image ``g(footprint)`` of the target footprint on the back layer: ``(x0, x1, y0, y1)``."""
    x0, x1, y0, y1 = scene.footprint
    ex = np.array([x0, x1, x1, x0])
    ey = np.array([y0, y0, y1, y1])
    gxp, gyp = forward_map(front, front_grid, D, ex, ey, cuts=cuts)
    return (float(gxp.min()), float(gxp.max()), float(gyp.min()), float(gyp.max()))


def _window_report(height: np.ndarray, s2x: np.ndarray, s2y: np.ndarray, kind: np.ndarray,
                   bg: Grid, active: tuple[float, float, float, float], S: float) -> dict:
    """Residual, slope and pixel-class statistics inside the active window.

    Returns the :class:`BackLayer` fields they fill, by name.
    """
    dy, dx = bg.pitch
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
    return {"residual_rms": float(math.sqrt(stats[0] / n)), "residual_max": float(stats[1]),
            "slope_max": float(stats[3]), "slope_excess_fraction": float(stats[4] / n),
            "invisible_fraction": inv, "given_up_fraction": given}


def design_back_layer(scene: Scene, geometry: DisplayGeometry, front: np.ndarray, front_grid: Grid,
                      back_grid: Grid | None = None, bumps: bool = True,
                      workers: int | None = None, fold_bumps: bool = True,
                      dark_outside: bool = True, restore_peaks: float = RESTORE_PEAKS,
                      cache: BackLayerCache | None = None, cuts: Cuts | None = None,
                      snap_kinks: bool = False) -> BackLayer:
    """Design the back layer for a given front layer (Algorithm 1, steps 2-3).

    Parameters
    ----------
    scene : Scene
    geometry : DisplayGeometry
    front : ndarray, shape front_grid.shape
        Front-layer profile ``z1`` (m) on ``front_grid``.
    front_grid : Grid
        The front layer's sample grid (m).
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
        Gain of the kink restoration of folded bumps
        (:func:`~passive3d.design.backlayer_kernels._peak_spike`): 1 restores the smoothed kinks in full
        for the renderer's central-difference reading, 0 leaves the profile as sampled; default
        :data:`RESTORE_PEAKS` (1/2, Claim 1's gain: module docstring).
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
    cache : BackLayerCache, optional
        The previous frame of a sequence (updated in place to this frame): its
        DCT denominators are reused, and its heights are kept or refined where the
        frame allows (:class:`BackLayerCache`). Without one every frame is designed
        from scratch.
    cuts : (cut_x, cut_y), optional
        The front layer's tear (:attr:`passive3d.design.core.Layer.cuts`):
        the mapping reads its slopes one-sided there. Not with ``cache``.
    snap_kinks : bool
        Move each folded bump's two kinks onto the cell edge beside them (an
        option; :func:`~passive3d.design.backlayer_kernels._snap_fraction`): every
        half-dot segment between kinks then covers a whole number ``n`` of cells,
        which read its lobe at the midpoint quantiles ``(k + 1/2) / n`` whatever
        the dot image's phase on the cells. Folded bumps only.

    Returns
    -------
    BackLayer
        Heights on the back grid (m), the mapping, the pixel classes and the report.
    """
    D = float(geometry.layer_distance)
    S = float(geometry.slope_bound)
    bg = back_grid or geometry.slm_grid()
    if cuts is not None and cache is not None:
        raise ConfigError("a torn front layer (cuts) is designed without a back-layer cache")
    options = (geometry, bg, bool(bumps), bool(fold_bumps), bool(dark_outside), float(restore_peaks),
               bool(snap_kinks))
    if cache is not None and cache.same_inputs(scene, front, front_grid, options):
        cache.last = {"path": "same", "changed_tiles": 0.0}
        return cache.back
    plan = cache.plan_for(bg, workers) if cache is not None else poisson_plan(bg, workers)
    warm = cache is not None and cache.holds(front_grid, options)
    cmap = _coarse_map(front, front_grid, D, bg, cuts)
    fx, fy, s2x, s2y, kind = _back_slopes(scene, front, front_grid, bg, cmap, geometry, bumps,
                                          fold_bumps, restore_peaks, dark_outside,
                                          out=cache.spare(bg.shape) if warm else None, cuts=cuts,
                                          snap_kinks=snap_kinks)
    changed = cache.changed_tiles(s2x, s2y) if warm else None
    if changed is None:
        path = "scratch"
        lsq = least_squares_height(s2x, s2y, bg, plan=plan)
        height, passes = _bounded(lsq, bg, S, plan)
    elif not changed.any():
        path = "unchanged"
        lsq, height, passes = cache.lsq, cache.back.height, cache.back.bound_passes
    else:
        path = "refined"
        lsq = refine_height(cache.lsq, s2x, s2y, plan)
        height, passes = _bounded(lsq, bg, S, plan)
    # the enforcement changes slopes slightly: the residual is measured on the final height
    active = _active_window(scene, front, front_grid, D, cuts)
    back = BackLayer(height, bg, fx, fy, kind,
                     **_window_report(height, s2x, s2y, kind, bg, active, S),
                     bound_passes=passes,
                     active=active,
                     bump_profile="folded" if fold_bumps else "parabola",
                     dark_outside=bool(dark_outside),
                     restore_peaks=float(restore_peaks) if fold_bumps else 0.0,
                     snap_kinks=bool(snap_kinks) and bool(fold_bumps))
    if cache is not None:
        cache.keep(scene, front, front_grid, options, s2x, s2y, lsq, back)
        cache.last = {"path": path,
                      "changed_tiles": 1.0 if changed is None else float(changed.mean())}
    return back


class BackLayerCache:
    """The previous frame of a sequence, for :func:`design_back_layer`'s next frame.

    It holds the back grid's DCT denominators (:class:`~passive3d.design.poisson.PoissonPlan`),
    the previous frame's inputs, its Eq. (15) slope field, its least-squares heights
    and its :class:`BackLayer`. Given the cache, a frame is made by the cheapest
    of three paths (:attr:`last` says which):

    * ``"same"``: the scene, the front layer, the grids and the options are the
      previous frame's; the previous :class:`BackLayer` is returned (the same
      object, nothing computed).
    * ``"unchanged"``: the mapping and slope pass gives the previous frame's
      slopes on every :data:`CHANGE_TILE` tile, bit for bit (a front layer that
      changed only where nothing maps); the previous heights are kept.
    * ``"refined"``: the least-squares heights are refined from the previous
      frame's (:func:`~passive3d.design.poisson.refine_height`: the normal
      equations' residual, solved in float32) and the slope bound is enforced
      as from scratch. The heights then differ from a from-scratch design by the
      float32 round-off of the change (and of the enforcement that follows);
      every slope stays within the bound, as from scratch.

    The first frame, or one on another grid or with other options, is designed
    from scratch (``"scratch"``). The cache is updated in place by every call:
    one cache per sequence, used by one caller at a time.

    Parameters
    ----------
    tile : int
        Side of the comparison tiles (back-layer cells).

    Attributes
    ----------
    last : dict
        How the last frame was made: ``"path"`` and ``"changed_tiles"`` (fraction
        of tiles whose slopes changed; 1 when designed from scratch).
    """

    def __init__(self, tile: int = CHANGE_TILE) -> None:
        if int(tile) < 1:
            raise ConfigError(f"tile must be a positive number of cells, got {tile}")
        self.tile = int(tile)
        self.last: dict = {}
        self.plan: PoissonPlan | None = None
        self.back: BackLayer | None = None
        self.lsq: np.ndarray | None = None
        self._inputs: tuple | None = None
        self._slopes: tuple[np.ndarray, np.ndarray] | None = None
        self._spare: tuple[np.ndarray, np.ndarray] | None = None

    def plan_for(self, grid: Grid, workers: int | None) -> PoissonPlan:
        """The Poisson plan of ``grid`` (kept; made on first use or for another grid).

        Parameters
        ----------
        grid : Grid
            The back grid.
        workers : int or None
            DCT threads.

        Returns
        -------
        PoissonPlan
        """
        if self.plan is None or not self.plan.fits(grid, workers):
            self.plan = poisson_plan(grid, workers)
        return self.plan

    def holds(self, front_grid: Grid, options: tuple) -> bool:
        """Whether the cache holds a frame designed on the same grids with the same options.

        Parameters
        ----------
        front_grid : Grid
            The new frame's front grid.
        options : tuple
            Geometry, back grid and design options of the new frame.

        Returns
        -------
        bool
        """
        return self._inputs is not None and self._inputs[2] == front_grid and self._inputs[3] == options

    def same_inputs(self, scene: Scene, front: np.ndarray, front_grid: Grid, options: tuple) -> bool:
        """Whether a frame's inputs are the previous frame's (exactly).

        Parameters
        ----------
        scene : Scene
            The new frame's target.
        front : ndarray
            Its front layer (m).
        front_grid : Grid
            Its front grid.
        options : tuple
            Geometry, back grid and design options.

        Returns
        -------
        bool
        """
        return (self.holds(front_grid, options) and np.array_equal(self._inputs[1], front)
                and self._inputs[0].same_target(scene))

    def spare(self, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """Buffers for the new frame's slopes: those of two frames ago, else new ones.

        Parameters
        ----------
        shape : (ny, nx)
            The back grid's shape.

        Returns
        -------
        (ndarray, ndarray)
        """
        if self._spare is not None and self._spare[0].shape == tuple(shape):
            out, self._spare = self._spare, None
            return out
        return np.empty(shape), np.empty(shape)

    def changed_tiles(self, s2x: np.ndarray, s2y: np.ndarray) -> np.ndarray:
        """Which tiles' slopes differ from the previous frame's.

        Parameters
        ----------
        s2x, s2y : ndarray, shape of the back grid
            The new frame's Eq. (15) slopes.

        Returns
        -------
        ndarray of bool, shape (ceil(ny / tile), ceil(nx / tile))
        """
        px, py = self._slopes
        ny, nx = s2x.shape
        out = np.empty((-(-ny // self.tile), -(-nx // self.tile)), dtype=np.bool_)
        _k_changed_tiles(s2x, s2y, px, py, self.tile, out)
        return out

    def keep(self, scene: Scene, front: np.ndarray, front_grid: Grid, options: tuple,
             s2x: np.ndarray, s2y: np.ndarray, lsq: np.ndarray, back: BackLayer) -> None:
        """Remember a designed frame (its slope buffers are reused two frames on).

        Parameters
        ----------
        scene : Scene
            Its target.
        front : ndarray
            Its front layer (m; copied).
        front_grid : Grid
            Its front grid.
        options : tuple
            Geometry, back grid and design options.
        s2x, s2y : ndarray
            Its Eq. (15) slopes.
        lsq : ndarray
            Its least-squares heights before the slope bound (m).
        back : BackLayer
            The designed back layer.
        """
        if self._slopes is not None and self._slopes[0] is not s2x:
            self._spare = self._slopes
        self._inputs = (scene, np.array(front, dtype=float, copy=True), front_grid, options)
        self._slopes = (s2x, s2y)
        self.lsq = lsq
        self.back = back
