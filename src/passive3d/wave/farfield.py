"""Coherent far-field reflectance of a phase pattern (paper Appendix C, Eqs. 39-40).

A layer multiplies the incident field by its modulation ``a(x) = exp(iφ(x))``
(φ the retardation, :mod:`passive3d.slm.encoding`). Under a plane wave of
direction tangent ``α_in`` the far field in direction ``α_out`` is the
Fourier transform of ``a`` at the spatial frequency

    f = (α_out - α_in) / λ          (Eq. 40; for a mirror, f = 2 h / λ)

so the coherent reflectance is ``R_c(α_out) ∝ |A((α_out - α_in)/λ)|²``.
A linear phase ``φ = (2π/λ) g x`` sends all light to ``α_in + g``: ``α_in + 2s``
for a mirror of slope s (``φ = 4π s x/λ``), the ray model's reflection.

Normalisation: reflectances here are densities per unit tangent of α_out,
``∫ R dα = 1`` for a field of unit total power (Parseval), so they compare
directly with geometric lightfields. Frequencies follow ``scipy.fft``'s
``fftfreq`` order shifted so the zero frequency sits at index ``n // 2``.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.fft as sfft

from ..errors import Passive3DError


class WaveError(Passive3DError, ValueError):
    """A wave-optics input (sampling, wavelength, angular resolution) is invalid."""


def _check_positive(name: str, value: float) -> None:
    if isinstance(value, bool) or not (isinstance(value, (int, float, np.floating)) and math.isfinite(value)
                                       and value > 0):
        raise WaveError(f"{name} must be positive and finite, got {value!r}")


def modulation(phase: np.ndarray, design_wavelength: float | None = None,
               wavelength: float | None = None) -> np.ndarray:
    """``a = exp(iφ)`` (Eq. 39), with φ scaled to another wavelength if asked.

    A non-dispersive layer keeps its optical path, so its phase at
    ``wavelength`` is ``φ · design_wavelength / wavelength``: wrap jumps of
    exactly 2π·n at the design wavelength are no longer whole periods.

    Parameters
    ----------
    phase : array_like
        Retardation φ (rad), any shape.
    design_wavelength : float, optional
        The wavelength ``phase`` is given at (m).
    wavelength : float, optional
        The wavelength to evaluate at (m); with ``design_wavelength`` it scales φ.

    Returns
    -------
    ndarray of complex128, shape of ``phase``
        The modulation ``exp(iφ)``.
    """
    p = np.asarray(phase, dtype=np.float64)
    if design_wavelength is not None and wavelength is not None:
        _check_positive("wavelength", wavelength)
        p = p * (design_wavelength / wavelength)
    a = np.empty(p.shape, dtype=np.complex128)
    np.cos(p, out=a.real)
    np.sin(p, out=a.imag)
    return a


def _power(A: np.ndarray) -> np.ndarray:
    """``|A|²`` without the square root of ``np.abs``."""
    return A.real * A.real + A.imag * A.imag


def angle_axis(n: int, dx: float, wavelength: float, alpha_in: float = 0.0) -> np.ndarray:
    """Outgoing tangents ``α_in + λ f`` of an ``n``-point FFT, zero frequency at index ``n // 2``.

    Parameters
    ----------
    n : int
        FFT length.
    dx : float
        Sample spacing (m).
    wavelength : float
        λ (m).
    alpha_in : float
        Incident tangent.

    Returns
    -------
    ndarray, shape (n,)
        The tangents, increasing.
    """
    return alpha_in + wavelength * sfft.fftshift(sfft.fftfreq(n, d=dx))


def far_field_1d(field: np.ndarray, dx: float, wavelength: float, alpha_in: float = 0.0,
                 pad: int = 1, workers: int = -1) -> tuple[np.ndarray, np.ndarray]:
    """Coherent reflectance (Eq. 40) of a flatland field sampled at ``dx`` (m).

    Parameters
    ----------
    field : ndarray, complex, shape (n,)
        The modulated field behind the layer, ``a(x)``.
    dx : float
        Sample spacing (m).
    wavelength : float
        λ (m).
    alpha_in : float
        Incident tangent.
    pad : int
        Zero-padding factor (finer angle sampling of the same aperture).
    workers : int
        Threads for :mod:`scipy.fft` (-1: all cores).

    Returns
    -------
    alpha : ndarray, shape (pad·n,)
        Outgoing tangents, increasing.
    R : ndarray, shape (pad·n,)
        Reflectance density per unit tangent, ``Σ R Δα = 1``.
    """
    _check_positive("dx", dx)
    _check_positive("wavelength", wavelength)
    a = np.asarray(field, dtype=np.complex128)
    n = a.shape[-1] * int(pad)
    A = sfft.fftshift(sfft.fft(a, n=n, workers=workers), axes=-1)
    power = _power(A)
    dalpha = wavelength / (n * dx)
    total = power.sum(axis=-1, keepdims=True)
    if np.any(total <= 0):
        raise WaveError("the field carries no power")
    return angle_axis(n, dx, wavelength, alpha_in), power / (total * dalpha)


def far_field_2d(field: np.ndarray, pitch: tuple[float, float], wavelength: float,
                 alpha_in: tuple[float, float] = (0.0, 0.0), workers: int = -1
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Coherent reflectance (Eq. 40) of a 2D field ``[y, x]`` with sample pitch ``(dy, dx)``.

    Parameters
    ----------
    field : ndarray, complex, shape (ny, nx)
        The modulated field behind the layer.
    pitch : (dy, dx)
        Sample pitch (m).
    wavelength : float
        λ (m).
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
        Density per unit tangent², ``R[iy, ix]``, ``Σ R Δαx Δαy = 1``.
    """
    dy, dx = pitch
    _check_positive("dx", dx)
    _check_positive("dy", dy)
    _check_positive("wavelength", wavelength)
    a = np.asarray(field)
    A = sfft.fft2(a, workers=workers, overwrite_x=False)
    power = sfft.fftshift(_power(A))
    ny, nx = a.shape
    area = (wavelength / (nx * dx)) * (wavelength / (ny * dy))
    power /= power.sum() * area
    return (angle_axis(nx, dx, wavelength, alpha_in[0]), angle_axis(ny, dy, wavelength, alpha_in[1]), power)
