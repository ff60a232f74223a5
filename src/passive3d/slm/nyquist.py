"""The sampling limit of an SLM (paper Eq. 43), applied to the phase it really shows.

A sampled phase ``exp(iφ)`` is unambiguous only while neighbouring cells
differ by at most π (Nyquist). For a reflective layer of slope s this is
``|s| ≤ λ/(4Δo)`` (Eq. 43); for the front layer's deflection profile, shown
as ``φ = 2π z1/λ`` (ERRATA 7), it is ``|s1| ≤ λ/(2Δo)``.

The step is measured on the *continuous* phase sampled at the SLM cells:
wrapping adds whole periods that ``exp(iφ)`` does not see (at the design
wavelength), while a step beyond π is aliased: the cell pattern then shows a
smaller step of the other sign and sends light the wrong way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..grid import Grid
from .encoding import phase_per_height


def step_ratio(phase: np.ndarray) -> np.ndarray:
    """Per-cell largest phase step to a neighbour, in units of π (float32).

    A cell's value is the largest ``|Δφ|/π`` over its (up to four) edge
    neighbours; a value above 1 violates the Nyquist bound (Eq. 43).

    Parameters
    ----------
    phase : ndarray, shape (ny, nx)
        Continuous (unwrapped) phase per cell (rad).

    Returns
    -------
    ndarray of float32, shape (ny, nx)
        The largest step to a neighbour over π.
    """
    p = np.asarray(phase, dtype=np.float64)
    r = np.zeros(p.shape, dtype=np.float32)
    if p.shape[1] > 1:
        dx = np.abs(np.diff(p, axis=1)).astype(np.float32)
        np.maximum(r[:, 1:], dx, out=r[:, 1:])
        np.maximum(r[:, :-1], dx, out=r[:, :-1])
    if p.shape[0] > 1:
        dy = np.abs(np.diff(p, axis=0)).astype(np.float32)
        np.maximum(r[1:, :], dy, out=r[1:, :])
        np.maximum(r[:-1, :], dy, out=r[:-1, :])
    r *= np.float32(1.0 / math.pi)
    return r


def slope_limit(layer: str, wavelength: float, pitch: float) -> float:
    """Largest model slope a layer can show on cells of ``pitch``: π per cell.

    ``λ/(4Δo)`` for the back layer (Eq. 43), ``λ/(2Δo)`` for the front layer.

    Parameters
    ----------
    layer : {"front", "back"}
        Which layer.
    wavelength : float
        λ (m).
    pitch : float
        Δo, the SLM cell pitch (m).

    Returns
    -------
    float
        The slope limit (tangent).
    """
    return math.pi / (phase_per_height(layer, wavelength) * pitch)


def window_mask(grid: Grid, window: tuple[float, float, float, float] | None) -> np.ndarray:
    """Cells of ``grid`` inside ``window = (x_min, x_max, y_min, y_max)`` (all if None)."""
    if window is None:
        return np.ones(grid.shape, dtype=bool)
    mx = (grid.x >= window[0]) & (grid.x <= window[1])
    my = (grid.y >= window[2]) & (grid.y <= window[3])
    return my[:, None] & mx[None, :]


@dataclass(frozen=True)
class NyquistReport:
    """Where a layer's shown phase exceeds π per cell.

    Parameters
    ----------
    ratio : ndarray of float32, shape of the frame
        Per-cell ``max |Δφ| / π`` (see :func:`step_ratio`); > 1 is aliased.
    max_ratio, max_ratio_active : float
        Largest ratio over the frame and over the active window.
    aliased_fraction, aliased_fraction_active : float
        Fraction of cells with ratio > 1, over the frame and the active window.
    slope_limit : float
        The layer's model-slope limit at this pitch and wavelength.
    """

    ratio: np.ndarray
    max_ratio: float
    max_ratio_active: float
    aliased_fraction: float
    aliased_fraction_active: float
    slope_limit: float

    def to_json(self) -> dict:
        """The report as a sidecar entry (the per-cell map left out)."""
        return {
            "criterion": "max |phase step| to a neighbouring cell <= pi (Eq. 43)",
            "slope_limit": self.slope_limit,
            "max_step_over_pi": self.max_ratio,
            "max_step_over_pi_active": self.max_ratio_active,
            "aliased_fraction": self.aliased_fraction,
            "aliased_fraction_active": self.aliased_fraction_active,
        }


def nyquist_report(phase: np.ndarray, frame: Grid, layer: str, wavelength: float,
                   window: tuple[float, float, float, float] | None = None) -> NyquistReport:
    """The Nyquist report of a layer's continuous phase on the SLM cells.

    Parameters
    ----------
    phase : ndarray, shape frame.shape
        Continuous (unwrapped) phase per cell (rad).
    frame : Grid
        The SLM cell grid (m).
    layer : {"front", "back"}
        Which layer (sets the slope limit).
    wavelength : float
        λ (m).
    window : (x_min, x_max, y_min, y_max), optional
        The active window (m); default the whole frame.

    Returns
    -------
    NyquistReport
        Step map, largest steps and aliased fractions, over the frame and the window.
    """
    return report_from_ratio(step_ratio(phase), frame, layer, wavelength, window)


def report_from_ratio(r: np.ndarray, frame: Grid, layer: str, wavelength: float,
                      window: tuple[float, float, float, float] | None = None) -> NyquistReport:
    """The Nyquist report of a per-cell step map ``r`` (units of π, :func:`step_ratio`)."""
    active = window_mask(frame, window)
    ra = r[active]
    bad = r > 1.0
    return NyquistReport(
        ratio=r,
        max_ratio=float(r.max()) if r.size else 0.0,
        max_ratio_active=float(ra.max()) if ra.size else 0.0,
        aliased_fraction=float(bad.mean()) if r.size else 0.0,
        aliased_fraction_active=float(bad[active].mean()) if ra.size else 0.0,
        slope_limit=slope_limit(layer, wavelength, frame.pitch[1]),
    )
