"""Conjugate-gradient polish of a hard ADMM solution of the front-layer QP.

Where no slope constraint binds at the optimum, the QP's optimum is the
unconstrained one, ``Q z = -c``. Preconditioned CG (the DCT inverse of the
unweighted Hessian, scaled by the mean weight) started from the ADMM iterate
removes the slow remainder of its error: the energy norm falls monotonically,
so the objective can only drop. The change is kept free of the cost's null
space (mean and tilts, which the constraints fix), and the result is kept
only if it meets Eqs. (13) and (18) at least as well as the ADMM iterate did.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.fft as sfft

from .admm_kernels import _k_hessian_apply
from .operators import _lxx, _lyy, data_weights, fft_workers, laplacian_eigenvalues, objective
from .problem import FrontProblem
from .solution import violations

#: Conjugate-gradient polish of a hard ADMM solution (:func:`polish_unconstrained`):
#: at most this many steps, stopping when a step lowers the objective by less
#: than POLISH_RTOL of it. Measured from the coarse-to-fine ADMM solutions at
#: 192x108: character-stage (whose objective is small, 138, so the relative
#: error is harsh) from 9.1e-4 to 7e-7 of the exact objective in 25 steps;
#: step-edge-logos (8.4e-6, no slow remainder) stops after a few steps, 27 ms.
POLISH_ITERATIONS = 25
POLISH_RTOL = 1e-7

Operator = Callable[[np.ndarray], np.ndarray]


def _cost_operators(problem: FrontProblem, workers: int) -> tuple[np.ndarray, Operator, Operator]:
    """The cost's linear term ``c``, its Hessian ``v -> Q v`` and the DCT preconditioner."""
    ny, nx = problem.shape
    dy, dx = problem.grid.pitch
    wxx, wyy, wc = data_weights(problem)
    px, py = problem.powers()
    c = _lxx(wxx * px, dx) + _lyy(wyy * py, dy)
    t1, t2, t3 = np.empty((ny, nx)), np.empty((ny, nx)), np.empty((ny - 1, nx - 1))
    q = np.empty((ny, nx))

    def apply(v):
        _k_hessian_apply(v, wxx, wyy, wc, dx, dy, t1, t2, t3, q)
        return q

    ax = laplacian_eigenvalues(nx, dx)
    ay = laplacian_eigenvalues(ny, dy)
    lam = (ax[None, :] + ay[:, None]) ** 2 * float(problem.weight.mean())
    lam[0, 0] = 1.0
    inv = 1.0 / lam
    inv[0, 0] = 0.0

    def precond(r):
        h = sfft.dctn(r, type=2, norm="ortho", workers=workers)
        h *= inv
        return sfft.idctn(h, type=2, norm="ortho", workers=workers, overwrite_x=True)

    return c, apply, precond


def _pcg(c: np.ndarray, apply: Operator, precond: Operator, z: np.ndarray, f0: float,
         max_iter: int, rtol: float) -> np.ndarray:
    """Preconditioned CG on ``Q x = -c`` from ``z``, until a step gains less than ``rtol |f0|``."""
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
    return x


def _keep_null_space(z: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``x`` with the mean and tilts of ``z``: only the constraints fix the cost's null space."""
    ny, nx = z.shape
    d = x - z
    Yc, Xc = np.mgrid[0:ny, 0:nx]
    basis = np.stack([np.ones(d.size), (Xc - Xc.mean()).ravel(), (Yc - Yc.mean()).ravel()], axis=1)
    d -= (basis @ np.linalg.lstsq(basis, d.ravel(), rcond=None)[0]).reshape(d.shape)
    return z + d


def polish_unconstrained(problem: FrontProblem, z: np.ndarray, max_iter: int = POLISH_ITERATIONS,
                         rtol: float = POLISH_RTOL, workers: int | None = None) -> np.ndarray | None:
    """Refine an ADMM solution by conjugate gradients on the cost alone; keep it only if feasible.

    See the module docstring. A binding constraint makes the unconstrained
    step infeasible, and then ``None`` says the ADMM solution stands.

    Parameters
    ----------
    problem : FrontProblem
        The QP.
    z : ndarray, shape (ny, nx)
        ADMM heights (m).
    max_iter : int
        Most CG steps.
    rtol : float
        Stop when one step lowers the objective by less than ``rtol`` of it.
    workers : int, optional
        Threads for :mod:`scipy.fft` (default :func:`~passive3d.design.qp.operators.fft_workers`).

    Returns
    -------
    ndarray, shape (ny, nx), or None
        Polished heights (m) if they lower the objective and violate Eqs. (13)
        and (18) no more than ``z``; else None.
    """
    workers = fft_workers(problem.shape, workers)
    c, apply, precond = _cost_operators(problem, workers)
    f0 = objective(problem, z)
    x = _pcg(c, apply, precond, z, f0, max_iter, rtol)
    x = _keep_null_space(z, x)
    f1 = objective(problem, x)
    fv0, bv0, _, _ = violations(problem, z - z.mean())
    fv1, bv1, _, _ = violations(problem, x - x.mean())
    if f1 <= f0 and fv1 <= fv0 and bv1 <= bv0:
        return x
    return None
