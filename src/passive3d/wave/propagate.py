"""Free space between the display's layers: the band-limited angular spectrum on a padded window.

Plane waves and directions
--------------------------
A plane wave of direction tangent ``α = (αx, αy)`` (the ray model's lateral
direction per unit z) has the spatial frequency ``f = α / (λ sqrt(1 + |α|²))``;
its direction sine is ``λ f``. The simulator works with direction tangents at
its boundary (lights, cameras, lightfields), so the wave and ray models share
their angles exactly, and with frequencies inside.

Carrier
-------
Every field is stored demodulated by a carrier ``f_c``, the frequency of the
light's central direction: ``u = ũ · exp(2πi f_c · x)``. A layer multiplies
``ũ`` as it multiplies ``u``; free space multiplies ``ũ``'s spectrum by the
transfer function at the physical frequencies ``f̃ + f_c``. The band a window
of pitch ``dx`` resolves, ``|f̃| < 1/(2 dx)`` per axis, is then centred on the
light instead of on the axis.

Transfer function and band limit
--------------------------------
Over a distance ``d`` the spectrum is multiplied by ``exp(i d (k_z - k))``,
``k_z = k sqrt(1 - λ²|f|²)`` (the exact angular spectrum; the constant
``exp(i k d)`` is dropped). Frequencies whose direction sine differs from the
carrier's by more than the band ``b`` on either axis are removed, and the
power they carry is counted as lost (Matsushima & Shimobaba's band limit is a
box too; here it is set by the window's padding, see below).

Padding
-------
Each field is confined to an SLM's aperture before it propagates (outside
the SLMs the light is absorbed). Over ``d`` a plane wave of physical
direction tangent ``t`` moves by ``d t``. The window is periodic, so light
that walks off one side of the aperture re-enters from the other after
``L - W`` (window minus aperture). It is discarded at the next aperture as
long as it has not reached the aperture again: ``L - W >= d · max |t|`` over
the band, per axis. That is the padding this module computes (in total per
axis; where it sits does not matter in a periodic window).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

from ..grid import Grid
from .kernels import get_transposed, multiply_inplace, put_transposed, shifted_rows_into, transfer_into


def frequency_of_tangent(alpha: tuple[float, float], wavelength: float) -> tuple[float, float]:
    """Spatial frequency (1/m) of a plane wave of direction tangent ``alpha``.

    Parameters
    ----------
    alpha : (αx, αy)
        Direction tangents.
    wavelength : float
        λ (m).

    Returns
    -------
    (fx, fy) : tuple of float
        ``α / (λ sqrt(1 + |α|²))``.
    """
    ax, ay = float(alpha[0]), float(alpha[1])
    n = wavelength * math.sqrt(1.0 + ax * ax + ay * ay)
    return ax / n, ay / n


def tangent_of_frequency(fx: np.ndarray, fy: np.ndarray, wavelength: float) -> tuple[np.ndarray, np.ndarray]:
    """Direction tangents of plane waves of frequencies ``(fx, fy)`` (1/m); NaN where evanescent.

    Returns
    -------
    (αx, αy) : ndarrays, broadcast shape of the inputs
        ``λ f / sqrt(1 - λ²|f|²)``.
    """
    sx, sy = wavelength * np.asarray(fx, float), wavelength * np.asarray(fy, float)
    c2 = 1.0 - sx * sx - sy * sy
    c = np.sqrt(np.where(c2 > 0, c2, np.nan))
    return sx / c, sy / c


def spill(distance: float, carrier_sine: float, band: float) -> float:
    """Largest lateral walk (m) over ``distance`` of a plane wave in the band ``|s - s_c| <= band``."""
    s = min(abs(carrier_sine) + band, 1.0 - 1e-12)
    return abs(distance) * s / math.sqrt(1.0 - s * s)


@dataclass(frozen=True)
class Window:
    """The periodic simulation window of one wavelength's fields.

    Attributes
    ----------
    grid : Grid
        Sample centres of the whole window (m), pitch ``dx`` on both axes.
    cells : (row0, col0)
        Index of the first sample of the SLM frame.
    aperture : (ny, nx)
        Samples the SLM frame occupies from there (``frame.shape * oversample``).
    oversample : int
        Samples per SLM cell and axis.
    carrier : (fx, fy)
        Carrier frequency (1/m) every field is demodulated by.
    band : float
        Half-width (direction sine) of the kept band around the carrier.
    wavelength : float
        λ (m).
    """

    grid: Grid
    cells: tuple[int, int]
    aperture: tuple[int, int]
    oversample: int
    carrier: tuple[float, float]
    band: float
    wavelength: float

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)`` samples of the window."""
        return self.grid.shape

    @property
    def pitch(self) -> float:
        """Sample spacing ``dx`` (m)."""
        return self.grid.pitch[1]

    @property
    def aperture_slices(self) -> tuple[slice, slice]:
        """Rows and columns of the SLM frame's samples."""
        (r0, c0), (ny, nx) = self.cells, self.aperture
        return slice(r0, r0 + ny), slice(c0, c0 + nx)

    @property
    def size(self) -> tuple[float, float]:
        """Window size ``(L_y, L_x)`` (m)."""
        return self.grid.size

    def demodulated_frequencies(self) -> tuple[np.ndarray, np.ndarray]:
        """``(f̃y, f̃x)``: the FFT's frequencies (1/m), in FFT order."""
        ny, nx = self.shape
        return sfft.fftfreq(ny, self.pitch), sfft.fftfreq(nx, self.pitch)

    def frequencies(self) -> tuple[np.ndarray, np.ndarray]:
        """``(fy, fx)``: physical frequencies ``f̃ + f_c`` (1/m), in FFT order."""
        fy, fx = self.demodulated_frequencies()
        return fy + self.carrier[1], fx + self.carrier[0]

    def in_band(self) -> tuple[np.ndarray, np.ndarray]:
        """Per row / per column: whether the demodulated frequency lies in the band."""
        fy, fx = self.demodulated_frequencies()
        lim = self.band / self.wavelength * (1 + 1e-12)
        return np.abs(fy) <= lim, np.abs(fx) <= lim


def nyquist_sine(pitch: float, wavelength: float) -> float:
    """Half-width (direction sine) of the band a window of sample pitch ``pitch`` resolves, ``λ/(2 dx)``."""
    return wavelength / (2.0 * pitch)


def transfer_function(window: Window, distance: float, dtype=np.complex64) -> np.ndarray:
    """Band-limited angular-spectrum transfer function of the window over ``distance`` (m).

    Returns
    -------
    H : ndarray, shape window.shape, FFT order
        ``exp(i d (k_z - k))`` inside the band, 0 outside and where evanescent.
    """
    fy, fx = window.frequencies()
    by, bx = window.in_band()
    out = np.empty(window.shape, dtype=dtype)
    transfer_into(fy, fx, window.wavelength, float(distance), by, bx, out)
    return out


def band_is_whole_window(window: Window) -> bool:
    """Whether the band keeps every frequency of the window (then nothing is lost to it)."""
    by, bx = window.in_band()
    return bool(by.all() and bx.all())


def propagate(u: np.ndarray, H: np.ndarray, workers: int, lossless: bool = False) -> tuple[np.ndarray, float]:
    """One free-space step: ``ifft2(fft2(u) · H)``.

    Parameters
    ----------
    u : ndarray, complex, shape H.shape
        The demodulated field (overwritten).
    H : ndarray
        From :func:`transfer_function`.
    workers : int
        scipy.fft threads.
    lossless : bool
        ``True`` when ``|H| = 1`` everywhere (skips the band-loss sum).

    Returns
    -------
    u : ndarray
        The propagated field.
    lost : float
        ``Σ|u|²`` removed by the band limit (same units as ``Σ|u|²``).
    """
    U = sfft.fft2(u, workers=workers, overwrite_x=True)
    before, after = multiply_inplace(U, H)
    lost = 0.0 if lossless else (before - after) / U.size
    return sfft.ifft2(U, workers=workers, overwrite_x=True), lost


def transfer_function_t(window: Window, distance: float, dtype=np.complex64) -> np.ndarray:
    """:func:`transfer_function` in the transposed layout ``[f_x, f_y]``, shape ``(nx, ny)``."""
    fy, fx = window.frequencies()
    by, bx = window.in_band()
    out = np.empty(window.shape[::-1], dtype=dtype)
    transfer_into(fx, fy, window.wavelength, float(distance), bx, by, out)  # symmetric in the two axes
    return out


class RowStepper:
    """Free space and layers on the aperture's rows only, with every transform along contiguous rows.

    The field between steps is held as ``N[a, k]``: the x-spectrum (``fft``
    along x, FFT order) of the field's row ``rows.start + a``. A layer is
    applied row by row (inverse x-transform, product, x-transform); free space
    needs the y-transform, which runs on the transposed layout ``[f_x, y]``
    (a transpose and contiguous transforms instead of a strided transform,
    2.5x slower here). Only the aperture's rows are kept because every step
    ends at an SLM that is zero outside them: the transforms that would fill
    the other rows, or read them, are not done (exact: those rows hold zeros,
    or are multiplied by zero next). Each step is a few whole-array calls
    (blocks of rows cost more in thread hand-offs than they save on a shared
    machine, measured).

    Parameters
    ----------
    window : Window
        The window (its shape and the aperture's rows).
    Ht : ndarray, shape (nx, ny)
        The transfer function over D, transposed (:func:`transfer_function_t`).
    rows : slice
        The aperture's rows in the window.
    workers : int
        scipy.fft threads.
    """

    def __init__(self, window: Window, Ht: np.ndarray, rows: slice, workers: int) -> None:
        self.window, self.Ht, self.rows, self.workers = window, Ht, rows, workers
        self.work = np.empty(Ht.shape, dtype=Ht.dtype)  # the transposed layout [f_x, y]

    @property
    def n(self) -> int:
        """Samples of the window (the FFT's Parseval factor)."""
        return self.window.shape[0] * self.window.shape[1]

    def new_rows(self) -> np.ndarray:
        """An uninitialised ``N`` (aperture rows x window columns)."""
        return np.empty((self.rows.stop - self.rows.start, self.window.shape[1]), dtype=self.Ht.dtype)

    def from_field(self, u: np.ndarray, N: np.ndarray) -> None:
        """``N`` = x-spectra of a field given on the aperture's rows."""
        N[:] = u
        U = self._fft(N)
        if not np.shares_memory(U, N):
            N[:] = U

    def from_shifted(self, src_t: np.ndarray, sx: int, sy: int, N: np.ndarray) -> tuple[float, float]:
        """Free space from a shifted transposed spectrum: ``N`` = rows of ``ifft2(shift(src) · H)``.

        ``src_t`` is a field's ``fft2`` in the layout ``[f_x, f_y]``; the field
        propagated is that field times ``exp(2πi (sx x / Lx + sy y / Ly))``.
        Returns ``(Σ|U|², Σ|U H|²)`` over the spectrum (``n`` times the
        powers before and after the band limit).
        """
        b = self.work
        before, after = shifted_rows_into(src_t, sx, sy, self.Ht, 0, b)
        put_transposed(self._ifft(b), self.rows.start, N, 0)
        return before, after

    def propagate(self, N: np.ndarray) -> tuple[float, float]:
        """Free space over D on ``N`` in place; returns ``(Σ|U|², Σ|U H|²)`` over the spectrum."""
        b = self.work
        get_transposed(N, 0, self.rows.start, b)
        B = self._fft(b)
        before, after = multiply_inplace(B, self.Ht)
        put_transposed(self._ifft(B), self.rows.start, N, 0)
        return before, after

    def layer(self, N: np.ndarray, t: np.ndarray, columns: np.ndarray | None = None
              ) -> tuple[float, float, np.ndarray | None]:
        """A layer ``t`` (aperture rows x window columns) on ``N`` in place.

        Returns ``(Σ|u|² before, Σ|u|² after)`` in space and, if ``columns``
        is given, the x-spectra of those columns (``N[:, columns]``).
        """
        u = self._ifft(N)
        before, after = multiply_inplace(u, t)
        U = self._fft(u)
        if not np.shares_memory(U, N):
            N[:] = U
        return before, after, None if columns is None else N[:, columns]

    def spectrum_t(self, N: np.ndarray) -> np.ndarray:
        """The whole ``fft2`` of the field whose rows ``N`` holds, in the layout ``[f_x, f_y]``, shape (nx, ny)."""
        out = np.empty(self.Ht.shape, dtype=N.dtype)
        get_transposed(N, 0, self.rows.start, out)
        return self._fft(out)

    def finish(self, cols: np.ndarray) -> np.ndarray:
        """The ``fft2`` of the field at the columns whose x-spectra ``cols`` holds, shape (ny, len)."""
        Z = np.zeros((cols.shape[1], self.window.shape[0]), dtype=cols.dtype)
        Z[:, self.rows] = cols.T
        return self._fft(Z).T

    def _fft(self, a: np.ndarray) -> np.ndarray:
        return sfft.fft(a, axis=1, workers=self.workers, overwrite_x=True)

    def _ifft(self, a: np.ndarray) -> np.ndarray:
        return sfft.ifft(a, axis=1, workers=self.workers, overwrite_x=True)
