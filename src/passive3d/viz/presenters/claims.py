"""Presenters of the layer-design figures: Fig. 3 (Claim 1), Claim 2's depths, Fig. 5's slopes."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ...experiments.claims import BumpSlopes, Claim1Layers, Claim2Depths, LayerSlopes  # noqa: E402
from ..design_figures import plot_fig3  # noqa: E402
from ..render_figures import suptitle  # noqa: E402
from .common import Figure  # noqa: E402


def layer_text(r: LayerSlopes) -> str:
    """One Claim 1 design's powers, slopes and verdict as the report's table shows them."""
    return (f"c = {r.c * 1e3:.1f} mm, p1 = {r.p1:+.3f} 1/m ({'positive' if r.p1 > 0 else 'negative'} lens), "
            f"p2 = {r.p2:+.3f} 1/m; max |slope| front {r.front_max:.4f}, back {r.back_max:.4f} vs S_M "
            f"{r.slope_bound:.4f} ({'feasible' if r.feasible else 'INFEASIBLE'}); design "
            f"{r.design_seconds:.2f} s")


def present_claim1(res: Claim1Layers) -> Figure:
    """Fig. 3: both rabbits' layers, with their powers, slopes and the Claim 2 interval.

    Parameters
    ----------
    res : Claim1Layers

    Returns
    -------
    Figure
    """
    numbers = {r.name: layer_text(r) for r in res.layers}
    numbers["Claim 2 interval for a plane as wide as the rabbit scene"] = (
        f"W = {res.width * 1e3:.2f} mm, S_BRDF = {res.brdf_slope:.4f}: {res.interval}")
    fig, _ = plot_fig3([r.design for r in res.layers], ["rabbit in front (c < D)", "rabbit behind (c > D)"])
    cap = ("Claim 1 for a bas-relief rabbit 2 mm in front of (top) and behind (bottom) the back layer "
           "(D = 35 mm). In front the lens is negative and the copied rabbit on the back layer is "
           "magnified; behind, the lens is positive and the copy shrinks (Eq. 5, factor D/c). Both "
           "depths lie inside the Claim 2 interval of a plane as wide as the scene.")
    return Figure(fig, cap, numbers)


def present_claim2(res: Claim2Depths) -> Figure:
    """Claim 2 (Sec. 6.2, Fig. 6): the slope each layer needs against depth, and the intervals.

    Parameters
    ----------
    res : Claim2Depths

    Returns
    -------
    Figure
    """
    rows = {case.label: str(case.interval) for case in res.prototype}
    for case in res.fig6:
        rows[case.label] = f"{case.interval}; plane at 1 cm {'feasible' if case.feasible else 'infeasible'}"
    c, D, W, S = res.depths, res.layer_distance, res.width, res.slope_bound
    fig, ax = plt.subplots(figsize=(7, 3.6))
    ax.plot(c * 1e3, res.front_needed, label="front layer (Eq. 9)")
    for sb, ls in ((0.0, "-"), (0.01, "--")):
        ax.plot(c * 1e3, res.back_needed[sb], ls, label=f"back layer, S_BRDF = {sb}")
    ax.axhline(S, color="k", lw=0.8, label=f"slope bound S_M = {S:.4g}")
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


def _plot_bump_slopes(res: BumpSlopes):
    om, S = res.angular_range, res.slope_bound
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.4), sharey=True)
    axes[0].plot(res.x * 1e3, res.target, "k-", lw=0.7)
    axes[0].set_title(f"(a) target slopes, bumps beta = {res.beta:g}", fontsize=9)
    axes[1].plot(res.x * 1e3, res.cropped, "k-", lw=0.7)
    axes[1].set_title(f"(b) cropped to Omega_M = {om:g}", fontsize=9)
    axes[2].plot(res.back_x * 1e3, res.back, "r-", lw=0.7)
    axes[2].set_title(f"(c) back layer slopes (Claim 1, c = {res.depth * 1e3:g} mm, "
                      f"D = {res.layer_distance * 1e3:g} mm)", fontsize=9)
    for ax, name in zip(axes, ("target", "cropped", "back layer")):
        ax.lines[0].set_label(f"{name} slope")
        ax.axhline(om, color="b", ls=":", lw=0.8, label=f"+-Omega_M = {om:g}")
        ax.axhline(-om, color="b", ls=":", lw=0.8)
        ax.axhline(S, color="r", ls="--", lw=0.8, label=f"+-S_M = {S:g}")
        ax.axhline(-S, color="r", ls="--", lw=0.8)
        ax.set_xlabel("x (mm)")
        ax.legend(fontsize=7, loc="best", framealpha=0.8)
    axes[0].set_ylabel("slope dz/dx")
    suptitle(fig, f"Fig. 5: slopes of a plane at {res.depth * 1e3:g} mm with bumps of beta = {res.beta:g}, cropped "
                 f"to Omega_M and on the back layer: max {res.measured:.4f} vs Eq. 8 {res.expected:.4f}, "
                 f"S_M = {S:g}", fontsize=10)
    fig.tight_layout()
    return fig


def present_bump_slopes(res: BumpSlopes) -> Figure:
    """Fig. 5: target slopes with bumps, cropped to Ω_M, and the back layer's, against Eq. 8.

    Parameters
    ----------
    res : BumpSlopes

    Returns
    -------
    Figure
    """
    fig = _plot_bump_slopes(res)
    cap = ("Slopes in flatland of a 1 cm plane at 1.2 cm carrying one uniform-lobe bump per 0.5 mm dot. "
           "(a) The bumps span +-beta = +-0.3, wider than the visible half-vectors. (b) Facets beyond "
           "Omega_M never reflect into the viewing range and are cropped (Fig. 5b). (c) The back layer "
           "holds the cropped bumps scaled by c/D plus the linear ramp of its parabola p2 (Eq. 5), "
           "which pushes it past S_M (dashed) at the edges. Eq. 8 is the bound this reaches "
           "to within one dot's ramp (the largest bump slope sits one dot inside the window's edge).")
    S = res.slope_bound
    nums = {"target max |slope| (bumps)": f"{float(abs(res.target).max()):.4f} (beta = {res.beta:g})",
            "cropped max |slope|": f"{float(abs(res.cropped).max()):.4f} (Omega_M = {res.angular_range:g})",
            "back layer max |slope| in its window": f"{res.measured:.4f}",
            "Eq. 8 with ERRATA 3-4, |D-c|(D/c)W/(2D^2) + (c/D) S_BRDF": f"{res.expected:.4f}",
            "one dot's ramp on the back layer, |p2| (D/c) dot": f"{res.one_dot:.4f}",
            "slope bound S_M": f"{S:g} ({'exceeded' if res.measured > S else 'met'})"}
    return Figure(fig, cap, nums)
