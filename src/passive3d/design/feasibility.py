"""What the display can show: Claim 2's depth interval and slope reports of designs.

Claim 2 (with ERRATA 3-4), for a plane of width W at depth c, BRDF bumps of
largest slope S_BRDF, layers bounded by S_M:

* front layer (a lens of power p1 = (c - D)/(D c)) spans the displayed
  window W at z = 0:                 ``|D - c| W / (2 D c) <= S_front``
* back layer (a mirror of power p2 = (D - c)/D^2 plus the relief scaled by
  c/D) spans the target's image, magnified by D/c (Eq. 33), so its width is
  ``(D/c) W``:     ``|D - c| (D/c) W / (2 D^2) + (c/D) S_BRDF <= S_M``

Both hold on an interval of depths around D, which :func:`depth_interval`
finds from the geometry each layer actually spans.

The front layer is crossed by more than the target's footprint: a ray that
meets a target point at depth z with a tangent within ``±Ω_M`` crosses z = 0
up to ``z Ω_M`` beside it, going in and coming out (:func:`reach_window`). A
design's slope report measures the front layer over that window, against the
front SLM's own bound ``2 S_M = λ/(2Δo)`` (it shows ``2π z1/λ``, ERRATA 7);
:func:`depth_interval` takes the same two as options (the paper's Claim 2 is
the default: width W, bound S_M).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from ..geometry import DisplayGeometry
from ..grid import Cuts, Grid, gradient
from ..scene import Scene
from .core import Design


def reach_window(footprint: tuple[float, float, float, float], depth_max: float,
                 angular_range: float) -> tuple[float, float, float, float]:
    """The part of the front layer crossed by rays that reach the target within the angular range.

    A ray meeting a target point ``P`` at depth ``z <= depth_max`` with
    tangent ``α``, ``|α_x|, |α_y| <= Ω_M``, crosses z = 0 at ``P - z α`` going
    in, and leaves toward ``α_out`` (also within ``±Ω_M`` for a camera in
    the range) through ``P + z α_out``: the footprint grown by
    ``depth_max Ω_M`` on every side.

    Parameters
    ----------
    footprint : (x_min, x_max, y_min, y_max)
        The target's footprint (m).
    depth_max : float
        The target's largest depth (m).
    angular_range : float
        Ω_M, the largest lighting and viewing tangent per axis.

    Returns
    -------
    (x_min, x_max, y_min, y_max) : tuple of float
        The grown window (m).
    """
    g = float(depth_max) * float(angular_range)
    x0, x1, y0, y1 = (float(v) for v in footprint)
    return (x0 - g, x1 + g, y0 - g, y1 + g)



def front_window(scene: Scene, geometry: DisplayGeometry, grid: Grid) -> tuple[float, float, float, float]:
    """The front window of a design: every front cell a ray within ±Ω_M crosses to or from the target.

    Both crossings count; beyond the front layer there is no cell (those rays
    leave its aperture), so the window grows up to the layer's edge and never
    below the scene's footprint.

    Parameters
    ----------
    scene : Scene
        The target (its footprint and deepest depth).
    geometry : DisplayGeometry
        Its angular range Ω_M.
    grid : Grid
        The front layer's grid.

    Returns
    -------
    (x_min, x_max, y_min, y_max)
        The window (m).
    """
    xmin, xmax, ymin, ymax = scene.footprint
    reach = reach_window(scene.footprint, scene.depth_range[1], geometry.angular_range)
    left, right, bottom, top = grid.extent
    return (max(reach[0], min(left, xmin)), min(reach[1], max(right, xmax)),
            max(reach[2], min(top, ymin)), min(reach[3], max(bottom, ymax)))

def front_slope_needed(c: float, D: float, width: float) -> float:
    """Largest front-layer slope a plane at depth ``c`` needs over ``width`` (Eq. 9, |·|)."""
    return abs(D - c) * width / (2.0 * D * c)


def back_slope_needed(c: float, D: float, width: float, brdf_slope: float) -> float:
    """Largest back-layer slope for a plane of target ``width`` at depth ``c`` (Eq. 8, ERRATA 3-4).

    The back layer holds the target's image, of width ``(D/c) W``.
    """
    image_width = (D / c) * width
    return abs(D - c) * image_width / (2.0 * D * D) + (c / D) * brdf_slope


@dataclass(frozen=True)
class DepthInterval:
    """Feasible plane depths ``[lo, hi]`` (m) and which layer limits each end.

    Parameters
    ----------
    lo, hi : float
        Nearest and farthest displayable depth (m); ``hi`` may be inf, both
        NaN when no depth works.
    lo_limited_by, hi_limited_by : {"front", "back", "none"}
        The layer whose slope bound ends the interval at that side
        (``"none"``: the far end is unbounded).
    """

    lo: float
    hi: float
    lo_limited_by: str
    hi_limited_by: str

    @property
    def empty(self) -> bool:
        """Whether no depth is displayable (``lo > hi`` or NaN)."""
        return not (self.lo <= self.hi)

    def __str__(self) -> str:
        if self.empty:
            return "no feasible depth"
        hi = "inf" if math.isinf(self.hi) else f"{self.hi * 1e3:.2f} mm"
        return (f"[{self.lo * 1e3:.2f} mm, {hi}] (near end limited by the {self.lo_limited_by} layer, "
                f"far end by the {self.hi_limited_by} layer)")


def depth_interval(D: float, width: float, slope_bound: float, brdf_slope: float = 0.0,
                   front_slope_bound: float | None = None, angular_range: float = 0.0) -> DepthInterval:
    """Claim 2: the depths c at which a plane of ``width`` W is displayable.

    Parameters
    ----------
    D : float
        Layer distance (m).
    width : float
        Width W of the target plane (m); the front window spans W, the back
        layer the image (D/c) W.
    slope_bound : float
        S_M of the back layer.
    brdf_slope : float
        S_BRDF, the largest slope of the BRDF bumps.
    front_slope_bound : float, optional
        Bound of the front layer (default ``slope_bound``, as in the paper;
        the front SLM's own bound is ``2 S_M``, :attr:`DisplayGeometry.front_slope_bound`).
    angular_range : float
        Ω_M: the front layer then spans the footprint grown by ``c Ω_M`` on
        each side, ``W + 2 c Ω_M`` (:func:`reach_window`); 0 (default): ``W``,
        as in the paper.

    Returns
    -------
    DepthInterval
        Empty (lo > hi) if no depth works, e.g. when ``(D/D) S_BRDF > S_M``.
    """
    Sf = slope_bound if front_slope_bound is None else front_slope_bound

    def margin(c: float) -> tuple[float, float]:
        return (Sf - front_slope_needed(c, D, width + 2.0 * c * angular_range),
                slope_bound - back_slope_needed(c, D, width, brdf_slope))

    def total(c: float) -> float:
        return min(margin(c))

    if total(D) < 0:
        return DepthInterval(math.nan, math.nan, "back", "back")
    # near end: search c in (0, D]
    a = D
    while total(a) >= 0 and a > 1e-9 * D:
        a *= 0.5
    lo = brentq(total, a, D, xtol=1e-15, rtol=1e-13) if total(a) < 0 else a
    # far end: search c in [D, inf)
    b = D
    hi = math.inf
    for _ in range(200):
        b *= 2.0
        if total(b) < 0:
            hi = brentq(total, D, b, xtol=1e-15, rtol=1e-13)
            break
    def limiter(c: float) -> str:
        f, k = margin(c)
        return "front" if f <= k else "back"
    eps = 1e-9 * D
    return DepthInterval(lo, hi, limiter(lo - eps), limiter(hi + eps) if math.isfinite(hi) else "none")


# -- slope reports of designs ------------------------------------------------

#: Relative slack on the slope bound before a slope counts as over it. A
#: design that sits exactly at the bound (an optimiser's active constraint)
#: must pass; 0.1 % of S_M is far below what the SLM's Nyquist limit can
#: resolve (it is not a hard cliff) and above the solvers' tolerances.
SLOPE_TOLERANCE = 1e-3

@dataclass(frozen=True)
class AxisReport:
    """Slope statistics of one layer along one axis, within the layer's active window."""

    max_abs: float
    bound: float
    fraction_over: float
    worst_xy: tuple[float, float]

    @property
    def ok(self) -> bool:
        """Whether the worst slope stays within the bound (with :data:`SLOPE_TOLERANCE` slack)."""
        return self.max_abs <= self.bound * (1 + SLOPE_TOLERANCE)

    @property
    def excess(self) -> float:
        """How far the worst slope exceeds the bound (0 if within)."""
        return max(0.0, self.max_abs - self.bound)


@dataclass(frozen=True)
class LayerReport:
    """Slope report of one layer: per axis, and a map of where the bound is exceeded."""

    name: str
    x: AxisReport
    y: AxisReport
    over_map: np.ndarray = field(repr=False)
    grid: Grid = field(repr=False)
    outside_max_abs: float = 0.0

    @property
    def ok(self) -> bool:
        """Whether both axes stay within the bound."""
        return self.x.ok and self.y.ok


@dataclass(frozen=True)
class SlopeReport:
    """Per-layer slope report of a design, with a verdict and advice.

    Parameters
    ----------
    front, back : LayerReport
        The slope statistics of each layer inside its active window.
    advice : tuple of str
        What to change when the design is infeasible (empty when feasible).
    """

    front: LayerReport
    back: LayerReport
    advice: tuple[str, ...] = ()

    @property
    def feasible(self) -> bool:
        """Whether both layers stay within their slope bounds."""
        return self.front.ok and self.back.ok

    def summary(self) -> str:
        """The report as text: one line per layer and axis, the verdict and the advice."""
        lines = []
        for lr in (self.front, self.back):
            for ax, r in (("x", lr.x), ("y", lr.y)):
                flag = "ok" if r.ok else "OVER"
                lines.append(
                    f"  {lr.name:5s} {ax}: max |slope| {r.max_abs:.5f} vs bound {r.bound:.5f} "
                    f"[{flag}]  over on {100 * r.fraction_over:.3g}% of the active area"
                    + ("" if r.ok else f", worst at x={r.worst_xy[0] * 1e3:+.3f} mm, "
                       f"y={r.worst_xy[1] * 1e3:+.3f} mm, by {r.excess:.5f}")
                )
        verdict = "feasible" if self.feasible else "INFEASIBLE"
        text = f"slope report: {verdict}\n" + "\n".join(lines)
        if not self.feasible and self.advice:
            text += "\n  to fix it:\n" + "\n".join(f"   - {a}" for a in self.advice)
        return text

    def to_json(self) -> dict:
        """The report as a JSON-ready dict (the over-bound maps left out)."""
        def ax(r: AxisReport) -> dict:
            return {"max_abs": r.max_abs, "bound": r.bound, "fraction_over": r.fraction_over,
                    "worst_x_m": r.worst_xy[0], "worst_y_m": r.worst_xy[1], "ok": r.ok}
        return {"feasible": self.feasible,
                "front": {"x": ax(self.front.x), "y": ax(self.front.y)},
                "back": {"x": ax(self.back.x), "y": ax(self.back.y)},
                "advice": list(self.advice)}


def _window_mask(grid: Grid, window) -> np.ndarray:
    X, Y = grid.mesh()
    if window is None:
        return np.ones(grid.shape, dtype=bool)
    x0, x1, y0, y1 = window
    tol = 0.5 * max(grid.pitch)
    return (X >= x0 - tol) & (X <= x1 + tol) & (Y >= y0 - tol) & (Y <= y1 + tol)


def _layer_report(name: str, height: np.ndarray, grid: Grid, window, bound: float, cuts: Cuts | None = None) -> LayerReport:
    sx, sy = gradient(height, grid, cuts)
    mask = _window_mask(grid, window)
    X, Y = grid.mesh()

    def axis(s: np.ndarray) -> AxisReport:
        a = np.where(mask, np.abs(s), 0.0)
        k = int(np.argmax(a))
        over = (a > bound * (1 + SLOPE_TOLERANCE)) & mask
        n = max(int(mask.sum()), 1)
        return AxisReport(float(a.flat[k]), bound, float(over.sum() / n),
                          (float(X.flat[k]), float(Y.flat[k])))

    rx, ry = axis(sx), axis(sy)
    lim = bound * (1 + SLOPE_TOLERANCE)
    over_map = mask & ((np.abs(sx) > lim) | (np.abs(sy) > lim))
    outside = ~mask
    out_max = float(max(np.abs(sx[outside]).max(initial=0.0), np.abs(sy[outside]).max(initial=0.0)))
    return LayerReport(name, rx, ry, over_map, grid, out_max)


def slope_report(design: Design) -> SlopeReport:
    """Slopes of both layers against their bounds, within the windows that show the target.

    The back layer's bound is the display's S_M, the front layer's the front
    SLM's own ``2 S_M = λ/(2Δo)`` (it shows ``2π z1/λ``, ERRATA 7;
    :attr:`DisplayGeometry.front_slope_bound`). Claim 1 and Algorithm 1
    designs set their front window to :func:`front_window`, every cell a ray
    within the angular range crosses on its way to or from the target. The SLM stage reports the
    per-pixel Nyquist limit of what each SLM actually displays.

    Parameters
    ----------
    design : Design
        The design to check; its ``active_front`` and ``active_back`` windows
        are the areas measured.

    Returns
    -------
    SlopeReport
        Both layers' statistics, with advice when a bound is exceeded.
    """
    g = design.geometry
    S = g.slope_bound
    front = _layer_report("front", design.front.height, design.front.grid, design.active_front,
                          g.front_slope_bound, design.front.cuts)
    back = _layer_report("back", design.back.height, design.back.grid, design.active_back, S)
    advice = _advice(design, front, back) if not (front.ok and back.ok) else ()
    return SlopeReport(front, back, advice)


def _advice(design: Design, front: LayerReport, back: LayerReport) -> tuple[str, ...]:
    g = design.geometry
    D, S, Sf, om = g.layer_distance, g.slope_bound, g.front_slope_bound, g.angular_range
    scene = design.scene
    lo, hi = scene.depth_range
    c = float(design.params.get("c_m", 0.5 * (lo + hi)))
    x0, x1, y0, y1 = scene.footprint
    width = max(x1 - x0, y1 - y0)
    sb = scene.max_bump_slope()
    out: list[str] = []
    if not back.ok:
        room = S - back_slope_needed(c, D, width, 0.0)
        if room > 0:
            beta_max = room * D / c
            if beta_max < sb:
                out.append(f"use narrower BRDFs: bump slopes up to {beta_max:.4f} fit at this depth "
                           f"and width (now {sb:.4f})")
        else:
            out.append("even a mirror BRDF does not fit the back layer at this depth and width")
    iv = depth_interval(D, width, S, sb, front_slope_bound=Sf, angular_range=om)
    if not iv.empty:
        out.append(f"move the scene closer to D = {D * 1e3:.2f} mm: a plane this wide with these "
                   f"BRDFs is displayable at depths {iv}")
    # largest width at this depth (front and back)
    def ok_width(w: float) -> bool:
        return (front_slope_needed(c, D, w + 2.0 * c * om) <= Sf and back_slope_needed(c, D, w, sb) <= S)
    if ok_width(1e-9):
        wlo, whi = 1e-9, width
        for _ in range(60):
            mid = 0.5 * (wlo + whi)
            wlo, whi = (mid, whi) if ok_width(mid) else (wlo, mid)
        out.append(f"use a smaller area: at {c * 1e3:.2f} mm a plane up to {wlo * 1e3:.2f} mm wide "
                   f"fits (now {width * 1e3:.2f} mm)")
    if any(not lr.ok and max(lr.x.max_abs, lr.y.max_abs) > 0.95 * g.angular_range
           for lr in (front, back)) and sb > 0:
        out.append("the relief itself has slopes beyond the bound: smooth or flatten the steep parts")
    return tuple(out)
