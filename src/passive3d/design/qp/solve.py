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

from ...errors import ConfigError, FeasibilityError
from .admm import solve_admm
from .problem import FrontProblem
from .reference import solve_piqp
from .solution import FrontSolution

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
