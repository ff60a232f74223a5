"""Settings of the display simulator, and the plan of a run: sampling, padding and memory, before allocating.

Sampling
--------
The window samples each SLM cell ``q × q`` times (pitch ``dx = Δo/q``); it
resolves direction sines within ``λ/(2 dx)`` of the carrier. A layer
multiplies the field by its pattern, so directions add: the incident spread
``a_in`` (the light's disc, and for a point light its change of direction
across the SLM), the front layer's largest deflection ``g1`` and the back
layer's ``g2`` (:func:`passive3d.wave.layers.deflection`). A product that leaves
the window's band folds back by ``λ/dx``; it must not fold into the band the
propagator keeps (``b``, see :mod:`.propagate`), nor, at the exit, into the
camera's pupil:

* after the front layer: ``a_in + g1 <= 2 N - b``;
* after the back layer: ``min(a_in + g1, b) + g2 <= 2 N - b``;
* leaving the front layer: ``min(a_in + g1 + g2, b) + g1 <= 2 N - reach``,

with ``N = λ/(2 dx)`` and ``reach`` the farthest pupil point from the carrier.
``oversample=None`` takes the smallest q that meets all three (and resolves
the fill factor and fringing); an explicit q that does not is refused.

Padding
-------
Per axis, the most of: the walk ``D · max |t|`` over the band (:mod:`.propagate`),
and for each camera its focus walk ``|z_f| (|v| + r_c)`` plus
``CAMERA_KERNEL_WIDTHS`` widths ``λ/r_c`` of its pupil's kernel, so the image
of the SLM does not pick up the periodic copies of the outgoing field.

Memory
------
A run holds three complex arrays of the window (the front layer's spectrum,
the transfer function, the transposed work array) and three of the SLM's rows
(the two layers, the field), plus about one more while a layer is built or a
whole outgoing spectrum is formed: at most seven of the window; the estimate is checked against ``max_memory`` before anything of
that size is allocated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.fft as sfft

from ..grid import Grid
from .farfield import WaveError
from .layers import LayerPhases, SlmRealism, deflection
from .propagate import Window, frequency_of_tangent, nyquist_sine, spill
from .sources import Source, Telecentric, central_tangent, incident_spread

PRECISIONS = {"single": np.complex64, "double": np.complex128}
BOUNDARIES = ("absorbing", "periodic")
#: finest oversampling the automatic choice tries
MAX_OVERSAMPLE = 16
#: arrays of the window's size held at once, at most (module docstring, Memory)
ARRAYS_PER_WINDOW = 7
DEFAULT_MAX_MEMORY = 4 * 2 ** 30
#: widths λ/r_c of a camera's pupil kernel kept clear between the SLM and its periodic copies: the
#: kernel (a jinc, tails ∝ r^-3/2) would otherwise reach the copies of the outgoing field
CAMERA_KERNEL_WIDTHS = 10


@dataclass(frozen=True)
class WaveSettings:
    """How the display is simulated.

    Parameters
    ----------
    phases : {"frames", "wrapped", "design"}
        What the SLMs show (:mod:`passive3d.wave.layers`): the encoded frames
        (LUT, wrap, 8-bit), the wrapped phase, or the design's float phase.
    n_directions : int
        Samples of the light's extent (plane-wave directions of a collimated
        light, emitters of a point light), per wavelength: the coherent
        members propagated through the display.
    sub_directions : int
        With a collimated light, the camera reads each member's outgoing
        spectrum at ``sub_directions²`` incident directions on average: the
        light's disc holds the sunflower spiral of ``n_directions ·
        sub_directions²`` directions, grouped around the spiral of
        ``n_directions`` (:func:`passive3d.wave.sources.spiral_clusters`);
        each group's member is propagated at the group's centre and its
        spectrum, shifted to each of the group's directions, passes the
        pupil (the tilt exact, the change of the walk over D within the group
        neglected). The pupil's sharp rim is then integrated on the finer
        spiral at the cost of a small inverse FFT per direction. 1: each
        member read at its own direction (the plain spiral), which is also
        what a window whose frequency bins exceed 2 % of the light's radius
        gets (the shifts are whole bins).
    oversample : int or None
        Simulation samples per SLM cell and axis; None picks the smallest
        that samples the light and both layers (module docstring).
    max_angle : float or None
        Half-width of the band the propagator keeps around the light's
        direction (direction sine); light beyond it is removed and counted as
        lost. None keeps the window's whole band, ``λ/(2 dx)``.
    padding : int or None
        Samples added to the frame along each axis; None: the least that
        keeps wrapped-around light off the SLMs (:mod:`.propagate`). A value
        below that is refused.
    realism : SlmRealism
        Fill factor, gap reflectance, fringing of both SLMs.
    front_realism : SlmRealism, optional
        The front SLM's, if it differs from ``realism``.
    wavelengths, weights : tuple of float, optional
        A spectrum (m, relative weights); default the design wavelength.
        Each layer shows ``φ λ0/λ`` at λ (:mod:`passive3d.wave.spectra` has
        a 20 nm LED and white light).
    precision : {"single", "double"}
        complex64 or complex128 fields (energy sums are float64 either way).
    workers : int
        scipy.fft threads (-1: all cores).
    max_memory : float
        Largest estimated memory (bytes) a run may take.
    boundary : {"absorbing", "periodic"}
        ``"absorbing"``: the SLMs are apertures in a dark plane, with padding.
        ``"periodic"``: the frame tiles the plane (no padding, no aperture);
        for gratings and energy checks. Incident directions are then snapped
        to the window's frequency grid so plane waves stay periodic.
    """

    phases: str = "frames"
    n_directions: int = 64
    sub_directions: int = 2
    oversample: int | None = None
    max_angle: float | None = None
    padding: int | None = None
    realism: SlmRealism = field(default_factory=SlmRealism)
    front_realism: SlmRealism | None = None
    wavelengths: tuple[float, ...] | None = None
    weights: tuple[float, ...] | None = None
    precision: str = "single"
    workers: int = -1
    max_memory: float = DEFAULT_MAX_MEMORY
    boundary: str = "absorbing"

    def __post_init__(self) -> None:
        if self.precision not in PRECISIONS:
            raise WaveError(f"precision must be one of {sorted(PRECISIONS)}, got {self.precision!r}")
        if self.boundary not in BOUNDARIES:
            raise WaveError(f"boundary must be one of {BOUNDARIES}, got {self.boundary!r}")
        if not (isinstance(self.n_directions, int) and self.n_directions >= 1):
            raise WaveError(f"n_directions must be a positive integer, got {self.n_directions!r}")
        if not (isinstance(self.sub_directions, int) and self.sub_directions >= 1):
            raise WaveError(f"sub_directions must be a positive integer, got {self.sub_directions!r}")
        if self.oversample is not None and not (isinstance(self.oversample, int) and self.oversample >= 1):
            raise WaveError(f"oversample must be a positive integer or None, got {self.oversample!r}")
        if self.max_angle is not None and not (math.isfinite(self.max_angle) and 0 < self.max_angle < 1):
            raise WaveError(f"max_angle must be a direction sine in (0, 1), got {self.max_angle!r}")
        if self.padding is not None and not (isinstance(self.padding, int) and self.padding >= 0):
            raise WaveError(f"padding must be a non-negative number of samples, got {self.padding!r}")
        if (self.wavelengths is None) != (self.weights is None):
            raise WaveError("give wavelengths and weights together")
        if self.wavelengths is not None:
            lam = np.asarray(self.wavelengths, float)
            w = np.asarray(self.weights, float)
            if lam.ndim != 1 or lam.shape != w.shape or lam.size == 0 or not np.all(np.isfinite(lam)) \
                    or np.any(lam <= 0) or np.any(w < 0) or w.sum() <= 0:
                raise WaveError("wavelengths must be positive and match non-negative weights that are not all zero")
        if not (self.max_memory > 0):
            raise WaveError(f"max_memory must be positive, got {self.max_memory!r}")

    @property
    def dtype(self):
        """The numpy complex type of the fields (:data:`PRECISIONS`)."""
        return PRECISIONS[self.precision]

    def layer_realism(self) -> tuple[SlmRealism, SlmRealism]:
        """``(front, back)`` realism."""
        return (self.front_realism or self.realism, self.realism)

    def min_oversample(self, pitch: float) -> int:
        """Fewest samples per cell that resolve both SLMs' realism."""
        return max(r.min_oversample(pitch) for r in self.layer_realism())

    def spectrum(self, design_wavelength: float) -> tuple[np.ndarray, np.ndarray]:
        """``(wavelengths, weights)`` with the weights normalised to sum 1."""
        if self.wavelengths is None:
            return np.array([design_wavelength]), np.array([1.0])
        w = np.asarray(self.weights, float)
        return np.asarray(self.wavelengths, float), w / w.sum()


@dataclass(frozen=True)
class WavePlan:
    """Everything a run needs to know before it allocates.

    Parameters
    ----------
    windows : tuple of Window
        One per wavelength (the same samples; carriers differ).
    weights : ndarray
        Spectral weights (sum 1).
    frame : Grid
        The SLM cells.
    oversample : int
        Field samples per SLM cell and axis.
    distance : float
        D (m).
    padding : (py, px)
        Samples added per axis (total; split evenly).
    angles : dict
        The sampling budget (module docstring): ``incident``, ``front``,
        ``back``, ``reach``, ``nyquist`` (smallest over the wavelengths), ``band``.
    memory : float
        Estimated peak memory (bytes).
    boundary : {"absorbing", "periodic"}
        As :class:`WaveSettings`.
    """

    windows: tuple[Window, ...]
    weights: np.ndarray
    frame: Grid
    oversample: int
    distance: float
    padding: tuple[int, int]
    angles: dict
    memory: float
    boundary: str

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)`` samples of the field window (padding included)."""
        return self.windows[0].shape

    def to_json(self) -> dict:
        """The plan as a JSON-ready dict (the window's samples, band, spectrum, budget and memory)."""
        w = self.windows[0]
        return {
            "window_shape": list(self.shape), "sample_pitch_m": w.pitch, "oversample": self.oversample,
            "padding_samples": list(self.padding),
            "padding_m": [self.padding[0] * w.pitch, self.padding[1] * w.pitch],
            "band_sine": [v.band for v in self.windows], "wavelengths_m": [v.wavelength for v in self.windows],
            "weights": [float(v) for v in self.weights], "boundary": self.boundary,
            "angles": self.angles, "memory_bytes": self.memory, "layer_distance_m": self.distance,
        }


def _sampling_ok(a_in: float, g1: float, g2: float, nyq: float, band: float, reach: float) -> bool:
    after_front = a_in + g1
    after_back = min(after_front, band) + g2
    leaving = min(after_back, band) + g1
    return (after_front <= 2 * nyq - band and after_back <= 2 * nyq - band and leaving <= 2 * nyq - reach
            and a_in <= band and reach <= band)


def _choose_oversample(angles: dict, pitch: float, lam_min: float, settings: WaveSettings, q_min: int) -> int:
    def ok(q):
        nyq = nyquist_sine(pitch / q, lam_min)
        band = min(settings.max_angle, nyq) if settings.max_angle else nyq
        return _sampling_ok(angles["incident"], angles["front"], angles["back"], nyq, band, angles["reach"])

    if settings.oversample is not None:
        q = settings.oversample
        if q < q_min:
            raise WaveError(f"oversample {q} cannot resolve the SLM realism (fill factor / fringing); use >= {q_min}")
        if not ok(q):
            need = next((k for k in range(q, MAX_OVERSAMPLE + 1) if ok(k)), None)
            raise WaveError(
                f"oversample {q} (samples of {pitch / q * 1e6:.4g} um) folds light: incident spread "
                f"{angles['incident']:.4g}, front deflection {angles['front']:.4g}, back {angles['back']:.4g}, "
                f"camera reach {angles['reach']:.4g} at {lam_min * 1e9:.4g} nm; "
                + (f"use oversample >= {need}" if need else "the light or the camera is too far off axis"))
        return q
    for q in range(q_min, MAX_OVERSAMPLE + 1):
        if ok(q):
            return q
    raise WaveError(f"no oversampling up to {MAX_OVERSAMPLE} samples the light and layers (incident spread "
                    f"{angles['incident']:.4g}, deflections {angles['front']:.4g} / {angles['back']:.4g}, camera "
                    f"reach {angles['reach']:.4g}); narrow the light or look nearer its mirror direction")


def _padding(settings, distance, frame, dx, carrier, band, lams, cameras) -> tuple[int, int]:
    if settings.boundary == "periodic":
        return (0, 0)
    need = []
    for axis in (0, 1):  # (y, x)
        ax = 1 - axis
        walk = max(spill(distance, carrier[ax] / math.sqrt(1 + carrier[0] ** 2 + carrier[1] ** 2), b)
                   for b in band)
        for cam in cameras:
            s = abs(cam.direction[ax]) + cam.radius
            kernel = CAMERA_KERNEL_WIDTHS * max(lams) / cam.radius if cam.radius > 0 else 0.0
            walk = max(walk, abs(cam.focus_depth) * s + kernel)
        need.append(int(math.ceil(walk / dx - 1e-9)))
    if settings.padding is not None:
        if settings.padding < max(need):
            raise WaveError(
                f"padding of {settings.padding} samples ({settings.padding * dx * 1e3:.4g} mm) is below the "
                f"{max(need)} samples ({max(need) * dx * 1e3:.4g} mm) that light walking over D = "
                f"{distance * 1e3:.4g} mm in the band needs; use padding >= {max(need)} or a smaller max_angle")
        need = [settings.padding, settings.padding]
    return need[0], need[1]


def make_plan(phases: LayerPhases, distance: float, source: Source, cameras: tuple[Telecentric, ...],
              settings: WaveSettings) -> WavePlan:
    """Plan a run: oversampling, band, padding, window, memory (nothing large is allocated).

    Parameters
    ----------
    phases : LayerPhases
        The phases the layers show (their frame, pitch and wavelength).
    distance : float
        D (m).
    source : Collimated or Spherical
        The light.
    cameras : tuple of Telecentric
        The views that will be imaged (their pupils bound the exit band).
    settings : WaveSettings
        The run's settings.

    Returns
    -------
    WavePlan
        The oversampling, windows, padding, angle budget and memory estimate.

    Raises
    ------
    WaveError
        Sampling, padding or memory out of bounds (one line, with the value and a fix).
    """
    if not (math.isfinite(distance) and distance > 0):
        raise WaveError(f"layer distance must be positive, got {distance!r}")
    lams, weights = settings.spectrum(phases.wavelength)
    frame, pitch = phases.frame, phases.pitch
    aperture = frame.size
    ac = central_tangent(source)
    reach = max((math.hypot(c.direction[0] - ac[0], c.direction[1] - ac[1]) + c.radius for c in cameras),
                default=0.0)
    angles = {"incident": incident_spread(source, aperture),
              "front": deflection(phases.front, pitch, phases.wavelength),
              "back": deflection(phases.back, pitch, phases.wavelength), "reach": reach}
    q = _choose_oversample(angles, pitch, float(lams.min()), settings, settings.min_oversample(pitch))
    dx = pitch / q
    bands = [min(settings.max_angle, nyquist_sine(dx, lam)) if settings.max_angle else nyquist_sine(dx, lam)
             for lam in lams]
    angles.update(nyquist=nyquist_sine(dx, float(lams.min())), band=min(bands))
    pad = _padding(settings, distance, frame, dx, ac, bands, lams, cameras)
    cells = (frame.shape[0] * q, frame.shape[1] * q)
    if settings.boundary == "periodic":
        shape = cells
    else:
        shape = (int(sfft.next_fast_len(cells[0] + pad[0])), int(sfft.next_fast_len(cells[1] + pad[1])))
        pad = (shape[0] - cells[0], shape[1] - cells[1])
    itemsize = np.dtype(settings.dtype).itemsize
    memory = float(ARRAYS_PER_WINDOW * shape[0] * shape[1] * itemsize)
    if memory > settings.max_memory:
        raise WaveError(
            f"the run needs about {memory / 2 ** 30:.3g} GiB ({shape[0]}x{shape[1]} samples of {dx * 1e6:.4g} um, "
            f"{settings.precision} precision) but max_memory is {settings.max_memory / 2 ** 30:.3g} GiB; lower "
            "oversample or max_angle (less padding), use single precision, or simulate a smaller frame")
    row0, col0 = pad[0] // 2, pad[1] // 2
    origin = (frame.origin[0] - 0.5 * pitch + 0.5 * dx - row0 * dx, frame.origin[1] - 0.5 * pitch + 0.5 * dx - col0 * dx)
    grid = Grid(shape, (dx, dx), origin)
    windows = []
    for lam, b in zip(lams, bands):
        fc = frequency_of_tangent(ac, lam)
        if settings.boundary == "periodic":
            fc = (round(fc[0] * grid.size[1]) / grid.size[1], round(fc[1] * grid.size[0]) / grid.size[0])
        windows.append(Window(grid, (row0, col0), cells, q, fc, b, float(lam)))
    return WavePlan(tuple(windows), weights, frame, q, float(distance), pad,
                    {k: float(v) for k, v in angles.items()}, memory, settings.boundary)
