"""Illumination spectra as (wavelengths, weights) samples."""

from __future__ import annotations

import numpy as np

from .farfield import WaveError, _check_positive


def normalised_spectrum(wavelengths, weights) -> tuple[np.ndarray, np.ndarray]:
    """A spectrum's wavelengths and its weights normalised to sum 1.

    Parameters
    ----------
    wavelengths : array_like, shape (k,)
        The wavelengths (m).
    weights : array_like, shape (k,)
        Their relative weights, non-negative and not all zero.

    Returns
    -------
    wavelengths, weights : ndarray of float64, shape (k,)
        The wavelengths and the weights over their sum.

    Raises
    ------
    WaveError
        If the shapes differ, the spectrum is empty, or the weights are negative or all zero.
    """
    lam = np.asarray(wavelengths, dtype=np.float64)
    w = np.asarray(weights, dtype=np.float64)
    if lam.shape != w.shape or lam.size == 0 or np.any(w < 0) or w.sum() <= 0:
        raise WaveError("wavelengths and non-negative weights must match and not all be zero")
    return lam, w / w.sum()


def led(centre: float = 633e-9, fwhm: float = 20e-9, n: int = 11) -> tuple[np.ndarray, np.ndarray]:
    """A Gaussian LED line of full width at half maximum ``fwhm`` (m), sampled over ±1.5 fwhm."""
    _check_positive("centre wavelength", centre)
    _check_positive("fwhm", fwhm)
    lam = centre + np.linspace(-1.5, 1.5, n) * fwhm
    sigma = fwhm / (2.0 * np.sqrt(2.0 * np.log(2.0)))
    return lam, np.exp(-0.5 * ((lam - centre) / sigma) ** 2)


def white(lo: float = 400e-9, hi: float = 700e-9, n: int = 31) -> tuple[np.ndarray, np.ndarray]:
    """A flat (equal-energy) visible spectrum from ``lo`` to ``hi`` (m)."""
    _check_positive("lowest wavelength", lo)
    lam = np.linspace(lo, hi, n)
    return lam, np.ones(n)
