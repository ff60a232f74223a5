"""Finite-difference operators, weights and objective of the front-layer QP.

Arrays ``z`` have shape (ny, nx) on a grid of pitch (dy, dx). Forward
differences ``_dx``/``_dy`` live on the edges, their transposes return to the
nodes; the second differences ``_lxx``/``_lyy`` are Neumann-consistent
(``-D'D``), so they are diagonal in the 2D DCT-II basis, with the
eigenvalues of :func:`laplacian_eigenvalues`; the mixed difference ``_mxy``
lives at cell centres. These private operators are shared by the solvers of
this package.
"""

from __future__ import annotations

import numpy as np

from .problem import FrontProblem

#: Default penalty γ (relative to the data weight scale, per unit slope^2
#: times Δg^-2) of softened Eq. (18) constraints.
SOFT_PENALTY = 1e4

#: Grids below this many nodes run their DCTs on one thread (measured: at
#: 192x108 a threaded DCT pair is ~3x slower than a single-threaded one).
SMALL_FFT = 200_000


def fft_workers(shape: tuple[int, int], workers: int | None) -> int:
    """Threads for the DCTs of a grid of ``shape``: ``workers`` if given, else 1 for small grids.

    Parameters
    ----------
    shape : (ny, nx)
        Grid shape.
    workers : int or None
        Requested :mod:`scipy.fft` workers (None or 0: choose).

    Returns
    -------
    int
        ``workers``, else 1 below :data:`SMALL_FFT` nodes (thread start-up
        costs more than it saves) and -1 (all cores) above.
    """
    ny, nx = shape
    return workers or (1 if ny * nx < SMALL_FFT else -1)


def laplacian_eigenvalues(n: int, h: float) -> np.ndarray:
    """Eigenvalues of the 1D Neumann ``D'D`` (``n`` nodes, pitch ``h``) in the DCT-II basis.

    Parameters
    ----------
    n : int
        Node count.
    h : float
        Pitch (m).

    Returns
    -------
    ndarray, shape (n,)
        ``4 sin^2(π k / 2n) / h^2`` (1/m^2), 0 for the mean mode.
    """
    return (4.0 * np.sin(np.pi * np.arange(n) / (2 * n)) ** 2) / h ** 2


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


def data_weights(problem: FrontProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Weights of the ∂xx (boundary columns 0), ∂yy (boundary rows 0) and ∂xy terms.

    A torn problem (``problem.cuts``) has no ∂xx term at either node of a cut
    x-edge, no ∂yy term at either node of a cut y-edge and no ∂xy term on a
    cell with a cut side (:func:`passive3d.design.qp.problem.torn_problem`).

    Parameters
    ----------
    problem : FrontProblem
        The QP (its node weights ``W``, shape (ny, nx)).

    Returns
    -------
    wxx, wyy : ndarray, shape (ny, nx)
        ``W`` with its first and last columns (rows) zero.
    wc : ndarray, shape (ny-1, nx-1)
        Mean of each cell's four node weights.
    """
    W = problem.weight
    wxx = W.copy()
    wxx[:, 0] = 0.0
    wxx[:, -1] = 0.0
    wyy = W.copy()
    wyy[0, :] = 0.0
    wyy[-1, :] = 0.0
    wc = 0.25 * (W[1:, 1:] + W[1:, :-1] + W[:-1, 1:] + W[:-1, :-1])
    if problem.cuts is not None:
        cx, cy = problem.cuts
        wxx[:, :-1][cx] = 0.0
        wxx[:, 1:][cx] = 0.0
        wyy[:-1, :][cy] = 0.0
        wyy[1:, :][cy] = 0.0
        wc[cx[:-1, :] | cx[1:, :] | cy[:, :-1] | cy[:, 1:]] = 0.0
    return wxx, wyy, wc


def objective(problem: FrontProblem, z: np.ndarray, soft: bool = False,
              penalty: float | None = None) -> float:
    """The QP objective at ``z`` (constant included, so 0 means every power met).

    Parameters
    ----------
    problem : FrontProblem
        The QP.
    z : ndarray, shape (ny, nx)
        Front-layer heights (m).
    soft : bool
        Add the Eq. (18) penalty of the infeasibility fallback.
    penalty : float, optional
        Relative γ of that penalty (default :data:`SOFT_PENALTY`).

    Returns
    -------
    float
        Objective value.
    """
    dy, dx = problem.grid.pitch
    wxx, wyy, wc = data_weights(problem)
    px, py = problem.powers()
    f = 0.5 * np.sum(wxx * (_lxx(z, dx) + px) ** 2) + 0.5 * np.sum(wyy * (_lyy(z, dy) + py) ** 2)
    f += np.sum(wc * _mxy(z, dx, dy) ** 2)
    if soft:
        gam = penalty_weight(problem, penalty)
        for s, lo, hi in ((_dx(z, dx), problem.back_lo_x, problem.back_hi_x),
                          (_dy(z, dy), problem.back_lo_y, problem.back_hi_y)):
            f += 0.5 * gam * np.sum(np.maximum(s - hi, 0) ** 2 + np.maximum(lo - s, 0) ** 2)
    return float(f)


def penalty_weight(problem: FrontProblem, penalty: float | None) -> float:
    """γ of the softened constraints, scaled like the data term's slope sensitivity.

    Parameters
    ----------
    problem : FrontProblem
        The QP (its mean weight and pitch).
    penalty : float or None
        Relative γ; None for :data:`SOFT_PENALTY`.

    Returns
    -------
    float
        γ per unit slope^2 (mean weight / (Δx Δy) times the relative γ).
    """
    dy, dx = problem.grid.pitch
    scale = float(problem.weight.mean()) / (dx * dy)
    return (SOFT_PENALTY if penalty is None else penalty) * scale

