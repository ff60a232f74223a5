"""A solved front layer and its constraint report, shared by every solver of the QP."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...grid import Grid
from .operators import _dx, _dy, objective
from .problem import FrontProblem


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


def violations(problem: FrontProblem, z: np.ndarray
               ) -> tuple[float, float, np.ndarray, np.ndarray]:
    """Excess of the slopes of ``z`` over Eq. (13) and over the Eq. (18) intervals.

    Parameters
    ----------
    problem : FrontProblem
        The QP (its bounds).
    z : ndarray, shape (ny, nx)
        Front-layer heights (m).

    Returns
    -------
    front : float
        Largest excess of ``|s1|`` over S_M (Eq. 13), >= 0.
    back : float
        Largest excess over the Eq. (18) intervals, >= 0.
    vx, vy : ndarray, shapes (ny, nx-1) and (ny-1, nx)
        Per-edge Eq. (18) excess (slope units).
    """
    dy, dx = problem.grid.pitch
    sx, sy = _dx(z, dx), _dy(z, dy)
    if problem.cuts is not None:  # a cut edge's difference is a height jump, not a slope
        sx, sy = np.where(problem.cuts[0], 0.0, sx), np.where(problem.cuts[1], 0.0, sy)
    S = problem.slope_bound
    front = max(float(np.max(np.abs(sx)) - S), float(np.max(np.abs(sy)) - S), 0.0)
    vx = np.maximum(np.maximum(sx - problem.back_hi_x, problem.back_lo_x - sx), 0.0)
    vy = np.maximum(np.maximum(sy - problem.back_hi_y, problem.back_lo_y - sy), 0.0)
    return front, float(max(vx.max(initial=0.0), vy.max(initial=0.0))), vx, vy


def finish_solution(problem: FrontProblem, z: np.ndarray, solver: str, iters: int, seconds: float,
                    soft: bool, penalty: float | None, converged: bool,
                    duals: tuple | None = None) -> FrontSolution:
    """A :class:`FrontSolution` of heights ``z``: mean removed, objective and violations measured.

    Parameters
    ----------
    problem : FrontProblem
        The QP that was solved.
    z : ndarray, shape (ny, nx)
        Solver heights (m), any mean.
    solver : str
        Solver name for the report.
    iters : int
        Iterations taken.
    seconds : float
        Wall time of the solve (s).
    soft : bool
        Whether Eq. (18) was softened; the objective includes its penalty then.
    penalty : float or None
        Relative γ of the penalty.
    converged : bool
        Whether the solver met its tolerance.
    duals : tuple, optional
        Solver state for a warm start.

    Returns
    -------
    FrontSolution
        The solution with its constraint report.
    """
    z = z - z.mean()
    fv, bv, vx, vy = violations(problem, z)
    return FrontSolution(z, problem.grid, objective(problem, z, soft, penalty), solver, iters,
                         seconds, soft, fv, bv, vx, vy, converged, duals)
