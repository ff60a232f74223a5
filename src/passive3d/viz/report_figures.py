"""Figure builders of the HTML report (``passive3d report``).

Each builder returns a :class:`Figure` (a matplotlib figure, a caption and
the measured numbers shown beside it) or raises :class:`Unavailable` when
the part of passive3d it needs is not present in this build.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


class Unavailable(Exception):
    """The section needs a part of passive3d that this build lacks (the reason is the message)."""


@dataclass
class Figure:
    """One report figure: the plot, its caption and measured numbers (label -> text)."""

    fig: object
    caption: str
    numbers: dict = field(default_factory=dict)


def _import(what: str, module: str):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise Unavailable(f"{what} needs {module} ({exc})") from None


def fig3_claim1(cache: dict) -> Figure:
    """Fig. 3: Claim 1 layers for the bas-relief rabbit in front of and behind the back layer."""
    gallery = _import("Fig. 3", "passive3d.scene.gallery")
    basrelief = _import("Fig. 3", "passive3d.design.basrelief")
    figs = _import("Fig. 3", "passive3d.viz.design_figures")
    feas = _import("Fig. 3", "passive3d.design.feasibility")
    designs, numbers = [], {}
    for name in ("bunny-front", "bunny-behind"):
        scene, geo = gallery.load(name)
        t0 = time.perf_counter()
        d = basrelief.claim1(scene, geo)
        dt = time.perf_counter() - t0
        cache[name] = d
        designs.append(d)
        rep = feas.slope_report(d)
        p = d.params
        numbers[name] = (f"c = {p['c_m'] * 1e3:.1f} mm, p1 = {p['p1_per_m']:+.3f} 1/m "
                         f"({'positive' if p['p1_per_m'] > 0 else 'negative'} lens), "
                         f"p2 = {p['p2_per_m']:+.3f} 1/m; max |slope| front "
                         f"{max(rep.front.x.max_abs, rep.front.y.max_abs):.4f}, back "
                         f"{max(rep.back.x.max_abs, rep.back.y.max_abs):.4f} vs S_M {geo.slope_bound:.4f}; "
                         f"design {dt:.2f} s")
    fig, _ = figs.plot_fig3(designs, ["rabbit in front (c < D)", "rabbit behind (c > D)"])
    cap = ("Claim 1 for a bas-relief rabbit 2 mm in front of (top) and behind (bottom) the back layer "
           "(D = 35 mm). In front the lens is negative and the copied rabbit on the back layer is "
           "magnified; behind, the lens is positive and the copy shrinks (Eq. 5, factor D/c).")
    return Figure(fig, cap, numbers)


def claim2_depths(cache: dict) -> Figure:
    """Sec. 6.2 / Fig. 5-6: Claim 2's feasible depths against the slope budget."""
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


def fig12_rendering(cache: dict) -> Figure:
    """Fig. 12 analogue: target and display of the rabbit under moving collimated light."""
    render = _import("Fig. 12", "passive3d.render.image")
    lights = _import("Fig. 12", "passive3d.render.lights")
    cams = _import("Fig. 12", "passive3d.render.cameras")
    est = _import("Fig. 12", "passive3d.render.estimator")
    design = cache.get("bunny-front")
    if design is None:
        gallery = _import("Fig. 12", "passive3d.scene.gallery")
        basrelief = _import("Fig. 12", "passive3d.design.basrelief")
        design = basrelief.claim1(*gallery.load("bunny-front"))
    om = design.geometry.angular_range
    dirs = [(-0.5 * om, 0.0), (0.0, 0.0), (0.5 * om, 0.0), (0.0, 0.5 * om)]
    sampling = est.Sampling(3, 2)
    fig, axes = plt.subplots(2, len(dirs), figsize=(3.2 * len(dirs), 5.2))
    errs, secs = [], 0.0
    cam = cams.OrthographicCamera((0.0, 0.0))
    for j, l in enumerate(dirs):
        t, d = render.pair(design, lights.CollimatedLight(l), cam, sampling=sampling)
        secs += t.seconds + d.seconds
        inside = t.lost < 1.0
        errs.append(float(np.sqrt(np.mean((t.values[inside] - d.values[inside]) ** 2))))
        vmax = max(t.values.max(), d.values.max(), 1e-9)
        for i, im in enumerate((t, d)):
            axes[i, j].imshow(im.values, cmap="gray", vmin=0, vmax=vmax, extent=[v * 1e3 for v in im.grid.extent])
            axes[i, j].set_xticks([])
            axes[i, j].set_yticks([])
        axes[0, j].set_title(f"light l = ({l[0]:+.3f}, {l[1]:+.3f})", fontsize=9)
    axes[0, 0].set_ylabel("target")
    axes[1, 0].set_ylabel("display")
    fig.tight_layout()
    cap = ("Bas-relief rabbit (mirror rabbit on a glossy plane, c = 33 mm) seen along the axis under a "
           "collimated light moving across the angular range: target (top) and Claim 1 display (bottom), "
           "paraxial rendering, 36 rays per dot.")
    nums = {"RMS target - display per light": ", ".join(f"{e:.4f}" for e in errs),
            "render time (8 images)": f"{secs:.1f} s"}
    return Figure(fig, cap, nums)


def fig17_wave(cache: dict) -> Figure:
    """Fig. 17: geometric vs wave-optics lightfields of an SLM surface."""
    wave = _import("Fig. 17", "passive3d.wave.fig17")
    figs = _import("Fig. 17", "passive3d.viz.wave_figures")
    run = getattr(wave, "run_fig17", None) or getattr(wave, "fig17", None)
    if run is None:
        raise Unavailable("passive3d.wave.fig17 has no run_fig17()/fig17() entry point yet")
    t0 = time.perf_counter()
    result = run()
    dt = time.perf_counter() - t0
    fig, _ = figs.plot_fig17(result)
    return Figure(fig, "Geometric (top) against wave-optics (below) lightfields of SLM-realised surfaces.",
                  {"compute time": f"{dt:.1f} s"})
