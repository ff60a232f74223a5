"""Partially coherent reflectance under a source of angular size Δa (Appendix C, Eqs. 41-42).

A spatially incoherent source subtending Δa (per axis) averages the coherent
intensity over its incident directions: the coherent reflectance convolved
with a box of width ``Δa/λ`` in spatial frequency, i.e. of width Δa in α
(Eq. 41). By the convolution theorem this equals the average, over window
positions x0, of the power spectra of ``a`` seen through a sinc window of
width ``Δc = λ/Δa`` (Eq. 42): the coherence length (ERRATA 8: 72 µm at
633 nm for Δa = 0.5°, 36 µm for 1°).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.fft as sfft
from scipy import ndimage

from .farfield import _check_positive, far_field_1d, far_field_2d, modulation
from .spectra import normalised_spectrum


def coherence_length(wavelength: float, delta_a: float) -> float:
    """The coherence length Δc = λ / Δa of a source of angular size Δa (Eq. 42).

    Parameters
    ----------
    wavelength : float
        λ (m).
    delta_a : float
        Δa, the source's angular size (rad).

    Returns
    -------
    float
        Δc (m).
    """
    _check_positive("wavelength", wavelength)
    _check_positive("angular resolution", delta_a)
    return wavelength / delta_a


def box_average(values: np.ndarray, width: float, axis: int = -1) -> np.ndarray:
    """Periodic moving average over a box of ``width`` samples (fractional widths exact).

    The box has weight 1 on the ``2r + 1`` central samples and ``e`` on the
    two next ones, with ``2r + 1 + 2e = width``; it is normalised to sum 1.
    Widths below one sample leave the values unchanged. O(n) per axis.

    Parameters
    ----------
    values : array_like
        Samples, periodic along ``axis``.
    width : float
        Box width in samples (may be fractional).
    axis : int
        The axis averaged along.

    Returns
    -------
    ndarray of float64, shape of ``values``
        The averaged values (a new array).
    """
    v = np.asarray(values, dtype=np.float64)
    n = v.shape[axis]
    if width <= 1.0:
        return v.copy()
    if width >= n:
        return np.broadcast_to(v.mean(axis=axis, keepdims=True), v.shape).copy()
    r = int(math.floor((width - 1.0) / 2.0))
    e = (width - (2 * r + 1)) / 2.0
    # odd integer core (centred moving average, periodic) plus two fractional edge taps
    out = ndimage.uniform_filter1d(v, 2 * r + 1, axis=axis, mode="wrap")
    out *= (2 * r + 1) / width
    if e > 0:
        out += (e / width) * (np.roll(v, r + 1, axis=axis) + np.roll(v, -(r + 1), axis=axis))
    return out


def partially_coherent_1d(field: np.ndarray, dx: float, wavelength: float, delta_a: float,
                          alpha_in: float = 0.0, pad: int = 1, workers: int = -1
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Reflectance under a source of angular width ``delta_a``: Eq. 41.

    Parameters
    ----------
    field : ndarray, complex, shape (n,)
        The modulated field behind the layer, ``a(x)``.
    dx : float
        Sample spacing (m).
    wavelength : float
        λ (m).
    delta_a : float
        Δa, the source's angular width (rad).
    alpha_in : float
        Incident tangent.
    pad : int
        Zero-padding factor of the FFT.
    workers : int
        Threads for :mod:`scipy.fft` (-1: all cores).

    Returns
    -------
    alpha : ndarray, shape (pad·n,)
        Outgoing tangents, increasing.
    R_ic : ndarray, shape (pad·n,)
        Reflectance density per unit tangent.
    """
    _check_positive("angular resolution", delta_a)
    alpha, R = far_field_1d(field, dx, wavelength, alpha_in, pad, workers)
    dalpha = alpha[1] - alpha[0]
    return alpha, box_average(R, delta_a / dalpha)


def partially_coherent_2d(field: np.ndarray, pitch: tuple[float, float], wavelength: float,
                          delta_a: float, alpha_in: tuple[float, float] = (0.0, 0.0), workers: int = -1
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """2D Eq. 41: the coherent reflectance averaged over a Δa × Δa square of source directions.

    Parameters
    ----------
    field : ndarray, complex, shape (ny, nx)
        The modulated field behind the layer, ``a[y, x]``.
    pitch : (dy, dx)
        Sample pitch (m).
    wavelength : float
        λ (m).
    delta_a : float
        Δa, the source's angular width per axis (rad).
    alpha_in : (ax, ay)
        Incident tangents.
    workers : int
        Threads for :mod:`scipy.fft` (-1: all cores).

    Returns
    -------
    alpha_x : ndarray, shape (nx,)
        Outgoing x tangents, increasing.
    alpha_y : ndarray, shape (ny,)
        Outgoing y tangents, increasing.
    R : ndarray, shape (ny, nx)
        Reflectance density per unit tangent², ``R[iy, ix]``.
    """
    _check_positive("angular resolution", delta_a)
    ax, ay, R = far_field_2d(field, pitch, wavelength, alpha_in, workers)
    R = box_average(R, delta_a / (ax[1] - ax[0]), axis=1)
    R = box_average(R, delta_a / (ay[1] - ay[0]), axis=0)
    return ax, ay, R


def local_spectra_average(field: np.ndarray, dx: float, wavelength: float, delta_a: float,
                          alpha_in: float = 0.0, workers: int = -1) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 42 evaluated directly: power spectra through a shifted sinc window, averaged over shifts.

    The window is the periodic sinc whose discrete spectrum is a box of
    ``round(Δa/Δα)`` samples (odd), so on the periodic sample grid the result
    equals Eq. 41 with that box (the identity this function exists to check).
    O(n² log n): for small fields.

    Parameters
    ----------
    field : ndarray, complex, shape (n,)
        The modulated field behind the layer.
    dx : float
        Sample spacing (m).
    wavelength : float
        λ (m).
    delta_a : float
        Δa, the source's angular width (rad).
    alpha_in : float
        Incident tangent.
    workers : int
        Threads for :mod:`scipy.fft` (-1: all cores).

    Returns
    -------
    alpha : ndarray, shape (n,)
        Outgoing tangents, increasing.
    R : ndarray, shape (n,)
        Reflectance density per unit tangent, ``Σ R Δα = 1``.
    """
    a = np.asarray(field, dtype=np.complex128)
    n = a.size
    alpha = np.asarray(far_field_1d(a, dx, wavelength, alpha_in)[0])
    dalpha = alpha[1] - alpha[0]
    m = int(round(delta_a / dalpha))
    m += (m + 1) % 2  # odd: a box centred on zero frequency
    spec = np.zeros(n)
    idx = (np.arange(m) - m // 2) % n
    spec[idx] = 1.0
    window = sfft.ifft(spec)  # periodic sinc of width ~ n/m samples = Δc/dx
    shifts = np.arange(n)
    # rows: a(x - x0) W(x) for every shift x0
    rows = np.stack([np.roll(a, s) for s in shifts]) * window[None, :]
    P = np.abs(sfft.fft(rows, axis=1, workers=workers)) ** 2
    R = sfft.fftshift(P.mean(axis=0))
    R /= R.sum() * dalpha
    return alpha, R


def polychromatic_1d(phase: np.ndarray, dx: float, design_wavelength: float,
                     wavelengths: np.ndarray, weights: np.ndarray, delta_a: float,
                     alpha: np.ndarray, alpha_in: float = 0.0, pad: int = 4, workers: int = -1
                     ) -> np.ndarray:
    """Spectrum-weighted partially coherent reflectance on a common angle grid ``alpha``.

    The layer keeps its optical path: at each λ its phase is ``φ λ0/λ``
    (:func:`~passive3d.wave.farfield.modulation`). Each wavelength's density
    is interpolated to ``alpha`` and summed with ``weights`` (normalised).

    Parameters
    ----------
    phase : ndarray, shape (n,)
        The layer's phase at the design wavelength (rad).
    dx : float
        Sample spacing (m).
    design_wavelength : float
        λ0, the wavelength ``phase`` is given at (m).
    wavelengths : ndarray, shape (k,)
        The spectrum's wavelengths (m).
    weights : ndarray, shape (k,)
        Their non-negative weights (normalised here).
    delta_a : float
        Δa, the source's angular width (rad).
    alpha : ndarray
        The common outgoing tangents to evaluate at.
    alpha_in : float
        Incident tangent.
    pad : int
        Zero-padding factor of each FFT.
    workers : int
        Threads for :mod:`scipy.fft` (-1: all cores).

    Returns
    -------
    ndarray, shape of ``alpha``
        Reflectance density per unit tangent (0 outside each wavelength's angles).

    Raises
    ------
    WaveError
        If wavelengths and weights differ in shape, are empty, or the weights are negative or all zero.
    """
    lam, w = normalised_spectrum(wavelengths, weights)
    out = np.zeros(np.shape(alpha))
    for lj, wj in zip(lam, w):
        a = modulation(phase, design_wavelength, lj)
        al, R = partially_coherent_1d(a, dx, lj, delta_a, alpha_in, pad, workers)
        out += wj * np.interp(alpha, al, R, left=0.0, right=0.0)
    return out
