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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..brdf import bump_slope_1d
from ..geometry import DisplayGeometry
from ..grid import Grid, bilinear, gradient
from ..gridkernels import OY, pack_grid
from ..scene import Scene
from .backlayer_kernels import (
    NEWTON_STEP_TOL,
    OUTSIDE_SATURATION,
    PEAK_MAX_CELL,
    SATURATION_MARGIN,
    _k_back_slopes,
    _k_inverse_map,
    _k_report,
)
from .basrelief import RESTORE_PEAKS
from .poisson import ENFORCE_OVER, ENFORCE_PASSES, enforce_slope_bound, integrate_slopes, least_squares_height

__all__ = [
    "ENFORCE_OVER", "ENFORCE_PASSES", "GAUSS_TABLE", "GIVEN_UP", "INVISIBLE", "MAPPING_ITERATIONS",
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
        }


def _gp(grid: Grid) -> np.ndarray:
    """``(oy, ox, py, px)``: the tail of :func:`passive3d.gridkernels.pack_grid` the kernels read."""
    return pack_grid(grid)[OY:]


def forward_map(front: np.ndarray, front_grid: Grid, D: float, x: np.ndarray, y: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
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

    Returns
    -------
    gx, gy : ndarray
        Back-layer points (m), shape of ``x + y``.
    """
    sx, sy = gradient(front, front_grid)
    return x + D * bilinear(sx, front_grid, x, y), y + D * bilinear(sy, front_grid, x, y)


def inverse_map(front: np.ndarray, front_grid: Grid, D: float, xb: np.ndarray, yb: np.ndarray,
                iterations: int = MAPPING_ITERATIONS) -> tuple[np.ndarray, np.ndarray]:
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

    Returns
    -------
    X, Y : ndarray
        Target points (m), the broadcast shape of ``xb`` and ``yb``.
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


def _coarse_map(front: np.ndarray, front_grid: Grid, D: float, bg: Grid) -> _CoarseMap:
    """Step 1: ``f`` on a coarse copy of the back grid (f is smooth; the kernel interpolates it)."""
    ny_c = max(8, min(bg.ny, front_grid.ny * 2))
    nx_c = max(8, min(bg.nx, front_grid.nx * 2))
    cg = Grid((ny_c, nx_c), (bg.size[0] / ny_c, bg.size[1] / nx_c),
              (bg.origin[0] - 0.5 * bg.pitch[0] + 0.5 * bg.size[0] / ny_c,
               bg.origin[1] - 0.5 * bg.pitch[1] + 0.5 * bg.size[1] / nx_c))
    cX, cY = cg.mesh()
    fxc, fyc = inverse_map(front, front_grid, D, cX, cY)
    jxc = np.ascontiguousarray(gradient(fxc, cg)[0])  # ∂f_x/∂x, ∂f_y/∂y: cells per dot
    jyc = np.ascontiguousarray(gradient(fyc, cg)[1])
    return _CoarseMap(cg, fxc, fyc, jxc, jyc)


def _back_slopes(scene: Scene, front: np.ndarray, front_grid: Grid, bg: Grid, cmap: _CoarseMap,
                 geometry: DisplayGeometry, bumps: bool, fold_bumps: bool, restore_peaks: float,
                 dark_outside: bool) -> tuple[np.ndarray, ...]:
    """Steps 2-3: Eq. (15) slopes with invisible facets saturated; ``(fx, fy, s2x, s2y, kind)``."""
    D = float(geometry.layer_distance)
    S = float(geometry.slope_bound)
    Om = float(geometry.angular_range)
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
    _k_back_slopes(_gp(bg), cmap.fx, cmap.fy, _gp(cmap.grid),
                   np.ascontiguousarray(scene.depth, dtype=float),
                   gx, gy, _gp(scene.grid), s1x, s1y, _gp(front_grid),
                   np.ascontiguousarray(scene.materials), dotp, beta_x, beta_y, gauss, _gauss_table(),
                   bool(fold_bumps), float(restore_peaks), cmap.jx, cmap.jy, bool(dark_outside),
                   D, Om, S, fx, fy, s2x, s2y, kind)
    return fx, fy, s2x, s2y, kind


def _heights(s2x: np.ndarray, s2y: np.ndarray, bg: Grid, S: float,
             workers: int | None) -> tuple[np.ndarray, int]:
    """Step 4: least-squares heights (bumps included) within the slope bound; ``(h, passes)``."""
    height = least_squares_height(s2x, s2y, bg, workers)
    height, passes, _ = enforce_slope_bound(height, bg, S * (1.0 + SLOPE_REPORT_TOLERANCE),
                                            S * (1.0 - SATURATION_MARGIN), workers=workers)
    return height, passes


def _active_window(scene: Scene, front: np.ndarray, front_grid: Grid, D: float
                   ) -> tuple[float, float, float, float]:
    """The image ``g(footprint)`` of the target footprint on the back layer: ``(x0, x1, y0, y1)``."""
    x0, x1, y0, y1 = scene.footprint
    ex = np.array([x0, x1, x1, x0])
    ey = np.array([y0, y0, y1, y1])
    gxp, gyp = forward_map(front, front_grid, D, ex, ey)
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
                      dark_outside: bool = True, restore_peaks: float = RESTORE_PEAKS) -> BackLayer:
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

    Returns
    -------
    BackLayer
        Heights on the back grid (m), the mapping, the pixel classes and the report.
    """
    D = float(geometry.layer_distance)
    S = float(geometry.slope_bound)
    bg = back_grid or geometry.slm_grid()
    cmap = _coarse_map(front, front_grid, D, bg)
    fx, fy, s2x, s2y, kind = _back_slopes(scene, front, front_grid, bg, cmap, geometry, bumps,
                                          fold_bumps, restore_peaks, dark_outside)
    height, passes = _heights(s2x, s2y, bg, S, workers)
    # the enforcement changes slopes slightly: the residual is measured on the final height
    active = _active_window(scene, front, front_grid, D)
    return BackLayer(height, bg, fx, fy, kind,
                     **_window_report(height, s2x, s2y, kind, bg, active, S),
                     bound_passes=passes,
                     active=active,
                     bump_profile="folded" if fold_bumps else "parabola",
                     dark_outside=bool(dark_outside),
                     restore_peaks=float(restore_peaks) if fold_bumps else 0.0)
