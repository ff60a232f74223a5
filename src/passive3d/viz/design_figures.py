"""Figures of designs: target, front and back layer maps and centre-line profiles (Fig. 3)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ..design.core import Design
from ..design.feasibility import SlopeReport
from ..scene import target_height
from .render_figures import suptitle


def _um(a: np.ndarray) -> np.ndarray:
    return a * 1e6


def plot_design_row(design: Design, axes, title: str = "") -> tuple:
    """One Fig.-3 row: target, front layer, back layer, back minus its parabola (maps), centre-line profiles.

    Heights are shown relative to each layer's mean (the target and the copy relative to their
    median), in µm.
    """
    scene = design.scene
    tgt = target_height(scene)
    panels = [
        (tgt - np.median(tgt), scene.grid, f"target z^v - c (c = {design.params.get('c_m', np.nan) * 1e3:.1f} mm)"),
        (design.front.height - design.front.height.mean(), design.front.grid, "front layer z1 (lens)"),
        (design.back.height - design.back.height.mean(), design.back.grid, "back layer z2 (mirror + copy)"),
    ]
    p2 = float(design.params.get("p2_per_m", 0.0))
    t2 = design.params.get("t2", [0.0, 0.0])
    if p2 or any(t2):
        X, Y = design.back.grid.mesh()
        copy = design.back.height - (-0.5 * p2 * (X * X + Y * Y) - t2[0] * X - t2[1] * Y)
        panels.append((copy - np.median(copy), design.back.grid, "back layer minus its parabola (scaled copy)"))
    for ax, (h, g, name) in zip(axes[:len(panels)], panels):
        l, r, b, t = g.extent
        im = ax.imshow(_um(h), extent=(l * 1e3, r * 1e3, b * 1e3, t * 1e3), cmap="gray", aspect="equal")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("x (mm)", fontsize=8)
        ax.set_ylabel("y (mm)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.figure.colorbar(im, ax=ax, fraction=0.035, pad=0.02, label="height (µm)")
    ax = axes[-1]
    for h, g, name, style in ((panels[0][0], scene.grid, "target", "k-"),
                              (panels[1][0], design.front.grid, "front", "b-"),
                              (panels[2][0], design.back.grid, "back", "r-")):
        row = h[h.shape[0] // 2]
        ax.plot(g.x * 1e3, _um(row), style, lw=0.8, label=name)
    ax.set_title("centre-line profiles (y = 0)", fontsize=9)
    ax.set_xlabel("x (mm)", fontsize=8)
    ax.set_ylabel("height (µm)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.legend(fontsize=7)
    if title:
        axes[0].set_ylabel(title + "\ny (mm)", fontsize=9)
    return axes[0].figure, axes


def plot_fig3(designs: list[Design], labels: list[str]) -> tuple:
    """Fig. 3: one row per design (e.g. target in front of / behind the back layer)."""
    fig, axes = plt.subplots(len(designs), 5, figsize=(21, 3.6 * len(designs) + 0.5), squeeze=False)
    for row, d, lab in zip(axes, designs, labels):
        plot_design_row(d, row, lab)
    g = designs[0].geometry
    suptitle(fig, f"Claim 1 layers ({', '.join(sorted({d.method for d in designs}))}): target, front and back "
                 f"layer heights (µm, offsets removed), D = {g.layer_distance * 1e3:.4g} mm",
                 fontsize=11)
    fig.tight_layout()
    return fig, axes


def plot_slope_maps(design: Design, report: SlopeReport, name: str | None = None) -> tuple:
    """Slope magnitude of both layers against each layer's own bound, with the bound's excess outlined in red.

    Each layer is judged against the slope report's bound (the front SLM's ``front_slope_bound``,
    2 S_M, and the back layer's S_M), marked on its colour bar; the red outline is where the report finds the bound exceeded
    inside the layer's active window. ``name`` heads the title (default the scene's name).
    """
    from matplotlib.lines import Line2D

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, layer, lr in ((axes[0], design.front, report.front), (axes[1], design.back, report.back)):
        sx, sy = layer.slopes()
        mag = np.maximum(np.abs(sx), np.abs(sy))
        bound = max(lr.x.bound, lr.y.bound)
        l, r, b, t = layer.grid.extent
        im = ax.imshow(mag, extent=(l * 1e3, r * 1e3, b * 1e3, t * 1e3), cmap="viridis",
                       vmin=0, vmax=max(bound * 1.2, float(mag.max())))
        worst = max(lr.x.max_abs, lr.y.max_abs)
        if lr.over_map.any():
            ax.contour(layer.grid.x * 1e3, layer.grid.y * 1e3, lr.over_map.astype(float), levels=[0.5],
                       colors="red", linewidths=0.8)
            ax.legend([Line2D([], [], color="red", lw=0.8)], ["over the bound (active window)"],
                      loc="upper right", fontsize=7, framealpha=0.8)
        ax.set_title(f"{lr.name} layer: max {worst:.4f} in its window vs bound {bound:.4f} "
                     f"[{'ok' if lr.ok else 'OVER'}]", fontsize=9)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        cb = fig.colorbar(im, ax=ax, fraction=0.035, label="slope max(|dz/dx|, |dz/dy|); red line: bound")
        cb.ax.axhline(bound, color="red", lw=1.5)
    verdict = "feasible" if report.feasible else "INFEASIBLE"
    suptitle(fig, f"{name or design.scene.name}: slopes of the {design.method} layers against their bounds "
                 f"(front {design.geometry.front_slope_bound:.4g}, back S_M = {design.geometry.slope_bound:.4g}) "
                 f"- {verdict}", fontsize=10)
    fig.tight_layout()
    return fig, axes
