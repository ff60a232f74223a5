"""Refined global design: Algorithm 1 corrected by the traced focus of every target bundle.

Why
---
Eq. (12) asks every front-layer node to carry the power of every target
point whose neighbourhood covers it; where neighbourhoods of different depths
overlap the QP settles on their mean, so a target point's bundle crosses a
lens that is the blur of the powers around it, and the display shows weaker
disparity than the target (paper Fig. 9).

What actually fixes a target point's depth is where its ray bundle focuses.
Rays leaving target point ``x^j`` (depth ``z_j``) with tangents ``α`` in the
angular range cross z = 0 at ``x0 = x^j - z_j α``, are deflected by the
front layer, ``α + s1(x0)``, and reach the back layer at

    x_b(α) = x0 + D (α + s1(x0)).                                   (Sec. 4.2)

The display reproduces the point iff all of them meet one back-layer point
(``dx_b/dα = 0``). Fitting ``x_b ≈ c + g α`` by least squares over the bundle
gives the focus error ``g`` (m per unit tangent); for a front layer that is
locally a lens of power ``q``, ``g = D - z_j + D z_j q``, so the bundle
sees the power

    q_j = p_j + g_j / (D z_j),    p_j = (z_j - D)/(D z_j)  (Eq. 11).

Eq. (12) is the local (per-node Hessian) approximation of asking ``q_j = p_j``.

How
---
Gauss-Newton / Landweber on the traced power error, with the Algorithm 1 QP
as the inner solver (so Eqs. 13 and 18 keep holding):

1. solve the QP with per-node target powers ``P^x``, ``P^y``, one per axis
   (start: both at Eq. 12's mean; the default ``axes="x-weighted"`` keeps them
   equal and moves them by the horizontal error alone);
2. trace every target bundle through the solved front layer and fit its focus
   along each axis, ``e^x_j = p_j - q^x_j``, ``e^y_j = p_j - q^y_j``;
3. spread each axis's errors back over each neighbourhood (the adjoint of the
   bundle average) and step ``P^x_i += ω Σ_{j: i∈N(j)} e^x_j / n_i`` (and
   the same for y);
4. re-solve with a warm start; stop when the RMS traced error stops falling.

One power per axis is what lets a varying depth be focused in both axes.
With a single power moved by the horizontal error (``axes="x-weighted"``,
the earlier rule) the vertical depth gain of the Sec. 6.1 step stayed at
0.19-0.29; with one power per axis it reaches 0.84-0.97. It has a price:
for depth varying along x, ``∂yy z1 = -P(x)`` forces ``∂xy z1 = -∂x P (y - y0)``,
a shear of the parallax (a point moves sideways as the viewer moves up,
:mod:`passive3d.design.parallax`), so the total parallax error does not
fall. The geometric renderer's images over lights x views favour it
slightly, the wave judge not at all (docs/global-design.md), so it is an
option (``axes="both"``) and the default stays one isotropic power moved by
the horizontal error.

A torn front layer (``tear=True``, an option) avoids the shear: the layer
is cut where the depth crosses its mid level (:func:`~passive3d.design.qp.tear_edges`),
each side starts from its own side's Eq. (12) powers and keeps its own lens,
and the height jumps along the cut (a phase-only SLM shows it modulo one
wave). Every reader takes the front slopes one-sided there
(:attr:`passive3d.design.core.Layer.cuts`). It restores the vertical depth
of a step (docs/global-design.md, "A torn front layer"); the horizontal gain
stays bounded by the band around the step whose views cross the tear.

For a single plane every bundle is already focused (``e = 0``) and the
result is Algorithm 1, i.e. Claim 1.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ..errors import ConfigError
from ..geometry import DisplayGeometry
from ..grid import Cuts, Grid, bilinear, gradient
from ..progress import Progress, Steps, span
from ..scene import Scene
from .algorithm1 import assemble_design, front_problem
from .core import Design
from .qp import (
    FrontProblem,
    FrontSolution,
    box_sum,
    solve,
    solve_coarse_to_fine,
    target_powers,
    tear_edges,
    tear_sides,
    torn_problem,
)

#: Bundle sampling per axis: tangents at the uniform midpoints of
#: [-Ω_M, Ω_M]; the linear focus fit is exact for a lens at any n >= 2, and 5
#: resolve the aperture of a step edge to 1/5 of its width. (Sampling the ends
#: ±Ω_M instead was tried: it over-corrects steps slightly more.)
BUNDLE_SAMPLES = 5
#: Landweber step ω; the bundle average is a contraction (a normalised box
#: blur, eigenvalues in (0, 1]), so any ω < 2 is stable. Measured on the
#: Sec. 6.1 step with one power per axis: ω = 1.8 reaches in 12 iterations
#: what ω = 1 reaches in 25 (depth gain at margin 0: x 0.849 / 0.852,
#: y 0.974 / 0.948; RMS traced error 2.70 / 2.69 1/m).
STEP = 1.8
#: Most outer iterations by default.
ITERATIONS = 12
#: Stop when the RMS traced power error falls by less than this fraction.
MIN_GAIN = 0.01
#: The refinement's rules for the front layer's powers (:func:`refine_front`).
REFINE_AXES = ("both", "x-weighted")


@dataclasses.dataclass(frozen=True)
class Bundles:
    """The target bundles of a front grid: one per node inside the scene footprint."""

    rows: np.ndarray
    cols: np.ndarray
    x: np.ndarray
    y: np.ndarray
    depth: np.ndarray
    power: np.ndarray  # Eq. (11), 1/m


def target_bundles(scene: Scene, grid: Grid, D: float) -> Bundles:
    """Target points at the front-grid nodes inside the scene footprint (as in Eq. 12)."""
    X, Y = grid.mesh()
    mask = scene.grid.contains(X, Y)
    rows, cols = np.nonzero(mask)
    x, y = X[rows, cols], Y[rows, cols]
    z = bilinear(scene.depth, scene.grid, x, y)
    return Bundles(rows, cols, x, y, z, target_powers(z, D))


def traced_power(front: np.ndarray, grid: Grid, bundles: Bundles, D: float,
                 angular_range: float, n: int = BUNDLE_SAMPLES, cuts: Cuts | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Power (1/m) each target bundle actually sees through ``front``, per axis.

    Traces ``n x n`` paraxial rays per target point through the front layer
    to z = D (Sec. 4.2) and fits ``x_b = c + g α`` along each axis; returns
    ``(q_x, q_y)`` with ``q = p + g / (D z)``. ``cuts``: the layer's tear
    (:class:`~passive3d.design.core.Layer`), its slopes read one-sided.
    """
    sx, sy = gradient(front, grid, cuts)  # s1 = ∇z1
    a = ((np.arange(n) + 0.5) / n * 2.0 - 1.0) * angular_range
    AX, AY = np.meshgrid(a, a)
    ax, ay = AX.ravel()[None, :], AY.ravel()[None, :]
    z = bundles.depth[:, None]
    x0 = bundles.x[:, None] - z * ax
    y0 = bundles.y[:, None] - z * ay
    s1x = bilinear(sx, grid, x0, y0)
    s1y = bilinear(sy, grid, x0, y0)
    xb = x0 + D * (ax + s1x)
    yb = y0 + D * (ay + s1y)
    am = ax - ax.mean()
    gx = ((xb - xb.mean(axis=1, keepdims=True)) * am).sum(axis=1) / (am * am).sum()
    am = ay - ay.mean()
    gy = ((yb - yb.mean(axis=1, keepdims=True)) * am).sum(axis=1) / (am * am).sum()
    zj = bundles.depth
    return bundles.power + gx / (D * zj), bundles.power + gy / (D * zj)


def _spread(grid: Grid, bundles: Bundles, values: np.ndarray, angular_range: float) -> np.ndarray:
    """``Σ_{j: i ∈ N(j)} values_j`` per node: the adjoint of the neighbourhood average."""
    return box_sum(grid, bundles.rows, bundles.cols, bundles.depth * angular_range, values)


@dataclasses.dataclass(frozen=True)
class RefineResult:
    """Front layer of the refinement with its history."""

    solution: FrontSolution
    problem: FrontProblem
    rms_error: list  # RMS traced power error (1/m) per outer iteration, start included
    iterations: int


def refine_front(scene: Scene, geometry: DisplayGeometry, problem: FrontProblem,
                 start: FrontSolution, iterations: int = ITERATIONS, step: float = STEP,
                 soft: bool | None = None, workers: int | None = None,
                 axis_weight: float = 1.0, axes: str = "x-weighted",
                 progress: Progress | None = None, tear: bool = False) -> RefineResult:
    """Landweber iterations on the traced power error (see the module docstring).

    Parameters
    ----------
    scene : Scene
        The target.
    geometry : DisplayGeometry
        The display designed for.
    problem : FrontProblem
        The Algorithm 1 QP.
    start : FrontSolution
        Its solution, the starting point.
    iterations : int
        Most outer iterations (each one warm-started QP solve).
    step : float
        ω of the power update.
    soft : bool or None
        The infeasibility fallback (None: the start's mode).
    workers : int, optional
        Threads for the QP's DCTs.
    axis_weight : float
        ``axes="x-weighted"`` only: weight ``w`` of the horizontal focus
        error in the one power per node, ``e = w e_x + (1 - w) e_y``.
    axes : {"x-weighted", "both"}
        ``"both"``: one power per axis per node (``P^x``, ``P^y``
        of :class:`~passive3d.design.qp.FrontProblem`), each moved by its
        own axis's traced error, so the lens focuses every bundle in x and in
        y. ``"x-weighted"``: one isotropic power per node moved by the
        ``axis_weight`` mix of the two errors (the default; where the
        target's power varies it cannot focus both axes, since ∂xy z1 = 0
        and ∂yy z1 = -P(x) conflict, and at ``w = 1`` it leaves the vertical
        focus where the QP puts it).
    progress : callable(done, total), optional
        Told ``(k, iterations)`` after each outer iteration, and
        ``(iterations, iterations)`` when the iteration stops early
        (:mod:`passive3d.progress`).
    tear : bool
        Tear the front layer where the target's depth crosses its mid level
        (:func:`~passive3d.design.qp.tear_edges`, :func:`~passive3d.design.qp.torn_problem`):
        each side its own lens, the height free to jump at the tear, every
        slope read one-sided there. The result's problem carries the cuts.

    Returns
    -------
    RefineResult
        The best front layer met (lowest RMS traced error), its problem, the
        RMS error per iteration (1/m, both axes pooled for ``"both"``) and the
        number of iterations run.
    """
    if axes not in REFINE_AXES:
        raise ConfigError(f"axes must be one of {', '.join(REFINE_AXES)}, got {axes!r}")
    D = geometry.layer_distance
    Om = geometry.angular_range
    bundles = target_bundles(scene, problem.grid, D)
    soft_mode = start.soft if soft is None else soft
    count = _spread(problem.grid, bundles, np.ones_like(bundles.depth), Om)
    reach = count > 0
    if tear:
        # each side of the tear starts as its own lens: a node's Eq. (12) power is
        # the mean over the neighbourhoods of its own side's target points (the
        # Landweber steps below then spread every bundle's error as before)
        problem = torn_problem(problem, tear_edges(scene, problem.grid))
        node_side = tear_sides(scene, problem.grid)
        bundle_side = node_side[bundles.rows, bundles.cols]
        power = problem.power.copy()
        for s in (False, True):
            m = bundle_side == s
            sub = Bundles(bundles.rows[m], bundles.cols[m], bundles.x[m], bundles.y[m], bundles.depth[m],
                          bundles.power[m])
            n_s = _spread(problem.grid, sub, np.ones(int(m.sum())), Om)
            p_s = _spread(problem.grid, sub, sub.power, Om)
            own = (node_side == s) & (n_s > 0)
            power[own] = p_s[own] / n_s[own]
        problem = dataclasses.replace(problem, power=power, power_y=None if problem.power_y is None else power)
        start = solve(problem, solver="admm", soft=soft_mode, warm=start, workers=workers)
    cuts = problem.cuts

    # bundles whose rays leave the front layer (less one node, where slopes
    # are one-sided) cannot be focused by it: they carry no error
    gx0, gy0 = problem.grid.origin
    dy, dx = problem.grid.pitch
    ny, nx = problem.grid.shape
    r = bundles.depth * Om
    whole = ((bundles.x - r >= gx0 + dx) & (bundles.x + r <= gx0 + (nx - 2) * dx)
             & (bundles.y - r >= gy0 + dy) & (bundles.y + r <= gy0 + (ny - 2) * dy))

    def errors(sol):
        qx, qy = traced_power(sol.height, sol.grid, bundles, D, Om, cuts=cuts)
        if axes == "both":
            errs = (bundles.power - qx, bundles.power - qy)
        else:
            errs = (bundles.power - (axis_weight * qx + (1.0 - axis_weight) * qy),)
        return tuple(np.where(whole, e, 0.0) for e in errs)

    def rms(errs):
        return float(np.sqrt(np.mean([np.mean(e * e) for e in errs])))

    def spread(e):
        upd = np.zeros(problem.shape)
        upd[reach] = _spread(problem.grid, bundles, e, Om)[reach] / count[reach]
        return upd

    best, best_problem = start, problem
    e = errors(start)
    hist = [rms(e)]
    px, py = (a.copy() for a in problem.powers())
    cur = start
    done = 0
    steps = Steps(progress, iterations)
    for _ in range(iterations):
        px = px + step * spread(e[0])
        if axes == "both":
            py = py + step * spread(e[1])
            prob = dataclasses.replace(problem, power=px, power_y=py)
        else:
            prob = dataclasses.replace(problem, power=px)
        cur = solve(prob, solver="admm", soft=soft_mode, warm=cur, workers=workers)
        e = errors(cur)
        err = rms(e)
        done += 1
        gain = (hist[-1] - err) / max(hist[-1], 1e-300)
        hist.append(err)
        if err < min(hist[:-1]):
            best, best_problem = cur, prob
        steps.advance()
        if gain < MIN_GAIN:
            break
    steps.finish()
    return RefineResult(best, best_problem, hist, done)


def refined(scene: Scene, geometry: DisplayGeometry, front_shape: tuple[int, int] | None = None,
            soft: bool | None = None, back_grid=None, iterations: int = ITERATIONS,
            step: float = STEP, axis_weight: float = 1.0, workers: int | None = None,
            axes: str = "x-weighted", progress: Progress | None = None, tear: bool = False,
            snap_kinks: bool = False, **solver_options) -> Design:
    """Algorithm 1 followed by the traced-focus refinement; both layers.

    Parameters
    ----------
    scene : Scene
        The target.
    geometry : DisplayGeometry
        The display designed for.
    front_shape : (ny, nx), optional
        Front-layer grid; default one node per dot over the whole layer.
    soft : bool or None
        The infeasibility fallback of :func:`passive3d.design.qp.solve`
        (``None``: only when the hard problem fails).
    back_grid : Grid, optional
        Default: the SLM grid.
    iterations : int
        Most outer iterations of :func:`refine_front`.
    step : float
        ω of the power update (:func:`refine_front`).
    axis_weight : float
        Weight in [0, 1] of the horizontal focus error (``axes="x-weighted"``,
        :func:`refine_front`).
    workers : int, optional
        Threads for the FFTs of the solvers and the Poisson integration.
    axes : {"x-weighted", "both"}
        One isotropic power per node (default), or one power per axis per
        node (:func:`refine_front`).
    progress : callable(done, total), optional
        Told the steps done of ``iterations + 2``: the Algorithm 1 start, each
        refinement iteration (an early stop jumps over the rest) and the back
        layer (:mod:`passive3d.progress`).
    tear : bool
        Tear the front layer along the depth's mid level (:func:`refine_front`;
        an option: the layer's :attr:`~passive3d.design.core.Layer.cuts` say
        where, and every reader takes its slopes one-sided there).
    snap_kinks : bool
        The back layer's folded bumps with their kinks on SLM cell edges
        (:func:`~passive3d.design.backlayer.design_back_layer`; an option).
    **solver_options
        Passed to the fast front-layer solver, as in
        :func:`passive3d.design.algorithm1.algorithm1`.

    Returns
    -------
    Design
        Method ``"refined"``; ``params["refine"]`` holds the RMS traced
        power error per iteration (1/m; the first entry is plain
        Algorithm 1).
    """
    if not 0.0 <= axis_weight <= 1.0:
        raise ConfigError(f"axis_weight must lie in [0, 1], got {axis_weight!r}")
    if iterations < 0:
        raise ConfigError(f"iterations must be >= 0, got {iterations!r}")
    if not 0.0 < step < 2.0:
        raise ConfigError(f"step must lie in (0, 2), got {step!r}")
    if axes not in REFINE_AXES:
        raise ConfigError(f"axes must be one of {', '.join(REFINE_AXES)}, got {axes!r}")
    timings: dict = {}
    total = iterations + 2
    steps = Steps(progress, total)
    problem, facets = front_problem(scene, geometry, front_shape, timings)
    t0 = time.perf_counter()
    # the start is plain Algorithm 1, with its default coarse-to-fine ladder
    start, _ = solve_coarse_to_fine(scene, geometry, problem, soft=soft, facets=facets,
                                    workers=workers, **solver_options)
    timings["front_qp_s"] = time.perf_counter() - t0
    steps.advance()
    t0 = time.perf_counter()
    tear = bool(tear)
    res = refine_front(scene, geometry, problem, start, iterations, step, soft, workers, axis_weight,
                       axes, progress=span(progress, 1, iterations, total), tear=tear)
    timings["refine_s"] = time.perf_counter() - t0
    steps.advance(iterations)
    extra = {"refine": {"rms_power_error_per_m": res.rms_error, "iterations": res.iterations,
                        "step": step, "axes": axes, "axis_weight": axis_weight, "tear": tear}}
    design = assemble_design(scene, geometry, res.solution, back_grid, "refined", timings,
                             extra=extra, workers=workers, cuts=res.problem.cuts,
                             snap_kinks=bool(snap_kinks))
    steps.finish()
    return design


# ---------------------------------------------------------------------------
# evaluation: disparity between the extreme views, traced through the front layer
# ---------------------------------------------------------------------------

#: Newton iterations of the view-ray inversion; the map x + D s1(x) is a
#: monotone perturbation of the identity (D·p < 1), 8 steps reach ~1e-12 m.
VIEW_NEWTON_STEPS = 8
#: Relative spread of the target's disparities below which it has no depth
#: contrast (one plane, round-off only) and :attr:`Disparity.gain` is 1.
FLAT_DISPARITY = 1e-9


@dataclasses.dataclass(frozen=True)
class Disparity:
    """Disparity of every target point between the views ``v = ±view`` along one axis (m at z = 0).

    ``target = 2 z view`` (a point at depth z seen from tangents ±v sits at
    ``x^j ± z v``, or ``y^j ± z v`` along y); ``display`` is the traced
    separation of the same point on the display. Divide by the dot size for
    dots (Fig. 9). ``axis`` says which: ``"x"`` (horizontal parallax) or ``"y"``.
    """

    x: np.ndarray
    y: np.ndarray
    depth: np.ndarray
    target: np.ndarray
    display: np.ndarray
    axis: str = "x"

    @property
    def ratio(self) -> float:
        """Mean display/target disparity (1 = the target's depth is shown; NaN without points)."""
        return float(np.mean(self.display / self.target)) if self.target.size else math.nan

    @property
    def gain(self) -> float:
        """Least-squares slope of display vs target disparity.

        How much of the target's depth *contrast* (e.g. between the two sides
        of a step) is shown; 1 where the target has none (a plane: its
        disparities agree to :data:`FLAT_DISPARITY` relative, round-off);
        NaN where no point was measured (every view left the front grid).
        """
        if not self.target.size:
            return math.nan
        t = self.target - self.target.mean()
        den = float((t * t).sum())
        flat = (FLAT_DISPARITY * float(np.mean(np.abs(self.target)))) ** 2 * t.size
        return float((t * (self.display - self.display.mean())).sum() / den) if den > flat else 1.0


#: The axes :func:`view_disparity` traces along.
DISPARITY_AXES = ("x", "y")


def view_disparity(front: np.ndarray, grid: Grid, scene: Scene, D: float, view: float,
                   margin: float | None = None, axis: str = "x", cuts: Cuts | None = None) -> Disparity:
    """Trace the two extreme views of every target point through the front layer.

    A camera ray leaving the display at ``x`` with tangent ``v`` came from the
    back-layer point ``b = x + D s1(x) - D v`` (free space, then the front
    layer's deflection on the way out). The back point that shows target
    point ``x^j`` is the one seen along the central view, ``b_j = x^j + D
    s1(x^j)``; its positions in the views ``±v`` solve ``x + D s1(x) = b_j ± D
    v`` (Newton). The target's disparity is ``2 z_j v`` exactly.

    Points whose views leave the front grid (minus ``margin``, default one
    neighbourhood radius) are dropped. ``axis="y"`` does the same along y
    (views ``(0, ±v)``, the slope ``∂z1/∂y``, each point's x held).

    Parameters
    ----------
    front : ndarray, shape grid.shape
        Front-layer height z1 (m).
    grid : Grid
        Its grid.
    scene : Scene
        The target (points at the front-grid nodes inside its footprint).
    D : float
        Layer distance (m).
    view : float
        View tangent v of the two views ``±v``.
    margin : float, optional
        Distance (m) the views keep from the front grid's edge along ``axis``.
    axis : {"x", "y"}
        The axis of the views and of the disparity.
    cuts : (cut_x, cut_y), optional
        The front layer's tear (:attr:`passive3d.design.core.Layer.cuts`):
        slopes and their derivatives read one-sided there.

    Returns
    -------
    Disparity
        Along ``axis``, of the points kept.
    """
    if axis not in DISPARITY_AXES:
        raise ConfigError(f"axis must be one of {DISPARITY_AXES}, got {axis!r}")
    along = 0 if axis == "x" else 1
    s = gradient(front, grid, cuts)[along]
    ss = gradient(s, grid, cuts)[along]
    b = target_bundles(scene, grid, D)
    ext = grid.extent  # (x0, x1, y1, y0)
    lo, hi = (ext[0], ext[1]) if axis == "x" else (min(ext[2], ext[3]), max(ext[2], ext[3]))
    margin = float(np.max(b.depth) * view) if margin is None else margin
    u, w = (b.x, b.y) if axis == "x" else (b.y, b.x)

    def at(field, pos, other):
        return bilinear(field, grid, pos, other) if axis == "x" else bilinear(field, grid, other, pos)

    keep = (u - b.depth * view > lo + margin) & (u + b.depth * view < hi - margin)
    uj, wj, zj = u[keep], w[keep], b.depth[keep]
    bj = uj + D * at(s, uj, wj)
    pos = []
    for sign in (-1.0, 1.0):
        goal = bj + sign * D * view
        x = uj + sign * zj * view  # the target's own position: exact for a perfect lens
        for _ in range(VIEW_NEWTON_STEPS):
            r = x + D * at(s, x, wj) - goal
            x = x - r / (1.0 + D * at(ss, x, wj))
        pos.append(x)
    xj, yj = (uj, wj) if axis == "x" else (wj, uj)
    return Disparity(xj, yj, zj, 2.0 * zj * view, pos[1] - pos[0], axis)
