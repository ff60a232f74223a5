"""Experiments of the flatland lightfield figures: Fig. 6's planes, Fig. 16's paraxial vs exact optics.

Lightfields are traced forward (:func:`passive3d.render.lightfield`); no
pixel estimator is involved, so :mod:`.rendering` is not used here.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from ..brdf import isotropic
from ..design.basrelief import claim1
from ..design.core import Design
from ..design.feasibility import DepthInterval, depth_interval, slope_report
from ..design.methods import METHODS
from ..geometry import DisplayGeometry
from ..grid import Grid
from ..metrics import rel_l1
from ..optics.paraxial import Rays
from ..progress import Progress, Steps
from ..render import Lightfield, lightfield
from ..render.lightfield import forward_rays
from ..scene import gallery, make_scene
from .context import Context

#: Fig. 6 binning: x over ±10 mm (the 1 cm plane plus its sheared band,
#: c·2Ω_M = 4 mm each side), α_out over ±0.5 (beyond ±2·S_BRDF = ±0.4).
FIG6_X = (-10e-3, 10e-3)
FIG6_A = (-0.5, 0.5)
FIG6_BINS = (100, 50)
#: Rows of the lightfield whose band is entirely inside the x window: |α| ≤ this.
FIG6_FIT_ALPHA = 0.3
#: Fig. 6 cases: (row, column label, gallery scene, S_M, design method).
FIG6_CASES = ((0, "(b) S_M = 0.4", "planes-fig6-10mm", 0.4, "claim1"),
              (0, "(c) S_M = 0.3", "planes-fig6-10mm", 0.3, "algorithm1"),
              (0, "(d) glossy, S_M = 0.3", "planes-fig6-10mm-glossy", 0.3, "claim1"),
              (1, "(b) S_M = 0.4", "planes-fig6-15mm", 0.4, "claim1"),
              (1, "(c) S_M = 0.3", "planes-fig6-15mm", 0.3, "claim1"))
#: The target scene of each row of Fig. 6.
FIG6_ROWS = ("planes-fig6-10mm", "planes-fig6-15mm")


def lightfield_depth(lf: Lightfield) -> float:
    """Depth (m) of a plane read off a flatland lightfield: slope ``dx/dα`` of the band's centroid.

    A point at depth ``c`` sends ``α_out`` through ``x = x_p + c α_out`` at
    z = 0, so the centroid of each α row moves by ``c`` per unit ``α``.

    Parameters
    ----------
    lf : Lightfield

    Returns
    -------
    float
        Metres; NaN when fewer than three rows within ``FIG6_FIT_ALPHA`` carry light.
    """
    xc = 0.5 * (lf.x_edges[1:] + lf.x_edges[:-1])
    ac = 0.5 * (lf.a_edges[1:] + lf.a_edges[:-1])
    w = lf.values.sum(axis=1)
    keep = (np.abs(ac) <= FIG6_FIT_ALPHA) & (w > 0.05 * max(float(w.max()), 1e-300))
    if keep.sum() < 3:
        return math.nan
    cen = (lf.values[keep] * xc[None, :]).sum(axis=1) / w[keep]
    return float(np.polyfit(ac[keep], cen, 1)[0])


@dataclass(frozen=True)
class PlaneTarget:
    """One target plane of Fig. 6: its lightfield and the depth read off it (m)."""

    row: int
    depth: float
    lightfield: Lightfield
    read_depth: float


@dataclass(frozen=True)
class PlaneCase:
    """One display of Fig. 6: the design's feasibility and its lightfield against the target's.

    Attributes
    ----------
    row : int
    label, scene, method : str
    slope_bound, brdf_slope, depth, layer_distance : float
        S_M, S_BRDF, plane depth c (m), D (m).
    interval : DepthInterval
        Claim 2 for the 1 cm plane.
    claim_feasible : bool
    design_feasible : bool
    front_max, back_max : float
        Largest |slope| of each layer.
    target, display : Lightfield
    target_depth, display_depth : float
        Depths read off the two lightfields (m).
    rel_l1 : float
        Display lightfield against the target's.
    design_seconds : float
    """

    row: int
    label: str
    scene: str
    method: str
    slope_bound: float
    brdf_slope: float
    depth: float
    layer_distance: float
    interval: DepthInterval
    claim_feasible: bool
    design_feasible: bool
    front_max: float
    back_max: float
    target: Lightfield
    display: Lightfield
    target_depth: float
    display_depth: float
    rel_l1: float
    design_seconds: float


@dataclass(frozen=True)
class PlaneLightfields:
    """Fig. 6: target planes (one per row) and their displays under several slope bounds."""

    targets: tuple[PlaneTarget, ...]
    cases: tuple[PlaneCase, ...]


def _plane_case(case, targets: dict, kw: dict, ctx: Context) -> PlaneCase:
    row, label, name, sm, method = case
    sc, geo = gallery.load(name)
    geo = replace(geo, slope_bound_override=sm)
    t0 = time.perf_counter()
    d = METHODS[method](sc, geo, **ctx.method_options(method))
    dt = time.perf_counter() - t0
    rep = slope_report(d)
    beta = sc.max_bump_slope()
    c = float(sc.depth.mean())
    iv = depth_interval(geo.layer_distance, 10e-3, sm, beta)
    claim = (not iv.empty) and iv.lo <= c <= iv.hi
    tgt = lightfield(sc, 0.0, side="target", **kw) if name != FIG6_ROWS[row] else targets[row].lightfield
    disp = lightfield(d, 0.0, side="display", **kw)
    return PlaneCase(row, label, name, method, sm, beta, c, geo.layer_distance, iv, claim, rep.feasible,
                     max(rep.front.x.max_abs, rep.front.y.max_abs), max(rep.back.x.max_abs, rep.back.y.max_abs),
                     tgt, disp, lightfield_depth(tgt), lightfield_depth(disp), rel_l1(disp.values, tgt.values), dt)


def plane_lightfields(ctx: Context, rays_per_bin: int, progress: Progress | None = None) -> PlaneLightfields:
    """Fig. 6: lightfields of 1 cm planes at 1 and 1.5 cm, target and display, with feasibility.

    Parameters
    ----------
    ctx : Context
        Algorithm 1's ADMM tolerance.
    rays_per_bin : int
        Entering rays per x bin.
    progress : callable(done, total), optional
        Told the lightfields done: each row's target, then each case (:mod:`passive3d.progress`).

    Returns
    -------
    PlaneLightfields
    """
    kw = dict(x_range=FIG6_X, a_range=FIG6_A, bins=FIG6_BINS, rays_per_bin=rays_per_bin)
    targets = {}
    steps = Steps(progress, len(FIG6_ROWS) + len(FIG6_CASES))
    for row, name in enumerate(FIG6_ROWS):
        sc, _ = gallery.load(name)
        t = lightfield(sc, 0.0, side="target", **kw)
        targets[row] = PlaneTarget(row, float(sc.depth.mean()), t, lightfield_depth(t))
        steps.advance()
    cases = []
    for case in FIG6_CASES:
        cases.append(_plane_case(case, targets, kw, ctx))
        steps.advance()
    cases = tuple(cases)
    return PlaneLightfields(tuple(targets.values()), cases)


@dataclass(frozen=True)
class LightfieldPair:
    """Target and display lightfields of a design under one incidence ``alpha_in`` (tangent)."""

    alpha_in: float
    target: Lightfield
    display: Lightfield
    rel_l1: float


def lightfield_pairs(design: Design, alphas=(0.0,), progress: Progress | None = None) -> tuple[LightfieldPair, ...]:
    """Flatland lightfields of target and display through the scene's middle row (Fig. 6).

    Parameters
    ----------
    design : Design
    alphas : sequence of float
        Incidence tangents ``α_in``.
    progress : callable(done, total), optional
        Told the incidences done so far of all (:mod:`passive3d.progress`).

    Returns
    -------
    tuple of LightfieldPair
        α_out binned over ``α_in ± 2.5 Ω_M`` (160 bins), 240 x bins, 40 rays per bin.
    """
    om = design.geometry.angular_range
    out = []
    steps = Steps(progress, len(alphas))
    for a in alphas:
        kw = dict(a_range=(-2.5 * om + a, 2.5 * om + a), bins=(240, 160), rays_per_bin=40)
        t = lightfield(design, a, side="target", **kw)
        d = lightfield(design, a, side="display", **kw)
        out.append(LightfieldPair(a, t, d, rel_l1(d.values, t.values)))
        steps.advance()
    return tuple(out)


#: Flatland layer sampling for the plane studies: 5 um cells (20 per 0.1 mm dot)
#: over 40 mm, so the copied bumps are resolved and no ray leaves the layers
#: for lack of width; the slope bound is the geometry's, unchanged.
PLANE_LAYER_PITCH = 5e-6
PLANE_LAYER_WIDTH = 40e-3


def plane_design(depth: float, geometry: DisplayGeometry, width: float = 10e-3, beta: float = 0.1,
                 dot: float = 0.1e-3) -> Design:
    """A flatland plane target of ``width`` at ``depth`` with a uniform lobe, designed by Claim 1.

    Parameters
    ----------
    depth, width, dot : float
        Metres.
    geometry : DisplayGeometry
    beta : float
        Half-width of the lobe (0: a mirror).

    Returns
    -------
    Design
        Layers of :data:`PLANE_LAYER_PITCH` cells over :data:`PLANE_LAYER_WIDTH`.
    """
    spd = 2
    grid = Grid.centered((3, int(round(width / dot)) * spd), dot / spd)
    sc = make_scene(f"plane-{depth * 1e3:g}mm", np.full(grid.shape, depth), grid, None,
                    (isotropic(beta),), dot)
    layers = Grid.centered((3, int(round(PLANE_LAYER_WIDTH / PLANE_LAYER_PITCH))), PLANE_LAYER_PITCH)
    return claim1(sc, geometry, c=depth, clip_outside=False, front_grid=layers, back_grid=layers)


def ray_divergence(design: Design, alpha_in: float, n: int = 4001) -> dict:
    """RMS ``α_out`` difference (rad) of the same rays through target and display, paraxial and exact.

    Rays enter along y = 0 over the target's footprint shifted by its depth;
    only rays alive on both sides are compared. Bumps are removed (a mirror
    plane) so the numbers measure the optics, not the lobe sampling.

    Parameters
    ----------
    design : Design
    alpha_in : float
        Incidence tangent.
    n : int
        Rays.

    Returns
    -------
    dict
        ``{optics}_rms_dalpha`` (tangent) and ``{optics}_rms_dx_um`` (µm) for
        paraxial and exact optics; None where no ray survives both sides.
    """
    sc = design.scene
    l, r, _, _ = sc.footprint
    c = float(sc.depth.mean())
    x = np.linspace(l, r, n) - c * alpha_in
    rays = Rays.make(x, np.zeros(n), np.full(n, alpha_in), np.zeros(n))
    out = {}
    for optics in ("paraxial", "exact"):
        t = forward_rays(design, "target", optics, rays)
        d = forward_rays(design, "display", optics, rays, window=True)
        ok = t.alive & d.alive
        out[f"{optics}_rms_dalpha"] = float(np.sqrt(np.mean((t.ax[ok] - d.ax[ok]) ** 2))) if ok.any() else None
        out[f"{optics}_rms_dx_um"] = float(np.sqrt(np.mean((t.x[ok] - d.x[ok]) ** 2)) * 1e6) if ok.any() else None
    return out


@dataclass(frozen=True)
class OpticsCase:
    """One plane of Fig. 16: its lightfields under paraxial and exact optics and the rays' divergence.

    Attributes
    ----------
    key : str
        ``"c=<mm>mm,angle=<deg>deg"``.
    depth, angle_deg : float
    target_paraxial, target_exact, display_paraxial, display_exact : Lightfield
    divergence : dict
        :func:`ray_divergence` of the mirror plane at the same depth.
    """

    key: str
    depth: float
    angle_deg: float
    target_paraxial: Lightfield
    target_exact: Lightfield
    display_paraxial: Lightfield
    display_exact: Lightfield
    divergence: dict


@dataclass(frozen=True)
class ParaxialVsExact:
    """Fig. 16: plane targets at several depths and light angles, and the seconds it took."""

    cases: tuple[OpticsCase, ...]
    seconds: float


def paraxial_vs_exact(geometry: DisplayGeometry, depths=None, angles_deg=(0.0, 10.0, 20.0, 30.0),
                      progress: Progress | None = None) -> ParaxialVsExact:
    """Appendix B / Fig. 16: plane targets at several depths and light angles, paraxial and exact.

    Parameters
    ----------
    geometry : DisplayGeometry
    depths : sequence of float, optional
        Plane depths (m); default 0.95, 0.75 and 0.5 D. Each is shown at 0 deg,
        the first also at the further ``angles_deg``.
    angles_deg : sequence of float
        Light angles (deg), the first being the untilted case.
    progress : callable(done, total), optional
        Told the cases done so far of all (:mod:`passive3d.progress`).

    Returns
    -------
    ParaxialVsExact
    """
    t0 = time.perf_counter()
    D = geometry.layer_distance
    depths = depths or (0.95 * D, 0.75 * D, 0.5 * D)
    cases = [(c, 0.0) for c in depths] + [(depths[0], a) for a in angles_deg[1:]]
    out = []
    steps = Steps(progress, len(cases))
    for c, ang in cases:
        des = plane_design(c, geometry)
        mirror_des = plane_design(c, geometry, beta=0.0)
        a_in = -math.tan(math.radians(ang))
        kw = dict(a_range=(-0.3 + a_in, 0.3 + a_in), bins=(140, 60), rays_per_bin=400, x_range=(-16e-3, 16e-3))
        lfs = [lightfield(des, a_in, side=side, optics=optics, **kw)
               for side, optics in (("target", "paraxial"), ("target", "exact"), ("display", "paraxial"),
                                    ("display", "exact"))]
        key = f"c={c * 1e3:.3g}mm,angle={ang:g}deg"
        out.append(OpticsCase(key, c, ang, *lfs, ray_divergence(mirror_des, a_in)))
        steps.advance()
    return ParaxialVsExact(tuple(out), time.perf_counter() - t0)
