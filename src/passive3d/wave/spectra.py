"""Illumination spectra as (wavelengths, weights) samples."""

from __future__ import annotations

import numpy as np

from .farfield import _check_positive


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
