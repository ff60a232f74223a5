"""Front-layer QP entry point: pick a solver and fall back to softened Eq. (18) when needed.

Infeasibility fallback
----------------------
Where Eq. (13) and Eq. (18) cannot both hold — an empty interval on some
edge, or boxes that no curl-free slope field meets — the back-layer
constraint (Eq. 18) is softened to the penalty
``γ/2 [(s1 - hi)_+^2 + (lo - s1)_+^2]`` while Eq. (13) stays hard. The
:class:`~passive3d.design.qp.solution.FrontSolution` then reports which edges
violate Eq. (18), by how much and where: what the design gave up.
"""

from __future__ import annotations

import numpy as np

from ...errors import ConfigError, FeasibilityError
from ...grid import Grid
from .admm import solve_admm
from .polish import polish_unconstrained
from .problem import FrontProblem
from .reference import solve_piqp
from .solution import FrontSolution, finish_solution

#: Conjugate-gradient steps that carry a smooth warm start to each piece of a torn
#: QP before its ADMM (:func:`torn_pieces`).
PIECE_POLISH_ITERATIONS = 200
#: Constraint excess (slope units) below which a hard solve counts as feasible;
#: ADMM meets its boxes to its residual tolerance, far below SLM slope steps.
FEASIBLE_SLACK = 1e-5


def solve(problem: FrontProblem, solver: str = "admm", soft: bool | None = None,
          **options) -> FrontSolution:
    """Solve with ``solver`` ("admm" or "piqp"), falling back to soft constraints if needed.

    ``soft=None`` (default) tries the hard problem first and switches to the
    documented fallback (softened Eq. 18) when an interval is empty or the
    hard problem does not converge; ``True``/``False`` force a mode.

    Parameters
    ----------
    problem : FrontProblem
        The QP.
    solver : {"admm", "piqp"}
        :func:`~passive3d.design.qp.admm.solve_admm` (fast path) or
        :func:`~passive3d.design.qp.reference.solve_piqp` (exact reference).
    soft : bool or None
        Force (True) or forbid (False) the fallback; None chooses.
    **options
        Passed to the solver (``warm`` only to the hard attempt).

    Returns
    -------
    FrontSolution
        The solution; ``soft`` says whether the fallback was used.

    Raises
    ------
    ConfigError
        If ``solver`` is unknown.
    """
    solvers = {"admm": solve_admm, "piqp": solve_piqp}
    if solver not in solvers:
        raise ConfigError(f"unknown front-layer solver {solver!r}; choose one of {sorted(solvers)}")
    if problem.cuts is not None:
        pieces = torn_pieces(problem)
        if pieces is not None:
            return _solve_pieces(problem, pieces, solver, soft, **options)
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


def torn_pieces(problem: FrontProblem) -> tuple[str, list[tuple[int, int]]] | None:
    """The rectangles a torn QP falls apart into, where its cuts are whole straight lines.

    A cut x-edge in every row of one column (and no cut y-edge) splits the
    grid into two independent QPs: no term of the torn objective and no
    constraint couples the two sides (:func:`~passive3d.design.qp.problem.torn_problem`),
    and each side's Neumann border is exactly the dropped curvature at the cut.
    Each piece is then solved on its own grid, where the DCT-ADMM needs no
    iterations to build the jump (on the full grid it converges slowly: the
    jump is a mode the dual updates grow step by step).

    Parameters
    ----------
    problem : FrontProblem
        A torn QP (``problem.cuts`` set).

    Returns
    -------
    (axis, spans) or None
        ``axis`` "x" (pieces side by side: column spans ``[a, b)``) or "y"
        (row spans), every piece at least 3 nodes wide; None where the cuts
        are not whole straight lines (the QP is then solved on the full grid).
    """
    cx, cy = problem.cuts
    ny, nx = problem.shape
    for axis, cut, other, n in (("x", cx, cy, nx), ("y", cy.T, cx.T, ny)):
        if other.any() or not cut.any():
            continue
        whole = cut.all(axis=0)
        if (cut.any(axis=0) & ~whole).any():
            return None
        ends = [0, *(np.nonzero(whole)[0] + 1), n]
        spans = [(int(a), int(b)) for a, b in zip(ends[:-1], ends[1:])]
        return (axis, spans) if min(b - a for a, b in spans) >= 3 else None
    return None


def _piece(problem: FrontProblem, axis: str, a: int, b: int) -> tuple[FrontProblem, tuple, tuple, tuple]:
    """The QP of one piece ``[a, b)`` of a torn problem, with its node, x-edge and y-edge slices."""
    g = problem.grid
    dy, dx = g.pitch
    if axis == "x":
        nodes, ex, ey = np.s_[:, a:b], np.s_[:, a:b - 1], np.s_[:, a:b]
        grid = Grid((g.shape[0], b - a), g.pitch, (g.origin[0], g.origin[1] + a * dx))
    else:
        nodes, ex, ey = np.s_[a:b, :], np.s_[a:b, :], np.s_[a:b - 1, :]
        grid = Grid((b - a, g.shape[1]), g.pitch, (g.origin[0] + a * dy, g.origin[1]))
    sub = FrontProblem(grid, problem.weight[nodes], problem.power[nodes], problem.slope_bound,
                       problem.back_lo_x[ex], problem.back_hi_x[ex], problem.back_lo_y[ey],
                       problem.back_hi_y[ey], problem.n_targets,
                       None if problem.power_y is None else problem.power_y[nodes])
    return sub, nodes, ex, ey


def _solve_pieces(problem: FrontProblem, pieces: tuple[str, list], solver: str, soft: bool | None,
                  **options) -> FrontSolution:
    """Solve each piece of a torn QP on its own and join the heights (the jump is free)."""
    axis, spans = pieces
    warm = options.pop("warm", None)
    kept = warm.duals[1] if (warm is not None and isinstance(warm.duals, tuple) and len(warm.duals) == 2
                             and warm.duals[0] == "pieces" and len(warm.duals[1]) == len(spans)) else None
    z = np.zeros(problem.shape)
    sols = []
    for i, (a, b) in enumerate(spans):
        sub, nodes, ex, ey = _piece(problem, axis, a, b)
        w = None
        if kept is not None and kept[i].height.shape == sub.shape:
            w = kept[i]
        elif warm is not None and warm.height.shape == problem.shape:
            h = warm.height[nodes]
            if solver == "admm" and not soft:
                # a smooth layer's heights are far from each piece's own lens: conjugate
                # gradients on the piece's cost first, kept where they stay feasible
                hp = polish_unconstrained(sub, h, max_iter=PIECE_POLISH_ITERATIONS)
                h = h if hp is None else hp
            w = FrontSolution(h, sub.grid, 0.0, "warm", 0, 0.0, warm.soft, 0.0, 0.0,
                              np.zeros(sub.back_lo_x.shape), np.zeros(sub.back_lo_y.shape))
        extra = {"warm": w} if solver == "admm" else {}
        sol = solve(sub, solver=solver, soft=soft, **extra, **options)
        z[nodes] = sol.height
        sols.append(sol)
    out = finish_solution(problem, z, f"{sols[0].solver} ({len(sols)} pieces)",
                          sum(s.iterations for s in sols), sum(s.seconds for s in sols),
                          any(s.soft for s in sols), options.get("penalty"),
                          all(s.converged for s in sols), ("pieces", tuple(sols)))
    return out
