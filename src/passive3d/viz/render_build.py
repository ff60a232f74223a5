"""Build the renderer's figures and animations for a design (used by ``passive3d figure``)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

import numpy as np

from ..brdf import isotropic
from ..design.basrelief import claim1
from ..design.core import Design
from ..geometry import DisplayGeometry
from ..grid import Grid
from ..metrics import disparity, rel_l1
from ..render import (CollimatedLight, OrthographicCamera, PointLight, Sampling, image, lightfield)
from ..scene import make_scene
from ..io import save_figure
from .render_figures import (VIDEO_FORMATS, plot_lighting_grid, plot_lightfield_overlay, plot_parallax,
                             plot_row, save_animation)

Progress = Callable[[int], None] | None
#: Animations are written in every one of these formats (GIF for pages, MP4 for players).
DEFAULT_VIDEOS = VIDEO_FORMATS


def _tick(progress: Progress) -> None:
    if progress is not None:
        progress(1)


def _masked_rel_l1(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> float:
    """Relative L1 of ``a`` against ``b`` over ``mask`` (0 where ``b`` is dark there)."""
    den = float(np.abs(b[mask]).sum())
    return float(np.abs(a[mask] - b[mask]).sum() / den) if den > 0 else 0.0


#: Lit frames: those whose target holds at least this fraction of the brightest frame's light.
LIT_FRACTION = 0.05


def lighting_grid(design: Design, out: Path, n: int = 7, sampling: Sampling | None = None,
                  progress: Progress = None, videos: tuple[str, ...] = DEFAULT_VIDEOS) -> dict:
    """Target, SLM-sampled target and display over an n x n grid of lights within ±Ω_M (Fig. 15).

    The camera looks along the axis. The middle block renders
    :func:`passive3d.render.surfaces.sampled_target`, the target as the back
    layer's cells sample it: display and sampled target should agree to the
    estimator's level, display and analytic target differ by what 10 SLM
    cells per dot do to a lobe (the dot-edge slope jump is smeared, the lobe
    narrows to ~0.7 β and peaks). Errors are measured only where the
    target's rays all stay on its surface (``lost == 0``): within the
    camera's blur radius (depth x acceptance) of the target's border the
    target loses rays while the display continues its border dots.
    """
    from ..render.surfaces import sampled_target

    om = design.geometry.angular_range
    ls = np.linspace(-om, om, n)
    cam = OrthographicCamera((0.0, 0.0))
    st = sampled_target(design)
    T, S, Dp, errs = [], [], [], []
    for ly in ls:
        rt, rs, rd = [], [], []
        for lx in ls:
            light = CollimatedLight((float(lx), float(ly)))
            t = image(design, light, cam, side="target", sampling=sampling)
            s = image(st, light, cam, side="target", sampling=sampling)
            d = image(design, light, cam, side="display", sampling=sampling)
            rt.append(t)
            rs.append(s)
            rd.append(d)
            inside = (t.lost == 0) & (s.lost == 0)
            errs.append((float(t.values[inside].sum()), _masked_rel_l1(d.values, t.values, inside),
                         _masked_rel_l1(d.values, s.values, inside), rel_l1(d, t) if t.values.sum() > 0 else 0.0))
            _tick(progress)
        T.append(rt)
        S.append(rs)
        Dp.append(rd)
    fig, ax = plot_lighting_grid(T, Dp, np.stack(np.meshgrid(ls, ls), -1), sampled=S)
    save_figure(fig, out / "lighting-grid.png")
    sweep = [np.concatenate([t.values, d.values], axis=1) for row_t, row_d in zip(T, Dp)
             for t, d in zip(row_t, row_d)]
    for fmt in videos:
        save_animation(sweep, out / f"light-sweep.{fmt}")
    top = max(e[0] for e in errs)
    lit = [e for e in errs if top > 0 and e[0] >= LIT_FRACTION * top]

    def med(k: int) -> float | None:
        return float(np.median([e[k] for e in lit])) if lit else None
    return {"lighting_grid_rel_l1_median_lit_vs_target": med(1),
            "lighting_grid_rel_l1_median_lit_vs_sampled_target": med(2),
            "lighting_grid_rel_l1_median_lit_unmasked": med(3),
            "lit_frames": len(lit), "frames": len(errs)}


def view_sweep(design: Design, out: Path, n: int = 7, sampling: Sampling | None = None,
               progress: Progress = None) -> dict:
    """Target and display from n view tangents across ±Ω_M in x, light mirrored to keep h = 0 (Fig. 14)."""
    om = design.geometry.angular_range
    vs = np.linspace(-om, om, n)
    T, Dp = [], []
    for v in vs:
        light = CollimatedLight((-float(v), 0.0))
        cam = OrthographicCamera((float(v), 0.0))
        T.append(image(design, light, cam, side="target", sampling=sampling))
        Dp.append(image(design, light, cam, side="display", sampling=sampling))
        _tick(progress)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(2.2 * n, 5))
    labels = [f"v={v:+.3f}" for v in vs]
    plot_row(T, labels, fig, axes[0])
    plot_row(Dp, labels, fig, axes[1])
    axes[0].set_title("target", fontsize=8, pad=12)
    axes[1].set_title("display", fontsize=8, pad=12)
    save_figure(fig, out / "view-sweep.png")
    return {}


def parallax(design: Design, out: Path, sampling: Sampling | None = None, progress: Progress = None) -> dict:
    """Red/cyan fusion of the leftmost and rightmost views (Figs. 9, 14d) with measured disparity (dots)."""
    om = design.geometry.angular_range
    res = {}
    pairs = []
    for side in ("target", "display"):
        views = []
        for v in (-om, om):
            views.append(image(design, CollimatedLight((-v, 0.0)), OrthographicCamera((v, 0.0)), side=side,
                               sampling=sampling))
            _tick(progress)
        pairs.append(tuple(views))
        nx = views[0].values.shape[1]
        res[f"disparity_{side}_dots"] = disparity(views[0].values, views[1].values, max_shift=nx // 2 - 1)
    # a plane at depth c seen from ±Ω shifts by 2 c Ω on the front plane (pixels at z = 0)
    res["disparity_expected_base_plane_dots"] = 2 * design.params.get("c_m", float(design.scene.depth.mean())) \
        * om / design.scene.dot_size
    fig, ax = plot_parallax(pairs, [f"target: disparity {res['disparity_target_dots']:.2f} dots",
                                    f"display: disparity {res['disparity_display_dots']:.2f} dots"])
    save_figure(fig, out / "parallax.png")
    return res


def point_source(design: Design, out: Path, heights=(5e-3, 10e-3, 20e-3, 40e-3, 80e-3),
                 sampling: Sampling | None = None, progress: Progress = None,
                 videos: tuple[str, ...] = DEFAULT_VIDEOS) -> dict:
    """A point source moving in height above the centre (Fig. 11); frames normalised each."""
    cam = OrthographicCamera((0.0, 0.0))
    frames, T, Dp = [], [], []
    for h in heights:
        light = PointLight((0.0, 0.0, -float(h)), radius=0.05 * h)
        t = image(design, light, cam, side="target", sampling=sampling)
        d = image(design, light, cam, side="display", sampling=sampling)
        T.append(t)
        Dp.append(d)
        frames.append(np.concatenate([t.values / max(t.values.max(), 1e-12),
                                      d.values / max(d.values.max(), 1e-12)], axis=1))
        _tick(progress)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(2.2 * len(heights), 5))
    labels = [f"h={h * 1e3:g} mm" for h in heights]
    for row, ims in zip(axes, (T, Dp)):
        normed = [type(im)(im.values / max(im.values.max(), 1e-12), im.grid, im.lost, im.missed, im.side,
                           im.optics, im.light, im.camera, im.sampling) for im in ims]
        plot_row(normed, labels, fig, row, vmax=1.0)
    axes[0].set_title("target (each image normalised)", fontsize=8, pad=12)
    axes[1].set_title("display", fontsize=8, pad=12)
    save_figure(fig, out / "point-source.png")
    for fmt in videos:
        save_animation(frames, out / f"point-source.{fmt}", normalise="each")
    return {}


def lightfield_figure(design: Design, out: Path, alphas=(0.0,), progress: Progress = None) -> dict:
    """Flatland lightfields of target (green) and display (red) through the scene's middle row (Fig. 6)."""
    import matplotlib.pyplot as plt

    om = design.geometry.angular_range
    fig, axes = plt.subplots(1, len(alphas), figsize=(4.5 * len(alphas), 3.4), squeeze=False)
    res = {}
    for a, ax in zip(alphas, axes[0]):
        kw = dict(a_range=(-2.5 * om + a, 2.5 * om + a), bins=(240, 160), rays_per_bin=40)
        t = lightfield(design, a, side="target", **kw)
        d = lightfield(design, a, side="display", **kw)
        res[f"lightfield_rel_l1_alpha_{a:g}"] = rel_l1(d.values, t.values)
        plot_lightfield_overlay(t, d, fig, ax, title=f"α_in = {a:g}: target green, display red")
        _tick(progress)
    save_figure(fig, out / "lightfield.png")
    return res


#: Flatland layer sampling for the plane studies: 5 um cells (20 per 0.1 mm dot)
#: over 40 mm, so the copied bumps are resolved and no ray leaves the layers
#: for lack of width; the slope bound is the geometry's, unchanged.
PLANE_LAYER_PITCH = 5e-6
PLANE_LAYER_WIDTH = 40e-3


def plane_design(depth: float, geometry: DisplayGeometry, width: float = 10e-3, beta: float = 0.1,
                 dot: float = 0.1e-3) -> Design:
    """A flatland plane target of ``width`` at ``depth`` with a uniform lobe, designed by Claim 1."""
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
    """
    from ..optics.paraxial import Rays
    from ..render.lightfield import forward_rays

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


def paraxial_vs_exact(geometry: DisplayGeometry, out: Path, depths=None, angles_deg=(0.0, 10.0, 20.0, 30.0),
                      progress: Progress = None) -> dict:
    """Appendix B / Fig. 16: plane targets at several depths and light angles, paraxial and exact.

    Returns the relative L1 divergence of each lightfield from the exact target's lightfield.
    """
    import matplotlib.pyplot as plt

    D = geometry.layer_distance
    depths = depths or (0.95 * D, 0.75 * D, 0.5 * D)
    cases = [(c, 0.0) for c in depths] + [(depths[0], a) for a in angles_deg[1:]]
    fig, axes = plt.subplots(3, len(cases), figsize=(3.2 * len(cases), 8.5), squeeze=False)
    res = {}
    for k, (c, ang) in enumerate(cases):
        des = plane_design(c, geometry)
        mirror_des = plane_design(c, geometry, beta=0.0)
        a_in = -math.tan(math.radians(ang))
        kw = dict(a_range=(-0.3 + a_in, 0.3 + a_in), bins=(140, 60), rays_per_bin=400,
                  x_range=(-16e-3, 16e-3))
        tp = lightfield(des, a_in, side="target", optics="paraxial", **kw)
        te = lightfield(des, a_in, side="target", optics="exact", **kw)
        dp = lightfield(des, a_in, side="display", optics="paraxial", **kw)
        de = lightfield(des, a_in, side="display", optics="exact", **kw)
        key = f"c={c * 1e3:.3g}mm,angle={ang:g}deg"
        res[key] = ray_divergence(mirror_des, a_in)
        plot_lightfield_overlay(tp, dp, fig, axes[0, k], title=f"{key}\nparaxial: target G, display R")
        plot_lightfield_overlay(te, de, fig, axes[1, k], title="exact: target G, display R")
        plot_lightfield_overlay(te, dp, fig, axes[2, k], title="exact target G, paraxial display R")
        _tick(progress)
    fig.subplots_adjust(hspace=0.55, wspace=0.45)  # room for the two-line titles and the y labels
    save_figure(fig, out / "paraxial-vs-exact.png")
    return res
