"""A telecentric camera on the simulated field: a pupil on the outgoing angles, pixels on the focus plane.

The outgoing field at z = 0 (travelling toward the viewer) is filtered by
the camera's pupil: the plane waves whose direction tangent lies within the
disc ``|α - v| <= r`` (``r = tan(acceptance/2)``) pass. A camera focused at
depth ``z_f`` images the plane z = z_f: the pupil's field is propagated back
by ``z_f`` (``exp(-i z_f (k_z - k))``), so a ray leaving z = 0 at ``x`` toward
``α`` reaches the pixel at ``x - z_f α``, as in the ray renderer.

The passed field is band-limited to the pupil's disc, so it lives on a coarse
grid: the disc's bounding box of the window's spectrum is cut out, shifted to
zero frequency (a phase, invisible in the intensity) and zero-padded to
twice its size, which samples the intensity ``|u|²`` without aliasing.
A pixel's value is the exact average of that band-limited intensity over the
pixel's square (its Fourier coefficients times ``sinc(p f)`` per axis, summed
at the pixel centres), not a sum of point samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

from ..grid import Grid
from .farfield import WaveError
from .propagate import Window, tangent_of_frequency
from .sources import Telecentric

#: points on the pupil's rim used to bound it in frequency
RIM_POINTS = 720


@dataclass(frozen=True)
class PupilCrop:
    """Where a camera's pupil sits in a window's spectrum, and the grid its image is formed on.

    Attributes
    ----------
    rows, cols : ndarray of int
        FFT-order indices of the pupil's bounding box in the window's spectrum.
    mask : ndarray, complex64, shape (len(rows), len(cols))
        The fraction of each bin inside the pupil (:func:`coverage`) times the focus phase.
    shape : (My, Mx)
        The coarse intensity grid (spacing ``L / M``), twice the box.
    place_rows, place_cols : ndarray of int
        Where the box goes in that grid (shifted to zero frequency).
    scale : float
        ``My Mx / (Ny Nx)``: the inverse FFT's normalisation on the coarse grid.
    camera : Telecentric
    """

    rows: np.ndarray
    cols: np.ndarray
    mask: np.ndarray
    shape: tuple[int, int]
    place_rows: np.ndarray
    place_cols: np.ndarray
    scale: float
    camera: Telecentric


def _box(k_lo: int, k_hi: int, n: int, name: str) -> tuple[np.ndarray, np.ndarray, int]:
    k = np.arange(k_lo, k_hi + 1)
    if k_lo <= -(n // 2) or k_hi >= (n + 1) // 2:
        raise WaveError(f"the camera's pupil reaches beyond the simulated band along {name}; raise the "
                        "oversampling or max_angle, or look closer to the light's mirror direction")
    m = int(sfft.next_fast_len(2 * k.size))
    mid = (k_lo + k_hi) // 2
    return k % n, (k - mid) % m, m


def pupil_crop(window: Window, camera: Telecentric) -> PupilCrop:
    """Cut a camera's pupil out of a window's spectrum (see the module docstring).

    Raises
    ------
    WaveError
        If the pupil is not inside the band the window resolves.
    """
    lam = window.wavelength
    (vx, vy), r = camera.direction, camera.radius
    a = np.linspace(0, 2 * math.pi, RIM_POINTS, endpoint=False)
    ax, ay = vx + r * np.cos(a), vy + r * np.sin(a)
    n = lam * np.sqrt(1 + ax * ax + ay * ay)
    fx, fy = ax / n - window.carrier[0], ay / n - window.carrier[1]
    Ly, Lx = window.size
    ny, nx = window.shape
    band = window.band / lam
    if fx.max() > band or fx.min() < -band or fy.max() > band or fy.min() < -band:
        raise WaveError(f"the camera (tangent {vx:.4g}, {vy:.4g}, radius {r:.4g}) looks outside the simulated "
                        f"band of ±{window.band:.4g} around the light's direction; raise oversample or max_angle")
    rows, prow, my = _box(int(math.floor(fy.min() * Ly)) - 1, int(math.ceil(fy.max() * Ly)) + 1, ny, "y")
    cols, pcol, mx = _box(int(math.floor(fx.min() * Lx)) - 1, int(math.ceil(fx.max() * Lx)) + 1, nx, "x")
    fyw, fxw = window.frequencies()
    FX, FY = np.meshgrid(fxw[cols], fyw[rows])
    s2 = lam * lam * (FX * FX + FY * FY)
    k = 2 * math.pi / lam
    phase = camera.focus_depth * k * s2 / (1.0 + np.sqrt(np.clip(1.0 - s2, 0.0, None)))
    mask = (coverage(FX, FY, lam, window.size, camera) * np.exp(1j * phase)).astype(np.complex64)
    return PupilCrop(rows, cols, mask, (my, mx), prow, pcol, my * mx / (ny * nx), camera)


def coverage(fx: np.ndarray, fy: np.ndarray, wavelength: float, size: tuple[float, float],
             camera: Telecentric) -> np.ndarray:
    """Fraction of each frequency bin (centres ``fx, fy``, widths ``1/L``) inside the pupil's disc.

    The disc's rim is taken as straight across a bin: the fraction is a ramp
    of the signed distance to the rim over the bin's width along the radius
    (``δα_x |cos θ| + δα_y |sin θ|``). A box-filtered pupil is the quadrature
    of the continuous one on the window's frequency grid: the power it passes
    changes smoothly with the window's size instead of jumping as bins cross
    the rim.
    """
    (vx, vy), r = camera.direction, camera.radius
    tx, ty = tangent_of_frequency(fx, fy, wavelength)
    dx, dy = tx - vx, ty - vy
    d = np.hypot(dx, dy)
    with np.errstate(invalid="ignore", divide="ignore"):
        c, s = np.where(d > 0, np.abs(dx) / d, 1.0), np.where(d > 0, np.abs(dy) / d, 0.0)
    h = wavelength / size[1] * c + wavelength / size[0] * s
    return np.clip((r - d) / h + 0.5, 0.0, 1.0)


def pupil_field(U: np.ndarray, crop: PupilCrop, workers: int, n: int | None = None) -> tuple[np.ndarray, float]:
    """The field behind the pupil on the coarse grid, and the power the pupil passes.

    Parameters
    ----------
    U : ndarray, shape window.shape (or some of its columns)
        The outgoing field's spectrum (unnormalised ``fft2``); ``crop.rows``
        and ``crop.cols`` index it.
    workers : int
        scipy.fft threads.
    n : int, optional
        Samples of the window (Parseval's factor); default ``U.size`` (the whole spectrum).

    Returns
    -------
    u : ndarray, complex64, shape crop.shape
        Samples at ``x0 + j L/M`` of the pupil-filtered field (x0: the window's first sample).
    power : float
        ``Σ|u_pupil|²`` on the window's grid (same units as ``Σ|u|²`` there).
    """
    Z = np.zeros(crop.shape, dtype=np.complex64)
    box = U[np.ix_(crop.rows, crop.cols)] * crop.mask
    Z[np.ix_(crop.place_rows, crop.place_cols)] = box
    power = float(np.sum(box.real.astype(np.float64) ** 2 + box.imag.astype(np.float64) ** 2)) / (n or U.size)
    u = sfft.ifft2(Z, workers=workers, overwrite_x=True)
    u *= np.float32(crop.scale)
    return u, power


def pixel_values(intensity: np.ndarray, window: Window, grid: Grid) -> np.ndarray:
    """Average of a band-limited periodic intensity over each pixel's square.

    Parameters
    ----------
    intensity : ndarray, shape (My, Mx)
        Samples at ``x0 + j L/M`` (x0: the window's first sample), band-limited
        below the coarse grid's Nyquist frequency.
    window : Window
    grid : Grid
        Pixel centres (m) on the focus plane; a pixel is the square of the grid's pitch.

    Returns
    -------
    values : ndarray, shape grid.shape
    """
    (Ly, Lx), (y0, x0) = window.size, (window.grid.origin[0], window.grid.origin[1])
    for lo, hi, w0, L, name in ((grid.extent[0], grid.extent[1], x0, Lx, "x"),
                                (grid.extent[3], grid.extent[2], y0, Ly, "y")):
        if lo < w0 - 0.5 * window.pitch - 1e-12 or hi > w0 + L - 0.5 * window.pitch + 1e-12:
            raise WaveError(f"the pixel grid spans {name} [{lo * 1e3:.4g}, {hi * 1e3:.4g}] mm, beyond the "
                            f"simulated window [{(w0 - 0.5 * window.pitch) * 1e3:.4g}, "
                            f"{(w0 + L - 0.5 * window.pitch) * 1e3:.4g}] mm")
    my, mx = intensity.shape
    C = sfft.fft2(intensity) / (my * mx)

    def basis(coords, origin, L, m, p):
        k = sfft.fftfreq(m, 1.0 / m)
        return np.sinc(p * k / L)[None, :] * np.exp(2j * math.pi * np.outer(coords - origin, k) / L)

    Ey = basis(grid.y, y0, Ly, my, grid.pitch[0])
    Ex = basis(grid.x, x0, Lx, mx, grid.pitch[1])
    return np.real(Ey @ C @ Ex.T)
