"""The fast path of the front-layer QP: ADMM with DCT-diagonal z-updates.

ADMM on the splitting ``u = (∂xx z, ∂yy z, ∂xy z)``, ``v = (∂x z, ∂y z)``.
With Neumann-consistent operators the z-update's normal matrix is diagonal
in the 2D DCT-II basis, so each iteration costs two real transforms
(:mod:`scipy.fft`, with ``workers``); the other updates are closed form
(weighted averages, box projections, the soft-box prox of the softened
Eq. 18), fused into compiled passes (:mod:`passive3d.design.qp.admm_kernels`).
Every :data:`CHECK_EVERY`-th iteration checks the residuals and solves the
z-update exactly in float64; the others add the float32 solve of the
right-hand side's change. It accepts a warm start.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

from ...errors import ConfigError, FeasibilityError
from .admm_kernels import _k_delta, _k_rhs, _k_update
from .operators import _dx, _dy, _lxx, _lyy, _mxy, data_weights, fft_workers, laplacian_eigenvalues, penalty_weight
from .polish import polish_unconstrained
from .problem import FrontProblem
from .solution import FrontSolution, finish_solution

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

#: ADMM checks its residuals every this many iterations; those iterations
#: also solve the z-update exactly in float64, the others add a float32 solve
#: of the right-hand side's change (half the transform cost).
CHECK_EVERY = 10
#: Residual balancing: on the check iterations that are multiples of this,
#: ρ is rescaled when the relative primal and dual residuals differ tenfold.
BALANCE_EVERY = 50
#: A warm start from a whole ADMM state (heights, splitting, duals, ρ) gets this
#: many iterations; if it has not converged by then it restarts from its current
#: heights alone (duals zero, ρ from its default), which converges in about as many
#: iterations as a cold finest level whatever the heights. Measured on the
#: step-edge logos at 108 x 192 nodes: the whole state of the same QP converges at
#: the first check (10 iterations, against 230 from the heights alone), a drift of
#: 0.04 / 0.08 mm per frame takes 80 / 100-110, and a drift with a depth change of
#: 0.05 / 0.1 mm per frame 180-1060 / 690-2000 (the carried ρ, balanced for the
#: previous QP's end game, then leaves a slow tail that residual balancing does not
#: see: both residuals within 4x of each other and of the tolerance).
WARM_STATE_BUDGET = 150
#: ... or at its first check already, where a residual is more than this multiple of
#: its tolerance (measured there, the larger residual: 0.7-0.8 for the same QP, 67-72
#: and 138 for the 0.04 and 0.08 mm drifts, 235-281 and 472-547 for the 0.05 and
#: 0.1 mm depth changes, which took 180-1060 and 690-2000 iterations with the state).
WARM_STATE_FAR = 200.0


@dataclass(frozen=True)
class _Setup:
    """The fixed data of one ADMM run: weights, bounds, scales and DCT denominators."""

    dx: float
    dy: float
    workers: int
    wxx: np.ndarray
    wyy: np.ndarray
    wc: np.ndarray
    P: tuple               # target powers (P^x, P^y), contiguous float64
    S: float
    bounds: tuple          # (lo_x, hi_x, lo_y, hi_y), contiguous float64
    gam: float             # γ of the softened Eq. (18), 0 in hard mode
    wscale: float          # mean node weight
    sigma: float           # slope-block weight, scaled by 1/(dx dy)
    alpha: float           # over-relaxation
    inv_den: np.ndarray    # DCT-II reciprocal of the z-update's normal matrix
    inv_den32: np.ndarray  # the same in float32


@dataclass
class _State:
    """The ADMM iterate (updated in place): heights, splitting, scaled duals, penalty."""

    z: np.ndarray
    split: tuple           # (u1, u2, u3, v1, v2)
    duals: tuple           # (l1, l2, l3, m1, m2)
    rho: float             # absolute ρ
    prox: tuple = ()       # (cxx, cyy, ccc) = 1 / (w + ρ) of the data proxes


@dataclass(frozen=True)
class _Work:
    """Scratch arrays of the iteration."""

    rhs: np.ndarray
    rhs_prev: np.ndarray
    delta32: np.ndarray
    norms: np.ndarray
    changes: tuple         # (du1, du2, du3, dv1, dv2), written on check iterations
    zero: tuple            # zeros shaped like the splitting


def _admm_bounds(problem: FrontProblem, soft: bool, penalty: float | None
                 ) -> tuple[tuple, float]:
    """The boxes of the v-update and γ: Eq. (18) when soft, else its intersection with Eq. (13)."""
    if soft:
        lox, hix, loy, hiy = problem.back_lo_x, problem.back_hi_x, problem.back_lo_y, problem.back_hi_y
        gam = penalty_weight(problem, penalty)
    else:
        lox, hix, loy, hiy = problem.hard_bounds()
        if np.any(lox > hix) or np.any(loy > hiy):
            raise FeasibilityError("empty slope interval (Eq. 13 and Eq. 18 conflict); use soft=True")
        gam = 0.0
    return tuple(np.ascontiguousarray(a, dtype=float) for a in (lox, hix, loy, hiy)), gam


def _setup(problem: FrontProblem, soft: bool, penalty: float | None, workers: int | None,
           sigma: float | None, relaxation: float | None) -> _Setup:
    """Weights, bounds and the DCT-II denominators ``1 / eig(K'K)`` of one run."""
    ny, nx = problem.shape
    dy, dx = problem.grid.pitch
    wxx, wyy, wc = data_weights(problem)
    P = tuple(np.ascontiguousarray(a, dtype=float) for a in problem.powers())
    bounds, gam = _admm_bounds(problem, soft, penalty)
    # slope blocks: balance the operator scales (Hessian ~ 1/Δ^2 vs slope ~ 1/Δ)
    sigma = (ADMM_SIGMA if sigma is None else sigma) / (dx * dy)
    AX, AY = np.meshgrid(laplacian_eigenvalues(nx, dx), laplacian_eigenvalues(ny, dy))
    hess_eig = AX ** 2 + AY ** 2 + 2.0 * AX * AY  # Lxx'Lxx + Lyy'Lyy + 2 Mxy'Mxy
    slope_eig = AX + AY
    base_den = hess_eig + sigma * slope_eig
    base_den[0, 0] = 1.0
    inv_den = 1.0 / base_den  # times rho / rho = 1: the z-update does not depend on rho
    inv_den[0, 0] = 0.0
    alpha = ADMM_RELAXATION if relaxation is None else float(relaxation)
    if not 0.0 < alpha < 2.0:
        raise ConfigError(f"ADMM relaxation must lie in (0, 2), got {relaxation!r}")
    return _Setup(dx, dy, fft_workers((ny, nx), workers), wxx, wyy, wc, P,
                  float(problem.slope_bound), bounds, gam, float(problem.weight.mean()), sigma,
                  alpha, inv_den, inv_den.astype(np.float32))


def _set_prox(setup: _Setup, st: _State) -> None:
    """The data proxes' reciprocals ``1 / (w + ρ)`` for the current ρ."""
    st.prox = (1.0 / (setup.wxx + st.rho), 1.0 / (setup.wyy + st.rho), 1.0 / (setup.wc + st.rho))


def _whole_state(warm: FrontSolution | None, shape: tuple[int, int], soft: bool) -> bool:
    """Whether ``warm`` holds an ADMM state of this grid and mode (hard or softened Eq. 18)."""
    return (warm is not None and warm.height.shape == tuple(shape) and warm.duals is not None
            and len(warm.duals) == 11 and bool(warm.soft) == bool(soft))


def _start(setup: _Setup, shape: tuple[int, int], warm: FrontSolution | None,
           rho: float | None, soft: bool = False) -> _State:
    """The first iterate: the warm solution's ADMM state (same grid and mode), else its heights (or zero)."""
    ny, nx = shape
    dx, dy, S = setup.dx, setup.dy, setup.S
    rho_h = (ADMM_RHO if rho is None else rho) * setup.wscale
    if _whole_state(warm, shape, soft):
        z = warm.height.copy()
        u1, u2, u3, v1, v2, l1, l2, l3, m1, m2, rho_rel = (
            a.copy() if isinstance(a, np.ndarray) else a for a in warm.duals)
        rho_h = rho_rel * setup.wscale
    else:
        z = np.zeros((ny, nx)) if warm is None else warm.height.copy()
        u1, u2, u3 = _lxx(z, dx), _lyy(z, dy), _mxy(z, dx, dy)
        v1 = np.clip(_dx(z, dx), -S, S)
        v2 = np.clip(_dy(z, dy), -S, S)
        l1, l2, l3 = np.zeros_like(u1), np.zeros_like(u2), np.zeros_like(u3)
        m1, m2 = np.zeros_like(v1), np.zeros_like(v2)
    st = _State(z, (u1, u2, u3, v1, v2), (l1, l2, l3, m1, m2), rho_h)
    _set_prox(setup, st)
    return st


def _workspace(st: _State) -> _Work:
    """Scratch arrays shaped like the iterate."""
    ny, nx = st.z.shape
    return _Work(np.empty((ny, nx)), np.empty((ny, nx)), np.empty((ny, nx), dtype=np.float32),
                 np.zeros(4), tuple(np.zeros_like(a) for a in st.split),
                 tuple(np.zeros_like(a) for a in st.split))


def _z_update(setup: _Setup, st: _State, work: _Work, exact: bool) -> None:
    """z-update ``(K'K) z = K'(u - λ)``, diagonal in DCT-II: exact, or by the change of ``K'(u - λ)``."""
    w = setup.workers
    _k_rhs(*st.split, *st.duals, setup.dx, setup.dy, setup.sigma, work.rhs)
    if exact:
        # exact (float64) solve; resets the round-off of the increments below
        zh = sfft.dctn(work.rhs, type=2, norm="ortho", workers=w)
        zh *= setup.inv_den
        st.z = sfft.idctn(zh, type=2, norm="ortho", workers=w, overwrite_x=True)
        work.rhs_prev[...] = work.rhs
    else:
        # the solve is linear: add the solve of the right-hand side's change,
        # in single precision (its round-off is 1e-7 of the change, which
        # shrinks as ADMM converges; at most CHECK_EVERY - 1 of them add up
        # before the next exact solve)
        _k_delta(work.rhs, work.rhs_prev, work.delta32)
        dh = sfft.dctn(work.delta32, type=2, norm="ortho", workers=w, overwrite_x=True)
        dh *= setup.inv_den32
        st.z += sfft.idctn(dh, type=2, norm="ortho", workers=w, overwrite_x=True)


def _uv_update(setup: _Setup, st: _State, work: _Work, soft: bool, check: bool) -> None:
    """Relaxed u/v proxes and dual ascent (one compiled pass); residual norms when ``check``."""
    g = setup.gam / (st.rho * setup.sigma) if soft else 0.0
    _k_update(st.z, *st.split, *st.duals, *work.changes, setup.wxx, setup.wyy, *setup.P, *st.prox,
              *setup.bounds, setup.dx, setup.dy, st.rho, setup.alpha, soft, g, setup.S,
              setup.sigma, work.norms, check)


def _residuals(setup: _Setup, work: _Work) -> tuple[float, float, float, float, float]:
    """``(primal, |Kz|, |u|, |λ|, dual)`` after a check pass, in the splitting's metric."""
    norms = work.norms
    pr = math.sqrt(norms[0])
    nk, nu, nl = math.sqrt(norms[1]), math.sqrt(norms[2]), math.sqrt(norms[3])
    # dual residual ρ K'(u - u_old), measured in the same metric via the DCT eigenvalues
    _k_rhs(*work.changes, *work.zero, setup.dx, setup.dy, setup.sigma, work.rhs)
    dh = sfft.dctn(work.rhs, type=2, norm="ortho", workers=setup.workers)
    dual = math.sqrt(float(np.sum(dh * dh * setup.inv_den)))
    return pr, nk, nu, nl, dual


def _rebalance(setup: _Setup, st: _State, pr: float, nk: float, nu: float, nl: float,
               dual: float) -> None:
    """Residual balancing of ρ (cheap: the DCT basis does not change); rescales the duals."""
    rp, rd = pr / max(nk, nu, 1e-30), dual / max(nl, 1e-30)
    if rp > 10 * rd or rd > 10 * rp:
        fac = math.sqrt(rp / max(rd, 1e-30))
        fac = min(max(fac, 0.1), 10.0)
        st.rho *= fac
        for lam in st.duals:
            lam /= fac
        _set_prox(setup, st)


def _iterate(setup: _Setup, st: _State, soft: bool, tol: float, max_iter: int,
             far: float = math.inf) -> tuple[int, bool]:
    """Run ADMM on ``st`` until the residuals meet ``tol``; returns ``(iterations, converged)``.

    Gives up at the first check if a residual exceeds ``far`` times its tolerance.
    """
    work = _workspace(st)
    it = 0
    for it in range(1, max_iter + 1):
        check = it % CHECK_EVERY == 0 or it == max_iter
        _z_update(setup, st, work, exact=check or it == 1)
        _uv_update(setup, st, work, soft, check)
        if check:
            pr, nk, nu, nl, dual = _residuals(setup, work)
            eps_p = tol * max(nk, nu, 1e-30)
            eps_d = tol * max(nl, 1e-30)
            if pr <= eps_p and dual <= eps_d:
                return it, True
            if it == CHECK_EVERY and max(pr / eps_p, dual / eps_d) > far:
                return it, False
            if it % BALANCE_EVERY == 0:
                _rebalance(setup, st, pr, nk, nu, nl, dual)
    return it, False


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
        The QP.
    soft : bool
        Use the infeasibility fallback (Eq. 18 as a penalty, Eq. 13 hard).
    penalty : float, optional
        Relative γ of the softened constraints (default :data:`SOFT_PENALTY`).
    tol : float
        Relative primal/dual residual tolerance.
    max_iter : int
        Most iterations.
    warm : FrontSolution, optional
        A previous solution (e.g. the last frame) to start from. Its whole
        ADMM state is reused when the grid and the mode (``soft``) match, for at
        most :data:`WARM_STATE_BUDGET` iterations; unconverged by then, the
        run restarts from its current heights alone. Otherwise its heights alone.
    workers : int, optional
        Threads for :mod:`scipy.fft` (default: one on small grids, else all cores).
    rho : float, optional
        Initial ADMM penalty relative to the data weight scale (default :data:`ADMM_RHO`).
    sigma : float, optional
        Weight of the slope blocks (default :data:`ADMM_SIGMA`).
    relaxation : float, optional
        Over-relaxation factor in (0, 2) (default :data:`ADMM_RELAXATION`).
    polish : bool
        Hard mode: finish with :func:`polish_unconstrained` (kept only where
        no constraint binds; the solver is then reported as "admm-dct+cg").

    Returns
    -------
    FrontSolution
        Heights on ``problem.grid`` (m, mean zero) with the constraint report;
        ``duals`` holds the ADMM state for a warm start.

    Raises
    ------
    FeasibilityError
        Hard mode, if some edge's Eq. (13) and Eq. (18) intervals do not meet.
    ConfigError
        If ``relaxation`` is outside (0, 2).
    """
    t0 = time.perf_counter()
    setup = _setup(problem, soft, penalty, workers, sigma, relaxation)
    st = _start(setup, problem.shape, warm, rho, soft)
    if _whole_state(warm, problem.shape, soft) and max_iter > WARM_STATE_BUDGET:
        it, converged = _iterate(setup, st, soft, tol, WARM_STATE_BUDGET, WARM_STATE_FAR)
        if not converged:  # the carried state is too far off: its heights alone
            restart = FrontSolution(st.z, problem.grid, math.nan, "admm-dct", it, 0.0, soft, math.nan,
                                    math.nan, np.zeros(0), np.zeros(0))
            st = _start(setup, problem.shape, restart, rho, soft)
            more, converged = _iterate(setup, st, soft, tol, max_iter - it)
            it += more
    else:
        it, converged = _iterate(setup, st, soft, tol, max_iter)
    # final feasibility: the z-iterate meets the boxes only to tolerance;
    # the returned slopes are reported as they are (no silent fix-up).
    duals = (*st.split, *st.duals, st.rho / setup.wscale)
    z, name = st.z, "admm-dct"
    if polish and converged and not soft:
        zp = polish_unconstrained(problem, z, workers=setup.workers)
        if zp is not None:
            z, name = zp, "admm-dct+cg"
    seconds = time.perf_counter() - t0
    return finish_solution(problem, z, name, it, seconds, soft, penalty, converged, duals)
