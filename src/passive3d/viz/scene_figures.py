"""Preview figures of scenes: depth, materials, BRDF lobes and a feasibility verdict.

:func:`scene_verdict` answers "can this display show this scene?" twice:
from Claim 2 (the plane-depth interval for the scene's width and widest
BRDF, ERRATA 3-4) and, where the scene's design method is installed, from
the slope report of an actual design. :func:`plot_scene_preview` draws the
four panels and the verdict.
"""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Rectangle

from ..design.feasibility import DepthInterval, SlopeReport, depth_interval, slope_report
from ..design.methods import METHODS
from ..geometry import DisplayGeometry
from ..scene import Scene

#: Relative depth variation up to which a scene counts as a bas-relief
#: (Claim 1 applies); the same rule as the design command's ``auto``.
BAS_RELIEF_RELATIVE = 0.02


@dataclass(frozen=True)
class SceneVerdict:
    """Whether a display can show a scene, and why."""

    method: str
    interval: DepthInterval
    width: float
    brdf_slope: float
    claim2_ok: bool
    report: SlopeReport | None
    note: str

    @property
    def feasible(self) -> bool:
        """The design's verdict where a design was made, Claim 2's otherwise."""
        return self.report.feasible if self.report is not None else self.claim2_ok

    def lines(self) -> list[str]:
        """The check as text lines: the verdict, Claim 2's interval and the design's slope summary."""
        basis = ("from the design's slope report" if self.report is not None
                 else "Claim 2 guide only, no design made")
        out = [f"verdict: {'FEASIBLE' if self.feasible else 'NOT FEASIBLE'} ({basis})",
               f"Claim 2: a {self.width * 1e3:.3g} mm plane with S_BRDF {self.brdf_slope:.3g} fits at "
               f"depths {self.interval}: scene {'inside' if self.claim2_ok else 'OUTSIDE'}"]
        if self.report is not None:
            out.append(f"{self.method}: " + self.report.summary().splitlines()[0])
            for lr in (self.report.front, self.report.back):
                worst = max(lr.x.max_abs, lr.y.max_abs)
                out.append(f"  {lr.name} layer max |slope| {worst:.4g} of {lr.x.bound:.4g}")
        if self.note:
            out.append(self.note)
        return out


def default_method(scene: Scene) -> str:
    """Claim 1 for bas-reliefs (relief <= 2 % of the depth), Algorithm 1 otherwise."""
    lo, hi = scene.depth_range
    return "claim1" if hi - lo <= BAS_RELIEF_RELATIVE * lo else "algorithm1"


def scene_verdict(scene: Scene, geometry: DisplayGeometry, method: str | None = None,
                  design: bool = True) -> SceneVerdict:
    """Claim 2 check and (if the method is installed and ``design``) a designed slope report."""
    D, S = geometry.layer_distance, geometry.slope_bound
    x0, x1, y0, y1 = scene.footprint
    width = max(x1 - x0, y1 - y0)
    sb = scene.max_bump_slope()
    iv = depth_interval(D, width, S, sb)
    lo, hi = scene.depth_range
    ok2 = (not iv.empty) and iv.lo <= lo and hi <= iv.hi
    method = method or default_method(scene)
    report = None
    note = ""
    if design and method in METHODS:
        report = slope_report(METHODS[method](scene, geometry))
    elif design:
        note = (f"design method {method!r} is not installed (have: {', '.join(sorted(METHODS))}); "
                "verdict from Claim 2 only")
    return SceneVerdict(method, iv, width, sb, ok2, report, note)


def _mm_extent(grid) -> tuple[float, float, float, float]:
    l, r, b, t = grid.extent
    return (l * 1e3, r * 1e3, b * 1e3, t * 1e3)


def plot_depth(scene: Scene, fig, ax) -> tuple:
    """Depth z^v of the smooth target; nearer is brighter.

    A bas-relief (depth variation under 0.1 mm) is shown as its relief in um
    toward the viewer, measured from the farthest depth.
    """
    lo, hi = scene.depth_range
    if hi - lo < 1e-4:
        im = ax.imshow((hi - scene.depth) * 1e6, extent=_mm_extent(scene.grid), cmap="viridis", aspect="equal")
        fig.colorbar(im, ax=ax, label=f"relief toward the viewer from {hi * 1e3:.4g} mm (um)", shrink=0.85)
        ax.set_title(f"depth {lo * 1e3:.5g}-{hi * 1e3:.5g} mm (relief {(hi - lo) * 1e6:.3g} um)")
    else:
        im = ax.imshow(scene.depth * 1e3, extent=_mm_extent(scene.grid), cmap="viridis_r", aspect="equal")
        fig.colorbar(im, ax=ax, label="depth z^v (mm), bright = near", shrink=0.85)
        ax.set_title(f"depth {lo * 1e3:.4g}-{hi * 1e3:.4g} mm")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    return fig, ax


def _brdf_colors(n: int) -> np.ndarray:
    return plt.get_cmap("tab10")(np.arange(n) % 10)


def plot_materials(scene: Scene, fig, ax) -> tuple:
    """Material map: one colour per BRDF of the table, with a legend."""
    colors = _brdf_colors(len(scene.brdfs))
    rgb = colors[scene.materials][..., :3]
    ax.imshow(rgb, extent=_mm_extent(scene.dot_grid), aspect="equal", interpolation="nearest")
    used = np.bincount(scene.materials.ravel(), minlength=len(scene.brdfs))
    handles = [Rectangle((0, 0), 1, 1, color=colors[k]) for k in range(len(scene.brdfs))]
    labels = [f"{b.name} ({100 * used[k] / scene.materials.size:.0f} %)" for k, b in enumerate(scene.brdfs)]
    ax.legend(handles, labels, loc="upper right", fontsize=7, framealpha=0.8)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ny, nx = scene.materials.shape
    ax.set_title(f"materials: {ny}x{nx} dots of {scene.dot_size * 1e6:.4g} um")
    return fig, ax


def plot_lobes(scene: Scene, geometry: DisplayGeometry, fig, ax) -> tuple:
    """Half-vector lobes: each BRDF's facet-slope support [-βx, βx] x [-βy, βy].

    The dashed square is the visible window |h| <= Ω_M; the dotted one the
    slope bound S_M. A mirror is a point at the origin.
    """
    colors = _brdf_colors(len(scene.brdfs))
    om = geometry.angular_range
    S = geometry.slope_bound
    lim = 1.15 * max(om, S, *(max(b.beta_x, b.beta_y) for b in scene.brdfs))
    ax.add_patch(Rectangle((-om, -om), 2 * om, 2 * om, fill=False, ls="--", color="k", lw=1,
                           label=f"visible |h| <= Omega_M = {om:.3g}"))
    ax.add_patch(Rectangle((-S, -S), 2 * S, 2 * S, fill=False, ls=":", color="gray", lw=1,
                           label=f"slope bound S_M = {S:.3g}"))
    for k, b in enumerate(scene.brdfs):
        if b.is_mirror:
            ax.plot([0], [0], "o", color=colors[k], ms=7, label=f"{b.name}: mirror")
            continue
        bx, by = max(b.beta_x, lim * 4e-3), max(b.beta_y, lim * 4e-3)
        ax.add_patch(Rectangle((-bx, -by), 2 * bx, 2 * by, color=colors[k], alpha=0.35,
                               label=f"{b.name}: {b.lobe} {b.beta_x:.3g} x {b.beta_y:.3g}"))
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("half-vector h_x")
    ax.set_ylabel("half-vector h_y")
    ax.set_title("BRDF lobes (facet slopes)")
    ax.legend(fontsize=7, loc="upper left", framealpha=0.8)
    return fig, ax


def plot_verdict(verdict: SceneVerdict, notes: list[str], fig, ax) -> tuple:
    """Text panel: the verdict and the loading notes."""
    ax.axis("off")
    color = ("tab:red" if not verdict.feasible else
             "tab:green" if verdict.report is not None else "tab:orange")
    lines = verdict.lines()
    ax.text(0.0, 1.0, lines[0], transform=ax.transAxes, va="top", fontsize=10, color=color, weight="bold")
    body = lines[1:] + [""] + notes
    wrapped: list[str] = []
    for line in body:
        while len(line) > 78:
            cut = line.rfind(" ", 0, 78)
            cut = 78 if cut <= 0 else cut
            wrapped.append(line[:cut])
            line = "    " + line[cut:].lstrip()
        wrapped.append(line)
    ax.text(0.0, 0.9, "\n".join(wrapped), transform=ax.transAxes, va="top", fontsize=7, family="monospace")
    return fig, ax


def plot_scene_preview(scene: Scene, geometry: DisplayGeometry, verdict: SceneVerdict,
                       notes: list[str] | tuple[str, ...] = (), fig=None, axes=None) -> tuple:
    """Four panels: depth, materials, BRDF lobes and the verdict. Returns ``(fig, axes)``."""
    if fig is None or axes is None:
        fig, axes = plt.subplots(2, 2, figsize=(13, 9), constrained_layout=True)
    axes = np.asarray(axes).ravel()
    plot_depth(scene, fig, axes[0])
    plot_materials(scene, fig, axes[1])
    plot_lobes(scene, geometry, fig, axes[2])
    plot_verdict(verdict, list(notes), fig, axes[3])
    D = geometry.layer_distance
    fig.suptitle(f"{scene.name}: {scene.description}\ndisplay D = {D * 1e3:.4g} mm, "
                 f"S_M = {geometry.slope_bound:.4g}, Omega_M = {geometry.angular_range:.4g}", fontsize=10)
    return fig, axes


#: Resolution of the scene preview (dots per inch).
PREVIEW_DPI = 110

