"""Presenters of the flatland lightfield figures: Fig. 6's planes, Fig. 16, and ``passive3d figure lightfield``."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ...experiments.lightfields import LightfieldPair, ParaxialVsExact, PlaneCase, PlaneLightfields  # noqa: E402
from ...io import save_figure  # noqa: E402
from ..render_figures import (
    plot_lightfield_overlay,  # noqa: E402
    suptitle,  # noqa: E402
)
from .common import Figure  # noqa: E402


def case_text(case: PlaneCase) -> str:
    """One Fig. 6 display's feasibility, slopes and read-off depth as the report's table shows them."""
    return (f"Claim 2 says {'feasible' if case.claim_feasible else 'infeasible'} ({case.interval}); design slopes "
            f"{'within' if case.design_feasible else 'OVER'} the bound (front {case.front_max:.3f}, back "
            f"{case.back_max:.3f}); display depth read off the lightfield {case.display_depth * 1e3:.2f} mm; "
            f"rel. L1 to target {case.rel_l1:.3f}; design {case.design_seconds:.1f} s")


def fig6_verdict(res: PlaneLightfields) -> str:
    """Whether Algorithm 1's display of the infeasible plane reads closer to D than its target (caption)."""
    verdict = "was not run"
    for case in res.cases:
        if case.method == "algorithm1":
            D = case.layer_distance
            verdict = ("simulates a plane closer to D (its band is less slanted)"
                       if abs(case.display_depth - D) < abs(case.target_depth - D) - 0.1e-3
                       else "here did not move the plane toward D (read-off depth within 0.1 mm or farther)")
    return verdict


def _plot_plane_lightfields(res: PlaneLightfields):
    fig, axes = plt.subplots(2, 4, figsize=(17, 6.6), squeeze=False)
    for t in res.targets:
        lf, ax = t.lightfield, axes[t.row, 0]
        m = lf.values.max()
        ax.imshow(lf.values[::-1] / max(m, 1e-12), extent=lf.extent, aspect="auto", cmap="gray",
                  vmin=0, vmax=1, interpolation="nearest")
        ax.set_title(f"(a) target, plane at {t.depth * 1e3:g} mm", fontsize=8)
        ax.set_xlabel("x_out (mm)")
        ax.set_ylabel("alpha_out (tangent)")
    col = {0: 1, 1: 1}
    for case in res.cases:
        plot_lightfield_overlay(case.target, case.display, fig, axes[case.row, col[case.row]],
                                title=f"{case.label}, {case.method}: target G, display R", key=col[case.row] == 1)
        col[case.row] += 1
    axes[1, 3].set_axis_off()
    axes[1, 3].text(0.02, 0.5, "the 1.5 cm plane needs lower slopes:\nno glossy variant needed", fontsize=9,
                    transform=axes[1, 3].transAxes)
    suptitle(fig, "Fig. 6: flatland lightfields L(x_out, alpha_out) of planes, targets (grey, each over its peak) "
                 "and displays over them (target green, display red, yellow both)", fontsize=10)
    fig.tight_layout()
    return fig


def present_plane_lightfields(res: PlaneLightfields) -> Figure:
    """Fig. 6: target lightfields and display overlays, with Claim 2's verdicts and read-off depths.

    Parameters
    ----------
    res : PlaneLightfields

    Returns
    -------
    Figure
    """
    nums = {f"target {t.depth * 1e3:g} mm: depth read off the lightfield": f"{t.read_depth * 1e3:.2f} mm"
            for t in res.targets}
    for case in res.cases:
        key = f"{case.depth * 1e3:g} mm, S_BRDF = {case.brdf_slope:g}, S_M = {case.slope_bound:g} ({case.method})"
        nums[key] = case_text(case)
    fig = _plot_plane_lightfields(res)
    cap = ("Flatland lightfields L(x_out, alpha_out) under collimated light at alpha_in = 0 on the Fig. 6 "
           "display (D = 2 cm, Omega_M = 0.2). (a) targets: 1 cm Lambertian planes (S_BRDF = 0.2) at 1 cm "
           "(top) and 1.5 cm (bottom); the band's slope dx/dalpha is the depth. (b) S_M = 0.4: Claim 1 "
           "reproduces both. (c) S_M = 0.3: the 1 cm plane is infeasible; Algorithm 1 keeps the slopes "
           f"in bound and, read off its lightfield, {fig6_verdict(res)} (the paper's Fig. 6c shows a closer plane); "
           "the 1.5 cm plane still fits. Depths are read off each band's centroid slope, which the "
           "position of each facet within its dot biases by about dot/(4 beta). (d) a glossy lobe "
           "(S_BRDF = 0.04) makes the 1 cm plane feasible at S_M = 0.3, but its "
           "band is narrow in alpha (dark from wide angles). Overlays: target green, display red, yellow "
           "where they agree.")
    return Figure(fig, cap, nums)


def plot_paraxial_vs_exact(res: ParaxialVsExact):
    """Fig. 16's overlays: per case, paraxial vs paraxial, exact vs exact, exact target vs paraxial display.

    Parameters
    ----------
    res : ParaxialVsExact

    Returns
    -------
    matplotlib Figure
    """
    fig, axes = plt.subplots(3, len(res.cases), figsize=(3.2 * len(res.cases), 8.5), squeeze=False)
    for k, c in enumerate(res.cases):
        plot_lightfield_overlay(c.target_paraxial, c.display_paraxial, fig, axes[0, k],
                                title=f"{c.key}\nparaxial: target G, display R", key=k == 0)
        plot_lightfield_overlay(c.target_exact, c.display_exact, fig, axes[1, k], title="exact: target G, display R",
                                key=k == 0)
        plot_lightfield_overlay(c.target_exact, c.display_paraxial, fig, axes[2, k],
                                title="exact target G, paraxial display R", key=k == 0)
    suptitle(fig, "Paraxial vs exact ray tracing: lightfields of plane targets (green) and their displays (red), "
                 "yellow where they agree", fontsize=10)
    fig.subplots_adjust(hspace=0.55, wspace=0.45, top=0.9)  # room for the two-line titles and the y labels
    return fig


def present_paraxial_vs_exact(res: ParaxialVsExact) -> Figure:
    """Fig. 16: the overlays and the RMS divergence of the same rays through target and display.

    Parameters
    ----------
    res : ParaxialVsExact

    Returns
    -------
    Figure
    """
    nums = {}
    for c in res.cases:
        r = c.divergence
        nums[c.key] = (f"RMS alpha_out display - target: paraxial {r['paraxial_rms_dalpha']:.2e}, exact "
                       f"{r['exact_rms_dalpha']:.2e}; RMS x_out: paraxial {r['paraxial_rms_dx_um']:.2f} um, "
                       f"exact {r['exact_rms_dx_um']:.2f} um")
    nums["compute time"] = f"{res.seconds:.1f} s"
    cap = ("Plane targets on the synthetic display (D = 2 cm) at several depths (left columns) and, at "
           "0.95 D, for tilted illumination (right columns); rows: paraxial target vs paraxial display, "
           "exact vs exact, exact target vs paraxial display (target green, display red, yellow where they "
           "agree). Close to the back layer the layers are nearly flat and exact tracing agrees with the "
           "paraxial design; deeper planes and steeper light need larger angles and the display drifts "
           "from the target. Numbers: the same rays through target and display (mirror planes).")
    return Figure(plot_paraxial_vs_exact(res), cap, nums)


def write_paraxial_vs_exact(res: ParaxialVsExact, out: Path) -> dict:
    """Write ``paraxial-vs-exact.png`` into ``out``; returns each case's ray divergence by key.

    Parameters
    ----------
    res : ParaxialVsExact
    out : Path
        Existing folder.

    Returns
    -------
    dict
        ``key -> ray divergence`` (:func:`passive3d.experiments.lightfields.ray_divergence`).
    """
    save_figure(plot_paraxial_vs_exact(res), out / "paraxial-vs-exact.png")
    return {c.key: c.divergence for c in res.cases}


def write_lightfield_pairs(pairs: tuple[LightfieldPair, ...], out: Path) -> dict:
    """Write ``lightfield.png`` (target green, display red per incidence) into ``out``.

    Parameters
    ----------
    pairs : tuple of LightfieldPair
    out : Path
        Existing folder.

    Returns
    -------
    dict
        ``lightfield_rel_l1_alpha_<α_in>`` per incidence.
    """
    fig, axes = plt.subplots(1, len(pairs), figsize=(4.5 * len(pairs) + 1, 3.8), squeeze=False,
                             constrained_layout=True)
    for p, ax in zip(pairs, axes[0]):
        plot_lightfield_overlay(p.target, p.display, fig, ax,
                                title=f"α_in = {p.alpha_in:g}: rel. L1 {p.rel_l1:.3f}")
    suptitle(fig, "Flatland lightfield of the centre row: target green, display red, yellow where they agree",
                 fontsize=10)
    save_figure(fig, out / "lightfield.png")
    return {f"lightfield_rel_l1_alpha_{p.alpha_in:g}": p.rel_l1 for p in pairs}
