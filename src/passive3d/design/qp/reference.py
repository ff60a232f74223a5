"""The exact reference of the front-layer QP: sparse matrices solved by the interior-point PIQP.

:func:`qp_matrices` writes the same QP as the fast path (Eq. 12 in 2D,
Eqs. 13 and 18) as sparse matrices; :func:`solve_piqp` solves it, hard or
with Eq. (18) softened into penalised slacks.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ...errors import ConfigError, FeasibilityError
from .operators import data_weights, penalty_weight
from .problem import FrontProblem
from .solution import FrontSolution, finish_solution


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
    """The hard-constrained front-layer QP (Eq. 12 in 2D, Eqs. 13 and 18) as sparse matrices.

    Parameters
    ----------
    problem : FrontProblem
        The QP.

    Returns
    -------
    QPMatrices
        Cost, slope rows and their bounds, scaled so entries are of order one.
    """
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
    wxx, wyy, wc = data_weights(problem)
    px, py = (a.ravel() for a in problem.powers())
    Wx, Wy, Wc = sp.diags(wxx.ravel()), sp.diags(wyy.ravel()), sp.diags(wc.ravel())
    Q = (Lx.T @ Wx @ Lx + Ly.T @ Wy @ Ly + 2.0 * M.T @ Wc @ M).tocsc()
    c = Lx.T @ (wxx.ravel() * px) + Ly.T @ (wyy.ravel() * py)
    const = 0.5 * float(np.sum(wxx.ravel() * px * px) + np.sum(wyy.ravel() * py * py))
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


def _finite(h_l: np.ndarray, h_u: np.ndarray, S: float) -> tuple[np.ndarray, np.ndarray]:
    """PIQP rejects infinite two-sided rows poorly: replace them by ±1e6 ``S``."""
    finite = 1e6 * S
    h_l = np.where(np.isfinite(h_l), h_l, -finite)
    h_u = np.where(np.isfinite(h_u), h_u, finite)
    return h_l, h_u


def _hard_rows(problem: FrontProblem, m: QPMatrices) -> tuple:
    """PIQP's ``(P, c, A_eq, G, h_l, h_u)`` of the hard problem (Eqs. 13 and 18 as slope boxes)."""
    lo, hi = m.lo, m.hi
    if np.any(lo > hi):
        raise FeasibilityError("empty slope interval (Eq. 13 and Eq. 18 conflict); use soft=True")
    h_l, h_u = _finite(lo, hi, problem.slope_bound)
    return m.Q, m.c, sp.csc_matrix(np.ones((1, m.n_z))), m.A, h_l, h_u


def _soft_rows(problem: FrontProblem, m: QPMatrices, penalty: float | None) -> tuple:
    """PIQP's ``(P, c, A_eq, G, h_l, h_u)`` with Eq. (18) moved into penalised slacks ``e``."""
    dy, dx = problem.grid.pitch
    delta = math.sqrt(dx * dy)
    # penalty on slope excess e (slope units): γ/2 e^2; with e scaled like the rows (e/Δ)
    gam = penalty_weight(problem, penalty) * delta * delta / m.obj_scale
    k = m.A.shape[0]
    blo = np.concatenate([problem.back_lo_x.ravel(), problem.back_lo_y.ravel()]) / delta
    bhi = np.concatenate([problem.back_hi_x.ravel(), problem.back_hi_y.ravel()]) / delta
    S = problem.slope_bound / delta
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
    ones = sp.csc_matrix(np.ones((1, m.n_z)))
    Aeq = sp.hstack([ones, sp.csc_matrix((1, 2 * k))]).tocsc()
    h_l, h_u = _finite(h_l, h_u, S)
    return Pm, c, Aeq, G, h_l, h_u


def solve_piqp(problem: FrontProblem, soft: bool = False, penalty: float | None = None,
               eps: float | None = None, max_iter: int = 500) -> FrontSolution:
    """Solve the front-layer QP exactly with the sparse interior-point solver PIQP.

    The constant mode is fixed by ``Σ z = 0``. In ``soft`` mode, Eq. (18) is
    moved into slacks ``e`` with penalty ``γ/2 |e|^2``
    (``A z - e_hi <= hi``, ``A z + e_lo >= lo``), Eq. (13) stays hard.

    Parameters
    ----------
    problem : FrontProblem
        The QP.
    soft : bool
        Soften Eq. (18).
    penalty : float, optional
        Relative γ of the softened constraints (default :data:`SOFT_PENALTY`).
    eps : float, optional
        PIQP's absolute and relative tolerance (default PIQP's own).
    max_iter : int
        Most interior-point iterations.

    Returns
    -------
    FrontSolution
        Heights on ``problem.grid`` (m, mean zero) with the constraint report.

    Raises
    ------
    ConfigError
        If PIQP (the ``qp`` extra) is not installed.
    FeasibilityError
        If PIQP proves the hard problem infeasible or fails.
    """
    try:
        import piqp
    except ImportError as exc:  # pragma: no cover - optional extra
        raise ConfigError("the reference QP solver needs the 'qp' extra (piqp)") from exc
    t0 = time.perf_counter()
    m = qp_matrices(problem)
    Pm, c, Aeq, G, h_l, h_u = _soft_rows(problem, m, penalty) if soft else _hard_rows(problem, m)
    solver = piqp.SparseSolver()
    if eps is not None:
        solver.settings.eps_abs = eps
        solver.settings.eps_rel = eps
    solver.settings.max_iter = max_iter
    solver.settings.verbose = False
    solver.setup(_canonical(Pm), c, _canonical(Aeq), np.zeros(1), _canonical(G), h_l, h_u, None, None)
    status = solver.solve()
    seconds = time.perf_counter() - t0
    if status == piqp.PIQP_PRIMAL_INFEASIBLE:
        raise FeasibilityError("the slope constraints (Eqs. 13, 18) admit no front layer; use soft=True")
    ok = status == piqp.PIQP_SOLVED
    if status not in (piqp.PIQP_SOLVED, piqp.PIQP_MAX_ITER_REACHED):
        raise FeasibilityError(f"PIQP failed on the front-layer QP (status {status})")
    x = np.asarray(solver.result.x)
    z = x[:m.n_z].reshape(problem.shape) * m.z_scale
    return finish_solution(problem, z, "piqp", int(solver.result.info.iter), seconds, soft, penalty, ok)
