"""The front-layer QP of Algorithm 1 (paper Sec. 4.1): its data on a 2D grid.

Problem
-------
On a coarse front-layer grid of pitch Δg (nodes ``x^i``) find heights ``z1``
minimising the 2D form of Eq. (12),

    f(z) = 1/2 Σ_i W_i [(∂xx z + P_i)^2 + (∂yy z + P_i)^2] + Σ_c W_c (∂xy z)^2,

i.e. asking the Hessian of ``z1`` to equal ``-P·I`` (a lens; a Laplacian-only
cost would admit astigmatic solutions). The problem carries one power per
axis, ``P^x`` (``power``) for ``∂xx`` and ``P^y`` (``power_y``) for ``∂yy``:
Eq. (12) sets both to ``P``; the traced-focus refinement
(:mod:`passive3d.design.refine`) moves each on its own, since where depth
varies one power per node cannot focus both axes. The weights and target powers come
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
of the cell's four node weights (:mod:`passive3d.design.qp.operators`).

Constraints per axis, on the forward differences ``s1 = (z_{k+1} - z_k)/Δ``:

* Eq. (13): ``|s1| <= S_M`` (the front layer must be showable), always hard;
* Eq. (18): ``|m/D - s1| <= S_M`` for every target slope product
  ``m = z^v s^v`` (micro-bumps included; the total facet slope cropped to
  ±Ω_M, since steeper facets reflect out of the visible range, Fig. 5b) met over
  the edge's Δg cell (Sec. 4.2: min/max over the coarse cell), i.e.
  ``max(m)/D - S_M <= s1 <= min(m)/D + S_M``.

:func:`build_problem` assembles both (Eqs. 11-13, 18) into a :class:`FrontProblem`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ...errors import ConfigError
from ...geometry import DisplayGeometry
from ...grid import Grid, bilinear, gradient
from ...scene import Scene

#: Floor weight relative to the mean neighbourhood weight: nodes no
#: neighbourhood reaches are pulled flat this weakly (it changes powers
#: inside the active region by ~this relative amount at most).
FLOOR_WEIGHT = 1e-4

#: Edges whose bound interval is narrower than this (slope units) are empty.
EMPTY_INTERVAL = 0.0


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
        ``P_i``: their weighted mean target power (1/m), Eq. (11); the x axis's
        when ``power_y`` is set.
    slope_bound : float
        S_M of Eq. (13), hard.
    back_lo_x, back_hi_x : ndarray, (ny, nx-1)
        Eq. (18) interval for x-slopes ``(z[:, k+1] - z[:, k]) / Δx``.
    back_lo_y, back_hi_y : ndarray, (ny-1, nx)
        Eq. (18) interval for y-slopes.
    n_targets : int
        Target points (nodes inside the scene footprint).
    power_y : ndarray, grid.shape, or None
        Target power of ``-∂yy z`` (1/m); None: ``power`` (an isotropic lens,
        Eq. 12).
    cuts : (cut_x, cut_y) or None
        A torn front layer (:func:`torn_problem`): edges, shapes (ny, nx-1) and
        (ny-1, nx), free of Eqs. (13) and (18) and of every curvature term that
        differences across them, so the height may jump there; None: smooth.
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
    power_y: np.ndarray | None = None
    cuts: tuple | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)`` of the front-layer grid."""
        return self.grid.shape

    def powers(self) -> tuple[np.ndarray, np.ndarray]:
        """The target powers of the two axes, ``(P^x, P^y)`` (1/m, grid.shape each).

        Returns
        -------
        px, py : ndarray, grid.shape
            Targets of ``-∂xx z`` and ``-∂yy z`` per node.
        """
        return self.power, self.power if self.power_y is None else self.power_y

    def hard_bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Intersection of Eq. (13) and Eq. (18) per edge: ``(lo_x, hi_x, lo_y, hi_y)``."""
        S = self.slope_bound
        lx, hx = np.maximum(self.back_lo_x, -S), np.minimum(self.back_hi_x, S)
        ly, hy = np.maximum(self.back_lo_y, -S), np.minimum(self.back_hi_y, S)
        if self.cuts is not None:
            cx, cy = self.cuts
            lx, hx = np.where(cx, -np.inf, lx), np.where(cx, np.inf, hx)
            ly, hy = np.where(cy, -np.inf, ly), np.where(cy, np.inf, hy)
        return lx, hx, ly, hy

    def empty_edges(self) -> tuple[np.ndarray, np.ndarray]:
        """Edges where Eq. (13) and Eq. (18) cannot both hold (masks for x- and y-edges)."""
        lx, hx, ly, hy = self.hard_bounds()
        return lx > hx + EMPTY_INTERVAL, ly > hy + EMPTY_INTERVAL


def target_powers(depth: np.ndarray, D: float) -> np.ndarray:
    """Front-layer power ``p = (z^v - D) / (D z^v)`` (1/m), Eq. (11).

    Parameters
    ----------
    depth : array_like
        Target depths ``z^v`` (m), any shape.
    D : float
        Layer distance (m).

    Returns
    -------
    ndarray, shape of ``depth``
        Target power of the front layer (1/m).
    """
    depth = np.asarray(depth, dtype=float)
    return (depth - D) / (D * depth)


def box_sum(grid: Grid, rows: np.ndarray, cols: np.ndarray, radius: np.ndarray,
            values: np.ndarray) -> np.ndarray:
    """Scatter each value over its square box of nodes and sum per node.

    Box ``j`` is centred on node ``(rows[j], cols[j])`` and covers the nodes
    within ``radius[j]`` of it along x and along y (clipped to the grid). The
    sum ``Σ_{j: i ∈ box j} values_j`` is computed with a summed-area table in
    O(N); it is the adjoint of the box average over the neighbourhoods of
    Eq. (12).

    Parameters
    ----------
    grid : Grid
        Node grid, shape (ny, nx), pitch (dy, dx) in m.
    rows, cols : ndarray of int, shape (n,)
        Centre node of each box.
    radius : ndarray, shape (n,)
        Half-width of each box (m).
    values : ndarray, shape (n,)
        Value each box spreads over its nodes.

    Returns
    -------
    ndarray, shape (ny, nx)
        Per node, the sum of the values of the boxes covering it.
    """
    ny, nx = grid.shape
    dy, dx = grid.pitch
    r = radius
    c0 = np.clip(np.ceil(cols - r / dx - 1e-9).astype(np.intp), 0, nx - 1)
    c1 = np.clip(np.floor(cols + r / dx + 1e-9).astype(np.intp), 0, nx - 1)
    r0 = np.clip(np.ceil(rows - r / dy - 1e-9).astype(np.intp), 0, ny - 1)
    r1 = np.clip(np.floor(rows + r / dy + 1e-9).astype(np.intp), 0, ny - 1)
    acc = np.zeros((ny + 1, nx + 1))
    np.add.at(acc, (r0, c0), values)
    np.add.at(acc, (r0, c1 + 1), -values)
    np.add.at(acc, (r1 + 1, c0), -values)
    np.add.at(acc, (r1 + 1, c1 + 1), values)
    return np.cumsum(np.cumsum(acc, axis=0), axis=1)[:ny, :nx]


def neighbourhood_weights(grid: Grid, target_mask: np.ndarray, depth: np.ndarray,
                          D: float, angular_range: float) -> tuple[np.ndarray, np.ndarray]:
    """Count ``n_i`` and power sum ``Σ p_j`` of the neighbourhoods covering each node.

    Target point j (node with ``target_mask``) at depth ``z_j`` covers the
    nodes within ``z_j Ω_M`` along x and along y (the square of z = 0
    crossings of its rays with tangents in ``[-Ω_M, Ω_M]^2``). Computed with
    a summed-area table, O(N) (:func:`box_sum`).

    Parameters
    ----------
    grid : Grid
        Front-layer grid, shape (ny, nx).
    target_mask : ndarray of bool, shape (ny, nx)
        Nodes that are target points.
    depth : ndarray, shape (ny, nx)
        Target depth at every node (m); read where ``target_mask``.
    D : float
        Layer distance (m).
    angular_range : float
        Ω_M (tangent).

    Returns
    -------
    count, power_sum : ndarray, shape (ny, nx)
        ``n_i`` and ``Σ p_j`` (1/m) over the neighbourhoods covering each node.
    """
    rows, cols = np.nonzero(target_mask)
    z = depth[rows, cols]
    p = target_powers(z, D)
    r = z * angular_range
    return box_sum(grid, rows, cols, r, np.ones_like(p)), box_sum(grid, rows, cols, r, p)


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
    """The visible facet ranges of every scene sample, both axes (see :class:`SceneFacets`).

    Parameters
    ----------
    scene : Scene
        Target (smooth depth, materials and BRDFs).
    angular_range : float
        Ω_M (tangent).

    Returns
    -------
    SceneFacets
        Per-sample facet ranges on the scene grid.
    """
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

    Parameters
    ----------
    geometry : DisplayGeometry
        Display (its layer size, m).
    scene : Scene
        Target (its dot size, m).
    shape : (ny, nx), optional
        Node counts; default one node per dot.

    Returns
    -------
    Grid
        Centred grid of ``shape`` nodes covering the layer.

    Raises
    ------
    ConfigError
        If the grid has fewer than 3 nodes on a side.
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

    Returns
    -------
    FrontProblem
        Weights and powers of Eq. (12) and the Eq. (18) intervals of every edge.

    Raises
    ------
    ConfigError
        If no front-layer node lies inside the scene footprint.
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



def tear_sides(scene: Scene, grid: Grid) -> np.ndarray:
    """Which side of the tear every front node lies on: the target's depth beyond its mid level.

    The depth is read at every node, continued past the footprint by its
    border (:func:`passive3d.grid.bilinear` clamps), so a step's tear runs
    across the whole layer and the two sides never join around its ends.

    Parameters
    ----------
    scene : Scene
        The target (its smooth depth).
    grid : Grid
        Front-layer grid, shape (ny, nx).

    Returns
    -------
    ndarray of bool, (ny, nx)
        True where the depth exceeds ``(min + max) / 2``.
    """
    X, Y = grid.mesh()
    depth = bilinear(scene.depth, scene.grid, X, Y)
    return depth > 0.5 * (float(np.min(scene.depth)) + float(np.max(scene.depth)))


def tear_edges(scene: Scene, grid: Grid) -> tuple[np.ndarray, np.ndarray]:
    """The edges of a front grid where the target's depth crosses its mid level: where to tear.

    The edges between the two sides of :func:`tear_sides`.

    Parameters
    ----------
    scene : Scene
        The target (its smooth depth).
    grid : Grid
        Front-layer grid, shape (ny, nx).

    Returns
    -------
    cut_x : ndarray of bool, (ny, nx-1)
        Edges between columns k and k+1 with the depth on either side of
        ``(min + max) / 2``.
    cut_y : ndarray of bool, (ny-1, nx)
        The same between rows.
    """
    above = tear_sides(scene, grid)
    return above[:, 1:] != above[:, :-1], above[1:, :] != above[:-1, :]


def torn_problem(problem: FrontProblem, cuts: tuple[np.ndarray, np.ndarray]) -> FrontProblem:
    """The QP of a front layer torn along ``cuts``: those edges free, each side its own lens.

    A cut edge carries neither Eq. (13) nor Eq. (18) (its forward difference
    is a height jump, not a slope), and the curvature terms that difference
    across it are dropped (:func:`passive3d.design.qp.data_weights`): ``∂xx``
    at both nodes of a cut x-edge, ``∂yy`` at both nodes of a cut y-edge,
    ``∂xy`` on every cell with a cut side. Where the depth varies along x, one
    smooth layer can focus y only with shear (``∂yy z = -P(x)`` forces
    ``∂xy z = -∂x P (y - y0)``); a torn one jumps by ``∝ (y - y0)^2`` instead.

    Parameters
    ----------
    problem : FrontProblem
        The smooth QP.
    cuts : (cut_x, cut_y)
        Boolean edge masks, shapes (ny, nx-1) and (ny-1, nx) (:func:`tear_edges`).

    Returns
    -------
    FrontProblem
        The same QP with ``cuts`` set and the cut edges' Eq. (18) intervals
        unbounded.

    Raises
    ------
    ConfigError
        If a mask does not have its edge shape.
    """
    cx, cy = (np.asarray(c, dtype=bool) for c in cuts)
    if cx.shape != problem.back_lo_x.shape or cy.shape != problem.back_lo_y.shape:
        raise ConfigError(f"cut masks must have shapes {problem.back_lo_x.shape} and {problem.back_lo_y.shape}, "
                          f"got {cx.shape} and {cy.shape}")
    inf = np.inf
    return replace(problem, cuts=(cx, cy),
                   back_lo_x=np.where(cx, -inf, problem.back_lo_x), back_hi_x=np.where(cx, inf, problem.back_hi_x),
                   back_lo_y=np.where(cy, -inf, problem.back_lo_y), back_hi_y=np.where(cy, inf, problem.back_hi_y))
