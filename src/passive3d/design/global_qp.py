"""The front-layer quadratic program of Algorithm 1 (paper Sec. 4.1), in 2D.

Problem
-------
On a coarse front-layer grid of pitch Δg (nodes ``x^i``) find heights ``z1``
minimising the 2D form of Eq. (12),

    f(z) = 1/2 Σ_i W_i [(∂xx z + P_i)^2 + (∂yy z + P_i)^2] + Σ_c W_c (∂xy z)^2,

i.e. asking the Hessian of ``z1`` to equal ``-P·I`` (a lens; a Laplacian-only
cost would admit astigmatic solutions). The weights and target powers come
from the neighbourhoods of Eq. (12): every target point ``x^j`` (a node inside
the scene footprint) with power ``p_j = (z^v_j - D)/(D z^v_j)`` (Eq. 11) owns
the square ``N(x^j)`` of half-width ``z^v_j Ω_M`` where its rays within the
angular range cross z = 0. Expanding the double sum of Eq. (12) over ``j`` and
``i ∈ N(x^j)`` gives, per node, ``W_i = n_i`` (how many neighbourhoods cover
``x^i``) and ``P_i`` = the mean power of those neighbourhoods, up to a
constant. A small floor weight toward ``P = 0`` keeps nodes no neighbourhood
reaches flat and the solution unique up to the constant (fixed by mean zero).

Second differences are taken at interior nodes (``∂xx`` with the standard
``[1, -2, 1]/Δx^2`` stencil), the mixed one at cell centres; ``W_c`` is the mean
of the cell's four node weights.

Constraints per axis, on the forward differences ``s1 = (z_{k+1} - z_k)/Δ``:

* Eq. (13): ``|s1| <= S_M`` (the front layer must be showable), always hard;
* Eq. (18): ``|m/D - s1| <= S_M`` for every target slope product
  ``m = z^v s^v`` (micro-bumps included; the total facet slope cropped to
  ±Ω_M, since steeper facets reflect out of the visible range, Fig. 5b) met over
  the edge's Δg cell (Sec. 4.2: min/max over the coarse cell), i.e.
  ``max(m)/D - S_M <= s1 <= min(m)/D + S_M``.

Infeasibility fallback
----------------------
Where Eq. (13) and Eq. (18) cannot both hold — an empty interval on some
edge, or boxes that no curl-free slope field meets — the back-layer
constraint (Eq. 18) is softened to the penalty
``γ/2 [(s1 - hi)_+^2 + (lo - s1)_+^2]`` while Eq. (13) stays hard. The
:class:`FrontSolution` then reports which edges violate Eq. (18), by how much
and where: what the design gave up.

Solvers
-------
:func:`solve_admm` is the fast path: ADMM on the splitting ``u = (∂xx z,
∂yy z, ∂xy z)``, ``v = (∂x z, ∂y z)``. With Neumann-consistent operators the
z-update's normal matrix is diagonal in the 2D DCT-II basis, so each iteration
costs two real transforms (:mod:`scipy.fft`, with ``workers``); the other
updates are closed form (weighted averages, box projections). Every tenth
iteration checks the residuals and solves the z-update exactly in float64;
the others add the float32 solve of the right-hand side's change. It accepts
a warm start. :func:`solve_coarse_to_fine` (the default of Algorithm 1)
starts it from a ladder of coarser grids built for the same scene.
:func:`solve_piqp` is the exact reference: the same QP as sparse matrices
(:func:`qp_matrices`) solved by the interior-point solver PIQP.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numba as nb
import numpy as np
import scipy.fft as sfft
import scipy.sparse as sp

from ..errors import ConfigError, FeasibilityError
from ..geometry import DisplayGeometry
from ..grid import Grid, bilinear, gradient
from ..scene import Scene

#: Floor weight relative to the mean neighbourhood weight: nodes no
#: neighbourhood reaches are pulled flat this weakly (it changes powers
#: inside the active region by ~this relative amount at most).
FLOOR_WEIGHT = 1e-4
#: Default penalty γ (relative to the data weight scale, per unit slope^2
#: times Δg^-2) of softened Eq. (18) constraints.
SOFT_PENALTY = 1e4
#: ADMM relative stopping tolerance on primal and dual residuals. Measured
#: against the exact (PIQP) objective with the defaults below: prototype step
#: with logos 3.8e-5 (192x108, from zero) and 8e-6 / 1.3e-5 (192x108 /
#: 384x216, coarse-to-fine); Sec. 6.1 step, relief, tilt 2e-7 - 3e-6; the
#: benchmark demands 1e-4. Eq. (13) holds to below FEASIBLE_SLACK.
ADMM_TOLERANCE = 3e-5
#: Initial ADMM penalty relative to the mean data weight (tuned on the
#: Sec. 6.1 scenes; residual balancing adapts it during the run).
ADMM_RHO = 1e-3
#: ADMM over-relaxation factor (Boyd et al. 2011, Sec. 3.4.3) and weight of
#: the slope blocks relative to the Hessian blocks (times 1/(dx dy)). Swept
#: on the prototype step with logos at 192x108 (σ 0.1-1, relaxation 1.6-1.9,
#: ρ 1e-3-3e-2): (0.1, 1.9) takes 290 iterations and ends 3.8e-5 from the
#: exact objective where the earlier (0.3, 1.6) took 430 and ended 7.6e-5
#: away; on the Sec. 6.1 step, relief and tilt it takes 19-44 % fewer
#: iterations and ends 5-13x closer.
ADMM_RELAXATION = 1.9
ADMM_SIGMA = 0.1
#: Coarse-to-fine start: the coarsest level keeps at least this many nodes on
#: its shorter side (measured on the prototype step with logos: 3 levels at
#: 192x108 take 220 fine iterations instead of 290 from zero, and land 5x
#: closer to the exact objective).
COARSEST_SIDE = 24
#: The coarse levels only provide a start: they stop at this multiple of the
#: tolerance (measured: the fine level's iterations and final objective do not
#: change from 1x to 10x, the coarse levels take 10-20 fewer iterations).
COARSE_TOLERANCE_FACTOR = 10.0
#: Conjugate-gradient polish of a hard ADMM solution (:func:`polish_unconstrained`):
#: at most this many steps, stopping when a step lowers the objective by less
#: than POLISH_RTOL of it. Measured from the coarse-to-fine ADMM solutions at
#: 192x108: character-stage (whose objective is small, 138, so the relative
#: error is harsh) from 9.1e-4 to 7e-7 of the exact objective in 25 steps;
#: step-edge-logos (8.4e-6, no slow remainder) stops after a few steps, 27 ms.
POLISH_ITERATIONS = 25
POLISH_RTOL = 1e-7
#: ADMM checks its residuals every this many iterations; those iterations
#: also solve the z-update exactly in float64, the others add a float32 solve
#: of the right-hand side's change (half the transform cost).
CHECK_EVERY = 10
#: Grids below this many nodes run their DCTs on one thread (measured: at
#: 192x108 a threaded DCT pair is ~3x slower than a single-threaded one).
SMALL_FFT = 200_000
#: Edges whose bound interval is narrower than this (slope units) are empty.
EMPTY_INTERVAL = 0.0
#: Constraint excess (slope units) below which a hard solve counts as feasible;
#: ADMM meets its boxes to its residual tolerance, far below SLM slope steps.
FEASIBLE_SLACK = 1e-5


# ---------------------------------------------------------------------------
# problem
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class FrontProblem:
    """The front-layer QP on its grid (all slopes dimensionless, powers 1/m).

    Attributes
    ----------
    grid : Grid
        Coarse front-layer grid (pitch Δg).
    weight : ndarray, grid.shape
        ``W_i``: number of neighbourhoods ``N(x^j)`` covering node i, plus the floor.
    power : ndarray, grid.shape
        ``P_i``: their weighted mean target power (1/m), Eq. (11).
    slope_bound : float
        S_M of Eq. (13), hard.
    back_lo_x, back_hi_x : ndarray, (ny, nx-1)
        Eq. (18) interval for x-slopes ``(z[:, k+1] - z[:, k]) / Δx``.
    back_lo_y, back_hi_y : ndarray, (ny-1, nx)
        Eq. (18) interval for y-slopes.
    """

    grid: Grid
    weight: np.ndarray
    power: np.ndarray
    slope_bound: float
    back_lo_x: np.ndarray
    back_hi_x: np.ndarray
    back_lo_y: np.ndarray
    back_hi_y: np.ndarray
    n_targets: int = 0

    @property
    def shape(self) -> tuple[int, int]:
        return self.grid.shape

    def hard_bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Intersection of Eq. (13) and Eq. (18) per edge: ``(lo_x, hi_x, lo_y, hi_y)``."""
        S = self.slope_bound
        return (np.maximum(self.back_lo_x, -S), np.minimum(self.back_hi_x, S),
                np.maximum(self.back_lo_y, -S), np.minimum(self.back_hi_y, S))

    def empty_edges(self) -> tuple[np.ndarray, np.ndarray]:
        """Edges where Eq. (13) and Eq. (18) cannot both hold (masks for x- and y-edges)."""
        lx, hx, ly, hy = self.hard_bounds()
        return lx > hx + EMPTY_INTERVAL, ly > hy + EMPTY_INTERVAL


def target_powers(depth: np.ndarray, D: float) -> np.ndarray:
    """Front-layer power ``p = (z^v - D) / (D z^v)`` (1/m), Eq. (11)."""
    depth = np.asarray(depth, dtype=float)
    return (depth - D) / (D * depth)


def neighbourhood_weights(grid: Grid, target_mask: np.ndarray, depth: np.ndarray,
                          D: float, angular_range: float) -> tuple[np.ndarray, np.ndarray]:
    """Count ``n_i`` and power sum ``Σ p_j`` of the neighbourhoods covering each node.

    Target point j (node with ``target_mask``) at depth ``z_j`` covers the
    nodes within ``z_j Ω_M`` along x and along y (the square of z = 0
    crossings of its rays with tangents in ``[-Ω_M, Ω_M]^2``). Computed with
    a summed-area table, O(N).
    """
    ny, nx = grid.shape
    dy, dx = grid.pitch
    rows, cols = np.nonzero(target_mask)
    z = depth[rows, cols]
    p = target_powers(z, D)
    r = z * angular_range
    c0 = np.clip(np.ceil(cols - r / dx - 1e-9).astype(np.intp), 0, nx - 1)
    c1 = np.clip(np.floor(cols + r / dx + 1e-9).astype(np.intp), 0, nx - 1)
    r0 = np.clip(np.ceil(rows - r / dy - 1e-9).astype(np.intp), 0, ny - 1)
    r1 = np.clip(np.floor(rows + r / dy + 1e-9).astype(np.intp), 0, ny - 1)
    out = []
    for val in (np.ones_like(p), p):
        acc = np.zeros((ny + 1, nx + 1))
        np.add.at(acc, (r0, c0), val)
        np.add.at(acc, (r0, c1 + 1), -val)
        np.add.at(acc, (r1 + 1, c0), -val)
        np.add.at(acc, (r1 + 1, c1 + 1), val)
        out.append(np.cumsum(np.cumsum(acc, axis=0), axis=1)[:ny, :nx])
    return out[0], out[1]


def _visible_range(z, g, b, g_other, b_other, angular_range):
    """Slope products ``z [lo, hi]`` of the visible facets of each sample, and which have any.

    A sample's facets along this axis span ``g ± b`` (smooth slope plus the
    bump's half-range); only the part inside ``[-Ω_M, Ω_M]`` reflects light
    within the range (Fig. 5b). Facets beyond the range on the *other* axis
    are invisible too (the range is a box per axis). Invisible facets impose
    no Eq. (18) constraint: the back layer saturates them instead
    (:mod:`passive3d.design.backlayer`).
    """
    lo = np.maximum(g - b, -angular_range)
    hi = np.minimum(g + b, angular_range)
    vis = (lo <= hi) & (np.abs(g_other) - b_other <= angular_range)
    return z * lo, z * hi, vis


def _material(scene: Scene, xx: np.ndarray, yy: np.ndarray) -> np.ndarray:
    """Material index of the dot containing each point."""
    di = np.clip(np.floor((yy - scene.dot_origin[0]) / scene.dot_size + 0.5).astype(np.intp),
                 0, scene.materials.shape[0] - 1)
    dj = np.clip(np.floor((xx - scene.dot_origin[1]) / scene.dot_size + 0.5).astype(np.intp),
                 0, scene.materials.shape[1] - 1)
    return scene.materials[di, dj]


@dataclass(frozen=True)
class SceneFacets:
    """The scene-side inputs of Eq. (18), independent of the front grid.

    Per scene sample and per axis (index 0: y, 1: x): the range
    ``z^v [lo, hi]`` of the visible facet slopes (:func:`_visible_range`) and
    whether any is visible; plus the slope fields and bump half-widths needed
    at cell centres. Computed once by :func:`scene_facets` and shared by every
    front grid built for the scene (the coarse-to-fine ladder builds several).
    """

    angular_range: float
    X: np.ndarray = field(repr=False)
    Y: np.ndarray = field(repr=False)
    slope: tuple = field(repr=False)      # (gy, gx)
    beta: tuple = field(repr=False)       # per material, (beta_y, beta_x)
    lo: tuple = field(repr=False)
    hi: tuple = field(repr=False)
    visible: tuple = field(repr=False)


def scene_facets(scene: Scene, angular_range: float) -> SceneFacets:
    """The visible facet ranges of every scene sample, both axes (see :class:`SceneFacets`)."""
    gx, gy = gradient(scene.depth, scene.grid)
    X, Y = scene.grid.mesh()
    mat = _material(scene, X, Y)
    betas = (np.array([b.beta_y for b in scene.brdfs]), np.array([b.beta_x for b in scene.brdfs]))
    slope = (gy, gx)
    lo, hi, vis = [], [], []
    for axis in (0, 1):
        other = 1 - axis
        l_, h_, v_ = _visible_range(scene.depth, slope[axis], betas[axis][mat], slope[other],
                                    betas[other][mat], angular_range)
        lo.append(l_)
        hi.append(h_)
        vis.append(v_)
    return SceneFacets(float(angular_range), X, Y, slope, betas, tuple(lo), tuple(hi), tuple(vis))


def _edge_extrema(scene: Scene, edge_grid: Grid, angular_range: float, axis: int,
                  facets: SceneFacets | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Min and max of ``m = z^v s^v`` over the visible facets of each edge cell.

    The cell of an edge is the Δg x Δg rectangle centred on the edge. The
    smooth part is sampled at the scene's grid samples that fall in the cell
    (and at the cell centre, so cells finer than the scene grid are covered);
    bumps add ``± z^v β`` of the dot's material, since every uniform or
    Gaussian bump reaches ``±β`` inside its dot. Facets outside the angular
    range are dropped (:func:`_visible_range`).

    Returns ``(m_min, m_max, covered)`` on ``edge_grid``; ``covered`` is False
    for cells outside the scene footprint or without a visible facet.
    """
    if facets is None or facets.angular_range != angular_range:
        facets = scene_facets(scene, angular_range)
    other = 1 - axis
    z = scene.depth
    X, Y = facets.X, facets.Y
    lo_s, hi_s, vis = facets.lo[axis], facets.hi[axis], facets.visible[axis]
    # cell index of every scene sample
    ey, ex = edge_grid.shape
    ci = np.floor((Y - edge_grid.origin[0]) / edge_grid.pitch[0] + 0.5).astype(np.intp)
    cj = np.floor((X - edge_grid.origin[1]) / edge_grid.pitch[1] + 0.5).astype(np.intp)
    inside = (ci >= 0) & (ci < ey) & (cj >= 0) & (cj < ex) & vis
    flat = (ci * ex + cj)[inside]
    m_max = np.full(ey * ex, -np.inf)
    m_min = np.full(ey * ex, np.inf)
    np.maximum.at(m_max, flat, hi_s[inside])
    np.minimum.at(m_min, flat, lo_s[inside])
    # cell centres inside the footprint (covers cells finer than the scene grid)
    EX, EY = edge_grid.mesh()
    cen = scene.grid.contains(EX, EY).ravel()
    zc = bilinear(z, scene.grid, EX, EY).ravel()
    gc = bilinear(facets.slope[axis], scene.grid, EX, EY).ravel()
    goc = bilinear(facets.slope[other], scene.grid, EX, EY).ravel()
    mc = _material(scene, EX.ravel(), EY.ravel())
    clo, chi, cvis = _visible_range(zc, gc, facets.beta[axis][mc], goc, facets.beta[other][mc],
                                    angular_range)
    cen &= cvis
    m_max = np.where(cen, np.maximum(m_max, chi), m_max)
    m_min = np.where(cen, np.minimum(m_min, clo), m_min)
    covered = np.isfinite(m_max) & np.isfinite(m_min)
    m_max = np.where(covered, m_max, 0.0)
    m_min = np.where(covered, m_min, 0.0)
    return m_min.reshape(ey, ex), m_max.reshape(ey, ex), covered.reshape(ey, ex)


def front_grid_for(geometry: DisplayGeometry, scene: Scene,
                   shape: tuple[int, int] | None = None) -> Grid:
    """The coarse front-layer grid: the whole layer at pitch Δg.

    By default Δg is the scene's dot size Δd (so the prototype's 1920x1080
    SLM at 8 um with 80 um dots gives a 192x108 grid, Sec. 5.2).
    """
    h, w = geometry.layer_size
    if shape is None:
        shape = (max(3, int(round(h / scene.dot_size))), max(3, int(round(w / scene.dot_size))))
    ny, nx = int(shape[0]), int(shape[1])
    if ny < 3 or nx < 3:
        raise ConfigError(f"front grid must be at least 3x3 nodes, got {shape}")
    return Grid.centered((ny, nx), (h / ny, w / nx))


def build_problem(scene: Scene, geometry: DisplayGeometry, grid: Grid | None = None,
                  floor_weight: float = FLOOR_WEIGHT,
                  facets: SceneFacets | None = None) -> FrontProblem:
    """Assemble the Algorithm 1 front-layer QP for ``scene`` on ``geometry``.

    Parameters
    ----------
    scene : Scene
        Target (smooth depth, materials and BRDFs).
    geometry : DisplayGeometry
        D, S_M and Ω_M.
    grid : Grid, optional
        Front-layer grid; default :func:`front_grid_for`.
    floor_weight : float
        Weight toward zero power at nodes no neighbourhood reaches, relative
        to the mean neighbourhood weight.
    facets : SceneFacets, optional
        :func:`scene_facets` of ``scene`` for ``geometry.angular_range``, when
        several grids are built for one scene (computed when not given).
    """
    grid = grid or front_grid_for(geometry, scene)
    D = geometry.layer_distance
    S = geometry.slope_bound
    Om = geometry.angular_range
    X, Y = grid.mesh()
    mask = scene.grid.contains(X, Y)
    if not np.any(mask):
        raise ConfigError("the scene footprint contains no front-layer node; use a finer front grid")
    depth = bilinear(scene.depth, scene.grid, X, Y)
    count, psum = neighbourhood_weights(grid, mask, depth, D, Om)
    floor = floor_weight * float(count[count > 0].mean())
    weight = count + floor
    power = psum / weight  # Eq. (11) averaged over the neighbourhoods (Eq. 12)
    ny, nx = grid.shape
    dy, dx = grid.pitch
    ex_grid = Grid((ny, nx - 1), (dy, dx), (grid.origin[0], grid.origin[1] + dx / 2))
    ey_grid = Grid((ny - 1, nx), (dy, dx), (grid.origin[0] + dy / 2, grid.origin[1]))
    inf = np.inf
    bounds = []
    if facets is None or facets.angular_range != Om:
        facets = scene_facets(scene, Om)
    for axis, eg in ((1, ex_grid), (0, ey_grid)):
        m_min, m_max, cov = _edge_extrema(scene, eg, Om, axis, facets)
        lo = np.where(cov, m_max / D - S, -inf)  # Eq. (18)
        hi = np.where(cov, m_min / D + S, inf)
        bounds += [lo, hi]
    return FrontProblem(grid, weight, power, S, bounds[0], bounds[1], bounds[2], bounds[3],
                        n_targets=int(mask.sum()))


# ---------------------------------------------------------------------------
# operators (z has shape (ny, nx); pitches dy, dx)
# ---------------------------------------------------------------------------

def _dx(z, dx):
    return (z[:, 1:] - z[:, :-1]) / dx


def _dxT(v, dx):
    out = np.zeros((v.shape[0], v.shape[1] + 1))
    out[:, :-1] -= v
    out[:, 1:] += v
    return out / dx


def _dy(z, dy):
    return (z[1:, :] - z[:-1, :]) / dy


def _dyT(v, dy):
    out = np.zeros((v.shape[0] + 1, v.shape[1]))
    out[:-1, :] -= v
    out[1:, :] += v
    return out / dy


def _lxx(z, dx):
    """Neumann second difference along x (symmetric); interior = [1,-2,1]/dx^2."""
    return -_dxT(_dx(z, dx), dx)


def _lyy(z, dy):
    return -_dyT(_dy(z, dy), dy)


def _mxy(z, dx, dy):
    return _dy(_dx(z, dx), dy)


def _mxyT(c, dx, dy):
    return _dxT(_dyT(c, dy), dx)


def _data_weights(problem: FrontProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Weights of the ∂xx (boundary columns 0), ∂yy (boundary rows 0) and ∂xy terms."""
    W = problem.weight
    wxx = W.copy()
    wxx[:, 0] = 0.0
    wxx[:, -1] = 0.0
    wyy = W.copy()
    wyy[0, :] = 0.0
    wyy[-1, :] = 0.0
    wc = 0.25 * (W[1:, 1:] + W[1:, :-1] + W[:-1, 1:] + W[:-1, :-1])
    return wxx, wyy, wc


def objective(problem: FrontProblem, z: np.ndarray, soft: bool = False,
              penalty: float | None = None) -> float:
    """The QP objective at ``z`` (constant included, so 0 means every power met).

    ``soft`` adds the Eq. (18) penalty of the infeasibility fallback.
    """
    dy, dx = problem.grid.pitch
    wxx, wyy, wc = _data_weights(problem)
    P = problem.power
    f = 0.5 * np.sum(wxx * (_lxx(z, dx) + P) ** 2) + 0.5 * np.sum(wyy * (_lyy(z, dy) + P) ** 2)
    f += np.sum(wc * _mxy(z, dx, dy) ** 2)
    if soft:
        gam = _penalty(problem, penalty)
        for s, lo, hi in ((_dx(z, dx), problem.back_lo_x, problem.back_hi_x),
                          (_dy(z, dy), problem.back_lo_y, problem.back_hi_y)):
            f += 0.5 * gam * np.sum(np.maximum(s - hi, 0) ** 2 + np.maximum(lo - s, 0) ** 2)
    return float(f)


def _penalty(problem: FrontProblem, penalty: float | None) -> float:
    """γ of the softened constraints, scaled like the data term's slope sensitivity."""
    dy, dx = problem.grid.pitch
    scale = float(problem.weight.mean()) / (dx * dy)
    return (SOFT_PENALTY if penalty is None else penalty) * scale


# ---------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class FrontSolution:
    """A solved front layer with its constraint report.

    Attributes
    ----------
    height : ndarray
        ``z1`` on ``grid`` (m), mean zero.
    grid : Grid
    objective : float
        QP objective (penalty included in soft mode).
    solver : str
    iterations : int
    seconds : float
    soft : bool
        Whether the infeasibility fallback (softened Eq. 18) was used.
    front_violation : float
        Largest excess of ``|s1|`` over S_M (Eq. 13), ≥ 0.
    back_violation : float
        Largest excess over the Eq. (18) interval, ≥ 0.
    back_violation_x, back_violation_y : ndarray
        Per-edge Eq. (18) excess (slope units), for maps of what was given up.
    converged : bool
    duals : tuple or None
        ADMM state for a warm start.
    """

    height: np.ndarray
    grid: Grid
    objective: float
    solver: str
    iterations: int
    seconds: float
    soft: bool
    front_violation: float
    back_violation: float
    back_violation_x: np.ndarray = field(repr=False)
    back_violation_y: np.ndarray = field(repr=False)
    converged: bool = True
    duals: tuple | None = field(default=None, repr=False)

    def report(self) -> dict:
        """JSON-able summary: what held, what was given up and where."""
        bad_x = np.argwhere(self.back_violation_x > 1e-9)
        bad_y = np.argwhere(self.back_violation_y > 1e-9)
        worst = None
        if bad_x.size or bad_y.size:
            if self.back_violation_x.max(initial=0) >= self.back_violation_y.max(initial=0):
                i, j = np.unravel_index(int(np.argmax(self.back_violation_x)), self.back_violation_x.shape)
                y = self.grid.origin[0] + i * self.grid.pitch[0]
                x = self.grid.origin[1] + (j + 0.5) * self.grid.pitch[1]
            else:
                i, j = np.unravel_index(int(np.argmax(self.back_violation_y)), self.back_violation_y.shape)
                y = self.grid.origin[0] + (i + 0.5) * self.grid.pitch[0]
                x = self.grid.origin[1] + j * self.grid.pitch[1]
            worst = {"x_m": float(x), "y_m": float(y)}
        return {
            "solver": self.solver,
            "iterations": self.iterations,
            "seconds": self.seconds,
            "objective": self.objective,
            "converged": self.converged,
            "fallback_softened_eq18": self.soft,
            "front_slope_excess_eq13": self.front_violation,
            "back_slope_excess_eq18": self.back_violation,
            "edges_violating_eq18": int(len(bad_x) + len(bad_y)),
            "worst_eq18_edge": worst,
        }


def _violations(problem: FrontProblem, z: np.ndarray):
    dy, dx = problem.grid.pitch
    sx, sy = _dx(z, dx), _dy(z, dy)
    S = problem.slope_bound
    front = max(float(np.max(np.abs(sx)) - S), float(np.max(np.abs(sy)) - S), 0.0)
    vx = np.maximum(np.maximum(sx - problem.back_hi_x, problem.back_lo_x - sx), 0.0)
    vy = np.maximum(np.maximum(sy - problem.back_hi_y, problem.back_lo_y - sy), 0.0)
    return front, float(max(vx.max(initial=0.0), vy.max(initial=0.0))), vx, vy


def _finish(problem, z, solver, iters, seconds, soft, penalty, converged, duals=None):
    z = z - z.mean()
    fv, bv, vx, vy = _violations(problem, z)
    return FrontSolution(z, problem.grid, objective(problem, z, soft, penalty), solver, iters,
                         seconds, soft, fv, bv, vx, vy, converged, duals)


# ---------------------------------------------------------------------------
# fast path: ADMM with DCT-diagonal z-updates
# ---------------------------------------------------------------------------

# ---------------------------------------------------------------------------
# compiled ADMM kernels (one fused pass per half-iteration)
# ---------------------------------------------------------------------------
# Serial on purpose: a pass takes 0.1-1.5 ms, and on the loaded 2-core machine
# the numba-parallel versions measured 36x (192x108) and 7x (384x216) slower.

@nb.njit(cache=True, inline="always")
def _soft_box_1(a, lo, hi, g, S):
    """Scalar prox of 1/2 (v-a)^2 + g/2 [(v-hi)_+^2 + (lo-v)_+^2] over |v| <= S."""
    v = a
    if a > hi or a < lo:
        vb = (a + g * (hi + lo)) / (1.0 + 2.0 * g)
        if vb > hi and vb < lo:
            v = vb
        elif a > hi:
            vu = (a + g * hi) / (1.0 + g)
            if vu >= lo:
                v = vu
        else:
            vl = (a + g * lo) / (1.0 + g)
            if vl <= hi:
                v = vl
    if v > S:
        v = S
    elif v < -S:
        v = -S
    return v


@nb.njit(cache=True)
def _k_rhs(u1, u2, u3, v1, v2, l1, l2, l3, m1, m2, dx, dy, sigma, out):
    """``out = Lxx(u1-l1) + Lyy(u2-l2) + 2 Mxy'(u3-l3) + σ (Dx'(v1-m1) + Dy'(v2-m2))``."""
    ny, nx = out.shape
    ixx = 1.0 / (dx * dx)
    iyy = 1.0 / (dy * dy)
    ixy = 2.0 / (dx * dy)
    sx = sigma / dx
    sy = sigma / dy
    for i in nb.prange(ny):
        for j in range(nx):
            a = u1[i, j] - l1[i, j]
            acc = 0.0
            if j > 0:
                acc += (u1[i, j - 1] - l1[i, j - 1] - a) * ixx
                acc += (v1[i, j - 1] - m1[i, j - 1]) * sx
            if j < nx - 1:
                acc += (u1[i, j + 1] - l1[i, j + 1] - a) * ixx
                acc -= (v1[i, j] - m1[i, j]) * sx
            b = u2[i, j] - l2[i, j]
            if i > 0:
                acc += (u2[i - 1, j] - l2[i - 1, j] - b) * iyy
                acc += (v2[i - 1, j] - m2[i - 1, j]) * sy
            if i < ny - 1:
                acc += (u2[i + 1, j] - l2[i + 1, j] - b) * iyy
                acc -= (v2[i, j] - m2[i, j]) * sy
            # Mxy' c at node (i, j): c[i-1,j-1] - c[i,j-1] - c[i-1,j] + c[i,j]
            c = 0.0
            if i > 0 and j > 0:
                c += u3[i - 1, j - 1] - l3[i - 1, j - 1]
            if i < ny - 1 and j > 0:
                c -= u3[i, j - 1] - l3[i, j - 1]
            if i > 0 and j < nx - 1:
                c -= u3[i - 1, j] - l3[i - 1, j]
            if i < ny - 1 and j < nx - 1:
                c += u3[i, j] - l3[i, j]
            out[i, j] = acc + c * ixy


@nb.njit(cache=True)
def _k_delta(rhs, prev, out):
    """``out = rhs - prev`` (rounded to ``out``'s precision), then ``prev = rhs``."""
    ny, nx = rhs.shape
    for i in range(ny):
        for j in range(nx):
            out[i, j] = rhs[i, j] - prev[i, j]
            prev[i, j] = rhs[i, j]


@nb.njit(cache=True)
def _k_update(z, u1, u2, u3, v1, v2, l1, l2, l3, m1, m2, du1, du2, du3, dv1, dv2,
              wxx, wyy, P, cxx, cyy, ccc, lox, hix, loy, hiy, dx, dy, rho, alpha, soft, g, S, sigma,
              norms, check):
    """Relaxed u/v updates (closed-form proxes) and dual ascent, in one pass.

    ``cxx, cyy, ccc`` are the reciprocals ``1/(w + ρ)`` of the data proxes.
    With ``check``, writes the u/v changes into ``du*``/``dv*`` and the squared
    norms ``|Kz - u|^2, |Kz|^2, |u|^2, |λ|^2`` (in the splitting's metric) into
    ``norms``; otherwise skips that bookkeeping.
    """
    ny, nx = z.shape
    ixx = 1.0 / (dx * dx)
    iyy = 1.0 / (dy * dy)
    ixy = 1.0 / (dx * dy)
    idx = 1.0 / dx
    idy = 1.0 / dy
    beta = 1.0 - alpha
    rows = np.zeros((ny, 4))
    for i in nb.prange(ny):
        npr = 0.0
        nk = 0.0
        nu = 0.0
        nl = 0.0
        for j in range(nx):
            zc = z[i, j]
            # Lxx, Lyy (Neumann symmetric)
            k1 = 0.0
            if j > 0:
                k1 += (z[i, j - 1] - zc) * ixx
            if j < nx - 1:
                k1 += (z[i, j + 1] - zc) * ixx
            k2 = 0.0
            if i > 0:
                k2 += (z[i - 1, j] - zc) * iyy
            if i < ny - 1:
                k2 += (z[i + 1, j] - zc) * iyy
            r = alpha * k1 + beta * u1[i, j]
            uo = u1[i, j]
            un = (rho * (r + l1[i, j]) - wxx[i, j] * P[i, j]) * cxx[i, j]
            u1[i, j] = un
            l1[i, j] += r - un
            if check:
                du1[i, j] = un - uo
                npr += (k1 - un) ** 2
                nk += k1 * k1
                nu += un * un
                nl += l1[i, j] ** 2
            r = alpha * k2 + beta * u2[i, j]
            uo = u2[i, j]
            un = (rho * (r + l2[i, j]) - wyy[i, j] * P[i, j]) * cyy[i, j]
            u2[i, j] = un
            l2[i, j] += r - un
            if check:
                du2[i, j] = un - uo
                npr += (k2 - un) ** 2
                nk += k2 * k2
                nu += un * un
                nl += l2[i, j] ** 2
            if i < ny - 1 and j < nx - 1:
                k3 = (z[i + 1, j + 1] - z[i + 1, j] - z[i, j + 1] + zc) * ixy
                r = alpha * k3 + beta * u3[i, j]
                uo = u3[i, j]
                un = rho * (r + l3[i, j]) * ccc[i, j]
                u3[i, j] = un
                l3[i, j] += r - un
                if check:
                    du3[i, j] = un - uo
                    npr += 2.0 * (k3 - un) ** 2
                    nk += 2.0 * k3 * k3
                    nu += 2.0 * un * un
                    nl += 2.0 * l3[i, j] ** 2
            if j < nx - 1:
                s = (z[i, j + 1] - zc) * idx
                r = alpha * s + beta * v1[i, j]
                vo = v1[i, j]
                b = r + m1[i, j]
                if soft:
                    vn = _soft_box_1(b, lox[i, j], hix[i, j], g, S)
                else:
                    vn = min(max(b, lox[i, j]), hix[i, j])
                v1[i, j] = vn
                m1[i, j] += r - vn
                if check:
                    dv1[i, j] = vn - vo
                    npr += sigma * (s - vn) ** 2
                    nk += sigma * s * s
                    nu += sigma * vn * vn
                    nl += sigma * m1[i, j] ** 2
            if i < ny - 1:
                s = (z[i + 1, j] - zc) * idy
                r = alpha * s + beta * v2[i, j]
                vo = v2[i, j]
                b = r + m2[i, j]
                if soft:
                    vn = _soft_box_1(b, loy[i, j], hiy[i, j], g, S)
                else:
                    vn = min(max(b, loy[i, j]), hiy[i, j])
                v2[i, j] = vn
                m2[i, j] += r - vn
                if check:
                    dv2[i, j] = vn - vo
                    npr += sigma * (s - vn) ** 2
                    nk += sigma * s * s
                    nu += sigma * vn * vn
                    nl += sigma * m2[i, j] ** 2
        rows[i, 0] = npr
        rows[i, 1] = nk
        rows[i, 2] = nu
        rows[i, 3] = nl
    if check:
        for k in range(4):
            norms[k] = rows[:, k].sum()


def solve_admm(problem: FrontProblem, soft: bool = False, penalty: float | None = None,
               tol: float = ADMM_TOLERANCE, max_iter: int = 5000, warm: FrontSolution | None = None,
               workers: int | None = None, rho: float | None = None,
               sigma: float | None = None, relaxation: float | None = None,
               polish: bool = True) -> FrontSolution:
    """Solve the front-layer QP by ADMM with DCT-diagonal linear solves.

    Each iteration is one compiled pass for the right-hand side, one DCT-II
    pair for the z-update (diagonal normal matrix) and one compiled pass for
    the relaxed u/v proxes, the dual ascent and the residual norms.

    Parameters
    ----------
    problem : FrontProblem
    soft : bool
        Use the infeasibility fallback (Eq. 18 as a penalty, Eq. 13 hard).
    penalty : float, optional
        Relative γ of the softened constraints (default :data:`SOFT_PENALTY`).
    tol : float
        Relative primal/dual residual tolerance.
    max_iter : int
    warm : FrontSolution, optional
        A previous solution (e.g. the last frame) to start from; its ADMM
        state is reused when the grid matches.
    workers : int, optional
        Threads for :mod:`scipy.fft` (default: all cores).
    rho : float, optional
        Initial ADMM penalty relative to the data weight scale (default :data:`ADMM_RHO`).
    sigma : float, optional
        Weight of the slope blocks (default :data:`ADMM_SIGMA`).
    relaxation : float, optional
        Over-relaxation factor in (0, 2) (default :data:`ADMM_RELAXATION`).
    polish : bool
        Hard mode: finish with :func:`polish_unconstrained` (kept only where
        no constraint binds; the solver is then reported as "admm-dct+cg").
    """
    t0 = time.perf_counter()
    ny, nx = problem.shape
    dy, dx = problem.grid.pitch
    # small transforms: thread start-up costs more than it saves
    workers = workers or (1 if ny * nx < SMALL_FFT else -1)
    wxx, wyy, wc = _data_weights(problem)
    P = np.ascontiguousarray(problem.power, dtype=float)
    S = float(problem.slope_bound)
    if soft:
        lox, hix, loy, hiy = problem.back_lo_x, problem.back_hi_x, problem.back_lo_y, problem.back_hi_y
        gam = _penalty(problem, penalty)
    else:
        lox, hix, loy, hiy = problem.hard_bounds()
        if np.any(lox > hix) or np.any(loy > hiy):
            raise FeasibilityError("empty slope interval (Eq. 13 and Eq. 18 conflict); use soft=True")
        gam = 0.0
    lox, hix, loy, hiy = (np.ascontiguousarray(a, dtype=float) for a in (lox, hix, loy, hiy))
    wscale = float(problem.weight.mean())
    rho_h = (ADMM_RHO if rho is None else rho) * wscale
    # slope blocks: balance the operator scales (Hessian ~ 1/Δ^2 vs slope ~ 1/Δ)
    sigma = (ADMM_SIGMA if sigma is None else sigma) / (dx * dy)
    ax = (4.0 * np.sin(np.pi * np.arange(nx) / (2 * nx)) ** 2) / dx ** 2
    ay = (4.0 * np.sin(np.pi * np.arange(ny) / (2 * ny)) ** 2) / dy ** 2
    AX, AY = np.meshgrid(ax, ay)
    hess_eig = AX ** 2 + AY ** 2 + 2.0 * AX * AY  # Lxx'Lxx + Lyy'Lyy + 2 Mxy'Mxy
    slope_eig = AX + AY
    base_den = hess_eig + sigma * slope_eig
    base_den[0, 0] = 1.0
    inv_den = 1.0 / base_den  # times rho / rho = 1: the z-update does not depend on rho
    inv_den[0, 0] = 0.0
    # state
    if warm is not None and warm.height.shape == (ny, nx) and warm.duals is not None:
        z = warm.height.copy()
        u1, u2, u3, v1, v2, l1, l2, l3, m1, m2, rho_rel = (
            a.copy() if isinstance(a, np.ndarray) else a for a in warm.duals)
        rho_h = rho_rel * wscale
    else:
        z = np.zeros((ny, nx)) if warm is None else warm.height.copy()
        u1, u2, u3 = _lxx(z, dx), _lyy(z, dy), _mxy(z, dx, dy)
        v1 = np.clip(_dx(z, dx), -S, S)
        v2 = np.clip(_dy(z, dy), -S, S)
        l1, l2, l3 = np.zeros_like(u1), np.zeros_like(u2), np.zeros_like(u3)
        m1, m2 = np.zeros_like(v1), np.zeros_like(v2)
    du1, du2, du3 = np.zeros_like(u1), np.zeros_like(u2), np.zeros_like(u3)
    dv1, dv2 = np.zeros_like(v1), np.zeros_like(v2)
    zero = (np.zeros_like(u1), np.zeros_like(u2), np.zeros_like(u3), np.zeros_like(v1),
            np.zeros_like(v2))
    rhs = np.empty((ny, nx))
    norms = np.zeros(4)
    cxx, cyy, ccc = 1.0 / (wxx + rho_h), 1.0 / (wyy + rho_h), 1.0 / (wc + rho_h)
    alpha = ADMM_RELAXATION if relaxation is None else float(relaxation)
    if not 0.0 < alpha < 2.0:
        raise ConfigError(f"ADMM relaxation must lie in (0, 2), got {relaxation!r}")
    converged = False
    it = 0
    inv_den32 = inv_den.astype(np.float32)
    rhs_prev = np.empty((ny, nx))
    delta32 = np.empty((ny, nx), dtype=np.float32)
    for it in range(1, max_iter + 1):
        check = it % CHECK_EVERY == 0 or it == max_iter
        # z-update: (K'K) z = K'(u - λ), diagonal in DCT-II
        _k_rhs(u1, u2, u3, v1, v2, l1, l2, l3, m1, m2, dx, dy, sigma, rhs)
        if check or it == 1:
            # exact (float64) solve; resets the round-off of the increments below
            zh = sfft.dctn(rhs, type=2, norm="ortho", workers=workers)
            zh *= inv_den
            z = sfft.idctn(zh, type=2, norm="ortho", workers=workers, overwrite_x=True)
            rhs_prev[...] = rhs
        else:
            # the solve is linear: add the solve of the right-hand side's change,
            # in single precision (its round-off is 1e-7 of the change, which
            # shrinks as ADMM converges; at most CHECK_EVERY - 1 of them add up
            # before the next exact solve)
            _k_delta(rhs, rhs_prev, delta32)
            dh = sfft.dctn(delta32, type=2, norm="ortho", workers=workers, overwrite_x=True)
            dh *= inv_den32
            z += sfft.idctn(dh, type=2, norm="ortho", workers=workers, overwrite_x=True)
        g = gam / (rho_h * sigma) if soft else 0.0
        _k_update(z, u1, u2, u3, v1, v2, l1, l2, l3, m1, m2, du1, du2, du3, dv1, dv2,
                  wxx, wyy, P, cxx, cyy, ccc, lox, hix, loy, hiy, dx, dy, rho_h, alpha, soft, g, S,
                  sigma, norms, check)
        if check:
            pr = math.sqrt(norms[0])
            nk, nu, nl = math.sqrt(norms[1]), math.sqrt(norms[2]), math.sqrt(norms[3])
            # dual residual ρ K'(u - u_old), measured in the same metric via the DCT eigenvalues
            _k_rhs(du1, du2, du3, dv1, dv2, *zero, dx, dy, sigma, rhs)
            dh = sfft.dctn(rhs, type=2, norm="ortho", workers=workers)
            dual = math.sqrt(float(np.sum(dh * dh * inv_den)))
            eps_p = tol * max(nk, nu, 1e-30)
            eps_d = tol * max(nl, 1e-30)
            if pr <= eps_p and dual <= eps_d:
                converged = True
                break
            # residual balancing (cheap: the DCT basis does not change)
            if it % 50 == 0:
                rp, rd = pr / max(nk, nu, 1e-30), dual / max(nl, 1e-30)
                if rp > 10 * rd or rd > 10 * rp:
                    fac = math.sqrt(rp / max(rd, 1e-30))
                    fac = min(max(fac, 0.1), 10.0)
                    rho_h *= fac
                    for lam in (l1, l2, l3, m1, m2):
                        lam /= fac
                    cxx, cyy, ccc = 1.0 / (wxx + rho_h), 1.0 / (wyy + rho_h), 1.0 / (wc + rho_h)
    # final feasibility: the z-iterate meets the boxes only to tolerance;
    # the returned slopes are reported as they are (no silent fix-up).
    duals = (u1, u2, u3, v1, v2, l1, l2, l3, m1, m2, rho_h / wscale)
    name = "admm-dct"
    if polish and converged and not soft:
        zp = polish_unconstrained(problem, z, workers=workers)
        if zp is not None:
            z, name = zp, "admm-dct+cg"
    seconds = time.perf_counter() - t0
    return _finish(problem, z, name, it, seconds, soft, penalty, converged, duals)


@nb.njit(cache=True)
def _k_hessian_apply(z, wxx, wyy, wc, dx, dy, t1, t2, t3, out):
    """``out = Q z`` with ``Q = Lxx Wxx Lxx + Lyy Wyy Lyy + 2 Mxy' Wc Mxy`` (the cost's Hessian)."""
    ny, nx = z.shape
    ixx = 1.0 / (dx * dx)
    iyy = 1.0 / (dy * dy)
    ixy = 1.0 / (dx * dy)
    for i in range(ny):
        for j in range(nx):
            zc = z[i, j]
            k1 = 0.0
            if j > 0:
                k1 += z[i, j - 1] - zc
            if j < nx - 1:
                k1 += z[i, j + 1] - zc
            t1[i, j] = wxx[i, j] * k1 * ixx
            k2 = 0.0
            if i > 0:
                k2 += z[i - 1, j] - zc
            if i < ny - 1:
                k2 += z[i + 1, j] - zc
            t2[i, j] = wyy[i, j] * k2 * iyy
            if i < ny - 1 and j < nx - 1:
                t3[i, j] = wc[i, j] * (z[i + 1, j + 1] - z[i + 1, j] - z[i, j + 1] + zc) * ixy
    for i in range(ny):
        for j in range(nx):
            a = t1[i, j]
            acc = 0.0
            if j > 0:
                acc += (t1[i, j - 1] - a) * ixx
            if j < nx - 1:
                acc += (t1[i, j + 1] - a) * ixx
            b = t2[i, j]
            if i > 0:
                acc += (t2[i - 1, j] - b) * iyy
            if i < ny - 1:
                acc += (t2[i + 1, j] - b) * iyy
            c = 0.0
            if i > 0 and j > 0:
                c += t3[i - 1, j - 1]
            if i < ny - 1 and j > 0:
                c -= t3[i, j - 1]
            if i > 0 and j < nx - 1:
                c -= t3[i - 1, j]
            if i < ny - 1 and j < nx - 1:
                c += t3[i, j]
            out[i, j] = acc + 2.0 * c * ixy


def polish_unconstrained(problem: FrontProblem, z: np.ndarray, max_iter: int = POLISH_ITERATIONS,
                         rtol: float = POLISH_RTOL, workers: int | None = None) -> np.ndarray | None:
    """Refine an ADMM solution by conjugate gradients on the cost alone; keep it only if feasible.

    Where no slope constraint binds at the optimum, the QP's optimum is the
    unconstrained one, ``Q z = -c``. Preconditioned CG (the DCT inverse of the
    unweighted Hessian, scaled by the mean weight) started from the ADMM
    iterate removes the slow remainder of its error: the energy norm falls
    monotonically, so the objective can only drop. The change is kept free of
    the cost's null space (mean and tilts, which the constraints fix), and
    the result is returned only if it meets Eqs. (13) and (18) at least as
    well as ``z`` did — a binding constraint makes the unconstrained step
    infeasible, and then ``None`` says the ADMM solution stands.

    Stops when one step lowers the objective by less than ``rtol`` of it.
    """
    ny, nx = problem.shape
    dy, dx = problem.grid.pitch
    workers = workers or (1 if ny * nx < SMALL_FFT else -1)
    wxx, wyy, wc = _data_weights(problem)
    P = problem.power
    c = _lxx(wxx * P, dx) + _lyy(wyy * P, dy)
    t1, t2, t3 = np.empty((ny, nx)), np.empty((ny, nx)), np.empty((ny - 1, nx - 1))
    q = np.empty((ny, nx))

    def apply(v):
        _k_hessian_apply(v, wxx, wyy, wc, dx, dy, t1, t2, t3, q)
        return q

    ax = (4.0 * np.sin(np.pi * np.arange(nx) / (2 * nx)) ** 2) / dx ** 2
    ay = (4.0 * np.sin(np.pi * np.arange(ny) / (2 * ny)) ** 2) / dy ** 2
    lam = (ax[None, :] + ay[:, None]) ** 2 * float(problem.weight.mean())
    lam[0, 0] = 1.0
    inv = 1.0 / lam
    inv[0, 0] = 0.0

    def precond(r):
        h = sfft.dctn(r, type=2, norm="ortho", workers=workers)
        h *= inv
        return sfft.idctn(h, type=2, norm="ortho", workers=workers, overwrite_x=True)

    f0 = objective(problem, z)
    x = z.copy()
    r = -c - apply(x)
    y = precond(r)
    p = y.copy()
    ry = float(np.vdot(r, y))
    drop = 0.0
    for _ in range(max_iter):
        Ap = apply(p)
        pAp = float(np.vdot(p, Ap))
        if not pAp > 0.0 or not ry > 0.0:
            break
        a = ry / pAp
        x += a * p
        r -= a * Ap
        drop = 0.5 * ry * a  # objective decrease of this exact line search
        y = precond(r)
        ry_new = float(np.vdot(r, y))
        p = y + (ry_new / ry) * p
        ry = ry_new
        if drop < rtol * abs(f0):
            break
    # keep the null space (mean, tilts) of the ADMM solution: only its constraints fix it
    d = x - z
    Yc, Xc = np.mgrid[0:ny, 0:nx]
    basis = np.stack([np.ones(d.size), (Xc - Xc.mean()).ravel(), (Yc - Yc.mean()).ravel()], axis=1)
    d -= (basis @ np.linalg.lstsq(basis, d.ravel(), rcond=None)[0]).reshape(d.shape)
    x = z + d
    f1 = objective(problem, x)
    fv0, bv0, _, _ = _violations(problem, z - z.mean())
    fv1, bv1, _, _ = _violations(problem, x - x.mean())
    if f1 <= f0 and fv1 <= fv0 and bv1 <= bv0:
        return x
    return None


# ---------------------------------------------------------------------------
# reference path: the same QP as sparse matrices, solved by PIQP
# ---------------------------------------------------------------------------

def _diff_1d(n: int, h: float) -> sp.csr_matrix:
    return sp.diags([-np.ones(n - 1), np.ones(n - 1)], [0, 1], shape=(n - 1, n), format="csr") / h


@dataclass(frozen=True)
class QPMatrices:
    """``min 1/2 x'Qx + c'x + const`` s.t. ``lo <= A x <= hi``, scaled for the solver.

    ``z = z_scale * x`` (x raveled row-major) and the true objective is
    ``obj_scale * (1/2 x'Qx + c'x + const)``; slope rows are multiplied by
    ``sqrt(dx dy)/ (dx dy)`` relative to slopes, bounds alike, so that rows
    and entries are of order one.
    """

    Q: sp.csc_matrix
    c: np.ndarray
    const: float
    A: sp.csc_matrix
    lo: np.ndarray
    hi: np.ndarray
    n_z: int
    z_scale: float = 1.0
    obj_scale: float = 1.0


def qp_matrices(problem: FrontProblem) -> QPMatrices:
    """The hard-constrained front-layer QP (Eq. 12 in 2D, Eqs. 13 and 18) as sparse matrices."""
    ny, nx = problem.shape
    dy, dx = problem.grid.pitch
    Dx1, Dy1 = _diff_1d(nx, dx), _diff_1d(ny, dy)
    Iy, Ix = sp.identity(ny, format="csr"), sp.identity(nx, format="csr")
    Lx1 = -(Dx1.T @ Dx1)
    Ly1 = -(Dy1.T @ Dy1)
    Lx = sp.kron(Iy, Lx1, format="csr")
    Ly = sp.kron(Ly1, Ix, format="csr")
    M = sp.kron(Dy1, Dx1, format="csr")
    Gx = sp.kron(Iy, Dx1, format="csr")
    Gy = sp.kron(Dy1, Ix, format="csr")
    wxx, wyy, wc = _data_weights(problem)
    P = problem.power.ravel()
    Wx, Wy, Wc = sp.diags(wxx.ravel()), sp.diags(wyy.ravel()), sp.diags(wc.ravel())
    Q = (Lx.T @ Wx @ Lx + Ly.T @ Wy @ Ly + 2.0 * M.T @ Wc @ M).tocsc()
    c = Lx.T @ (wxx.ravel() * P) + Ly.T @ (wyy.ravel() * P)
    const = 0.5 * float(np.sum(wxx.ravel() * P * P) + np.sum(wyy.ravel() * P * P))
    lox, hix, loy, hiy = problem.hard_bounds()
    A = sp.vstack([Gx, Gy]).tocsc()
    lo = np.concatenate([lox.ravel(), loy.ravel()])
    hi = np.concatenate([hix.ravel(), hiy.ravel()])
    # scale for the solver: x = z / (dx dy), objective / mean(W), slope rows * Δ
    s_z = dx * dy
    wbar = float(problem.weight.mean())
    delta = math.sqrt(dx * dy)
    return QPMatrices((Q * (s_z * s_z / wbar)).tocsc(), np.asarray(c).ravel() * (s_z / wbar),
                      const / wbar, (A * (s_z / delta)).tocsc(), lo / delta, hi / delta, ny * nx,
                      s_z, wbar)


def _canonical(M) -> sp.csc_matrix:
    """CSC with summed duplicates and sorted indices (PIQP reads the raw arrays)."""
    M = sp.csc_matrix(M, dtype=float)
    M.sum_duplicates()
    M.sort_indices()
    M.eliminate_zeros()
    return M


def solve_piqp(problem: FrontProblem, soft: bool = False, penalty: float | None = None,
               eps: float | None = None, max_iter: int = 500) -> FrontSolution:
    """Solve the front-layer QP exactly with the sparse interior-point solver PIQP.

    The constant mode is fixed by ``Σ z = 0``. In ``soft`` mode, Eq. (18) is
    moved into slacks ``e`` with penalty ``γ/2 |e|^2``
    (``A z - e_hi <= hi``, ``A z + e_lo >= lo``), Eq. (13) stays hard.

    Raises
    ------
    FeasibilityError
        If PIQP proves the hard problem infeasible or fails.
    """
    try:
        import piqp
    except ImportError as exc:  # pragma: no cover - optional extra
        raise ConfigError("the reference QP solver needs the 'qp' extra (piqp)") from exc
    t0 = time.perf_counter()
    m = qp_matrices(problem)
    n = m.n_z
    S = problem.slope_bound
    ones = sp.csc_matrix(np.ones((1, n)))
    if not soft:
        lo, hi = m.lo, m.hi
        if np.any(lo > hi):
            raise FeasibilityError("empty slope interval (Eq. 13 and Eq. 18 conflict); use soft=True")
        Pm, c, G = m.Q, m.c, m.A
        h_l, h_u = lo, hi
        Aeq = ones
        x_l = x_u = None
    else:
        dy, dx = problem.grid.pitch
        delta = math.sqrt(dx * dy)
        # penalty on slope excess e (slope units): γ/2 e^2; with e scaled like the rows (e/Δ)
        gam = _penalty(problem, penalty) * delta * delta / m.obj_scale
        k = m.A.shape[0]
        blo = np.concatenate([problem.back_lo_x.ravel(), problem.back_lo_y.ravel()]) / delta
        bhi = np.concatenate([problem.back_hi_x.ravel(), problem.back_hi_y.ravel()]) / delta
        S = S / delta
        Pm = sp.block_diag([m.Q, gam * sp.identity(2 * k)], format="csc")
        c = np.concatenate([m.c, np.zeros(2 * k)])
        Z = sp.csc_matrix((k, k))
        I = sp.identity(k, format="csc")
        G = sp.vstack([sp.hstack([m.A, Z, Z]),          # Eq. (13), hard
                       sp.hstack([m.A, -I, Z]),         # s - e_hi <= hi
                       sp.hstack([m.A, Z, I])]).tocsc()  # s + e_lo >= lo
        big = np.inf
        h_l = np.concatenate([np.full(k, -S), np.full(k, -big), blo])
        h_u = np.concatenate([np.full(k, S), bhi, np.full(k, big)])
        Aeq = sp.hstack([ones, sp.csc_matrix((1, 2 * k))]).tocsc()
        x_l = x_u = None
        # PIQP rejects infinite two-sided rows poorly: replace by large finite values
        finite = 1e6 * S
        h_l = np.where(np.isfinite(h_l), h_l, -finite)
        h_u = np.where(np.isfinite(h_u), h_u, finite)
    if not soft:
        finite = 1e6 * S
        h_l = np.where(np.isfinite(h_l), h_l, -finite)
        h_u = np.where(np.isfinite(h_u), h_u, finite)
    solver = piqp.SparseSolver()
    if eps is not None:
        solver.settings.eps_abs = eps
        solver.settings.eps_rel = eps
    solver.settings.max_iter = max_iter
    solver.settings.verbose = False
    solver.setup(_canonical(Pm), c, _canonical(Aeq), np.zeros(1), _canonical(G), h_l, h_u, x_l, x_u)
    status = solver.solve()
    seconds = time.perf_counter() - t0
    if status == piqp.PIQP_PRIMAL_INFEASIBLE:
        raise FeasibilityError("the slope constraints (Eqs. 13, 18) admit no front layer; use soft=True")
    ok = status == piqp.PIQP_SOLVED
    if status not in (piqp.PIQP_SOLVED, piqp.PIQP_MAX_ITER_REACHED):
        raise FeasibilityError(f"PIQP failed on the front-layer QP (status {status})")
    x = np.asarray(solver.result.x)
    z = x[:n].reshape(problem.shape) * m.z_scale
    return _finish(problem, z, "piqp", int(solver.result.info.iter), seconds, soft, penalty, ok)


def upsampled_start(coarse: FrontSolution, grid: Grid) -> FrontSolution:
    """A warm start on ``grid`` from a solution on a coarser grid (heights only).

    The heights are interpolated bilinearly; the ADMM state is not carried.
    (Interpolating the coarse splitting variables and scaled duals as well
    was tried: the interpolated duals violate the fine grid's stationarity
    ``K'y = 0``, and the fine ADMM then took 4110 iterations instead of 220
    on the prototype step with logos.)
    """
    X, Y = grid.mesh()
    z = bilinear(coarse.height, coarse.grid, X, Y)
    return FrontSolution(z - z.mean(), grid, math.nan, coarse.solver, 0, 0.0, coarse.soft, math.nan,
                         math.nan, np.zeros((grid.shape[0], grid.shape[1] - 1)),
                         np.zeros((grid.shape[0] - 1, grid.shape[1])), False, None)


def coarse_to_fine_shapes(shape: tuple[int, int], coarsest: int = COARSEST_SIDE
                          ) -> list[tuple[int, int]]:
    """The grid ladder of :func:`solve_coarse_to_fine`, coarsest first, ``shape`` last.

    Halves the node count per axis while the shorter side stays at least
    ``coarsest`` nodes (192x108 -> 48x27, 96x54, 192x108).
    """
    out = [(int(shape[0]), int(shape[1]))]
    while min(out[-1]) // 2 >= max(int(coarsest), 3):
        out.append((out[-1][0] // 2, out[-1][1] // 2))
    return out[::-1]


def solve_coarse_to_fine(scene: Scene, geometry: DisplayGeometry, problem: FrontProblem,
                         soft: bool | None = None, coarsest: int = COARSEST_SIDE,
                         facets: SceneFacets | None = None,
                         **options) -> tuple[FrontSolution, list[dict]]:
    """Solve ``problem`` by the fast path, started from a ladder of coarser grids.

    Each level's QP is built for the same scene on a grid of half the nodes
    per axis (:func:`coarse_to_fine_shapes`), solved warm-started from the
    level below (:func:`upsampled_start`), and the finest level is
    ``problem`` itself, solved to the full tolerance: the result is the
    solution of ``problem`` whatever the start. With ``warm`` in ``options``
    (a previous frame on this grid) the ladder is skipped. The coarse levels fix the
    smooth, long-wavelength part of the lens, which a DCT-ADMM started from
    zero spends most of its iterations on.

    ``facets`` (:func:`scene_facets`) is shared by the levels' problems.
    Returns the solution and one record per level (shape, iterations, seconds, soft).
    """
    options = dict(options)
    warm = options.pop("warm", None)
    # a given warm start (e.g. the previous frame) is better than any ladder
    shapes = [problem.shape] if warm is not None else coarse_to_fine_shapes(problem.shape, coarsest)
    grids = [front_grid_for(geometry, scene, shape) for shape in shapes[:-1]] + [problem.grid]
    if len(grids) > 1 and facets is None:
        facets = scene_facets(scene, geometry.angular_range)
    levels: list[dict] = []
    coarse_options = dict(options)
    coarse_options["tol"] = COARSE_TOLERANCE_FACTOR * options.get("tol", ADMM_TOLERANCE)
    coarse_options["polish"] = False  # a start needs no polish
    for k, grid in enumerate(grids[:-1]):
        t0 = time.perf_counter()
        sol = solve(build_problem(scene, geometry, grid, facets=facets), solver="admm", soft=soft,
                    warm=warm, **coarse_options)
        levels.append({"shape": list(grid.shape), "iterations": sol.iterations,
                       "seconds": time.perf_counter() - t0, "soft": sol.soft})
        # the next level starts from these heights, interpolated
        warm = upsampled_start(sol, grids[k + 1])
    sol = solve(problem, solver="admm", soft=soft, warm=warm, **options)
    levels.append({"shape": list(problem.shape), "iterations": sol.iterations,
                   "seconds": sol.seconds, "soft": sol.soft})
    return sol, levels


def solve(problem: FrontProblem, solver: str = "admm", soft: bool | None = None,
          **options) -> FrontSolution:
    """Solve with ``solver`` ("admm" or "piqp"), falling back to soft constraints if needed.

    ``soft=None`` (default) tries the hard problem first and switches to the
    documented fallback (softened Eq. 18) when an interval is empty or the
    hard problem does not converge; ``True``/``False`` force a mode.
    """
    solvers = {"admm": solve_admm, "piqp": solve_piqp}
    if solver not in solvers:
        raise ConfigError(f"unknown front-layer solver {solver!r}; choose one of {sorted(solvers)}")
    fn = solvers[solver]
    if soft is not None:
        return fn(problem, soft=soft, **options)
    ex, ey = problem.empty_edges()
    if not (ex.any() or ey.any()):
        try:
            sol = fn(problem, soft=False, **options)
            if sol.converged and sol.back_violation < FEASIBLE_SLACK and sol.front_violation < FEASIBLE_SLACK:
                return sol
        except FeasibilityError:
            pass
    options.pop("warm", None)
    return fn(problem, soft=True, **options)
