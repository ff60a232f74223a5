"""Flatland lightfields of a layer: wave optics (Eq. 42) and geometric optics, and their distance.

Under collimated light at ``α_in`` seen with angular resolution Δa, the
light leaving position x0 towards α is the integrand of Eq. 42: the power of
``a`` through a sinc window of width ``Δc = λ/Δa`` centred on x0, at the
frequency ``(α - α_in)/λ``. Since a sinc window is a box in frequency, the
whole row for one α is the inverse transform of ``A`` band-limited to
``|λ f + α_in - α| ≤ Δa/2``: one inverse FFT per outgoing angle gives all x0.

The geometric lightfield of a mirror-like layer sends each point x to
``α_in + 2 s(x)`` (``α_in + s1`` for the front layer), seen through the same
box of width Δa. Both are binned over the same x bins (e.g. the dots) and
normalised by the layer's total power, so light the wave model sends out of
the angle grid counts as missing.

Every function returns a :class:`~passive3d.lightfield.Lightfield` indexed
``values[α, x]``; its rows are evaluated at the requested tangents
(``Lightfield.alpha``), each standing for a bin of one grid step.
"""

from __future__ import annotations

import numpy as np
import scipy.fft as sfft

from ..lightfield import Lightfield, edges_from_centres
from .farfield import WaveError, _check_positive, modulation
from .spectra import normalised_spectrum


def _bin_sum(values: np.ndarray, x: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Sum of ``values[..., i]`` over samples with ``edges[b] <= x[i] < edges[b+1]`` (last axis)."""
    order = None
    if np.any(np.diff(x) < 0):
        order = np.argsort(x, kind="stable")
        x, values = x[order], values[..., order]
    lo = np.searchsorted(x, edges[:-1], side="left")
    hi = np.searchsorted(x, edges[1:], side="left")
    c = np.concatenate([np.zeros(values.shape[:-1] + (1,)), np.cumsum(values, axis=-1)], axis=-1)
    return c[..., hi] - c[..., lo]


def _lightfield(values: np.ndarray, x_edges: np.ndarray, alpha: np.ndarray, alpha_in: float,
                delta_a: float, optics: str) -> Lightfield:
    """The :class:`Lightfield` of ``values[α, x]`` evaluated at the tangents ``alpha``."""
    return Lightfield(values, np.asarray(x_edges, float), edges_from_centres(alpha), alpha=alpha,
                      alpha_in=float(alpha_in), delta_a=float(delta_a), optics=optics)


def _check_alpha(alpha: np.ndarray) -> np.ndarray:
    a = np.asarray(alpha, dtype=np.float64)
    if a.ndim != 1 or a.size < 2 or not np.allclose(np.diff(a), a[1] - a[0], rtol=1e-6) or a[1] <= a[0]:
        raise WaveError("alpha must be a uniformly increasing 1D grid of at least 2 tangents")
    return a


def wave_lightfield_1d(field: np.ndarray, dx: float, wavelength: float, delta_a: float,
                       alpha: np.ndarray, x_edges: np.ndarray, alpha_in: float = 0.0, x0: float = 0.0,
                       pad: int = 2, workers: int = -1) -> Lightfield:
    """Wave-optics lightfield (Eq. 42 per window position) of a flatland field.

    Parameters
    ----------
    field : ndarray, complex, shape (n,)
        ``a(x)`` sampled at ``x0 + i·dx``.
    dx, wavelength : float
        Sample spacing and λ (m).
    delta_a : float
        Angular resolution Δa (rad); the window is a sinc of width λ/Δa.
    alpha : ndarray
        Outgoing tangents to evaluate (uniform grid).
    x_edges : ndarray
        Spatial bin edges (m).
    alpha_in : float
        Incident tangent.
    x0 : float
        Position of the first sample (m).
    pad : int
        Zero padding (the layer is an aperture in a dark plane, not periodic).
    workers : int
        Threads for :mod:`scipy.fft` (-1: all cores).

    Returns
    -------
    Lightfield
        ``values[α, x]``, shape (alpha.size, x_edges.size - 1): power density
        per unit tangent as a fraction of the field's power; ``optics="wave"``.
    """
    _check_positive("dx", dx)
    _check_positive("wavelength", wavelength)
    _check_positive("angular resolution", delta_a)
    alpha = _check_alpha(alpha)
    a = np.asarray(field, dtype=np.complex128)
    n = a.size
    N = n * int(pad)
    A = sfft.fft(a, n=N, workers=workers)
    f = sfft.fftfreq(N, d=dx)
    alpha_k = alpha_in + wavelength * f
    power = float(np.sum(np.abs(a) ** 2))
    if power <= 0:
        raise WaveError("the field carries no power")
    x = x0 + np.arange(n) * dx
    rows = np.empty((alpha.size, len(x_edges) - 1))
    chunk = 64
    for s in range(0, alpha.size, chunk):
        aj = alpha[s:s + chunk]
        mask = np.abs(alpha_k[None, :] - aj[:, None]) <= 0.5 * delta_a
        u = sfft.ifft(A[None, :] * mask, axis=1, workers=workers)[:, :n]
        rows[s:s + chunk] = _bin_sum(np.abs(u) ** 2, x, x_edges)
    # a row holds the power in one band of width Δa (Parseval): density = power / Δa
    values = rows / (power * delta_a)
    return _lightfield(values, x_edges, alpha, alpha_in, delta_a, "wave")


def geometric_lightfield_1d(x: np.ndarray, slope: np.ndarray, delta_a: float, alpha: np.ndarray,
                            x_edges: np.ndarray, alpha_in: float = 0.0, deflection: float = 2.0
                            ) -> Lightfield:
    """Geometric lightfield: each sample sends its share of power to ``α_in + deflection · s``.

    ``deflection`` is 2 for a reflective layer (α += 2∇z), 1 for the front
    layer's deflection profile. The same box of width Δa as the wave model
    blurs the angles.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Sample positions (m), each carrying 1/n of the power.
    slope : ndarray, shape (n,)
        Layer slope at each sample.
    delta_a : float
        Angular resolution Δa (box width, tangent).
    alpha : ndarray
        Outgoing tangents to evaluate (uniform grid).
    x_edges : ndarray
        Spatial bin edges (m).
    alpha_in : float
        Incident tangent.
    deflection : float
        Outgoing tangent per unit slope.

    Returns
    -------
    Lightfield
        ``values[α, x]``, shape (alpha.size, x_edges.size - 1), normalised as
        :func:`wave_lightfield_1d`; ``optics="geometric"``.
    """
    _check_positive("angular resolution", delta_a)
    alpha = _check_alpha(alpha)
    x = np.asarray(x, dtype=np.float64)
    out = alpha_in + deflection * np.asarray(slope, dtype=np.float64)
    hit = np.abs(alpha[:, None] - out[None, :]) <= 0.5 * delta_a
    rows = _bin_sum(hit.astype(np.float64), x, x_edges)
    # each sample carries 1/n of the power, spread over Δa of tangent
    values = rows / x.size / delta_a
    return _lightfield(values, x_edges, alpha, alpha_in, delta_a, "geometric")


def lightfield_distance(wave: Lightfield, geo: Lightfield) -> float:
    """Total-variation distance between two lightfields, in [0, 1].

    ½ Σ |m_w - m_g| over the grid plus ½ of the power either puts off the grid,
    with ``m`` the per-bin power fractions: the fraction of power the wave
    model puts somewhere else than the geometric one.

    Parameters
    ----------
    wave, geo : Lightfield
        The wave and geometric lightfields, on the same ``(x, α)`` grid.

    Returns
    -------
    float
        The distance, 0 for equal lightfields.

    Raises
    ------
    WaveError
        If the grids differ.
    """
    if wave.values.shape != geo.values.shape or not np.allclose(wave.alpha, geo.alpha):
        raise WaveError("lightfields must share their (x, alpha) grid")
    # the sums run over the [x, α] transposes, which fixes their rounding (the Fig. 17 numbers)
    mw, mg = wave.mass.T, geo.mass.T
    off = max(0.0, 1.0 - mw.sum()) + max(0.0, 1.0 - mg.sum())
    return float(0.5 * (np.abs(mw - mg).sum() + off))


def stray_fraction(wave: Lightfield, geo: Lightfield) -> float:
    """Fraction of the wave model's power outside the geometric lightfield's support (or off the grid).

    Parameters
    ----------
    wave, geo : Lightfield
        The wave and geometric lightfields, on the same ``(x, α)`` grid.

    Returns
    -------
    float
        The stray fraction, in [0, 1] up to round-off.
    """
    support = geo.values.T > 0  # x-major, as lightfield_distance
    return float(1.0 - wave.mass.T[support].sum())


def polychromatic_lightfield_1d(phase: np.ndarray, dx: float, design_wavelength: float,
                                wavelengths: np.ndarray, weights: np.ndarray, delta_a: float,
                                alpha: np.ndarray, x_edges: np.ndarray, alpha_in: float = 0.0,
                                x0: float = 0.0, pad: int = 2, workers: int = -1) -> Lightfield:
    """Spectrum-weighted wave lightfield of a layer of phase ``phase`` at ``design_wavelength``.

    The layer keeps its optical path, so at λ its phase is ``φ λ0/λ``: wrap
    jumps of 2π·n at λ0 become partial jumps, the chromatic lobes of wrapping.

    Parameters
    ----------
    phase : ndarray, shape (n,)
        Phase (rad) at ``design_wavelength``, sampled at ``x0 + i·dx``.
    dx, design_wavelength : float
        Sample spacing and λ0 (m).
    wavelengths, weights : ndarray, shape (k,)
        The spectrum (m) and its non-negative weights (normalised here).
    delta_a, alpha, x_edges, alpha_in, x0, pad, workers
        As :func:`wave_lightfield_1d`.

    Returns
    -------
    Lightfield
        The weighted sum of the per-wavelength ``values[α, x]``.
    """
    lam, w = normalised_spectrum(wavelengths, weights)
    total = None
    for lj, wj in zip(lam, w):
        lf = wave_lightfield_1d(modulation(phase, design_wavelength, lj), dx, lj, delta_a, alpha, x_edges,
                                alpha_in, x0, pad, workers)
        total = wj * lf.values if total is None else total + wj * lf.values
    return _lightfield(total, x_edges, _check_alpha(alpha), alpha_in, delta_a, "wave")
