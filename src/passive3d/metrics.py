"""Image and lightfield comparison metrics, and disparity by cross-correlation.

All functions take plain arrays (or objects with ``.values``) of equal shape.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import ConfigError


def _arr(a) -> np.ndarray:
    return np.asarray(getattr(a, "values", a), dtype=float)


def _pair(a, ref) -> tuple[np.ndarray, np.ndarray]:
    a, ref = _arr(a), _arr(ref)
    if a.shape != ref.shape:
        raise ConfigError(f"cannot compare arrays of shapes {a.shape} and {ref.shape}")
    return a, ref


def rel_l1(a, ref) -> float:
    """``Σ|a - ref| / Σ|ref|`` (inf if the reference is all zero and ``a`` is not)."""
    a, ref = _pair(a, ref)
    den = np.abs(ref).sum()
    num = np.abs(a - ref).sum()
    return float(num / den) if den > 0 else (0.0 if num == 0 else math.inf)


def rel_l2(a, ref) -> float:
    """``||a - ref||_2 / ||ref||_2``."""
    a, ref = _pair(a, ref)
    den = np.sqrt((ref * ref).sum())
    num = np.sqrt(((a - ref) ** 2).sum())
    return float(num / den) if den > 0 else (0.0 if num == 0 else math.inf)


def psnr(a, ref, peak: float | None = None) -> float:
    """Peak signal-to-noise ratio in dB, ``10 log10(peak^2 / MSE)``; peak defaults to ``max(ref)``."""
    a, ref = _pair(a, ref)
    peak = float(ref.max()) if peak is None else float(peak)
    mse = float(((a - ref) ** 2).mean())
    if mse == 0:
        return math.inf
    if peak <= 0:
        raise ConfigError("PSNR needs a positive peak")
    return 10.0 * math.log10(peak * peak / mse)


def disparity(left, right, max_shift: int | None = None, axis: int = 1) -> float:
    """Shift (pixels, subpixel) that best aligns ``right`` onto ``left`` along ``axis``.

    The normalised cross-correlation of the mean-free images is evaluated at
    every integer shift within ``±max_shift`` and refined by a parabola
    through the peak and its neighbours. A positive result means features in
    ``right`` sit at larger indices than in ``left``.
    """
    a, b = _pair(left, right)
    if axis == 0:
        a, b = a.T, b.T
    n = a.shape[1]
    max_shift = max_shift if max_shift is not None else n // 4
    if not 0 < max_shift < n:
        raise ConfigError(f"max_shift must be in (0, {n}), got {max_shift}")
    a = a - a.mean()
    b = b - b.mean()
    shifts = np.arange(-max_shift, max_shift + 1)
    scores = np.empty(len(shifts))
    for k, s in enumerate(shifts):
        if s >= 0:
            pa, pb = a[:, : n - s], b[:, s:]
        else:
            pa, pb = a[:, -s:], b[:, : n + s]
        den = math.sqrt(float((pa * pa).sum() * (pb * pb).sum()))
        scores[k] = float((pa * pb).sum()) / den if den > 0 else -np.inf
    k = int(np.argmax(scores))
    if 0 < k < len(shifts) - 1 and np.all(np.isfinite(scores[k - 1:k + 2])):
        y0, y1, y2 = scores[k - 1], scores[k], scores[k + 1]
        den = y0 - 2 * y1 + y2
        off = 0.5 * (y0 - y2) / den if den != 0 else 0.0
        return float(shifts[k] + np.clip(off, -0.5, 0.5))
    return float(shifts[k])
