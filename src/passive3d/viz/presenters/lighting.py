"""Presenters of the lighting figures: Figs. 10-13 and 15, ``passive3d figure lighting-grid`` / ``point-source``."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ...experiments.lighting import (  # noqa: E402
    AnisotropicLights,
    CollimatedSweep,
    LightingGrid,
    PointSource,
    RabbitLights,
    lighting_grid_summary,
    lit_frames,
)
from ...io import save_figure  # noqa: E402
from ..render_figures import (  # noqa: E402
    VIDEO_FORMATS,
    plot_lighting_grid,
    plot_row,
    save_animation,
    suptitle,  # noqa: E402
)
from .common import (  # noqa: E402
    RADIANCE,
    ROW_TITLE_PAD,
    Figure,
    add_renderer_notes,
    design_note,
    err_text,
    imshow_mm,
    ratio_text,
    with_sentence,
)


def _plot_collimated_sweep(res: CollimatedSweep):
    n_rows, n = len(res.rows), len(res.rows[0].lights)
    fig, axes = plt.subplots(2 * n_rows, 1, figsize=(2.3 * n, 2.6 * 2 * n_rows), squeeze=False)
    for k, row in enumerate(res.rows):
        labels = [f"l=({lx:+.2f}, {ly:.2f})" for lx, ly in row.lights]
        vmax = max(max(float(im.values.max()) for im in row.targets), 1e-12)  # the target's peak; glints clip
        plot_row(row.targets, labels, fig, axes[2 * k, 0], vmax=vmax, cbar=RADIANCE)
        plot_row(row.displays, [""] * n, fig, axes[2 * k + 1, 0], vmax=vmax, cbar=RADIANCE)
        axes[2 * k, 0].set_title(f"{row.name}: target", fontsize=8, pad=ROW_TITLE_PAD)
        axes[2 * k + 1, 0].set_title(f"{row.name}: display", fontsize=8, pad=ROW_TITLE_PAD)
    suptitle(fig, "Fig. 10: collimated light l = (lx, ly) sweeping in x, camera on the axis; target above display",
                 fontsize=10)
    return fig


def present_collimated_sweep(res: CollimatedSweep) -> Figure:
    """Fig. 10: the synthetic surfaces under a sweep of collimated lights, target rows above display rows.

    Parameters
    ----------
    res : CollimatedSweep

    Returns
    -------
    Figure
    """
    fig = _plot_collimated_sweep(res)
    nums = {}
    for row in res.rows:
        nums[f"{row.name}: rel. L1 display vs target per light"] = ", ".join(err_text(e) for e in row.errors)
        nums[f"{row.name}: mean brightness display / target per light"] = ", ".join(
            ratio_text(r) for r in row.mean_ratios)
    nums["render time"] = f"{res.seconds:.1f} s"
    add_renderer_notes(nums, res.notes)
    fig.tight_layout()
    cap = ("Synthetic surfaces (Algorithm 1) seen along the axis under collimated light sweeping across "
           "the angular range in x: target rows above display rows, one grey scale per scene set by its "
           "brightest target pixel (brighter display pixels clip to white). Shading "
           "and highlights move with the light in the target; the checker of matte (beta = Omega_M) and "
           "glossy (beta = 0.05) dots lights up at different angles. The display keeps the checker and its "
           "switch from glossy (on the axis) to matte (off it) on the step, but as speckle: its back-layer "
           "bumps, 5 x 5 SLM cells per 0.1 mm dot, send glints, so per-pixel errors are of the order of the "
           "signal (rel. L1 ~1) while the mean brightness follows the target (ratios in the table).")
    return Figure(fig, with_sentence(cap, res.renderers), nums)


#: Fig. 11 shows each image over this quantile of its pixels rather than its peak: a few isolated
#: glints on the display (steep back-layer bumps) would otherwise set the scale and leave it black.
FIG11_SHOW_QUANTILE = 0.99


def _over_quantile(ims, q: float):
    return [replace(im, values=im.values / max(float(np.quantile(im.values, q)), 1e-12)) for im in ims]


def present_point_source(res: PointSource) -> Figure:
    """Fig. 11: the point light at each height, each image shown over its own 99 % quantile.

    Parameters
    ----------
    res : PointSource

    Returns
    -------
    Figure
    """
    hs = res.heights
    fig, axes = plt.subplots(2, 1, figsize=(2.6 * len(hs), 5.6), squeeze=False)
    q = f"radiance / image's {FIG11_SHOW_QUANTILE:.0%} quantile"
    plot_row(_over_quantile(res.targets, FIG11_SHOW_QUANTILE), [f"h = {h * 1e3:g} mm" for h in hs], fig,
             axes[0, 0], vmax=1.0, cbar=q)
    plot_row(_over_quantile(res.displays, FIG11_SHOW_QUANTILE), [""] * len(hs), fig, axes[1, 0], vmax=1.0, cbar=q)
    axes[0, 0].set_title(f"{res.name}: target (each image normalised)", fontsize=8, pad=ROW_TITLE_PAD)
    axes[1, 0].set_title("display", fontsize=8, pad=ROW_TITLE_PAD)
    suptitle(fig, "Fig. 11: a point light above the centre at height h; target above display", fontsize=10)
    fig.tight_layout()
    cap = (f"A point light (a small sphere, radius 5 % of its height) above the centre of {res.name} (Algorithm 1), "
           "at increasing heights: close sources light each point from a different angle, so the "
           "brightness varies across the surface: the lit patch of glossy dots grows with the height, in "
           "the display as in the target. Each image is shown over its own "
           f"{FIG11_SHOW_QUANTILE:.0%} quantile (clipped at 1), as the paper normalises each image; a peak "
           "normalisation let one display glint set the scale. The errors compare each image over its "
           "mean: what remains is the display's speckle (as in Fig. 10) and, for low sources, the part of "
           "the surface the light reaches from beyond Omega_M, where the display is not designed to follow.")
    nums = {"rel. L1 of the images, each over its mean, per height": ", ".join(err_text(e) for e in res.errors),
            "fraction of the surface lit from beyond Omega_M (light tangent > Omega_M) per height":
                ", ".join(f"{b:.2f}" for b in res.beyond),
            "mean brightness display / target per height": ", ".join(ratio_text(r) for r in res.mean_ratios),
            "render time": f"{res.seconds:.1f} s"}
    add_renderer_notes(nums, res.notes)
    return Figure(fig, with_sentence(cap, res.renderers), nums)


def write_point_source(res: PointSource, out: Path, videos: tuple[str, ...] = VIDEO_FORMATS) -> dict:
    """Write ``point-source.png`` and its animations (each frame normalised to its maximum) into ``out``.

    Parameters
    ----------
    res : PointSource
    out : Path
        Existing folder.
    videos : tuple of str
        Animation formats (:data:`passive3d.viz.render_figures.VIDEO_FORMATS`).

    Returns
    -------
    dict
        Empty.
    """
    frames = [np.concatenate([t.values / max(t.values.max(), 1e-12), d.values / max(d.values.max(), 1e-12)], axis=1)
              for t, d in zip(res.targets, res.displays)]
    fig, axes = plt.subplots(2, 1, figsize=(2.2 * len(res.heights), 5))
    labels = [f"h={h * 1e3:g} mm" for h in res.heights]
    for row, ims in zip(axes, (res.targets, res.displays)):
        normed = [replace(im, values=im.values / max(im.values.max(), 1e-12)) for im in ims]
        plot_row(normed, labels, fig, row, vmax=1.0, cbar="radiance / image's peak")
    axes[0].set_title("target (each image normalised)", fontsize=8, pad=12)
    axes[1].set_title("display", fontsize=8, pad=12)
    suptitle(fig, f"{res.name}: a point light above the centre at height h", fontsize=10)
    save_figure(fig, out / "point-source.png")
    for fmt in videos:
        save_animation(frames, out / f"point-source.{fmt}", normalise="each")
    return {}


def _plot_rabbit_lights(res: RabbitLights):
    n, m = len(res.names), len(res.lights)
    fig, axes = plt.subplots(2 * n, m, figsize=(3.6 * m, 2.6 * 2 * n + 0.4), squeeze=False, constrained_layout=True)
    for k, name in enumerate(res.names):
        for j, l in enumerate(res.lights):
            t, d = res.targets[k][j], res.displays[k][j]
            vmax = max(t.values.max(), d.values.max(), 1e-9)
            for i, im in enumerate((t, d)):
                shown = imshow_mm(axes[2 * k + i, j], im.values, im.grid, vmax)
            cb = fig.colorbar(shown, ax=axes[2 * k:2 * k + 2, j], fraction=0.04, pad=0.02, shrink=0.8)
            cb.set_label(RADIANCE, fontsize=7)
            cb.ax.tick_params(labelsize=6)
            axes[2 * k, j].set_title(f"{name}: light l = ({l[0]:+.3f}, {l[1]:+.3f})", fontsize=8)
        axes[2 * k, 0].set_ylabel(f"{name} target\ny (mm)", fontsize=8)
        axes[2 * k + 1, 0].set_ylabel("display\ny (mm)", fontsize=8)
    suptitle(fig, "Fig. 12: bas-relief rabbits under a moving collimated light l, camera on the axis; "
                 "target above display, one grey scale per pair", fontsize=10)
    return fig


def present_rabbit_lights(res: RabbitLights) -> Figure:
    """Fig. 12: the rabbits under moving collimated light, with errors and the base plane's parallax.

    Parameters
    ----------
    res : RabbitLights

    Returns
    -------
    Figure
    """
    fig = _plot_rabbit_lights(res)
    nums = {f"{name}: rel. L1 display vs target per light": ", ".join(f"{e:.2e}" for e in errs)
            for name, errs in zip(res.names, res.errors)}
    par = res.parallax
    nums["bunny-front: disparity of the +-Omega_M views (dots)"] = (
        f"target {par.target:.2f}, display {par.display:.2f}, 2 c Omega_M / dot = {par.expected:.2f}")
    nums["render time"] = f"{res.seconds:.1f} s (hit-plane estimator, hit tables included)"
    cap = ("Bas-relief rabbits seen along the axis under a collimated light moving across the angular range: "
           "the mirror rabbit on a glossy plane (c = 33 mm, rows 1-2) and a glossy rabbit (c = 34 mm, rows "
           "3-4), target above display (Claim 1, paraxial rendering). The relief is thin, so it shows no "
           "parallax of its own, but the whole plane shifts between the extreme views by 2 c Omega_M / dot, "
           "in the display as in the target. The errors are largest at l = +-0.02 in x: there the half-vector "
           "(0.01) sits at the edge of the background lobe (beta = 0.007 plus the light's radius), where a "
           "small slope error of the display switches the background on or off.")
    return Figure(fig, with_sentence(cap, res.renderers), nums)


def present_anisotropic_lights(res: AnisotropicLights) -> Figure:
    """Fig. 13: the step edge with anisotropic lobes under horizontal and vertical light.

    Parameters
    ----------
    res : AnisotropicLights

    Returns
    -------
    Figure
    """
    labels = [f"l = ({l[0]:+.3f}, {l[1]:+.3f})" for l in res.lights]
    vmax = max(max(float(im.values.max()) for im in res.targets + res.displays), 1e-12)
    fig, axes = plt.subplots(2, 1, figsize=(11, 5.4), squeeze=False)
    plot_row(res.targets, labels, fig, axes[0, 0], vmax=vmax, cbar=RADIANCE)
    plot_row(res.displays, [""] * len(res.lights), fig, axes[1, 0], vmax=vmax, cbar=RADIANCE)
    axes[0, 0].set_title("target", fontsize=8, pad=ROW_TITLE_PAD)
    axes[1, 0].set_title("display (Algorithm 1)", fontsize=8, pad=ROW_TITLE_PAD)
    suptitle(fig, f"Fig. 13: {res.name} (background lobe along x, logos along y) under horizontal and vertical "
                 "light, camera on the axis", fontsize=10)
    fig.tight_layout()
    nums = {f"{lab}: mean background / logo": f"target {a[0]:.3f} / {a[1]:.3f}, display {b[0]:.3f} / {b[1]:.3f}"
            for lab, a, b in zip(labels, res.target_means, res.display_means)}
    nums["rel. L1 display vs target per light"] = ", ".join(err_text(e) for e in res.errors)
    nums["render time"] = f"{res.seconds:.1f} s"
    add_renderer_notes(nums, res.notes)
    nums["Algorithm 1 design time"] = design_note(res.design_seconds, res.admm_tol)
    cap = ("Step edge (planes at 34 and 36 mm on the prototype, D = 35 mm) with a background lobe "
           f"anisotropic along x (beta {res.beta_major:g} x {res.beta_minor:g}) and logos along y, camera on the "
           f"axis. With the light moved horizontally by |l| = {res.light:.3f} (half-vector {res.light / 2:.4f}, "
           "between the two half-widths) the background is bright and the logos dark; moved vertically, the "
           "reverse, in the display as in the target (means in the table), though the display adds ring-shaped "
           "ripples from its front layer.")
    return Figure(fig, with_sentence(cap, res.renderers), nums)


def present_lighting_grid(res: LightingGrid) -> Figure:
    """Fig. 15: the character on a stage under an n x n grid of lights, target block and display block.

    Parameters
    ----------
    res : LightingGrid

    Returns
    -------
    Figure
    """
    n = len(res.targets)
    fig, ax = plt.subplots(figsize=(13, 6.4))
    plot_lighting_grid(res.targets, res.displays, res.lights, fig, ax)
    suptitle(fig, f"Fig. 15: character on a stage under a {n} x {n} grid of collimated lights", fontsize=10)
    fig.tight_layout()
    lit = [e.rel_l1 for e in lit_frames(res.frames, masked=False)]
    nums = {"median rel. L1 over lit frames (>= 5 % of the brightest)":
            f"{np.median(lit):.3f} over {len(lit)} of {len(res.frames)} frames" if lit else "no lit frame",
            "render time": f"{res.seconds:.1f} s"}
    cap = (f"A rounded character on a stage (bas-relief at 34 mm, Claim 1, prototype) under a {n} x {n} grid "
           "of collimated light directions within +-Omega_M/2, camera on the axis: target (left block) and "
           "display (right block). The glossy body and stage light up where their normals face the "
           "half-vector; the steep stage edges fall outside the range and stay dark, and the mirror eyes and "
           "mouth flash at other lights.")
    return Figure(fig, with_sentence(cap, res.renderers), nums)


def write_lighting_grid(res: LightingGrid, out: Path, videos: tuple[str, ...] = VIDEO_FORMATS) -> dict:
    """Write ``lighting-grid.png`` and the light-sweep animations into ``out``.

    Parameters
    ----------
    res : LightingGrid
        With its SLM-sampled target, if rendered.
    out : Path
        Existing folder.
    videos : tuple of str
        Animation formats.

    Returns
    -------
    dict
        :func:`passive3d.experiments.lighting.lighting_grid_summary`.
    """
    fig, _ = plot_lighting_grid(res.targets, res.displays, res.lights, sampled=res.sampled)
    save_figure(fig, out / "lighting-grid.png")
    sweep = [np.concatenate([t.values, d.values], axis=1) for row_t, row_d in zip(res.targets, res.displays)
             for t, d in zip(row_t, row_d)]
    for fmt in videos:
        save_animation(sweep, out / f"light-sweep.{fmt}")
    return lighting_grid_summary(res)
