"""The two SLM layers as the simulator sees them: phases per cell, and the field each cell transmits.

Sources of the phases (:class:`LayerPhases`)
-------------------------------------------
* ``"frames"``: what the SLMs display: the design encoded by
  :func:`passive3d.slm.frames.encode_design` (resampled to the cells, wrapped
  at the phase range, rounded to the nearest of the LUT's 256 levels), read
  back as ``lut.phases[grey]``. Frames exported for hardware are mirrored by
  their orientation; they are mirrored back into the design's orientation.
* ``"wrapped"``: the same phases wrapped at the phase range but not quantised.
* ``"design"``: the design's continuous phase ``k z`` on the cells (no wrap, no
  quantisation): a continuous relief of the same shape.

Each layer's phase is the retardation at the design wavelength λ0: the back
layer ``4π z2/λ0``, the front layer ``2π z1/λ0`` (:mod:`passive3d.slm.encoding`).
At another wavelength λ a non-dispersive layer keeps its optical path, so it
shows ``φ λ0/λ``.

From cells to a field (:func:`transmission`)
--------------------------------------------
A cell is sampled by ``q × q`` simulation samples and holds its phase over
them (a piecewise-constant cell, whose diffraction envelope is
``sinc(Δo f)`` as q grows). Realism switches (:class:`SlmRealism`):

* **fringing** (pixel crosstalk): the liquid crystal's phase profile does not
  jump at a cell edge but is smoothed by the fringing field; modelled as a
  Gaussian blur of the displayed phase with the given full width at half
  maximum (m). It needs samples finer than that width.
* **fill factor** F (per axis): the modulating part of a cell is the central
  ``F Δo × F Δo`` square; the gaps reflect with amplitude ``gap_amplitude``
  and no modulation (phase 0). A sample partly in a gap transmits the
  area-weighted mix.

Quantisation and the LUT are part of the ``"frames"`` source; ``"wrapped"``
and ``"design"`` switch them off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy import ndimage

from ..design.core import Design
from ..grid import Grid
from ..slm.encoding import encode_layer, slm_grid
from ..slm.frames import Orientation, SlmFrame, SlmSettings, encode_design
from .farfield import WaveError

SOURCES = ("frames", "wrapped", "design")
#: FWHM of a Gaussian in units of its standard deviation
FWHM_PER_SIGMA = 2.0 * math.sqrt(2.0 * math.log(2.0))
#: fringing blurs narrower than this many samples (FWHM) are not resolved by the window
MIN_FRINGING_SAMPLES = 2.0
#: quantile of the per-cell deflections taken as a layer's largest (outlier cells are ignored)
DEFLECTION_QUANTILE = 0.999


@dataclass(frozen=True)
class LayerPhases:
    """Both layers' phases per SLM cell, in the design's orientation.

    Parameters
    ----------
    front, back : ndarray, float64, shape frame.shape
        Retardation (rad) at ``wavelength`` (row 0 = smallest y, column 0 = smallest x).
    frame : Grid
        The SLM cell grid (both SLMs alike, centred on the optical axis).
    wavelength : float
        λ0, the wavelength the phases are for (m).
    source : str
        ``"frames"``, ``"wrapped"``, ``"design"`` or ``"grey"`` (frames given as grey levels).
    """

    front: np.ndarray
    back: np.ndarray
    frame: Grid
    wavelength: float
    source: str

    def __post_init__(self) -> None:
        for name in ("front", "back"):
            a = np.asarray(getattr(self, name), dtype=np.float64)
            if a.shape != self.frame.shape:
                raise WaveError(f"{name} phases have shape {a.shape} but the SLM frame is "
                                f"{self.frame.shape}; give both layers on the SLM's cells")
            if not np.all(np.isfinite(a)):
                raise WaveError(f"{name} phases must be finite")
            object.__setattr__(self, name, a)

    @property
    def pitch(self) -> float:
        """The SLM cell pitch (m)."""
        return self.frame.pitch[1]


def phases_from_design(design: Design, source: str = "frames", slm: SlmSettings | None = None) -> LayerPhases:
    """The phases a design's two SLMs show (``source`` as in the module docstring).

    Parameters
    ----------
    design : Design
        The design whose layers are shown.
    source : {"frames", "wrapped", "design"}
        Quantised frames, the wrapped phase before quantisation, or the continuous phase.
    slm : SlmSettings, optional
        The SLMs; default the design's own display (:meth:`SlmSettings.from_design`).

    Returns
    -------
    LayerPhases
        Both layers on the SLM cells, at the SLMs' wavelength.

    Raises
    ------
    passive3d.slm.SamplingError
        ``"frames"``: the pitch cannot sample the design (Eq. 43) or the frame misses its window.
    """
    if source not in SOURCES:
        raise WaveError(f"phase source must be one of {SOURCES}, got {source!r}")
    slm = slm or SlmSettings.from_design(design)
    if source == "frames":
        return phases_from_frames(encode_design(design, slm), slm)
    frame = slm_grid(slm.shape, slm.pitch)
    out = {}
    for layer, lay, win in (("front", design.front, design.active_front), ("back", design.back, design.active_back)):
        enc = encode_layer(lay.height, lay.grid, layer, slm.wavelength, slm.phase_range, frame, win, lay.cuts)
        out[layer] = enc.wrapped if source == "wrapped" else enc.phase
    return LayerPhases(out["front"], out["back"], frame, slm.wavelength, source)


def phases_from_frames(frames: Sequence[SlmFrame], settings: SlmSettings) -> LayerPhases:
    """The displayed phases of encoded frames (``lut.phases[grey]``, unmirrored).

    Parameters
    ----------
    frames : sequence of SlmFrame
        One front and one back frame (from :func:`passive3d.slm.frames.encode_design`).
    settings : SlmSettings
        The SLMs they were encoded for (its LUT maps grey to phase).

    Returns
    -------
    LayerPhases
        Both layers' shown phases in design orientation (source ``"grey"``).

    Raises
    ------
    WaveError
        If a layer's frame is missing.
    """
    by_layer = {f.layer: f for f in frames}
    missing = {"front", "back"} - set(by_layer)
    if missing:
        raise WaveError(f"the simulator needs both frames; missing {sorted(missing)} (encode both layers)")
    grey = {}
    for layer, fr in by_layer.items():
        o = fr.sidecar.get("orientation", {})
        grey[layer] = Orientation(bool(o.get("flip_x")), bool(o.get("flip_y"))).apply(fr.grey)
    return phases_from_grey(grey["front"], grey["back"], settings, oriented=False)


def phases_from_grey(front: np.ndarray, back: np.ndarray, settings: SlmSettings,
                     oriented: bool = True) -> LayerPhases:
    """Phases of two grey-level frames (e.g. read from the exported PNGs).

    Parameters
    ----------
    front, back : ndarray of integers in [0, 255], shape settings.shape
        The frames as sent to the SLMs.
    settings : SlmSettings
        Pitch, shape, LUT and (if ``oriented``) the flips the frames carry.
    oriented : bool
        Whether the frames are mirrored by ``settings.orientation`` (files are).

    Returns
    -------
    LayerPhases
        The phases ``settings.lut.phases[grey]`` in design orientation (source ``"grey"``).

    Raises
    ------
    WaveError
        If a frame's shape differs from the SLM's or it holds values outside 0..255.
    """
    out = {}
    for layer, g in (("front", front), ("back", back)):
        g = np.asarray(g)
        if g.shape != settings.shape:
            raise WaveError(f"{layer} frame is {g.shape[0] if g.ndim else 0}x{g.shape[1] if g.ndim > 1 else 0} "
                            f"cells but the SLM has {settings.shape[0]}x{settings.shape[1]}; give frames of the "
                            "SLM's size or set its frame shape to match")
        if not np.issubdtype(g.dtype, np.integer) or (g.size and (g.min() < 0 or g.max() > 255)):
            raise WaveError(f"{layer} frame must hold grey levels 0..255 (uint8), got {g.dtype}")
        if oriented:
            g = settings.orientation.get(layer, Orientation()).apply(g)
        out[layer] = settings.lut.phases[g.astype(np.intp)]
    return LayerPhases(out["front"], out["back"], slm_grid(settings.shape, settings.pitch),
                       settings.wavelength, "grey")


def deflection(phase: np.ndarray, pitch: float, wavelength: float, quantile: float = DEFLECTION_QUANTILE) -> float:
    """A layer's largest deflection (direction tangent): ``λ0 |Δφ| / (2π Δo)`` per axis.

    Phase steps are taken modulo 2π into (-π, π] (a wrap is not a deflection)
    and the ``quantile`` over the cells and both axes is returned, so a few
    aliased cells do not set the simulator's sampling.
    """
    p = np.asarray(phase, dtype=np.float64)
    steps = []
    for axis in (0, 1):
        if p.shape[axis] > 1:
            d = np.diff(p, axis=axis)
            d -= 2 * math.pi * np.rint(d / (2 * math.pi))
            steps.append(np.abs(d).ravel())
    if not steps:
        return 0.0
    s = np.concatenate(steps)
    return float(np.quantile(s, quantile)) * wavelength / (2 * math.pi * pitch)


@dataclass(frozen=True)
class SlmRealism:
    """Departures of a real SLM from ideal cells (see the module docstring).

    Parameters
    ----------
    fill_factor : float
        Linear fraction of a cell's pitch that modulates, per axis, in (0, 1].
    gap_amplitude : float
        Reflection amplitude of the gaps, in [0, 1] (phase 0).
    fringing : float
        FWHM (m) of the Gaussian blur of the phase profile; 0 = sharp cells.
    """

    fill_factor: float = 1.0
    gap_amplitude: float = 0.0
    fringing: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.fill_factor) and 0 < self.fill_factor <= 1):
            raise WaveError(f"fill factor must be in (0, 1], got {self.fill_factor!r}")
        if not (math.isfinite(self.gap_amplitude) and 0 <= self.gap_amplitude <= 1):
            raise WaveError(f"gap amplitude must be in [0, 1], got {self.gap_amplitude!r}")
        if not (math.isfinite(self.fringing) and self.fringing >= 0):
            raise WaveError(f"fringing width must be >= 0 m, got {self.fringing!r}")

    @property
    def ideal(self) -> bool:
        """Whether the cells are ideal: full fill factor and no fringing."""
        return self.fill_factor == 1.0 and self.fringing == 0.0

    def min_oversample(self, pitch: float) -> int:
        """Fewest samples per cell that resolve the gaps and the fringing blur."""
        q = 1
        if self.fill_factor < 1.0:
            q = max(q, 2)
        if self.fringing > 0:
            q = max(q, int(math.ceil(MIN_FRINGING_SAMPLES * pitch / self.fringing - 1e-9)))
        return q


def cell_coverage(q: int, fill_factor: float) -> np.ndarray:
    """Fraction of each of a cell's ``q`` sub-samples (per axis) inside its central ``fill_factor``."""
    edges = np.arange(q + 1) / q
    lo, hi = 0.5 - fill_factor / 2, 0.5 + fill_factor / 2
    return np.clip(np.minimum(edges[1:], hi) - np.maximum(edges[:-1], lo), 0.0, None) * q


def transmission(phase: np.ndarray, q: int, realism: SlmRealism, scale: float, pitch: float,
                 dtype=np.complex64) -> np.ndarray:
    """The field a layer's cells transmit per unit incident field, sampled ``q × q`` per cell.

    Parameters
    ----------
    phase : ndarray, shape (ny, nx)
        Phases per cell (rad) at the design wavelength.
    q : int
        Samples per cell and axis.
    realism : SlmRealism
    scale : float
        λ0 / λ: the phase shown at the simulated wavelength is ``scale · phase``.
    pitch : float
        Cell pitch Δo (m).

    Returns
    -------
    t : ndarray, complex, shape (ny q, nx q)
    """
    p = np.asarray(phase, dtype=np.float64) * scale
    if realism.fringing > 0:
        p = np.repeat(np.repeat(p, q, axis=0), q, axis=1)
        sigma = realism.fringing / FWHM_PER_SIGMA / (pitch / q)
        p = ndimage.gaussian_filter(p, sigma, mode="nearest")
    t = np.empty(p.shape, dtype=dtype)
    np.cos(p, out=t.real)
    np.sin(p, out=t.imag)
    if realism.fringing == 0 and q > 1:
        t = np.repeat(np.repeat(t, q, axis=0), q, axis=1)  # a sharp cell holds its phase
    if realism.fill_factor < 1.0:
        c = cell_coverage(q, realism.fill_factor)
        cov = np.outer(np.tile(c, phase.shape[0]), np.tile(c, phase.shape[1]))
        t *= cov
        if realism.gap_amplitude > 0:
            t += (1.0 - cov) * realism.gap_amplitude
    return t
