"""Presenters of the parallax figures: Fig. 9, Fig. 14 and ``passive3d figure parallax`` / ``view-sweep``."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ...experiments.parallax import BorderDisparity, Parallax, RegionDisparity, StepParallax, SurfaceParallax, ViewSweep  # noqa: E402
from ...io import save_figure  # noqa: E402
from ..render_figures import (  # noqa: E402
    plot_parallax,
    plot_row,
    suptitle,  # noqa: E402
)
from .common import RADIANCE, ROW_TITLE_PAD, Figure, add_renderer_notes, design_note, err_text, with_sentence  # noqa: E402


def region_text(r: RegionDisparity) -> str:
    """One region's expected and measured disparity as the report's table shows it."""
    txt = [f"{v:+.2f}" if good else f"no match within +-{r.window:g}"
           for v, good in ((r.target, r.target_found), (r.display, r.display_found))]
    ratio = (f"{r.display / r.target:.2f}" if r.target_found and r.display_found and abs(r.target) > 1e-9
             else "n/a")
    return (f"{r.label} (mean depth {r.depth * 1e3:.2f} mm): expected {r.expected:+.2f}, target {txt[0]}, "
            f"display {txt[1]} dots (display/target {ratio})")


def present_surface_parallax(res: SurfaceParallax) -> Figure:
    """Fig. 9: red/cyan fusions of the ``±Ω_M`` views of each synthetic surface, with disparities.

    Parameters
    ----------
    res : SurfaceParallax

    Returns
    -------
    Figure
    """
    n = len(res.scenes)
    fig, axes = plt.subplots(2, n, figsize=(4.8 * n, 8), squeeze=False)
    nums = {}
    for j, sp in enumerate(res.scenes):
        nums[f"{sp.name}: disparity, camera focused at {sp.focus * 1e3:.2f} mm"] = "; ".join(
            region_text(r) for r in sp.regions)
        plot_parallax([sp.pairs["target"], sp.pairs["display"]], [f"{sp.name}: target", f"{sp.name}: display"],
                      fig, axes[:, j])
    nums["render time"] = f"{res.seconds:.1f} s"
    nums["Algorithm 1 design time"] = design_note(res.design_seconds, res.admm_tol)
    add_renderer_notes(nums, res.notes)
    suptitle(fig, "Fig. 9: the views -+Omega_M fused, red = left view, cyan = right view (light mirrored); "
                 "target above display", fontsize=10)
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
    return Figure(fig, with_sentence(cap, res.renderers), nums)


def border_text(b: BorderDisparity) -> str:
    """One border's expected and measured disparity as the report's table shows it."""
    fmt = [f"{v:+.2f}" if math.isfinite(v) else "no edge found" for v in (b.target, b.display)]
    ratio = (f"{b.display / b.target:.2f}" if math.isfinite(b.target) and math.isfinite(b.display)
             and abs(b.target) > 1e-9 else "n/a")
    return (f"{b.name} (plane at {b.depth * 1e3:.1f} mm): expected {b.expected:+.2f}, target {fmt[0]}, "
            f"display {fmt[1]} (display/target {ratio})")


def _plot_step_parallax(res: StepParallax):
    sw = res.sweep
    fig = plt.figure(figsize=(15, 6.4))
    gs = fig.add_gridspec(2, 3, width_ratios=[2.2, 1, 1])
    a_t, a_d = fig.add_subplot(gs[0, 0]), fig.add_subplot(gs[1, 0])
    labels = [f"v = {v:+.3f}" for v in sw.views]
    vmax = max(max(float(im.values.max()) for im in sw.targets + sw.displays), 1e-12)
    plot_row(sw.targets, labels, fig, a_t, vmax=vmax, cbar=RADIANCE)
    plot_row(sw.displays, [""] * len(sw.views), fig, a_d, vmax=vmax, cbar=RADIANCE)
    a_t.set_title("target, light mirrored (h = 0)", fontsize=8, pad=ROW_TITLE_PAD)
    a_d.set_title("display (Algorithm 1)", fontsize=8, pad=ROW_TITLE_PAD)
    pa = [fig.add_subplot(gs[0, 1:]), fig.add_subplot(gs[1, 1:])]
    plot_parallax([res.pairs["target"], res.pairs["display"]], ["(d) target: red -Omega_M, cyan +Omega_M",
                                                                "(d) display"], fig, pa)
    suptitle(fig, f"Fig. 14: {res.name}, views across the range (light mirrored, h = 0) and the fused extreme "
                 "views", fontsize=10)
    fig.tight_layout()
    return fig


def present_step_parallax(res: StepParallax) -> Figure:
    """Fig. 14: the mirror step's view sweep and the red/cyan parallax of its borders.

    Parameters
    ----------
    res : StepParallax

    Returns
    -------
    Figure
    """
    fig = _plot_step_parallax(res)
    D = res.focus
    nums = {f"disparity of the +-Omega_M views at the step's two borders, camera focused at D = {D * 1e3:g} mm "
            "(dots)": "; ".join(border_text(b) for b in res.borders),
            "rel. L1 display vs target per view": ", ".join(err_text(e) for e in res.sweep.errors),
            "render time": f"{res.seconds:.1f} s",
            "Algorithm 1 design time": design_note(res.design_seconds, res.admm_tol)}
    add_renderer_notes(nums, res.notes)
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
    return Figure(fig, with_sentence(cap, res.renderers), nums)


def write_parallax(res: Parallax, out: Path) -> dict:
    """Write ``parallax.png`` (red/cyan fusions of target and display) into ``out``.

    Parameters
    ----------
    res : Parallax
    out : Path
        Existing folder.

    Returns
    -------
    dict
        ``disparity_target_dots``, ``disparity_display_dots``, ``disparity_expected_base_plane_dots``.
    """
    fig, _ = plot_parallax([res.pairs["target"], res.pairs["display"]],
                           [f"target: disparity {res.target:.2f} dots", f"display: disparity {res.display:.2f} dots"])
    suptitle(fig, f"Parallax of the views -+Omega_M (red left, cyan right), camera focused on the front layer: "
                 f"expected {res.expected:.2f} dots", fontsize=10)
    fig.tight_layout()
    save_figure(fig, out / "parallax.png")
    return {"disparity_target_dots": res.target, "disparity_display_dots": res.display,
            "disparity_expected_base_plane_dots": res.expected}


def write_view_sweep(res: ViewSweep, out: Path) -> dict:
    """Write ``view-sweep.png`` (target row above display row) into ``out``; returns ``{}``.

    Parameters
    ----------
    res : ViewSweep
    out : Path
        Existing folder.

    Returns
    -------
    dict
    """
    fig, axes = plt.subplots(2, 1, figsize=(2.2 * len(res.views) + 1, 5.3))
    labels = [f"v={v:+.3f}" for v in res.views]
    plot_row(res.targets, labels, fig, axes[0], cbar=RADIANCE)
    plot_row(res.displays, labels, fig, axes[1], cbar=RADIANCE)
    axes[0].set_title("target", fontsize=8, pad=12)
    axes[1].set_title("display", fontsize=8, pad=12)
    suptitle(fig, "View sweep: target and display from view tangents v across the range, light mirrored (h = 0)",
                 fontsize=10)
    save_figure(fig, out / "view-sweep.png")
    return {}
