"""Least-squares integration of slope fields and the slope-bound enforcement (DCT-II, Neumann).

Heights ``h`` on a grid minimise ``Σ (Dx h - ŝx)^2 + Σ (Dy h - ŝy)^2`` with
forward differences and ŝ the node slopes averaged onto the edges; the normal
equations ``(Dx'Dx + Dy'Dy) h = div`` are diagonal in the DCT-II basis, so one
DCT pair solves them (:func:`integrate_slopes`). :func:`enforce_slope_bound`
then pulls the few edges the least-squares heights push beyond a bound back
by over-relaxed alternating projections.

For a sequence of frames (:class:`passive3d.design.backlayer.BackLayerCache`):
:class:`PoissonPlan` keeps a grid's DCT denominators in both precisions, so
they are computed once per grid, not once per solve; :func:`refine_height`
updates the previous frame's least-squares heights to a new slope field by
one step of iterative refinement (the residual of the normal equations in
float64, its DCT solve in float32): the change is solved to the float32
round-off of the *change*, and the previous frame's own round-off is
corrected with it, so errors do not add up over frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np
import scipy.fft as sfft

from ..grid import Grid
from ..jit import KERNEL_OPTIONS

#: Most alternating-projection passes of :func:`enforce_slope_bound` (each one
#: DCT pair over the back layer).
ENFORCE_PASSES = 32
#: Over-correction of the excess per pass (1 = plain alternating projections).
ENFORCE_OVER = 3.0


@nb.njit(**KERNEL_OPTIONS, parallel=True)
def _k_divergence(sx, sy, dx, dy, div):
    """``Dx' ex + Dy' ey`` with the node slopes averaged onto the edges."""
    ny, nx = sx.shape
    for i in nb.prange(ny):
        for j in range(nx):
            acc = 0.0
            if j < nx - 1:
                acc -= 0.5 * (sx[i, j] + sx[i, j + 1]) / dx
            if j > 0:
                acc += 0.5 * (sx[i, j - 1] + sx[i, j]) / dx
            if i < ny - 1:
                acc -= 0.5 * (sy[i, j] + sy[i + 1, j]) / dy
            if i > 0:
                acc += 0.5 * (sy[i - 1, j] + sy[i, j]) / dy
            div[i, j] = acc


@nb.njit(**KERNEL_OPTIONS, parallel=True)
def _k_residual_divergence(sx, sy, h, dx, dy, out):
    """``Dx' (ŝx - Dx h) + Dy' (ŝy - Dy h)``: the normal equations' residual at ``h`` (into ``out``).

    Zero where ``h`` is the least-squares height of the node slopes ``(sx, sy)``;
    computed in float64, stored in ``out``'s precision.
    """
    ny, nx = sx.shape
    ix = 1.0 / dx
    iy = 1.0 / dy
    for i in nb.prange(ny):
        left = 0.0  # residual of the edge (j-1, j), carried along the row
        for j in range(nx):
            acc = left * ix
            if j < nx - 1:
                left = 0.5 * (sx[i, j] + sx[i, j + 1]) - (h[i, j + 1] - h[i, j]) * ix
                acc -= left * ix
            if i < ny - 1:
                acc -= (0.5 * (sy[i, j] + sy[i + 1, j]) - (h[i + 1, j] - h[i, j]) * iy) * iy
            if i > 0:
                acc += (0.5 * (sy[i - 1, j] + sy[i, j]) - (h[i, j] - h[i - 1, j]) * iy) * iy
            out[i, j] = acc


@nb.njit(**KERNEL_OPTIONS, parallel=True)
def _k_clip_divergence(h, dx, dy, clip_to, over, div):
    """Divergence of the slope *changes* that pull edges beyond ``±clip_to`` back; returns max |slope|.

    An edge slope ``s`` beyond the clip is to become
    ``sign(s) (clip_to - over (|s| - clip_to))``: the projection onto the
    slope box, over-corrected by ``over`` times the excess (one step of
    over-relaxed alternating projections, see :func:`enforce_slope_bound`).
    Edges inside the box do not change. Differences are scaled by the
    reciprocal pitches (half the CPU time of dividing; the float32 ``div``
    rounds away the last-bit difference).
    """
    ny, nx = h.shape
    worst = np.zeros(ny)
    k = 1.0 + over
    ix = 1.0 / dx
    iy = 1.0 / dy
    for i in nb.prange(ny):
        w = 0.0
        up = i > 0
        down = i < ny - 1
        left = 0.0  # pull of the edge (j-1, j), carried along the row
        for j in range(nx):
            acc = left * ix
            if j < nx - 1:
                s = (h[i, j + 1] - h[i, j]) * ix
                w = max(w, abs(s))
                left = _pull(s, clip_to, k)
                acc -= left * ix
            if down:
                s = (h[i + 1, j] - h[i, j]) * iy
                w = max(w, abs(s))
                acc -= _pull(s, clip_to, k) * iy
            if up:
                acc += _pull((h[i, j] - h[i - 1, j]) * iy, clip_to, k) * iy
            div[i, j] = acc
        worst[i] = w
    return worst.max()


@nb.njit(**KERNEL_OPTIONS, inline="always")
def _pull(s, c, k):
    """Change of edge slope ``s``: 0 inside ``±c``, else back past the clip by ``k - 1`` x the excess.

    ``k = 1 + over``; branch-free.
    """
    return -k * (max(s - c, 0.0) - max(-c - s, 0.0))



def _poisson_inverse(grid: Grid, dtype=np.float64) -> np.ndarray:
    """Reciprocal eigenvalues of ``Dx'Dx + Dy'Dy`` (Neumann) in the DCT-II basis; 0 for the mean."""
    dy, dx = grid.pitch
    ny, nx = grid.shape
    lx = 4.0 * np.sin(np.pi * np.arange(nx) / (2 * nx)) ** 2 / dx ** 2
    ly = 4.0 * np.sin(np.pi * np.arange(ny) / (2 * ny)) ** 2 / dy ** 2
    inv = np.add.outer(ly.astype(dtype), lx.astype(dtype))
    inv[0, 0] = 1.0
    np.reciprocal(inv, out=inv)
    inv[0, 0] = 0.0
    return inv


@dataclass(frozen=True)
class PoissonPlan:
    """A grid's DCT-II Poisson denominators in float64 and float32, kept for many solves.

    Parameters
    ----------
    grid : Grid
        The grid the plan solves on (pitch in m).
    inv64, inv32 : ndarray, shape grid.shape
        Reciprocal eigenvalues of ``Dx'Dx + Dy'Dy`` (Neumann) in the DCT-II basis
        (m^2), 0 for the mean, in each precision.
    workers : int or None
        Threads for the DCTs (None: all cores).
    """

    grid: Grid
    inv64: np.ndarray
    inv32: np.ndarray
    workers: int | None = None

    def fits(self, grid: Grid, workers: int | None) -> bool:
        """Whether this plan solves on ``grid`` with ``workers`` threads.

        Parameters
        ----------
        grid : Grid
            A grid.
        workers : int or None
            DCT threads.

        Returns
        -------
        bool
        """
        return self.grid == grid and self.workers == workers


def poisson_plan(grid: Grid, workers: int | None = None) -> PoissonPlan:
    """The :class:`PoissonPlan` of ``grid``: its DCT-II denominators in both precisions.

    Parameters
    ----------
    grid : Grid
        The grid (pitch in m).
    workers : int, optional
        Threads for the DCTs (default all cores).

    Returns
    -------
    PoissonPlan
    """
    inv64 = _poisson_inverse(grid)
    return PoissonPlan(grid, inv64, _poisson_inverse(grid, np.float32), workers)


def _poisson(div: np.ndarray, grid: Grid, workers: int | None,
             inv_den: np.ndarray | None = None) -> np.ndarray:
    """Solve ``(Dx'Dx + Dy'Dy) h = div`` (Neumann, mean zero) by DCT-II, in ``div``'s precision.

    ``div`` may be overwritten. ``inv_den`` is :func:`_poisson_inverse` of the
    grid (computed when not given).
    """
    if inv_den is None:
        inv_den = _poisson_inverse(grid, div.dtype)
    w = workers or -1
    hh = sfft.dctn(div, type=2, norm="ortho", workers=w, overwrite_x=True)
    hh *= inv_den
    return sfft.idctn(hh, type=2, norm="ortho", workers=w, overwrite_x=True)


def least_squares_height(sx: np.ndarray, sy: np.ndarray, grid: Grid,
                         workers: int | None = None, plan: PoissonPlan | None = None) -> np.ndarray:
    """Least-squares height of a slope field (DCT-II Poisson solve, Neumann, mean zero).

    Parameters
    ----------
    sx, sy : ndarray of float64, shape (ny, nx), C-contiguous
        Node slopes along x and y (dimensionless).
    grid : Grid
        Their grid (pitch in m).
    workers : int, optional
        Threads for the DCTs (default all cores).
    plan : PoissonPlan, optional
        ``grid``'s denominators (:func:`poisson_plan`), computed when not given; its
        ``workers`` then replace ``workers``. The result is the same bit for bit.

    Returns
    -------
    ndarray, shape (ny, nx)
        Heights ``h`` (m) minimising ``Σ (Dx h - ŝx)^2 + Σ (Dy h - ŝy)^2``.
    """
    dy, dx = grid.pitch
    div = np.empty(sx.shape)
    _k_divergence(sx, sy, dx, dy, div)
    if plan is not None:
        return _poisson(div, grid, plan.workers, plan.inv64)
    return _poisson(div, grid, workers)


def refine_height(h: np.ndarray, sx: np.ndarray, sy: np.ndarray, plan: PoissonPlan
                  ) -> np.ndarray:
    """The least-squares height of ``(sx, sy)`` from a nearby one ``h`` (one refinement step).

    ``h + P(r)``, with ``r = Dx'(ŝx - Dx h) + Dy'(ŝy - Dy h)`` the residual of the
    normal equations at ``h`` (float64 stencil) and ``P`` the DCT-II Poisson solve
    in float32: half the transform cost of :func:`least_squares_height`. ``P`` is
    exact up to its float32 round-off, so the result differs from the exact
    least-squares height by that round-off of the *change* ``P(r)`` (measured on
    the 1920 x 1080 back layer of a drifting Algorithm-1 sequence: below 2e-5 of
    the change's largest value) plus the same fraction of ``h``'s own error: a
    sequence of refinements does not accumulate round-off.

    Parameters
    ----------
    h : ndarray of float64, shape (ny, nx)
        Heights (m) near the solution, e.g. the previous frame's least-squares heights.
    sx, sy : ndarray of float64, shape (ny, nx), C-contiguous
        Node slopes along x and y (dimensionless).
    plan : PoissonPlan
        The grid's denominators.

    Returns
    -------
    ndarray of float64, shape (ny, nx)
        The refined heights (m), mean zero when ``h`` is.
    """
    dy, dx = plan.grid.pitch
    r = np.empty(h.shape, dtype=np.float32)
    _k_residual_divergence(sx, sy, h, dx, dy, r)
    return h + _poisson(r, plan.grid, plan.workers, plan.inv32)


def integrate_slopes(sx: np.ndarray, sy: np.ndarray, grid: Grid, workers: int | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares height from a slope field (DCT-II Poisson solve, Neumann).

    Minimises ``Σ (Dx h - ŝx)^2 + Σ (Dy h - ŝy)^2`` with forward differences
    and ŝ the node slopes averaged onto the edges; the normal equations are
    diagonal in the DCT-II basis.

    Parameters
    ----------
    sx, sy : array_like, shape (ny, nx)
        Node slopes along x and y (dimensionless).
    grid : Grid
        Their grid (pitch in m).
    workers : int, optional
        Threads for the DCTs (default all cores).

    Returns
    -------
    h : ndarray, shape (ny, nx)
        Heights (m), mean zero.
    rx, ry : ndarray, shapes (ny, nx-1) and (ny-1, nx)
        Edge residuals ``Dx h - ŝx`` and ``Dy h - ŝy`` (slope units).
    """
    dy, dx = grid.pitch
    sx = np.ascontiguousarray(sx, dtype=float)
    sy = np.ascontiguousarray(sy, dtype=float)
    h = least_squares_height(sx, sy, grid, workers)
    rx = (h[:, 1:] - h[:, :-1]) / dx - 0.5 * (sx[:, 1:] + sx[:, :-1])
    ry = (h[1:, :] - h[:-1, :]) / dy - 0.5 * (sy[1:, :] + sy[:-1, :])
    return h, rx, ry


def enforce_slope_bound(h: np.ndarray, grid: Grid, bound: float, clip_to: float,
                        max_passes: int = ENFORCE_PASSES, over: float = ENFORCE_OVER,
                        workers: int | None = None, plan: PoissonPlan | None = None
                        ) -> tuple[np.ndarray, int, float]:
    """Bring every forward-difference slope of ``h`` within ``bound`` (alternating projections).

    The least-squares height of a clipped but non-integrable slope field
    overshoots the clip a little where the field curls (material boundaries
    at the edge of an invisible region). Each pass clips the height's own
    edge slopes to ``±clip_to`` (over-relaxed by ``over``) and integrates the
    change (one DCT pair, in single precision: the change is a small
    correction, so its relative round-off of 1e-7 is far below the slope
    tolerance); edges already inside keep their slopes up to the spread of
    the correction.

    Parameters
    ----------
    h : ndarray, shape (ny, nx)
        Heights (m); not modified.
    grid : Grid
        Their grid (pitch in m).
    bound : float
        Largest accepted |forward-difference slope|.
    clip_to : float
        Slope the excess edges are pulled back to (at most ``bound``).
    max_passes : int
        Most passes.
    over : float
        Over-correction of the excess per pass.
    workers : int, optional
        Threads for the DCTs (default all cores).
    plan : PoissonPlan, optional
        ``grid``'s denominators (:func:`poisson_plan`); its ``workers`` then
        replace ``workers``. The result is the same bit for bit.

    Returns
    -------
    h : ndarray, shape (ny, nx)
        Corrected heights (m).
    passes : int
        Passes made.
    slope_max : float
        Largest |forward-difference slope| of the result.
    """
    dy, dx = grid.pitch
    div = np.empty(h.shape, dtype=np.float32)  # the kernel rounds on store
    inv_den = None
    if plan is not None:
        inv_den, workers = plan.inv32, plan.workers
    worst = 0.0
    h = h.copy()
    for k in range(max_passes + 1):
        worst = float(_k_clip_divergence(h, dx, dy, clip_to, over, div))
        if worst <= bound or k == max_passes:
            return h, k, worst
        if inv_den is None:
            inv_den = _poisson_inverse(grid, np.float32)
        h += _poisson(div, grid, workers, inv_den)
    return h, max_passes, worst

