"""From a layer's height profile to the phase an SLM shows (paper Secs. 5.2, C.2; ERRATA 7).

Encoding per layer
------------------
* **back layer** (reflective, height ``z2``): a mirror of height z retards the
  reflected light by the round trip ``2 z``, so ``φ = 4π z2 / λ``.
* **front layer** (deflection profile ``z1``): the model deflects a ray by the
  slope ``s1 = ∇z1`` at each crossing, with (η - 1) folded in. As a
  transmissive element of physical height ``h = z1 / (η - 1)`` the phase is
  ``φ = 2π (η - 1) h / λ = 2π z1 / λ``. On a reflective SLM (the prototype)
  the same deflection needs half the height, ``h = z1 / 2``, and again
  ``φ = 4π h / λ = 2π z1 / λ``. Either way ``φ = 2π z1 / λ``.

Sign: the phase is the retardation (path delay) and the field behind the
layer is ``u · exp(+iφ)``; a linear phase ``∇φ = (2π/λ) g`` sends light from
``α`` to ``α + g`` in the ray model's unfolded frame, i.e. ``α + 2 s`` for a
mirror and ``α + s1`` for the front layer.

Wrapping
--------
An SLM's retardation is limited to its phase range ``T`` (wavelength
dependent). The phase is wrapped modulo ``P``, the largest multiple of 2π
not above ``T`` (``P = T`` for the usual ``T = 2π, 6π``), so that wrapping is
invisible at the design wavelength; an SLM with ``T < 2π`` wraps modulo
``T`` and the sidecar records the resulting phase error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..grid import Cuts, Grid, bilinear, fractional_index, gradient
from .errors import SamplingError, SlmError
from .lut import check_phase_range

LAYERS = ("front", "back")
FRONT_REALISATIONS = ("reflective", "transmissive")

#: relative slack when testing whether T is a multiple of 2π (float round-off in "6pi")
_PERIOD_RTOL = 1e-9


def phase_per_height(layer: str, wavelength: float) -> float:
    """Phase per metre of model height for ``layer`` at ``wavelength``.

    ``4π/λ`` for the back layer, ``2π/λ`` for the front layer's deflection
    profile (see the module docstring; ERRATA 7).

    Parameters
    ----------
    layer : {"front", "back"}
        Which layer.
    wavelength : float
        λ (m), positive.

    Returns
    -------
    float
        k (rad/m).
    """
    check_layer(layer)
    if not (math.isfinite(wavelength) and wavelength > 0):
        raise SlmError(f"wavelength must be positive, got {wavelength!r}")
    return (4.0 if layer == "back" else 2.0) * math.pi / wavelength


def physical_height_factor(layer: str, front_realisation: str = "reflective",
                           refractive_index: float = 1.5) -> float:
    """Physical relief per metre of model height.

    1 for the back layer; ``1/2`` for the front layer on a reflective SLM,
    ``1/(η - 1)`` for a transmissive front element.
    """
    check_layer(layer)
    if layer == "back":
        return 1.0
    if front_realisation == "reflective":
        return 0.5
    if front_realisation == "transmissive":
        return 1.0 / (refractive_index - 1.0)
    raise SlmError(f"front realisation must be one of {FRONT_REALISATIONS}, got {front_realisation!r}")


def check_layer(layer: str) -> None:
    """Raise :class:`SlmError` unless ``layer`` is one of :data:`LAYERS`."""
    if layer not in LAYERS:
        raise SlmError(f"layer must be one of {LAYERS}, got {layer!r}")


def wrap_period(phase_range: float) -> float:
    """The wrap period P: the largest multiple of 2π not above ``T``, or ``T`` if ``T < 2π``.

    Parameters
    ----------
    phase_range : float
        T, the SLM's phase range (rad), positive.

    Returns
    -------
    float
        P (rad).
    """
    check_phase_range(phase_range)
    n = math.floor(phase_range / (2 * math.pi) * (1 + _PERIOD_RTOL))
    return n * 2 * math.pi if n >= 1 else float(phase_range)


def wrap(phase: np.ndarray, period: float) -> np.ndarray:
    """``phase mod period`` in ``[0, period)``.

    Parameters
    ----------
    phase : array_like
        Phase (rad), any shape.
    period : float
        Wrap period P (rad), positive.

    Returns
    -------
    ndarray of float64, shape of ``phase``
        The wrapped phase (rad).
    """
    p = np.asarray(phase, dtype=np.float64)
    w = p - period * np.floor(p * (1.0 / period))
    # round-off can leave w a hair outside [0, period)
    w[(w >= period) | (w < 0)] = 0.0
    return w


def slm_grid(shape: tuple[int, int], pitch: float) -> Grid:
    """The cell grid of an SLM frame, centred on the optical axis (row 0 = smallest y)."""
    ny, nx = int(shape[0]), int(shape[1])
    if ny < 1 or nx < 1:
        raise SlmError(f"SLM frame shape must be positive, got {shape}")
    if not (math.isfinite(pitch) and pitch > 0):
        raise SlmError(f"SLM pitch must be positive, got {pitch!r}")
    return Grid.centered((ny, nx), pitch)


def same_grid(a: Grid, b: Grid, rtol: float = 1e-9) -> bool:
    """Whether two grids have the same samples (within ``rtol`` of a pitch)."""
    if a.shape != b.shape:
        return False
    tol = rtol * max(a.pitch)
    return (all(abs(p - q) <= tol for p, q in zip(a.pitch, b.pitch))
            and all(abs(p - q) <= tol * max(a.shape) for p, q in zip(a.origin, b.origin)))


def _window_inside(grid: Grid, window: tuple[float, float, float, float]) -> bool:
    left, right, bottom, top = grid.extent  # x0, x1, y1, y0
    xmin, xmax, ymin, ymax = window
    eps = 1e-9 * max(grid.pitch)
    return xmin >= left - eps and xmax <= right + eps and ymin >= top - eps and ymax <= bottom + eps


def _torn_bilinear(height: np.ndarray, grid: Grid, X: np.ndarray, Y: np.ndarray, cuts: Cuts) -> np.ndarray:
    """Bilinear lookup that never blends across a cut edge of a torn layer.

    A point whose interpolation cell straddles a cut takes the height of its
    own side: the nearer node column (row) across the cut, interpolated along
    the cut, continued by that side's one-sided slope. The jump stays a jump.
    """
    values = bilinear(height, grid, X, Y)
    sx, sy = gradient(height, grid, cuts)
    ny, nx = height.shape
    fi, fj = fractional_index(grid, X, Y)
    fi = np.clip(fi, 0.0, ny - 1.0)
    fj = np.clip(fj, 0.0, nx - 1.0)
    i0 = np.minimum(fi.astype(np.intp), max(ny - 2, 0))
    j0 = np.minimum(fj.astype(np.intp), max(nx - 2, 0))
    wi, wj = fi - i0, fj - j0
    i1, j1 = np.minimum(i0 + 1, ny - 1), np.minimum(j0 + 1, nx - 1)
    cut_x, cut_y = cuts
    if cut_x is not None and nx > 1:
        hit = cut_x[i0, j0] | cut_x[i1, j0]
        jn = np.where(wj < 0.5, j0, j1)
        h = height[i0, jn] * (1 - wi) + height[i1, jn] * wi
        s = sx[i0, jn] * (1 - wi) + sx[i1, jn] * wi
        values = np.where(hit, h + s * (X - (grid.origin[1] + jn * grid.pitch[1])), values)
    if cut_y is not None and ny > 1:
        hit = cut_y[i0, j0] | cut_y[i0, j1]
        im = np.where(wi < 0.5, i0, i1)
        h = height[im, j0] * (1 - wj) + height[im, j1] * wj
        s = sy[im, j0] * (1 - wj) + sy[im, j1] * wj
        values = np.where(hit, h + s * (Y - (grid.origin[0] + im * grid.pitch[0])), values)
    return values


def resample(height: np.ndarray, grid: Grid, frame: Grid,
             window: tuple[float, float, float, float] | None = None, cuts: Cuts | None = None) -> tuple[np.ndarray, float]:
    """A layer's height on the SLM cell grid (bilinear; identity when the grids agree).

    Parameters
    ----------
    height : ndarray, shape grid.shape
        Model height (m).
    grid : Grid
        The layer's own grid.
    frame : Grid
        The SLM cell grid.
    window : (x_min, x_max, y_min, y_max), optional
        The active window that must be shown (m); the frame must cover it.
    cuts : (cut_x, cut_y), optional
        A torn layer's cut edges (:attr:`passive3d.design.core.Layer.cuts`): cells
        never blend across them, each side continued by its own slope, so the
        height jumps there from one SLM cell to the next.

    Returns
    -------
    height_on_frame : ndarray, shape frame.shape
    outside_fraction : float
        Fraction of SLM cells outside the layer's grid (filled by edge continuation).

    Raises
    ------
    SamplingError
        If the frame does not cover the active window (the design would be cut).
    """
    if window is not None and not _window_inside(frame, window):
        l, r, b, t = frame.extent
        raise SamplingError(
            "the SLM frame does not cover the layer's active window: frame spans "
            f"x [{l * 1e3:.4g}, {r * 1e3:.4g}] mm, y [{t * 1e3:.4g}, {b * 1e3:.4g}] mm, the window "
            f"x [{window[0] * 1e3:.4g}, {window[1] * 1e3:.4g}] mm, y [{window[2] * 1e3:.4g}, "
            f"{window[3] * 1e3:.4g}] mm; use a finer pitch or a larger frame")
    if same_grid(grid, frame):
        return np.asarray(height, dtype=np.float64), 0.0
    X, Y = frame.mesh()
    inside = grid.contains(X, Y)
    h = np.asarray(height, dtype=np.float64)
    values = bilinear(h, grid, X, Y) if cuts is None else _torn_bilinear(h, grid, X, Y, cuts)
    return values, float(1.0 - inside.mean())


@dataclass(frozen=True)
class EncodedLayer:
    """A layer sampled on the SLM cells, with its wrapped phase.

    Attributes
    ----------
    layer : {"front", "back"}
    height : ndarray, float64 (m)
        Model height on the frame.
    k : float
        Phase per model height (rad/m), :func:`phase_per_height`.
    wrapped : ndarray (rad)
        ``k · height mod P`` in ``[0, P)``.
    period : float
        Wrap period P (rad).
    frame : Grid
        SLM cell grid (row 0 = smallest y, column 0 = smallest x).
    outside_fraction : float
        Fraction of cells outside the design's layer grid.
    """

    layer: str
    height: np.ndarray
    k: float
    wrapped: np.ndarray
    period: float
    frame: Grid
    outside_fraction: float

    @property
    def phase(self) -> np.ndarray:
        """The continuous (unwrapped) phase ``k · z`` (rad)."""
        return self.k * self.height


def encode_layer(height: np.ndarray, grid: Grid, layer: str, wavelength: float, phase_range: float,
                 frame: Grid, window: tuple[float, float, float, float] | None = None,
                 cuts: Cuts | None = None) -> EncodedLayer:
    """Sample a layer at the SLM pitch and convert it to a wrapped phase (reference path).

    ``φ = 4π z2/λ`` (back) or ``2π z1/λ`` (front), wrapped modulo P
    (:func:`wrap_period`). See the module docstring.

    Parameters
    ----------
    height : ndarray, shape grid.shape
        Model height of the layer (m).
    grid : Grid
        The layer's own grid (m).
    layer : {"front", "back"}
        Which layer (sets the phase per height).
    wavelength : float
        λ (m).
    phase_range : float
        The SLM's phase range T (rad).
    frame : Grid
        The SLM cell grid (m).
    window : (x_min, x_max, y_min, y_max), optional
        The active window the frame must cover (m).
    cuts : (cut_x, cut_y), optional
        A torn layer's cut edges (:func:`resample`).

    Returns
    -------
    EncodedLayer
        The height on the frame and its wrapped phase.

    Raises
    ------
    SamplingError
        If the frame does not cover the active window.
    """
    k = phase_per_height(layer, wavelength)
    period = wrap_period(phase_range)
    z, outside = resample(height, grid, frame, window, cuts)
    return EncodedLayer(layer, z, k, wrap(k * z, period), period, frame, outside)
