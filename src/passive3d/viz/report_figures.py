"""Figure builders of the HTML report (``passive3d report``).

Each builder takes a :class:`Context` (the sampling profile, the output
folder and a cache of designs shared between sections) and returns a
:class:`Figure`: a matplotlib figure (or a PNG already written by another
figure builder), a caption and the measured numbers shown beside it. A
builder raises :class:`Unavailable` when the part of passive3d it needs is
not present in this build; any other exception is reported by the report
as a failure of that section alone.

Sign conventions follow :mod:`passive3d.render`: a light at tangent ``l``
sends ``α_in = -l``, a camera at tangent ``v`` collects ``α_out ≈ v``, and a
mirror lights the camera at ``v = -l`` (half-vector ``(v + l)/2 = 0``). A
point at depth ``c`` seen along ``v`` by a camera focused at depth ``f``
appears at ``x + (c - f) v``, so the views ``v = ±Ω`` of a plane at depth
``c`` are shifted by ``2 (c - f) Ω / Δd`` dots (Figs. 9, 14d).
"""

from __future__ import annotations

import importlib
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


class Unavailable(Exception):
    """The section needs a part of passive3d that this build lacks (the reason is the message)."""


@dataclass
class Figure:
    """One report figure: the plot (or its PNG bytes), its caption and measured numbers (label -> text)."""

    fig: object
    caption: str
    numbers: dict = field(default_factory=dict)
    png: bytes | None = None


@dataclass(frozen=True)
class Profile:
    """How much work the report spends.

    Attributes
    ----------
    name : str
    hit_per_dot : int or None
        Hit samples per dot of the hit-plane estimator (None: the renderer's
        default), which makes every telecentric paraxial image (Figs. 9-15).
    reference_sampling : (n_pos, n_dir)
        Sampling of the reference estimator where the hit-plane estimator is
        not used (targets of wide lobes and displays of wide lobes with
        parabolic bumps, :data:`WIDE_LOBE_SLOPE`; cameras it does not cover). (4, 2) costs ~0.1 s per 400 pixels; on the synthetic
        step's matte/glossy checker it is 9-19 % rel. L1 per pixel from
        Sampling(8, 16), with the mean within 3 % (measured).
    n_lights : int
        Lights per axis of the lighting grids (Figs. 10, 15).
    n_views : int
        Viewpoints of the view sweep (Fig. 14).
    heights : tuple of float
        Point-light heights (m) of Fig. 11.
    admm_tol : float
        Relative ADMM tolerance of Algorithm 1's front-layer QP.
    synthetic_scenes : tuple of str
        Gallery scenes with real depth used by Figs. 9-11.
    lightfield_rays : int
        Entering rays per x bin of the flatland lightfields (Fig. 6).
    fig17_dots : int
        Dots of the Fig. 17 surface.
    """

    name: str
    hit_per_dot: int | None
    reference_sampling: tuple[int, int]
    n_lights: int
    n_views: int
    heights: tuple[float, ...]
    admm_tol: float
    synthetic_scenes: tuple[str, ...]
    lightfield_rays: int
    fig17_dots: int


PROFILES: dict[str, Profile] = {
    "full": Profile("full", None, (4, 2), 5, 5, (5e-3, 10e-3, 20e-3, 40e-3), 1e-4,
                    ("synthetic-step", "synthetic-relief"), 2000, 12),
    "quick": Profile("quick", None, (4, 2), 3, 3, (5e-3, 20e-3), 1e-3, ("synthetic-step",), 400, 6),
}


#: Scenes whose bumps are at least this steep (S_BRDF; the synthetic scenes' matte
#: dots, beta = Omega_M = 0.2, and glossy ones, 0.05) have their *targets*
#: rendered by the reference estimator: on a uniform beta = 0.2 lobe (a 1 mm
#: plane at 15 mm, light (0.15, 0.06), camera on the axis) the hit-plane
#: estimator's mean is 15 % below the closed form pi r^2 / (16 beta^2), the
#: reference's at Sampling(4, 2) within 10 % (tests/test_report.py). Their
#: *displays* go to the hit-plane estimator when the back layer carries
#: Algorithm 1's folded bumps (Figs. 9-11: the sampled reference is about 2x
#: off there, docs/rendering.md), to the reference when it carries Eq. (7)'s
#: parabolas (Claim 1), which the hit-plane estimator does not render
#: (:func:`passive3d.render.hitplane.supported`). Narrow lobes agree (bunny,
#: step logos, character: 1-3 % rel. L1 where lit).
WIDE_LOBE_SLOPE = 0.05


@dataclass
class Context:
    """What every builder shares: the profile, where files go, the designs and hit tables made so far."""

    profile: Profile
    outdir: Path
    designs: dict = field(default_factory=dict)
    design_seconds: dict = field(default_factory=dict)
    tables: dict = field(default_factory=dict)
    table_seconds: float = 0.0
    render_log: list = field(default_factory=list)

    def sampling(self):
        """The reference estimator's sampling (cameras the hit-plane estimator does not cover)."""
        render = _import("rendering", "passive3d.render")
        return render.Sampling(*self.profile.reference_sampling)

    def hit_sampling(self):
        render = _import("rendering", "passive3d.render")
        return render.HitSampling(self.profile.hit_per_dot)


def _import(what: str, module: str):
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise Unavailable(f"{what} needs {module} ({exc})") from None


def design_of(ctx: Context, name: str):
    """The gallery scene ``name`` designed by its gallery method (cached in ``ctx``)."""
    if name in ctx.designs:
        return ctx.designs[name]
    gallery = _import(name, "passive3d.scene.gallery")
    methods = _import(name, "passive3d.design.methods")
    entry = gallery.GALLERY[name]
    if entry.method not in methods.METHODS:
        raise Unavailable(f"{name} needs the design method {entry.method!r}, not registered in this build")
    scene, geo = gallery.load(name)
    opts = {"tol": ctx.profile.admm_tol} if entry.method == "algorithm1" else {}
    t0 = time.perf_counter()
    design = methods.METHODS[entry.method](scene, geo, **opts)
    ctx.design_seconds[name] = time.perf_counter() - t0
    ctx.designs[name] = design
    return design


def _design_note(ctx: Context, names) -> str:
    return ", ".join(f"{n} {ctx.design_seconds[n]:.1f} s" for n in names if n in ctx.design_seconds)


def _imshow(ax, values: np.ndarray, grid, vmax: float | None = None, cmap: str = "gray"):
    l, r, b, t = grid.extent
    ax.imshow(values, cmap=cmap, vmin=0, vmax=vmax or max(float(values.max()), 1e-12),
              extent=(l * 1e3, r * 1e3, b * 1e3, t * 1e3), interpolation="nearest")
    ax.set_xticks([])
    ax.set_yticks([])


def _rel_l1(a, ref) -> float:
    metrics = _import("comparisons", "passive3d.metrics")
    return metrics.rel_l1(a, ref)


# ---------------------------------------------------------------------------
# Fig. 3 and Claim 2


def fig3_claim1(ctx: Context) -> Figure:
    """Fig. 3: Claim 1 layers for the bas-relief rabbit in front of and behind the back layer."""
    figs = _import("Fig. 3", "passive3d.viz.design_figures")
    feas = _import("Fig. 3", "passive3d.design.feasibility")
    designs, numbers = [], {}
    for name in ("bunny-front", "bunny-behind"):
        d = design_of(ctx, name)
        designs.append(d)
        rep = feas.slope_report(d)
        p = d.params
        geo = d.geometry
        numbers[name] = (f"c = {p['c_m'] * 1e3:.1f} mm, p1 = {p['p1_per_m']:+.3f} 1/m "
                         f"({'positive' if p['p1_per_m'] > 0 else 'negative'} lens), "
                         f"p2 = {p['p2_per_m']:+.3f} 1/m; max |slope| front "
                         f"{max(rep.front.x.max_abs, rep.front.y.max_abs):.4f}, back "
                         f"{max(rep.back.x.max_abs, rep.back.y.max_abs):.4f} vs S_M {geo.slope_bound:.4f} "
                         f"({'feasible' if rep.feasible else 'INFEASIBLE'}); design "
                         f"{ctx.design_seconds.get(name, 0.0):.2f} s")
    sc = designs[0].scene
    x0, x1, y0, y1 = sc.footprint
    W = max(x1 - x0, y1 - y0)
    geo = designs[0].geometry
    iv = feas.depth_interval(geo.layer_distance, W, geo.slope_bound, sc.max_bump_slope())
    numbers["Claim 2 interval for a plane as wide as the rabbit scene"] = (
        f"W = {W * 1e3:.2f} mm, S_BRDF = {sc.max_bump_slope():.4f}: {iv}")
    fig, _ = figs.plot_fig3(designs, ["rabbit in front (c < D)", "rabbit behind (c > D)"])
    cap = ("Claim 1 for a bas-relief rabbit 2 mm in front of (top) and behind (bottom) the back layer "
           "(D = 35 mm). In front the lens is negative and the copied rabbit on the back layer is "
           "magnified; behind, the lens is positive and the copy shrinks (Eq. 5, factor D/c). Both "
           "depths lie inside the Claim 2 interval of a plane as wide as the scene.")
    return Figure(fig, cap, numbers)


def claim2_depths(ctx: Context) -> Figure:
    """Sec. 6.2 / Fig. 6: Claim 2's feasible depths against the slope budget."""
    feas = _import("Claim 2", "passive3d.design.feasibility")
    geometry = _import("Claim 2", "passive3d.geometry")
    proto = geometry.prototype()
    D, S = proto.layer_distance, proto.slope_bound
    W = proto.layer_size[1] / 2  # a plane half the display's width
    rows = {}
    for label, sb in (("mirror BRDF", 0.0), ("bumps of slope 0.01", 0.01)):
        iv = feas.depth_interval(D, W, S, sb)
        rows[f"prototype, {label}"] = str(iv)
    # the synthetic setup of Fig. 6: D = 2 cm, W = 1 cm
    for sm, sb in ((0.4, 0.2), (0.3, 0.2), (0.3, 0.04)):
        iv = feas.depth_interval(0.02, 0.01, sm, sb)
        ok = (not iv.empty) and iv.lo <= 0.01 <= iv.hi
        rows[f"Fig. 6: S_M = {sm}, S_BRDF = {sb}"] = f"{iv}; plane at 1 cm {'feasible' if ok else 'infeasible'}"
    c = np.linspace(0.6 * D, 1.6 * D, 400)
    fig, ax = plt.subplots(figsize=(7, 3.6))
    ax.plot(c * 1e3, [feas.front_slope_needed(ci, D, W) for ci in c], label="front layer (Eq. 9)")
    for sb, ls in ((0.0, "-"), (0.01, "--")):
        ax.plot(c * 1e3, [feas.back_slope_needed(ci, D, W, sb) for ci in c], ls, label=f"back layer, S_BRDF = {sb}")
    ax.axhline(S, color="k", lw=0.8)
    ax.text(c[0] * 1e3, S * 1.03, "S_M", fontsize=8)
    ax.set_ylim(0, 3 * S)
    ax.set_xlabel("plane depth c (mm)")
    ax.set_ylabel("largest slope needed")
    ax.legend(fontsize=8)
    ax.set_title(f"prototype, D = {D * 1e3:.0f} mm, W = {W * 1e3:.2f} mm")
    fig.tight_layout()
    cap = ("Claim 2 (with ERRATA 3-4): slope each layer needs for a plane of width W at depth c (for a "
           "mirror the back layer spans (D/c) W and needs exactly the front layer's slope, so those two "
           "curves coincide). The "
           "paper quotes [30, 42] mm for a mirror and [32, 38] mm with bumps of slope 0.01 on the prototype, "
           "and for Fig. 6 a 1 cm plane feasible at S_M = 0.4, infeasible at 0.3, feasible again at 0.3 with "
           "S_BRDF = 0.04.")
    return Figure(fig, cap, rows)


# ---------------------------------------------------------------------------
# Fig. 5: slopes of a target with bumps, cropped, and on the back layer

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


def _flat_plane(depth: float, width: float, dot: float, beta: float, samples: int):
    brdf = _import("Fig. 5", "passive3d.brdf")
    scene = _import("Fig. 5", "passive3d.scene")
    grid_m = _import("Fig. 5", "passive3d.grid")
    grid = grid_m.Grid.centered((3, int(round(width / dot)) * samples), dot / samples)
    return scene.make_scene(f"plane-{depth * 1e3:g}mm", np.full(grid.shape, depth), grid, None,
                            (brdf.isotropic(beta),), dot)


def fig5_slopes(ctx: Context) -> Figure:
    """Fig. 5: target slopes with bumps, the same cropped to Ω_M, and the back layer's slopes."""
    geometry = _import("Fig. 5", "passive3d.geometry")
    basrelief = _import("Fig. 5", "passive3d.design.basrelief")
    feas = _import("Fig. 5", "passive3d.design.feasibility")
    scene_m = _import("Fig. 5", "passive3d.scene")
    grid_m = _import("Fig. 5", "passive3d.grid")
    geo = geometry.synthetic()
    D, om, S = geo.layer_distance, geo.angular_range, geo.slope_bound
    full = _flat_plane(FIG5_DEPTH, FIG5_WIDTH, FIG5_DOT, FIG5_BETA, FIG5_SAMPLES_PER_DOT)
    cropped = replace(full, brdfs=tuple(b.cropped(om) for b in full.brdfs))
    x = full.grid.x
    y = np.zeros_like(x)
    _, s_full, _ = scene_m.target_surface(full).evaluate(x, y)
    _, s_crop, _ = scene_m.target_surface(cropped).evaluate(x, y)
    layers = grid_m.Grid.centered((3, int(round(FIG5_LAYER_WIDTH / FIG5_LAYER_PITCH))), FIG5_LAYER_PITCH)
    d = basrelief.claim1(cropped, geo, c=FIG5_DEPTH, clip_outside=False, front_grid=layers, back_grid=layers)
    sx, _ = grid_m.gradient(d.back.height, d.back.grid)
    bx = d.back.grid.x
    back = sx[sx.shape[0] // 2]
    x0, x1, _, _ = d.active_back
    inside = (bx >= x0) & (bx <= x1)
    measured = float(np.abs(back[inside]).max())
    expected = feas.back_slope_needed(FIG5_DEPTH, D, FIG5_WIDTH, min(FIG5_BETA, om))
    one_dot = abs(D - FIG5_DEPTH) / D ** 2 * (D / FIG5_DEPTH) * FIG5_DOT
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.4), sharey=True)
    axes[0].plot(x * 1e3, s_full, "k-", lw=0.7)
    axes[0].set_title(f"(a) target slopes, bumps beta = {FIG5_BETA:g}", fontsize=9)
    axes[1].plot(x * 1e3, s_crop, "k-", lw=0.7)
    axes[1].set_title(f"(b) cropped to Omega_M = {om:g}", fontsize=9)
    axes[2].plot(bx[inside] * 1e3, back[inside], "r-", lw=0.7)
    axes[2].set_title(f"(c) back layer slopes (Claim 1, c = {FIG5_DEPTH * 1e3:g} mm, D = {D * 1e3:g} mm)",
                      fontsize=9)
    for ax in axes:
        ax.axhline(om, color="b", ls=":", lw=0.8)
        ax.axhline(-om, color="b", ls=":", lw=0.8)
        ax.axhline(S, color="r", ls="--", lw=0.8)
        ax.axhline(-S, color="r", ls="--", lw=0.8)
        ax.set_xlabel("x (mm)")
    axes[0].set_ylabel("slope dz/dx")
    axes[0].text(x[0] * 1e3, om * 1.05, "Omega_M", color="b", fontsize=7)
    axes[0].text(x[0] * 1e3, S * 1.05, "S_M", color="r", fontsize=7)
    fig.tight_layout()
    cap = ("Slopes in flatland of a 1 cm plane at 1.2 cm carrying one uniform-lobe bump per 0.5 mm dot. "
           "(a) The bumps span +-beta = +-0.3, wider than the visible half-vectors. (b) Facets beyond "
           "Omega_M never reflect into the viewing range and are cropped (Fig. 5b). (c) The back layer "
           "holds the cropped bumps scaled by c/D plus the linear ramp of its parabola p2 (Eq. 5), "
           "which pushes it past S_M (dashed) at the edges. Eq. 8 is the bound this reaches "
           "to within one dot's ramp (the largest bump slope sits one dot inside the window's edge).")
    nums = {"target max |slope| (bumps)": f"{float(np.abs(s_full).max()):.4f} (beta = {FIG5_BETA:g})",
            "cropped max |slope|": f"{float(np.abs(s_crop).max()):.4f} (Omega_M = {om:g})",
            "back layer max |slope| in its window": f"{measured:.4f}",
            "Eq. 8 with ERRATA 3-4, |D-c|(D/c)W/(2D^2) + (c/D) S_BRDF": f"{expected:.4f}",
            "one dot's ramp on the back layer, |p2| (D/c) dot": f"{one_dot:.4f}",
            "slope bound S_M": f"{S:g} ({'exceeded' if measured > S else 'met'})"}
    return Figure(fig, cap, nums)


# ---------------------------------------------------------------------------
# Fig. 6: flatland lightfields of planes under the slope bound

#: Fig. 6 binning: x over ±10 mm (the 1 cm plane plus its sheared band,
#: c·2Ω_M = 4 mm each side), α_out over ±0.5 (beyond ±2·S_BRDF = ±0.4).
FIG6_X = (-10e-3, 10e-3)
FIG6_A = (-0.5, 0.5)
FIG6_BINS = (100, 50)
#: Rows of the lightfield whose band is entirely inside the x window: |α| ≤ this.
FIG6_FIT_ALPHA = 0.3


def lightfield_depth(lf) -> float:
    """Depth (m) of a plane read off a flatland lightfield: slope ``dx/dα`` of the band's centroid.

    A point at depth ``c`` sends ``α_out`` through ``x = x_p + c α_out`` at
    z = 0, so the centroid of each α row moves by ``c`` per unit ``α``.
    """
    xc = 0.5 * (lf.x_edges[1:] + lf.x_edges[:-1])
    ac = 0.5 * (lf.a_edges[1:] + lf.a_edges[:-1])
    w = lf.values.sum(axis=1)
    keep = (np.abs(ac) <= FIG6_FIT_ALPHA) & (w > 0.05 * max(float(w.max()), 1e-300))
    if keep.sum() < 3:
        return math.nan
    cen = (lf.values[keep] * xc[None, :]).sum(axis=1) / w[keep]
    return float(np.polyfit(ac[keep], cen, 1)[0])


def fig6_lightfields(ctx: Context) -> Figure:
    """Fig. 6: lightfields of 1 cm planes at 1 and 1.5 cm, target and display, with feasibility."""
    gallery = _import("Fig. 6", "passive3d.scene.gallery")
    render = _import("Fig. 6", "passive3d.render")
    methods = _import("Fig. 6", "passive3d.design.methods")
    feas = _import("Fig. 6", "passive3d.design.feasibility")
    figs = _import("Fig. 6", "passive3d.viz.render_figures")
    kw = dict(x_range=FIG6_X, a_range=FIG6_A, bins=FIG6_BINS, rays_per_bin=ctx.profile.lightfield_rays)
    # (row, column label, scene, S_M, method)
    cases = [(0, "(b) S_M = 0.4", "planes-fig6-10mm", 0.4, "claim1"),
             (0, "(c) S_M = 0.3", "planes-fig6-10mm", 0.3, "algorithm1"),
             (0, "(d) glossy, S_M = 0.3", "planes-fig6-10mm-glossy", 0.3, "claim1"),
             (1, "(b) S_M = 0.4", "planes-fig6-15mm", 0.4, "claim1"),
             (1, "(c) S_M = 0.3", "planes-fig6-15mm", 0.3, "claim1")]
    fig, axes = plt.subplots(2, 4, figsize=(17, 6.6), squeeze=False)
    nums = {}
    targets = {}
    for row, name in ((0, "planes-fig6-10mm"), (1, "planes-fig6-15mm")):
        sc, _ = gallery.load(name)
        t = render.lightfield(sc, 0.0, side="target", **kw)
        targets[row] = t
        c = float(sc.depth.mean())
        m = t.values.max()
        axes[row, 0].imshow(t.values[::-1] / max(m, 1e-12), extent=t.extent, aspect="auto", cmap="gray",
                            vmin=0, vmax=1, interpolation="nearest")
        axes[row, 0].set_title(f"(a) target, plane at {c * 1e3:g} mm", fontsize=8)
        axes[row, 0].set_xlabel("x_out (mm)")
        axes[row, 0].set_ylabel("alpha_out")
        nums[f"target {c * 1e3:g} mm: depth read off the lightfield"] = f"{lightfield_depth(t) * 1e3:.2f} mm"
    col = {0: 1, 1: 1}
    verdict = "was not run"
    for row, label, name, sm, method in cases:
        sc, geo = gallery.load(name)
        geo = replace(geo, slope_bound_override=sm)
        if method not in methods.METHODS:
            raise Unavailable(f"Fig. 6 needs the design method {method!r}")
        t0 = time.perf_counter()
        opts = {"tol": ctx.profile.admm_tol} if method == "algorithm1" else {}
        d = methods.METHODS[method](sc, geo, **opts)
        dt = time.perf_counter() - t0
        rep = feas.slope_report(d)
        beta = sc.max_bump_slope()
        c = float(sc.depth.mean())
        iv = feas.depth_interval(geo.layer_distance, 10e-3, sm, beta)
        claim = (not iv.empty) and iv.lo <= c <= iv.hi
        tgt = (render.lightfield(sc, 0.0, side="target", **kw) if name != ("planes-fig6-10mm", "planes-fig6-15mm")[row]
               else targets[row])
        disp = render.lightfield(d, 0.0, side="display", **kw)
        ax = axes[row, col[row]]
        figs.plot_lightfield_overlay(tgt, disp, fig, ax, title=f"{label}, {method}: target G, display R")
        col[row] += 1
        if method == "algorithm1":
            c_eff = lightfield_depth(disp)
            c_tgt = lightfield_depth(tgt)
            verdict = ("simulates a plane closer to D (its band is less slanted)"
                       if abs(c_eff - geo.layer_distance) < abs(c_tgt - geo.layer_distance) - 0.1e-3
                       else "here did not move the plane toward D (read-off depth within 0.1 mm or farther)")
        key = f"{c * 1e3:g} mm, S_BRDF = {beta:g}, S_M = {sm:g} ({method})"
        nums[key] = (f"Claim 2 says {'feasible' if claim else 'infeasible'} ({iv}); design slopes "
                     f"{'within' if rep.feasible else 'OVER'} the bound (front "
                     f"{max(rep.front.x.max_abs, rep.front.y.max_abs):.3f}, back "
                     f"{max(rep.back.x.max_abs, rep.back.y.max_abs):.3f}); display depth read off the "
                     f"lightfield {lightfield_depth(disp) * 1e3:.2f} mm; rel. L1 to target "
                     f"{_rel_l1(disp.values, tgt.values):.3f}; design {dt:.1f} s")
    axes[1, 3].set_axis_off()
    axes[1, 3].text(0.02, 0.5, "the 1.5 cm plane needs lower slopes:\nno glossy variant needed", fontsize=9,
                    transform=axes[1, 3].transAxes)
    fig.tight_layout()
    cap = ("Flatland lightfields L(x_out, alpha_out) under collimated light at alpha_in = 0 on the Fig. 6 "
           "display (D = 2 cm, Omega_M = 0.2). (a) targets: 1 cm Lambertian planes (S_BRDF = 0.2) at 1 cm "
           "(top) and 1.5 cm (bottom); the band's slope dx/dalpha is the depth. (b) S_M = 0.4: Claim 1 "
           "reproduces both. (c) S_M = 0.3: the 1 cm plane is infeasible; Algorithm 1 keeps the slopes "
           f"in bound and, read off its lightfield, {verdict} (the paper's Fig. 6c shows a closer plane); "
           "the 1.5 cm plane still fits. Depths are read off each band's centroid slope, which the "
           "position of each facet within its dot biases by about dot/(4 beta). (d) a glossy lobe "
           "(S_BRDF = 0.04) makes the 1 cm plane feasible at S_M = 0.3, but its "
           "band is narrow in alpha (dark from wide angles). Overlays: target green, display red, yellow "
           "where they agree.")
    return Figure(fig, cap, nums)


# ---------------------------------------------------------------------------
# rendered figures (Figs. 9-15)


def estimator_sentence(log: list) -> str:
    """The caption's sentence saying which estimator made a section's images (from ``ctx.render_log``)."""
    kinds = {k for k, _ in log}
    parts = []
    if "hitplane" in kinds:
        txt = ("the hit-plane estimator (passive3d.render.hitplane: converged, telecentric camera, "
               "paraxial optics)")
        if any(k == "hitplane" and w for k, w in log):
            txt += ("; it focuses on z = 0, so a camera focused at depth f is emulated by moving the pixel "
                    "grid by f v (where that camera's rays cross z = 0), with the blur of a camera focused "
                    "on z = 0")
        parts.append(txt)
    if "reference" in kinds:
        why = sorted({w for k, w in log if k == "reference"})
        parts.append("the reference estimator (sampled positions x directions, not converged: 10-20 % "
                     "per pixel, the mean within a few per cent) for " + ", ".join(
                         "scenes with wide lobes (S_BRDF >= 0.05), where the hit-plane estimator is not "
                         "validated (targets; displays with parabolic bumps)"
                         if w == "wide lobes" else w for w in why))
    return ("Images: " + "; ".join(parts) + ".") if parts else ""


def _pad_grid(grid, pad: int):
    g = _import("rendering", "passive3d.grid")
    (dy, dx), (y0, x0) = grid.pitch, grid.origin
    return g.Grid((grid.ny + 2 * pad, grid.nx + 2 * pad), grid.pitch, (y0 - pad * dy, x0 - pad * dx))


def _hit_table(design, side: str, grid, max_tangent: float, pad: int, ctx: Context):
    """A hit table of ``design``'s ``side`` over ``grid`` padded by ``pad`` pixels, cached in ``ctx``.

    The table depends only on the surface and the region it covers, so one
    per design, side and grid serves every light and view. Returns the
    table and the seconds spent building it in this call (0 when cached).
    """
    hp = _import("rendering", "passive3d.render.hitplane")
    key = (id(design), side, grid, pad)
    tab = ctx.tables.get(key)
    if tab is not None and tab.max_tangent >= max_tangent:
        return tab, 0.0
    t0 = time.perf_counter()
    tab = hp.hit_table(design, side, _pad_grid(grid, pad), max_tangent, ctx.hit_sampling())
    dt = time.perf_counter() - t0
    ctx.tables[key] = tab
    ctx.table_seconds += dt
    return tab, dt


def render_image(design, light, camera, side: str, ctx: Context, grid=None, notes: list | None = None):
    """One image of ``design``'s ``side``: hit-plane estimator where it applies, else the reference.

    Telecentric cameras (any focus) with paraxial optics go to
    :func:`passive3d.render.hitplane.fast_image` with a hit table per design
    and side shared by every light and view. That estimator is focused on
    z = 0; a camera focused at depth ``f`` with view tangent ``v`` collects
    the rays leaving z = 0 at ``x_f + f α ≈ x_f + f v``, so its image is the
    z = 0 image on the grid moved by ``f v`` (labelled with the requested
    grid; only the depth-of-field blur differs). Other cameras, targets with
    lobes of ``S_BRDF >= WIDE_LOBE_SLOPE`` and the displays of such lobes that
    estimator does not render (parabolic bumps), use the reference estimator
    at the profile's ``reference_sampling``, recorded in ``notes`` and in
    ``ctx.render_log`` (read by :func:`estimator_sentence`). The returned ``seconds`` include building the hit
    table when this call built it.
    """
    render = _import("rendering", "passive3d.render")
    hp = _import("rendering", "passive3d.render.hitplane")
    grid = grid or design.scene.dot_grid
    telecentric = isinstance(camera, render.OrthographicCamera) and camera.acceptance > 0
    wide = design.scene.max_bump_slope() >= WIDE_LOBE_SLOPE
    if not telecentric or (wide and (side == "target" or not hp.supported(
            replace(camera, focus_depth=0.0), "paraxial", design, side))):
        why = "wide lobes" if telecentric else type(camera).__name__
        ctx.render_log.append(("reference", why))
        if notes is not None:
            notes.append(f"reference estimator at Sampling{ctx.profile.reference_sampling} ({why})")
        return render.image(design, light, camera, side=side, sampling=ctx.sampling(), grid=grid)
    ctx.render_log.append(("hitplane", "focus emulated" if camera.focus_depth != 0.0 else ""))
    f = float(camera.focus_depth)
    vx, vy = camera.direction
    om = design.geometry.angular_range
    # one table covers every view and light in the angular range (diagonal) plus the camera disc
    max_tan = max(math.hypot(om, om), math.hypot(vx, vy)) + camera.radius
    pad = 0 if f == 0.0 else int(math.ceil(abs(f) * max_tan / min(grid.pitch))) + 1
    tab, dt = _hit_table(design, side, grid, max_tan, pad, ctx)
    g = _import("rendering", "passive3d.grid")
    shifted = grid if f == 0.0 else g.Grid(grid.shape, grid.pitch, (grid.origin[0] + f * vy,
                                                                     grid.origin[1] + f * vx))
    cam0 = replace(camera, focus_depth=0.0)
    im = hp.fast_image(design, light, cam0, side=side, grid=shifted, sampling=ctx.hit_sampling(), table=tab)
    meta = dict(im.meta, focus_emulated=f, table_built_seconds=dt)
    return replace(im, grid=grid, camera=camera, seconds=im.seconds + dt, meta=meta)


def _views(design, v: float, side: str, ctx: Context, focus: float = 0.0, grid=None, notes=None):
    render = _import("rendering", "passive3d.render")
    return render_image(design, render.CollimatedLight((-v, 0.0)),
                        render.OrthographicCamera((v, 0.0), focus_depth=focus), side, ctx, grid, notes)


def _parallax_pairs(design, ctx: Context, focus: float, grid=None, notes=None):
    om = design.geometry.angular_range
    pairs, secs = {}, 0.0
    for side in ("target", "display"):
        left = _views(design, -om, side, ctx, focus, grid, notes)
        right = _views(design, om, side, ctx, focus, grid, notes)
        secs += left.seconds + right.seconds
        pairs[side] = (left, right)
    return pairs, secs


def _disparity(left, right, cols: slice | None = None, max_shift: int | None = None) -> float:
    metrics = _import("disparity", "passive3d.metrics")
    a, b = left.values, right.values
    if cols is not None:
        a, b = a[:, cols], b[:, cols]
    ms = max_shift or max(1, a.shape[1] // 3)
    return metrics.disparity(a, b, max_shift=min(ms, a.shape[1] - 1))


def bas_relief_parallax(ctx: Context, name: str = "bunny-front") -> dict:
    """Disparity (dots) of the ±Ω_M views of a Claim 1 bas-relief, camera focused on the front layer.

    The whole relief sits near its base plane ``c``, so both target and
    display shift by ``2 c Ω_M / Δd`` between the two views. Images cover
    the whole front layer (:func:`passive3d.render.layer_grid`) so the
    shifted scene stays inside them.
    """
    render = _import("parallax", "passive3d.render")
    d = design_of(ctx, name)
    grid = render.layer_grid(d)
    pairs, secs = _parallax_pairs(d, ctx, 0.0, grid)
    om = d.geometry.angular_range
    c = float(d.params.get("c_m", np.median(d.scene.depth)))
    out = {side: _disparity(*pairs[side], max_shift=grid.nx // 2 - 1) for side in pairs}
    out["expected"] = 2 * c * om / d.scene.dot_size
    out["seconds"] = secs
    out["pairs"] = pairs
    return out


def fig12_rendering(ctx: Context) -> Figure:
    """Fig. 12 analogue: target and display of the rabbits under moving collimated light."""
    log0 = len(ctx.render_log)
    render = _import("Fig. 12", "passive3d.render")
    names = ("bunny-front", "bunny-glossy")
    designs = [design_of(ctx, n) for n in names]
    om = designs[0].geometry.angular_range
    dirs = [(-0.5 * om, 0.0), (0.0, 0.0), (0.5 * om, 0.0), (0.0, 0.5 * om)]
    fig, axes = plt.subplots(2 * len(names), len(dirs), figsize=(3.2 * len(dirs), 2.5 * 2 * len(names)),
                             squeeze=False)
    nums, secs = {}, 0.0
    cam = render.OrthographicCamera((0.0, 0.0))
    for k, (name, design) in enumerate(zip(names, designs)):
        errs = []
        for j, l in enumerate(dirs):
            t, d = _pair_with_fallback(design, render.CollimatedLight(l), cam, ctx)
            secs += t.seconds + d.seconds
            errs.append(_rel_l1(d, t) if t.values.sum() > 0 else math.nan)
            vmax = max(t.values.max(), d.values.max(), 1e-9)
            for i, im in enumerate((t, d)):
                _imshow(axes[2 * k + i, j], im.values, im.grid, vmax)
            axes[2 * k, j].set_title(f"{name}: light l = ({l[0]:+.3f}, {l[1]:+.3f})", fontsize=8)
        axes[2 * k, 0].set_ylabel(f"{name}\ntarget", fontsize=8)
        axes[2 * k + 1, 0].set_ylabel("display", fontsize=8)
        nums[f"{name}: rel. L1 display vs target per light"] = ", ".join(f"{e:.2e}" for e in errs)
    fig.tight_layout()
    par = bas_relief_parallax(ctx, "bunny-front")
    nums["bunny-front: disparity of the +-Omega_M views (dots)"] = (
        f"target {par['target']:.2f}, display {par['display']:.2f}, 2 c Omega_M / dot = {par['expected']:.2f}")
    secs += par["seconds"]
    nums["render time"] = f"{secs:.1f} s (hit-plane estimator, hit tables included)"
    cap = ("Bas-relief rabbits seen along the axis under a collimated light moving across the angular range: "
           "the mirror rabbit on a glossy plane (c = 33 mm, rows 1-2) and a glossy rabbit (c = 34 mm, rows "
           "3-4), target above display (Claim 1, paraxial rendering). The relief is thin, so it shows no "
           "parallax of its own, but the whole plane shifts between the extreme views by 2 c Omega_M / dot, "
           "in the display as in the target. The errors are largest at l = +-0.02 in x: there the half-vector "
           "(0.01) sits at the edge of the background lobe (beta = 0.007 plus the light's radius), where a "
           "small slope error of the display switches the background on or off.")
    return Figure(fig, cap + " " + estimator_sentence(ctx.render_log[log0:]), nums)


#: Disparities are measured between the views ``v = ±Ω_M/2`` (half the
#: baseline) and doubled: the synthetic scenes carry a 10-dot checker, whose
#: 20-dot period makes a cross-correlation ambiguous beyond ±10 dots, and the
#: full baseline shifts their nearest and farthest parts by up to 10 dots.
PARALLAX_BASELINE_FRACTION = 0.5
#: Search window of that measurement (dots): below half the checker period.
PARALLAX_MAX_SHIFT = 9
#: Fig. 9 regions stay this far (m) inside the image's outer columns: there
#: the scene's footprint ends (dark beyond it) and moves with the view, an
#: edge at the image border's depth that pulled the cross-correlation of the
#: step's left third off its checker shift (no match within the window).
PARALLAX_MARGIN = 1.0e-3


def depth_disparities(design, ctx: Context, focus: float, regions: dict, grid=None,
                      notes: list | None = None) -> tuple[list[str], float]:
    """Measured and expected disparity (dots, full ±Ω_M baseline) of image column ranges.

    ``regions`` maps a label to a column slice of the image grid. The
    expected value is ``2 (c - f) Ω_M / Δd`` with ``c`` the mean target depth
    under the region's columns (all rows) and ``f`` the camera's focus depth.
    """
    om = design.geometry.angular_range
    k = PARALLAX_BASELINE_FRACTION
    views, secs = {}, 0.0
    for side in ("target", "display"):
        pair = (_views(design, -k * om, side, ctx, focus, grid, notes),
                _views(design, k * om, side, ctx, focus, grid, notes))
        secs += pair[0].seconds + pair[1].seconds
        views[side] = pair
    sc = design.scene
    X = sc.grid.x
    depth_row = sc.depth[sc.depth.shape[0] // 2]
    lines = []
    for rname, cols in regions.items():
        xs = views["target"][0].grid.x[cols]
        inside = (X >= xs.min()) & (X <= xs.max())
        c_mean = float(sc.depth[:, inside].mean()) if inside.any() else float(np.interp(xs, X, depth_row).mean())
        exp = 2 * (c_mean - focus) * om / sc.dot_size
        raw = [_disparity(*views[side], cols, max_shift=PARALLAX_MAX_SHIFT) for side in ("target", "display")]
        ok = [abs(r) < PARALLAX_MAX_SHIFT - 0.5 for r in raw]
        t, dd = (r / k for r in raw)
        txt = [f"{v:+.2f}" if good else f"no match within +-{PARALLAX_MAX_SHIFT / k:g}" for v, good in zip((t, dd), ok)]
        ratio = f"{dd / t:.2f}" if all(ok) and abs(t) > 1e-9 else "n/a"
        lines.append(f"{rname} (mean depth {c_mean * 1e3:.2f} mm): expected {exp:+.2f}, target {txt[0]}, "
                     f"display {txt[1]} dots (display/target {ratio})")
    return lines, secs


def fig9_parallax(ctx: Context) -> Figure:
    """Fig. 9: red/cyan fusion of the ±Ω_M views of the synthetic surfaces, with disparities."""
    log0 = len(ctx.render_log)
    figs = _import("Fig. 9", "passive3d.viz.render_figures")
    names = ctx.profile.synthetic_scenes
    fig, axes = plt.subplots(2, len(names), figsize=(4.8 * len(names), 8), squeeze=False)
    nums, secs, notes = {}, 0.0, []
    for j, name in enumerate(names):
        d = design_of(ctx, name)
        lo, hi = d.scene.depth_range
        focus = 0.5 * (lo + hi)
        pairs, s = _parallax_pairs(d, ctx, focus, notes=notes)
        secs += s
        gx = pairs["target"][0].grid.x
        x0, x1 = float(gx[0]), float(gx[-1])
        w3 = (x1 - x0) / 3
        regions = {"left third": np.nonzero((gx >= x0 + PARALLAX_MARGIN) & (gx <= x0 + w3))[0],
                   "right third": np.nonzero((gx >= x1 - w3) & (gx <= x1 - PARALLAX_MARGIN))[0]}
        regions = {k: slice(int(v[0]), int(v[-1]) + 1) for k, v in regions.items()}
        lines, s = depth_disparities(d, ctx, focus, regions, notes=notes)
        secs += s
        nums[f"{name}: disparity, camera focused at {focus * 1e3:.2f} mm"] = "; ".join(lines)
        figs.plot_parallax([pairs["target"], pairs["display"]],
                           [f"{name}: target", f"{name}: display"], fig, axes[:, j])
    nums["render time"] = f"{secs:.1f} s"
    nums["Algorithm 1 design time"] = _design_note(ctx, names) + f" (ADMM tol {ctx.profile.admm_tol:g})"
    if notes:
        nums["renderer"] = "; ".join(sorted(set(notes)))
    fig.tight_layout()
    cap = ("Leftmost (red) and rightmost (cyan) views, v = -+Omega_M = -+0.2 with the light mirrored "
           "(half-vector 0), of synthetic surfaces with real depth (15-20 mm, D = 2 cm) designed by "
           "Algorithm 1: target (top) and display (bottom). The camera focuses at the middle depth, so "
           "features in front shift one way and behind the other, by 2 (c - f) Omega_M / dot (measured "
           "between the views -+Omega_M/2 and doubled, away from the image's outer millimetre where the "
           "footprint's own edge moves with the view). On the step the target's disparities are the "
           "expected +-10 dots and the display's are weaker (ratios in the table), as the paper finds: each "
           "front-layer node averages the powers of the depths its neighbourhood reaches (Eq. 12). The "
           "relief's depths stay within 0.6 mm of the focus (expected shifts under 2.5 dots, about the "
           "camera's blur there), which this measurement does not resolve: its values are listed, not "
           "claimed. The display images speckle: their back-layer bumps (5 x 5 SLM cells per dot) send "
           "glints, under either estimator. Steep parts (|slope| > Omega_M) stay dark in both.")
    return Figure(fig, cap + " " + estimator_sentence(ctx.render_log[log0:]), nums)


def _pair_with_fallback(design, light, cam, ctx: Context, notes: list | None = None):
    """Target and display images (see :func:`render_image`)."""
    return (render_image(design, light, cam, "target", ctx, None, notes),
            render_image(design, light, cam, "display", ctx, None, notes))


def _err(d, t) -> str:
    """Relative L1 of display ``d`` to target ``t``, or a word where the target is dark."""
    return f"{_rel_l1(d, t):.3f}" if float(np.abs(t.values).sum()) > 0 else "target dark"


#: Points between a strip's title and its axes: clears the per-image labels drawn above the strip.
ROW_TITLE_PAD = 14


def _light_row(design, lights, ctx: Context, camera=None, notes: list | None = None):
    render = _import("rendering", "passive3d.render")
    cam = camera or render.OrthographicCamera((0.0, 0.0))
    T, Dp, secs = [], [], 0.0
    for light in lights:
        t, d = _pair_with_fallback(design, light, cam, ctx, notes)
        T.append(t)
        Dp.append(d)
        secs += t.seconds + d.seconds
    return T, Dp, secs


def fig10_collimated(ctx: Context) -> Figure:
    """Fig. 10: synthetic surfaces under collimated light from varying angles (fixed camera)."""
    log0 = len(ctx.render_log)
    render = _import("Fig. 10", "passive3d.render")
    figs = _import("Fig. 10", "passive3d.viz.render_figures")
    names = ctx.profile.synthetic_scenes
    n = ctx.profile.n_lights
    fig, axes = plt.subplots(2 * len(names), 1, figsize=(2.3 * n, 2.6 * 2 * len(names)), squeeze=False)
    nums, secs, notes = {}, 0.0, []
    for k, name in enumerate(names):
        d = design_of(ctx, name)
        om = d.geometry.angular_range
        ls = np.linspace(-om, om, n)
        T, Dp, s = _light_row(d, [render.CollimatedLight((float(lx), 0.3 * om)) for lx in ls], ctx, notes=notes)
        secs += s
        labels = [f"l=({lx:+.2f}, {0.3 * om:.2f})" for lx in ls]
        vmax = max(max(float(im.values.max()) for im in T), 1e-12)  # the target's peak; display glints clip
        figs.plot_row(T, labels, fig, axes[2 * k, 0], vmax=vmax)
        figs.plot_row(Dp, [""] * n, fig, axes[2 * k + 1, 0], vmax=vmax)
        axes[2 * k, 0].set_title(f"{name}: target", fontsize=8, pad=ROW_TITLE_PAD)
        axes[2 * k + 1, 0].set_title(f"{name}: display", fontsize=8, pad=ROW_TITLE_PAD)
        nums[f"{name}: rel. L1 display vs target per light"] = ", ".join(_err(dd, t) for t, dd in zip(T, Dp))
        nums[f"{name}: mean brightness display / target per light"] = ", ".join(
            f"{float(dd.values.mean()) / float(t.values.mean()):.2f}" if t.values.mean() > 0 else "target dark"
            for t, dd in zip(T, Dp))
    nums["render time"] = f"{secs:.1f} s"
    if notes:
        nums["renderer"] = "; ".join(sorted(set(notes)))
    fig.tight_layout()
    cap = ("Synthetic surfaces (Algorithm 1) seen along the axis under collimated light sweeping across "
           "the angular range in x: target rows above display rows, one grey scale per scene set by its "
           "brightest target pixel (brighter display pixels clip to white). Shading "
           "and highlights move with the light in the target; the checker of matte (beta = Omega_M) and "
           "glossy (beta = 0.05) dots lights up at different angles. The display keeps the checker and its "
           "switch from glossy (on the axis) to matte (off it) on the step, but as speckle: its back-layer "
           "bumps, 5 x 5 SLM cells per 0.1 mm dot, send glints, so per-pixel errors are of the order of the "
           "signal (rel. L1 ~1) while the mean brightness follows the target (ratios in the table).")
    return Figure(fig, cap + " " + estimator_sentence(ctx.render_log[log0:]), nums)


#: Fig. 11 shows each image over this quantile of its pixels rather than its peak: a few isolated
#: glints on the display (steep back-layer bumps) would otherwise set the scale and leave it black.
FIG11_SHOW_QUANTILE = 0.99


def fig11_point_light(ctx: Context) -> Figure:
    """Fig. 11: a point source at varying heights above the centre, each image normalised."""
    log0 = len(ctx.render_log)
    render = _import("Fig. 11", "passive3d.render")
    figs = _import("Fig. 11", "passive3d.viz.render_figures")
    name = ctx.profile.synthetic_scenes[0]
    d = design_of(ctx, name)
    hs = ctx.profile.heights
    lights = [render.PointLight((0.0, 0.0, -float(h)), radius=0.05 * h) for h in hs]
    notes: list = []
    T, Dp, secs = _light_row(d, lights, ctx, notes=notes)

    def normed(ims, q):
        return [replace(im, values=im.values / max(float(np.quantile(im.values, q)), 1e-12)) for im in ims]

    # shown: each image over its own FIG11_SHOW_QUANTILE (a glint does not set the scale);
    # compared: each image over its mean, so the error measures the pattern, not the overall level
    Tn, Dn = normed(T, FIG11_SHOW_QUANTILE), normed(Dp, FIG11_SHOW_QUANTILE)
    Tm = [replace(im, values=im.values / max(float(im.values.mean()), 1e-300)) for im in T]
    Dm = [replace(im, values=im.values / max(float(im.values.mean()), 1e-300)) for im in Dp]
    fig, axes = plt.subplots(2, 1, figsize=(2.6 * len(hs), 5.6), squeeze=False)
    figs.plot_row(Tn, [f"h = {h * 1e3:g} mm" for h in hs], fig, axes[0, 0], vmax=1.0)
    figs.plot_row(Dn, [""] * len(hs), fig, axes[1, 0], vmax=1.0)
    axes[0, 0].set_title(f"{name}: target (each image normalised)", fontsize=8, pad=ROW_TITLE_PAD)
    axes[1, 0].set_title("display", fontsize=8, pad=ROW_TITLE_PAD)
    fig.tight_layout()
    errs = [_err(dd, t) for t, dd in zip(Tm, Dm)]
    cap = (f"A point light (a small sphere, radius 5 % of its height) above the centre of {name} (Algorithm 1), "
           "at increasing heights: close sources light each point from a different angle, so the "
           "brightness varies across the surface: the lit patch of glossy dots grows with the height, in "
           "the display as in the target. Each image is shown over its own "
           f"{FIG11_SHOW_QUANTILE:.0%} quantile (clipped at 1), as the paper normalises each image; a peak "
           "normalisation let one display glint set the scale. The errors compare each image over its "
           "mean: what remains is the display's speckle (as in Fig. 10) and, for low sources, the part of "
           "the surface the light reaches from beyond Omega_M, where the display is not designed to follow.")
    sc = d.scene
    X, Y = sc.grid.mesh()
    om = d.geometry.angular_range
    beyond = [float((np.hypot(X, Y) / (h + sc.depth) > om).mean()) for h in hs]
    nums = {"rel. L1 of the images, each over its mean, per height": ", ".join(errs),
            "fraction of the surface lit from beyond Omega_M (light tangent > Omega_M) per height":
                ", ".join(f"{b:.2f}" for b in beyond),
            "mean brightness display / target per height": ", ".join(
                f"{float(dd.values.mean()) / float(t.values.mean()):.2f}" if t.values.mean() > 0 else "target dark"
                for t, dd in zip(T, Dp)),
            "render time": f"{secs:.1f} s"}
    if notes:
        nums["renderer"] = "; ".join(sorted(set(notes)))
    return Figure(fig, cap + " " + estimator_sentence(ctx.render_log[log0:]), nums)


def _region_means(ims, mask: np.ndarray) -> list[tuple[float, float]]:
    out = []
    for im in ims:
        v = im.values
        if v.shape != mask.shape:
            raise ValueError(f"image {v.shape} and material map {mask.shape} differ")
        out.append((float(v[~mask].mean()), float(v[mask].mean())))
    return out


def fig13_anisotropic(ctx: Context) -> Figure:
    """Fig. 13: the step edge with anisotropic background and logos under horizontal and vertical light."""
    log0 = len(ctx.render_log)
    render = _import("Fig. 13", "passive3d.render")
    figs = _import("Fig. 13", "passive3d.viz.render_figures")
    name = "step-edge-logos"
    d = design_of(ctx, name)
    bx = max(b.beta_x for b in d.scene.brdfs)
    minor = min(b.beta_x for b in d.scene.brdfs)
    # h = l/2 between the minor and major lobe half-widths: the aligned lobe reflects, the other not
    lmag = bx + minor
    dirs = [(lmag, 0.0), (-lmag, 0.0), (0.0, lmag), (0.0, -lmag)]
    notes: list = []
    T, Dp, secs = _light_row(d, [render.CollimatedLight(l) for l in dirs], ctx, notes=notes)
    mask = d.scene.materials.astype(bool)
    mt, md = _region_means(T, mask), _region_means(Dp, mask)
    labels = [f"l = ({l[0]:+.3f}, {l[1]:+.3f})" for l in dirs]
    vmax = max(max(float(im.values.max()) for im in T + Dp), 1e-12)
    fig, axes = plt.subplots(2, 1, figsize=(11, 5.4), squeeze=False)
    figs.plot_row(T, labels, fig, axes[0, 0], vmax=vmax)
    figs.plot_row(Dp, [""] * len(dirs), fig, axes[1, 0], vmax=vmax)
    axes[0, 0].set_title("target", fontsize=8, pad=ROW_TITLE_PAD)
    axes[1, 0].set_title("display (Algorithm 1)", fontsize=8, pad=ROW_TITLE_PAD)
    fig.tight_layout()
    nums = {}
    for lab, a, b in zip(labels, mt, md):
        nums[f"{lab}: mean background / logo"] = (f"target {a[0]:.3f} / {a[1]:.3f}, "
                                                 f"display {b[0]:.3f} / {b[1]:.3f}")
    nums["rel. L1 display vs target per light"] = ", ".join(_err(dd, t) for t, dd in zip(T, Dp))
    nums["render time"] = f"{secs:.1f} s"
    if notes:
        nums["renderer"] = "; ".join(sorted(set(notes)))
    nums["Algorithm 1 design time"] = _design_note(ctx, [name]) + f" (ADMM tol {ctx.profile.admm_tol:g})"
    cap = ("Step edge (planes at 34 and 36 mm on the prototype, D = 35 mm) with a background lobe "
           f"anisotropic along x (beta {bx:g} x {minor:g}) and logos along y, camera on the axis. With the "
           f"light moved horizontally by |l| = {lmag:.3f} (half-vector {lmag / 2:.4f}, between the two "
           "half-widths) the background is bright and the logos dark; moved vertically, the reverse, in "
           "the display as in the target (means in the table), though the display adds ring-shaped ripples "
           "from its front layer.")
    return Figure(fig, cap + " " + estimator_sentence(ctx.render_log[log0:]), nums)


#: Fig. 14 edge positions are read at this fraction of each plane's plateau.
EDGE_LEVEL = 0.5
#: Plateau of each plane: the median brightness this far (m) from the step's middle, on the plane's side.
EDGE_PLATEAU = (1.0e-3, 3.0e-3)


def edge_position(x: np.ndarray, profile: np.ndarray, plateau: float, start: float, toward: float) -> float:
    """Where ``profile`` first falls below ``EDGE_LEVEL * plateau`` going from ``start`` toward ``toward`` (m).

    Linear interpolation between the two samples around the crossing (sub-pixel); NaN without a crossing.
    """
    level = EDGE_LEVEL * plateau
    order = np.argsort(x) if toward > start else np.argsort(x)[::-1]
    xs, ps = x[order], profile[order]
    keep = (xs - start) * np.sign(toward - start) >= 0
    xs, ps = xs[keep], ps[keep]
    below = np.nonzero(ps < level)[0]
    if below.size == 0 or below[0] == 0:
        return math.nan
    k = int(below[0])
    x0, x1, p0, p1 = xs[k - 1], xs[k], ps[k - 1], ps[k]
    return float(x0 + (p0 - level) / (p0 - p1) * (x1 - x0))


def step_edge_disparities(design, pairs: dict, focus: float) -> list[str]:
    """Disparity (dots) of the two borders of a mirror step between the views ``v = ±Ω_M``.

    Mirror planes carry no texture, so the features are where each plane
    ends at the dark ramp between them: the near plane's border (left of
    the step's middle) and the far plane's (right of it). Each border is
    located at half its plane's plateau in the column-mean profile over the
    scene's rows (sub-pixel), in both views; a border at depth ``c`` moves by
    ``2 (c - f) Ω_M / Δd`` dots between them (``f`` the camera's focus). The
    scene's outer edges are not used: the display's planes continue past
    the scene's footprint to the edge of its layers (Algorithm 1 designs the
    whole layer), so they have no edge there.
    """
    sc = design.scene
    om = design.geometry.angular_range
    X = sc.grid.x
    row = sc.depth[sc.depth.shape[0] // 2]
    mid = 0.5 * (X[0] + X[-1])
    _, _, y0, y1 = sc.footprint
    out = []
    sides = {}
    for side, (left, right) in pairs.items():
        g = left.grid
        rows = (g.y >= min(y0, y1) + 0.5e-3) & (g.y <= max(y0, y1) - 0.5e-3)
        pos = {}
        for name, sgn in (("near border", -1.0), ("far border", 1.0)):
            shifts = []
            for im in (left, right):
                prof = im.values[rows].mean(axis=0)
                inner = (sgn * (g.x - mid) >= EDGE_PLATEAU[0]) & (sgn * (g.x - mid) <= EDGE_PLATEAU[1])
                plateau = float(np.median(prof[inner]))
                shifts.append(edge_position(g.x, prof, plateau, mid + sgn * EDGE_PLATEAU[0], mid))
            pos[name] = (shifts[1] - shifts[0]) / sc.dot_size
        sides[side] = pos
    for name, sgn in (("near border", -1.0), ("far border", 1.0)):
        xs = mid + sgn * np.array(EDGE_PLATEAU)
        c = float(np.interp(xs, X, row).mean())
        exp = 2 * (c - focus) * om / sc.dot_size
        t, dd = sides["target"][name], sides["display"][name]
        fmt = [f"{v:+.2f}" if math.isfinite(v) else "no edge found" for v in (t, dd)]
        ratio = f"{dd / t:.2f}" if math.isfinite(t) and math.isfinite(dd) and abs(t) > 1e-9 else "n/a"
        out.append(f"{name} (plane at {c * 1e3:.1f} mm): expected {exp:+.2f}, target {fmt[0]}, display {fmt[1]} "
                   f"(display/target {ratio})")
    return out


def fig14_step_mirror(ctx: Context) -> Figure:
    """Fig. 14: the mirror step edge from a view sweep with mirrored light, and its red/cyan parallax."""
    log0 = len(ctx.render_log)
    render = _import("Fig. 14", "passive3d.render")
    figs = _import("Fig. 14", "passive3d.viz.render_figures")
    name = "step-edge-mirror"
    d = design_of(ctx, name)
    om = d.geometry.angular_range
    D = d.geometry.layer_distance
    vs = np.linspace(-om, om, ctx.profile.n_views)
    T, Dp, secs, notes = [], [], 0.0, []
    for v in vs:
        t, dd = _pair_with_fallback(d, render.CollimatedLight((-float(v), 0.0)),
                                    render.OrthographicCamera((float(v), 0.0)), ctx, notes)
        T.append(t)
        Dp.append(dd)
        secs += t.seconds + dd.seconds
    render_m = _import("Fig. 14", "passive3d.render")
    grid = render_m.layer_grid(d)
    pairs, s = _parallax_pairs(d, ctx, D, grid, notes)
    secs += s
    fig = plt.figure(figsize=(15, 6.4))
    gs = fig.add_gridspec(2, 3, width_ratios=[2.2, 1, 1])
    a_t, a_d = fig.add_subplot(gs[0, 0]), fig.add_subplot(gs[1, 0])
    labels = [f"v = {v:+.3f}" for v in vs]
    vmax = max(max(float(im.values.max()) for im in T + Dp), 1e-12)
    figs.plot_row(T, labels, fig, a_t, vmax=vmax)
    figs.plot_row(Dp, [""] * len(vs), fig, a_d, vmax=vmax)
    a_t.set_title("target, light mirrored (h = 0)", fontsize=8, pad=ROW_TITLE_PAD)
    a_d.set_title("display (Algorithm 1)", fontsize=8, pad=ROW_TITLE_PAD)
    pa = [fig.add_subplot(gs[0, 1:]), fig.add_subplot(gs[1, 1:])]
    figs.plot_parallax([pairs["target"], pairs["display"]], ["(d) target: red -Omega_M, cyan +Omega_M",
                                                             "(d) display"], fig, pa)
    fig.tight_layout()
    lines = step_edge_disparities(d, pairs, D)
    nums = {f"disparity of the +-Omega_M views at the step's two borders, camera focused at D = {D * 1e3:g} mm "
            "(dots)": "; ".join(lines),
            "rel. L1 display vs target per view": ", ".join(_err(b, a) for a, b in zip(T, Dp)),
            "render time": f"{secs:.1f} s",
            "Algorithm 1 design time": _design_note(ctx, [name]) + f" (ADMM tol {ctx.profile.admm_tol:g})"}
    if notes:
        nums["renderer"] = "; ".join(sorted(set(notes)))
    cap = ("Step edge with mirror planes at 32 and 38 mm (prototype, D = 35 mm). Left: views across the "
           "range with the light at the mirror direction, so the half-vector stays 0 and brightness does "
           "not change; only parallax does. Right (d): leftmost and rightmost views fused in red and cyan, "
           "camera focused on the back layer: the near plane and the far plane shift in opposite directions "
           "by 2 (c - D) Omega_M / dot. Mirror planes have no texture, so the disparity is read at the two "
           "borders of the dark step between them (half-plateau crossings): the target's equal the "
           "expected +-2.97 dots, the display's have the right signs but are weaker (ratios in the table; "
           "Eq. 12 averages the two depths near the step). The display's planes do not end at the scene's "
           "footprint (x = +-4 mm) but run on to the edge of its layers: Algorithm 1 designs the whole "
           "layer, so the scene's outer edges, which the target shows, are no feature of the display.")
    return Figure(fig, cap + " " + estimator_sentence(ctx.render_log[log0:]), nums)


#: Fig. 15 light tangents span ±this fraction of Ω_M: the character's glossy
#: lobe (β = 0.004) and gentle relief reflect only half-vectors up to ~0.02,
#: so lights beyond ±Ω_M/2 (h = l/2 > 0.01) leave most of it dark.
FIG15_RANGE = 0.5


def fig15_lighting_grid(ctx: Context) -> Figure:
    """Fig. 15: the character on a stage under an n x n grid of light directions."""
    log0 = len(ctx.render_log)
    render = _import("Fig. 15", "passive3d.render")
    figs = _import("Fig. 15", "passive3d.viz.render_figures")
    name = "character-stage"
    d = design_of(ctx, name)
    om = d.geometry.angular_range
    n = ctx.profile.n_lights
    ls = np.linspace(-FIG15_RANGE * om, FIG15_RANGE * om, n)
    T, Dp, errs, secs = [], [], [], 0.0
    for ly in ls:
        rt, rd, s = _light_row(d, [render.CollimatedLight((float(lx), float(ly))) for lx in ls], ctx)
        T.append(rt)
        Dp.append(rd)
        secs += s
        errs += [(float(t.values.sum()), _rel_l1(dd, t) if t.values.sum() > 0 else math.nan)
                 for t, dd in zip(rt, rd)]
    fig, ax = plt.subplots(figsize=(13, 6.4))
    figs.plot_lighting_grid(T, Dp, np.stack(np.meshgrid(ls, ls), -1), fig, ax)
    fig.tight_layout()
    top = max(e[0] for e in errs)
    lit = [e[1] for e in errs if e[0] >= 0.05 * top]
    nums = {"median rel. L1 over lit frames (>= 5 % of the brightest)":
            f"{np.median(lit):.3f} over {len(lit)} of {len(errs)} frames" if lit else "no lit frame",
            "render time": f"{secs:.1f} s"}
    cap = (f"A rounded character on a stage (bas-relief at 34 mm, Claim 1, prototype) under a {n} x {n} grid "
           "of collimated light directions within +-Omega_M/2, camera on the axis: target (left block) and "
           "display (right block). The glossy body and stage light up where their normals face the "
           "half-vector; the steep stage edges fall outside the range and stay dark, and the mirror eyes and "
           "mouth flash at other lights.")
    return Figure(fig, cap + " " + estimator_sentence(ctx.render_log[log0:]), nums)


# ---------------------------------------------------------------------------
# Figs. 16 and 17


def fig16_paraxial(ctx: Context) -> Figure:
    """Fig. 16: paraxial vs exact ray tracing on plane targets (the renderer's builder)."""
    rb = _import("Fig. 16", "passive3d.viz.render_build")
    geometry = _import("Fig. 16", "passive3d.geometry")
    geo = geometry.synthetic()
    D = geo.layer_distance
    t0 = time.perf_counter()
    if ctx.profile.name == "quick":
        res = rb.paraxial_vs_exact(geo, ctx.outdir, depths=(0.95 * D, 0.5 * D), angles_deg=(0.0, 30.0))
    else:
        res = rb.paraxial_vs_exact(geo, ctx.outdir)
    dt = time.perf_counter() - t0
    png_path = ctx.outdir / "paraxial-vs-exact.png"
    nums = {}
    for key, r in res.items():
        nums[key] = (f"RMS alpha_out display - target: paraxial {r['paraxial_rms_dalpha']:.2e}, exact "
                     f"{r['exact_rms_dalpha']:.2e}; RMS x_out: paraxial {r['paraxial_rms_dx_um']:.2f} um, "
                     f"exact {r['exact_rms_dx_um']:.2f} um")
    nums["compute time"] = f"{dt:.1f} s"
    cap = ("Plane targets on the synthetic display (D = 2 cm) at several depths (left columns) and, at "
           "0.95 D, for tilted illumination (right columns); rows: paraxial target vs paraxial display, "
           "exact vs exact, exact target vs paraxial display (target green, display red, yellow where they "
           "agree). Close to the back layer the layers are nearly flat and exact tracing agrees with the "
           "paraxial design; deeper planes and steeper light need larger angles and the display drifts "
           "from the target. Numbers: the same rays through target and display (mirror planes).")
    return Figure(None, cap, nums, png=png_path.read_bytes())


def fig17_wave(ctx: Context) -> Figure:
    """Fig. 17: geometric vs wave-optics lightfields of a quadratic surface shown on SLMs of several pitches."""
    wave = _import("Fig. 17", "passive3d.wave.fig17")
    figs = _import("Fig. 17", "passive3d.viz.wave_figures")
    run = getattr(wave, "run", None)
    if run is None:
        raise Unavailable("passive3d.wave.fig17 has no run() entry point")
    setup = wave.Fig17Setup(n_dots=ctx.profile.fig17_dots)
    t0 = time.perf_counter()
    result = run(setup, fine_per_dot=4)
    dt = time.perf_counter() - t0
    fig, _ = figs.plot_fig17(result)
    nums = {f"{k}: TV distance to geometric optics": f"{v:.3f} (stray light {result.stray.get(k, math.nan):.3f})"
            for k, v in result.distance.items()}
    nums["compute time"] = f"{dt:.1f} s"
    cap = (f"A quadratic surface with one uniform bump (beta = {setup.beta:g}) per {setup.dot * 1e6:g} um dot, "
           f"collimated light at 0 deg, angular resolution {math.degrees(setup.delta_a):g} deg, "
           f"{setup.wavelength * 1e9:g} nm. (a) geometric optics; (b) wave optics of the continuous surface; "
           "(c-e) wave optics of the surface as SLMs of 1, 8 and 24 um pitch show it (wrapped to the phase "
           "range, 8-bit, constant per cell). 1 um is as good as the continuous surface, 8 um (the prototype) "
           "is close apart from weak side lobes, 24 um loses the lobe. TV distance: fraction of the light "
           "the wave model puts elsewhere than geometric optics, per dot.")
    return Figure(fig, cap, nums)
