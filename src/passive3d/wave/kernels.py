"""Fused per-sample kernels of the display simulator (numba, parallel over rows).

Each kernel does one pass over a field and returns the powers the energy
account needs, summed in float64 per row and then over rows (independent of
the thread count), so single-precision fields still balance their energy to
~1e-7. ``fastmath`` lets the compiler vectorise the complex products and
reorder those sums (memory-bound passes run 3x faster); no result depends
on NaN or infinity handling.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..jit import KERNEL_OPTIONS

#: The wave kernels' options: the package's, with fastmath (their sums of squared magnitudes
#: and phase evaluations are checked to 1e-6 against the numpy path in tests/test_wave_display.py).
FAST_OPTIONS = {**KERNEL_OPTIONS, "fastmath": True}


@numba.njit(**KERNEL_OPTIONS)
def ordered_sum(a):  # pragma: no cover - compiled
    """``Σ a`` in index order (a 1D float64 array).

    Inside a ``parallel=True`` kernel ``a.sum()`` becomes a parallel reduction
    whose last bits change with the thread count (Dask workers run one thread each).
    """
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i]
    return s


@numba.njit(parallel=True, **FAST_OPTIONS)
def multiply_inplace(u, t):  # pragma: no cover - compiled
    """``u *= t`` elementwise; returns ``(Σ|u|² before, Σ|u|² after)`` (float64)."""
    ny, nx = u.shape
    before = np.zeros(ny)
    after = np.zeros(ny)
    for i in numba.prange(ny):
        b = 0.0
        a = 0.0
        for j in range(nx):
            v = u[i, j]
            w = v * t[i, j]
            u[i, j] = w
            b += np.float64(v.real * v.real + v.imag * v.imag)
            a += np.float64(w.real * w.real + w.imag * w.imag)
        before[i] = b
        after[i] = a
    return ordered_sum(before), ordered_sum(after)


@numba.njit(parallel=True, **FAST_OPTIONS)
def plane_wave_into(t, ey, ex, out):  # pragma: no cover - compiled
    """``out[i, j] = t[i, j] · ey[i] · ex[j]`` (a separable plane wave through ``t``); returns Σ|out|²."""
    ny, nx = out.shape
    rows = np.zeros(ny)
    for i in numba.prange(ny):
        a = 0.0
        e = ey[i]
        for j in range(nx):
            w = t[i, j] * (e * ex[j])
            out[i, j] = w
            a += np.float64(w.real * w.real + w.imag * w.imag)
        rows[i] = a
    return ordered_sum(rows)


@numba.njit(parallel=True, **KERNEL_OPTIONS)
def spherical_wave_into(t, y, x, px, py, h, k, fcx, fcy, out):  # pragma: no cover - compiled
    """A point emitter at ``(px, py)``, a height ``h > 0`` in front of the plane, through ``t``.

    ``out = t · cos²θ · exp(i (k (r - h) - 2π (fcx x + fcy y)))`` with
    ``r = sqrt((x - px)² + (y - py)² + h²)`` and ``cos θ = h / r``: the
    spherical wave's phase (demodulated by the carrier ``(fcx, fcy)``) with the
    amplitude whose square, ``cos⁴θ``, is the renderer's point-light weight.
    The phase ``k (r - h) = k ρ² / (r + h)`` is formed in float64. Returns Σ|out|².
    """
    ny, nx = out.shape
    rows = np.zeros(ny)
    two_pi = 2.0 * math.pi
    for i in numba.prange(ny):
        a = 0.0
        dy = y[i] - py
        for j in range(nx):
            dx = x[j] - px
            rho2 = dx * dx + dy * dy
            r = math.sqrt(rho2 + h * h)
            ph = k * rho2 / (r + h) - two_pi * (fcx * x[j] + fcy * y[i])
            amp = (h / r) ** 2
            w = t[i, j] * complex(amp * math.cos(ph), amp * math.sin(ph))
            out[i, j] = w
            a += w.real * w.real + w.imag * w.imag
        rows[i] = a
    return ordered_sum(rows)


@numba.njit(parallel=True, **KERNEL_OPTIONS)
def transfer_into(fy, fx, wavelength, distance, band_y, band_x, out):  # pragma: no cover - compiled
    """The band-limited angular-spectrum transfer function over ``distance`` (m), into ``out``.

    ``out = exp(i d (k_z - k))`` with ``k_z = k sqrt(1 - λ²|f|²)`` at the
    physical frequencies ``(fy[i], fx[j])`` (1/m), and 0 where the
    demodulated frequency leaves the band (``|fx - fcx| > band_x``, given as
    a boolean per column / row) or the wave is evanescent. The phase is formed
    in float64 as ``-d k s² / (1 + sqrt(1 - s²))``, ``s² = λ²|f|²``.
    """
    ny, nx = out.shape
    k = 2.0 * math.pi / wavelength
    lam2 = wavelength * wavelength
    for i in numba.prange(ny):
        for j in range(nx):
            s2 = lam2 * (fx[j] * fx[j] + fy[i] * fy[i])
            if (not band_y[i]) or (not band_x[j]) or s2 >= 1.0:
                out[i, j] = 0.0
            else:
                ph = -distance * k * s2 / (1.0 + math.sqrt(1.0 - s2))
                out[i, j] = complex(math.cos(ph), math.sin(ph))


@numba.njit(parallel=True, **FAST_OPTIONS)
def accumulate_power(acc, u, scale):  # pragma: no cover - compiled
    """``acc += scale · |u|²`` (acc float64)."""
    ny, nx = u.shape
    for i in numba.prange(ny):
        for j in range(nx):
            v = u[i, j]
            acc[i, j] += scale * (v.real * v.real + v.imag * v.imag)


@numba.njit(parallel=True, **FAST_OPTIONS)
def shifted_rows_into(src, sx, sy, h, r0, out):  # pragma: no cover - compiled
    """Rows ``r0 ..`` of a shifted spectrum times ``h``, in the transposed layout ``[f_x, f_y]``.

    ``out[b, j] = src[(r0 + b - sx) % nx, (j - sy) % ny] · h[r0 + b, j]`` for
    ``b < out.shape[0]``; returns ``(Σ|src rows|², Σ|out|²)`` over those rows
    (float64). The transposed spectrum of ``t · exp(2πi (sx x / Lx + sy y / Ly))``
    is that of ``t`` shifted by ``(sx, sy)`` bins.
    """
    nb, ny = out.shape
    nx = src.shape[0]
    before = np.zeros(nb)
    after = np.zeros(nb)
    s0 = sy % ny
    for b in numba.prange(nb):
        si = (r0 + b - sx) % nx
        bb = 0.0
        aa = 0.0
        for j in range(ny):
            jj = j - s0
            if jj < 0:
                jj += ny
            v = src[si, jj]
            w = v * h[r0 + b, j]
            out[b, j] = w
            bb += np.float64(v.real * v.real + v.imag * v.imag)
            aa += np.float64(w.real * w.real + w.imag * w.imag)
        before[b] = bb
        after[b] = aa
    return ordered_sum(before), ordered_sum(after)


#: side of the square tiles a transpose moves at a time (two 32 x 32 complex64 tiles stay in L1)
TILE = 32


@numba.njit(parallel=True, **FAST_OPTIONS)
def put_transposed(blk, y0, dst, c0):  # pragma: no cover - compiled
    """``dst[a, c0 + b] = blk[b, y0 + a]`` for every row ``a`` of ``dst`` and row ``b`` of ``blk`` (tiled)."""
    nap = dst.shape[0]
    nb = blk.shape[0]
    for ta in numba.prange((nap + TILE - 1) // TILE):
        a0 = ta * TILE
        a1 = min(a0 + TILE, nap)
        for b0 in range(0, nb, TILE):
            b1 = min(b0 + TILE, nb)
            for a in range(a0, a1):
                for b in range(b0, b1):
                    dst[a, c0 + b] = blk[b, y0 + a]


@numba.njit(parallel=True, **FAST_OPTIONS)
def get_transposed(src, c0, y0, blk):  # pragma: no cover - compiled
    """``blk[b, y0 + a] = src[a, c0 + b]`` for every row ``a`` of ``src``; the rest of ``blk`` is zeroed (tiled)."""
    nb, ny = blk.shape
    nap = src.shape[0]
    for tb in numba.prange((nb + TILE - 1) // TILE):
        b0 = tb * TILE
        b1 = min(b0 + TILE, nb)
        for b in range(b0, b1):
            for j in range(y0):
                blk[b, j] = 0.0
            for j in range(y0 + nap, ny):
                blk[b, j] = 0.0
        for a0 in range(0, nap, TILE):
            a1 = min(a0 + TILE, nap)
            for b in range(b0, b1):
                for a in range(a0, a1):
                    blk[b, y0 + a] = src[a, c0 + b]
