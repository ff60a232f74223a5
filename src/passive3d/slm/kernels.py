"""Fused per-cell kernels of the encoding stage (numba, parallel over rows).

They compute exactly what the reference numpy functions compute
(:func:`~passive3d.slm.encoding.wrap`, :func:`~passive3d.slm.lut.quantise`
with a linear table, :func:`~passive3d.slm.nyquist.step_ratio`) in one pass
over a frame; the tests compare both.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..jit import KERNEL_OPTIONS


@numba.njit(inline="always", **KERNEL_OPTIONS)
def wrap_grey(p, period, inv_p, inv_s):  # pragma: no cover - compiled
    """One cell: ``(w, g)``, the phase ``p`` wrapped into [0, period) and its linear-LUT grey level.

    ``g = clamp(rint(w / step), 0, 255)`` as a float; ``inv_p = 1 / period``,
    ``inv_s = 1 / step``.
    """
    w = p - period * math.floor(p * inv_p)
    if w >= period or w < 0.0:
        w = 0.0
    g = np.rint(w * inv_s)
    if g > 255.0:
        g = 255.0
    elif g < 0.0:
        g = 0.0
    return w, g


@numba.njit(parallel=True, **KERNEL_OPTIONS)
def wrap_quantise_linear(height, k, period, step):  # pragma: no cover - compiled
    """``(wrapped float32, grey uint8, max circular error)`` of ``k * height``.

    wrapped = (k z) mod period in [0, period); grey = clamp(rint(wrapped/step), 0, 255).
    """
    ny, nx = height.shape
    wrapped = np.empty((ny, nx), dtype=np.float32)
    grey = np.empty((ny, nx), dtype=np.uint8)
    rowmax = np.zeros(ny)
    inv_p = 1.0 / period
    inv_s = 1.0 / step
    for i in numba.prange(ny):
        m = 0.0
        for j in range(nx):
            w, g = wrap_grey(k * height[i, j], period, inv_p, inv_s)
            wrapped[i, j] = w
            grey[i, j] = np.uint8(g)
            e = g * step - w
            e -= period * np.rint(e * inv_p)
            e = abs(e)
            if e > m:
                m = e
        rowmax[i] = m
    return wrapped, grey, rowmax.max()


@numba.njit(parallel=True, **KERNEL_OPTIONS)
def step_ratio_scaled(height, scale):  # pragma: no cover - compiled
    """Per-cell ``max |Δ(scale · height)|`` to the edge neighbours (float32)."""
    ny, nx = height.shape
    r = np.zeros((ny, nx), dtype=np.float32)
    for i in numba.prange(ny):
        for j in range(nx):
            m = 0.0
            z = height[i, j]
            if j > 0:
                m = max(m, abs(z - height[i, j - 1]))
            if j < nx - 1:
                m = max(m, abs(height[i, j + 1] - z))
            if i > 0:
                m = max(m, abs(z - height[i - 1, j]))
            if i < ny - 1:
                m = max(m, abs(height[i + 1, j] - z))
            r[i, j] = m * scale
    return r
