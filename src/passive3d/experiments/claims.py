"""Experiments of the layer-design figures: Claim 1 (Fig. 3), Claim 2 (Sec. 6.2) and Fig. 5's slopes."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..brdf import isotropic
from ..design.basrelief import claim1
from ..design.core import Design
from ..design.feasibility import DepthInterval, back_slope_needed, depth_interval, front_slope_needed, slope_report
from ..geometry import prototype, synthetic
from ..grid import Grid, gradient
from ..scene import Scene, make_scene, target_surface
from .context import Context, design_of


@dataclass(frozen=True)
class LayerSlopes:
    """One Claim 1 design: its lens powers, largest slopes and design time.

    Attributes
    ----------
    name : str
        Gallery scene.
    design : Design
    c, p1, p2 : float
        Base-plane depth (m) and parabola powers (1/m) of Eq. 5.
    front_max, back_max, slope_bound : float
        Largest |slope| of each layer inside its window and the bound S_M.
    feasible : bool
    design_seconds : float
    """

    name: str
    design: Design
    c: float
    p1: float
    p2: float
    front_max: float
    back_max: float
    slope_bound: float
    feasible: bool
    design_seconds: float


@dataclass(frozen=True)
class Claim1Layers:
    """Fig. 3: the rabbit in front of and behind the back layer, and Claim 2 for a plane as wide.

    Attributes
    ----------
    layers : tuple of LayerSlopes
        ``bunny-front`` then ``bunny-behind``.
    width : float
        Width W (m) of the scene's footprint (its larger side).
    brdf_slope : float
        The scene's S_BRDF.
    interval : DepthInterval
        Claim 2's depths for a plane of that width and lobe.
    """

    layers: tuple[LayerSlopes, ...]
    width: float
    brdf_slope: float
    interval: DepthInterval


def _layer_slopes(ctx: Context, name: str) -> LayerSlopes:
    d = design_of(ctx, name)
    rep = slope_report(d)
    p = d.params
    return LayerSlopes(name, d, p["c_m"], p["p1_per_m"], p["p2_per_m"],
                       max(rep.front.x.max_abs, rep.front.y.max_abs), max(rep.back.x.max_abs, rep.back.y.max_abs),
                       d.geometry.slope_bound, rep.feasible, ctx.design_seconds.get(name, 0.0))


def claim1_layers(ctx: Context) -> Claim1Layers:
    """Fig. 3: Claim 1 layers of the bas-relief rabbit in front of and behind the back layer.

    Parameters
    ----------
    ctx : Context
        Its design cache receives both designs.

    Returns
    -------
    Claim1Layers
    """
    layers = tuple(_layer_slopes(ctx, name) for name in ("bunny-front", "bunny-behind"))
    d = layers[0].design
    sc, geo = d.scene, d.geometry
    x0, x1, y0, y1 = sc.footprint
    W = max(x1 - x0, y1 - y0)
    iv = depth_interval(geo.layer_distance, W, geo.slope_bound, sc.max_bump_slope())
    return Claim1Layers(layers, W, sc.max_bump_slope(), iv)


@dataclass(frozen=True)
class DepthCase:
    """Claim 2 for one setup: the feasible depths and, where asked, whether a plane at ``depth`` fits.

    Attributes
    ----------
    label : str
    layer_distance, width, slope_bound, brdf_slope : float
        D (m), W (m), S_M and S_BRDF.
    interval : DepthInterval
    depth : float or None
        Plane depth (m) tested against the interval.
    feasible : bool or None
        Whether ``depth`` lies inside ``interval``.
    """

    label: str
    layer_distance: float
    width: float
    slope_bound: float
    brdf_slope: float
    interval: DepthInterval
    depth: float | None = None
    feasible: bool | None = None


@dataclass(frozen=True)
class Claim2Depths:
    """Sec. 6.2 / Fig. 6: Claim 2's intervals and the slope each layer needs across depths.

    Attributes
    ----------
    prototype : tuple of DepthCase
        The prototype, a plane half the display wide, mirror and 0.01 bumps.
    fig6 : tuple of DepthCase
        Fig. 6's synthetic setup (D = 2 cm, W = 1 cm, plane at 1 cm).
    depths : ndarray (n,)
        Plane depths c (m) of the curves.
    front_needed : ndarray (n,)
        Eq. 9's front-layer slope at each depth.
    back_needed : dict float -> ndarray (n,)
        The back layer's slope for each S_BRDF (0 and 0.01).
    layer_distance, width, slope_bound : float
        The prototype's D, W and S_M of the curves.
    """

    prototype: tuple[DepthCase, ...]
    fig6: tuple[DepthCase, ...]
    depths: np.ndarray
    front_needed: np.ndarray
    back_needed: dict
    layer_distance: float
    width: float
    slope_bound: float


#: Fig. 6's synthetic display and plane: D = 2 cm, a 1 cm plane at 1 cm; (S_M, S_BRDF) per case.
FIG6_SETUP = (0.02, 0.01, 0.01)
FIG6_CASES = ((0.4, 0.2), (0.3, 0.2), (0.3, 0.04))


def claim2_depths(ctx: Context | None = None) -> Claim2Depths:
    """Claim 2 (with ERRATA 3-4) on the prototype and on Fig. 6's setup, and the slopes it compares.

    Parameters
    ----------
    ctx : Context, optional
        Unused (no design, no image); accepted like every experiment's.

    Returns
    -------
    Claim2Depths
    """
    proto = prototype()
    D, S = proto.layer_distance, proto.slope_bound
    W = proto.layer_size[1] / 2  # a plane half the display's width
    rows = tuple(DepthCase(f"prototype, {label}", D, W, S, sb, depth_interval(D, W, S, sb))
                 for label, sb in (("mirror BRDF", 0.0), ("bumps of slope 0.01", 0.01)))
    d6, w6, c6 = FIG6_SETUP
    fig6 = []
    for sm, sb in FIG6_CASES:
        iv = depth_interval(d6, w6, sm, sb)
        ok = (not iv.empty) and iv.lo <= c6 <= iv.hi
        fig6.append(DepthCase(f"Fig. 6: S_M = {sm}, S_BRDF = {sb}", d6, w6, sm, sb, iv, c6, ok))
    c = np.linspace(0.6 * D, 1.6 * D, 400)
    front = np.array([front_slope_needed(ci, D, W) for ci in c])
    back = {sb: np.array([back_slope_needed(ci, D, W, sb) for ci in c]) for sb in (0.0, 0.01)}
    return Claim2Depths(rows, tuple(fig6), c, front, back, D, W, S)


#: Fig. 5 flatland study: a 10 mm plane at 12 mm (synthetic display, D = 2 cm)
#: with 0.5 mm dots (20 across, so single bumps are visible) and a lobe
#: wider than the visible range, β = 0.3 > Ω_M = 0.2, so cropping matters;
#: at this depth the back layer's ramp pushes it past S_M = 0.25.
FIG5_DEPTH = 12e-3
FIG5_WIDTH = 10e-3
FIG5_DOT = 0.5e-3
FIG5_BETA = 0.3
FIG5_SAMPLES_PER_DOT = 40
FIG5_LAYER_PITCH = 5e-6
FIG5_LAYER_WIDTH = 30e-3


def flat_plane(depth: float, width: float, dot: float, beta: float, samples: int) -> Scene:
    """A flatland (3-row) plane at ``depth`` (m) of ``width`` (m), one uniform lobe ``beta`` per ``dot``.

    Parameters
    ----------
    depth, width, dot : float
        Metres.
    beta : float
        Half-width of the isotropic lobe.
    samples : int
        Scene samples per dot along x.

    Returns
    -------
    Scene
    """
    grid = Grid.centered((3, int(round(width / dot)) * samples), dot / samples)
    return make_scene(f"plane-{depth * 1e3:g}mm", np.full(grid.shape, depth), grid, None, (isotropic(beta),), dot)


@dataclass(frozen=True)
class BumpSlopes:
    """Fig. 5: slopes along x of a plane with bumps, the same cropped to Ω_M, and its back layer.

    Attributes
    ----------
    x : ndarray (n,)
        Target sample positions (m).
    target, cropped : ndarray (n,)
        Target slopes with the full lobe and cropped to Ω_M.
    back_x, back : ndarray (m,)
        Back-layer positions (m) inside its window and the slopes there.
    depth, beta, angular_range, slope_bound, layer_distance : float
        c (m), β, Ω_M, S_M and D (m).
    measured : float
        Largest |back-layer slope| inside its window.
    expected : float
        Eq. 8 with ERRATA 3-4 for the cropped lobe.
    one_dot : float
        One dot's ramp on the back layer, ``|p2| (D/c) dot``.
    """

    x: np.ndarray
    target: np.ndarray
    cropped: np.ndarray
    back_x: np.ndarray
    back: np.ndarray
    depth: float
    beta: float
    angular_range: float
    slope_bound: float
    layer_distance: float
    measured: float
    expected: float
    one_dot: float


def bump_slopes(ctx: Context | None = None) -> BumpSlopes:
    """Fig. 5: target slopes with bumps, the same cropped to Ω_M, and the back layer's slopes (Claim 1).

    Parameters
    ----------
    ctx : Context, optional
        Unused (no image); accepted like every experiment's.

    Returns
    -------
    BumpSlopes
    """
    geo = synthetic()
    D, om, S = geo.layer_distance, geo.angular_range, geo.slope_bound
    full = flat_plane(FIG5_DEPTH, FIG5_WIDTH, FIG5_DOT, FIG5_BETA, FIG5_SAMPLES_PER_DOT)
    cropped = replace(full, brdfs=tuple(b.cropped(om) for b in full.brdfs))
    x = full.grid.x
    y = np.zeros_like(x)
    _, s_full, _ = target_surface(full).evaluate(x, y)
    _, s_crop, _ = target_surface(cropped).evaluate(x, y)
    layers = Grid.centered((3, int(round(FIG5_LAYER_WIDTH / FIG5_LAYER_PITCH))), FIG5_LAYER_PITCH)
    d = claim1(cropped, geo, c=FIG5_DEPTH, clip_outside=False, front_grid=layers, back_grid=layers)
    sx, _ = gradient(d.back.height, d.back.grid)
    bx = d.back.grid.x
    back = sx[sx.shape[0] // 2]
    x0, x1, _, _ = d.active_back
    inside = (bx >= x0) & (bx <= x1)
    measured = float(np.abs(back[inside]).max())
    expected = back_slope_needed(FIG5_DEPTH, D, FIG5_WIDTH, min(FIG5_BETA, om))
    one_dot = abs(D - FIG5_DEPTH) / D ** 2 * (D / FIG5_DEPTH) * FIG5_DOT
    return BumpSlopes(x, s_full, s_crop, bx[inside], back[inside], FIG5_DEPTH, FIG5_BETA, om, S, D,
                      measured, expected, one_dot)
