"""Geometric vs wave optics on a quadratic surface with a uniform BRDF (paper Fig. 17, App. C.2).

The surface is a parabola ``z = ½ p x²`` whose base slope ``p x`` varies
linearly, plus one uniform-lobe micro-bump per dot (Eq. 7, slopes ``±β``).
It is lit by collimated light at ``α_in`` and seen with angular resolution
Δa. We compare the geometric lightfield with the wave lightfield of

* the continuous surface, and
* the surface as an SLM shows it: sampled at pixel centres of pitch Δo,
  wrapped modulo the phase range, quantised to 8-bit levels and held
  constant over each pixel.

The agreement metric is the total-variation distance between the binned
lightfields (:func:`~passive3d.wave.lightfield.lightfield_distance`): the
fraction of the light the wave model sends elsewhere than geometric optics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..brdf import bump_height_1d, bump_slope_1d
from ..lightfield import Lightfield
from ..slm.encoding import wrap, wrap_period
from ..slm.lut import Lut, quantise
from .farfield import WaveError, modulation
from .lightfield import geometric_lightfield_1d, lightfield_distance, stray_fraction, wave_lightfield_1d


@dataclass(frozen=True)
class Fig17Setup:
    """Parameters of the study (SI units; tangents for angles).

    ``beta = 0.02`` matches the 8 µm pitch by Eq. 43 (λ/(4Δo) = 0.0198).
    """

    wavelength: float = 633e-9
    beta: float = 0.02
    dot: float = 160e-6
    n_dots: int = 12
    base_slope: float = 0.01          # |p x| at the surface's edges
    delta_a: float = math.radians(1.0)
    alpha_in: float = 0.0
    dx: float = 0.25e-6               # simulation sampling (finer than every pitch)
    phase_range: float = 6 * math.pi
    pitches: tuple[float, ...] = (1e-6, 8e-6, 24e-6)
    alpha_max: float = 0.12
    n_alpha: int = 241

    @property
    def width(self) -> float:
        """Width of the simulated surface, ``n_dots · dot`` (m)."""
        return self.n_dots * self.dot

    def x(self) -> np.ndarray:
        """Sample positions of the simulation (m): cell centres at spacing ``dx`` across the width."""
        n = int(round(self.width / self.dx))
        return -0.5 * self.width + (np.arange(n) + 0.5) * self.dx

    @property
    def curvature(self) -> float:
        """Curvature p of the quadratic surface: its slope reaches ``base_slope`` at the edges (1/m)."""
        return self.base_slope / (0.5 * self.width)

    def alpha(self) -> np.ndarray:
        """The outgoing tangents evaluated, ``n_alpha`` from ``-alpha_max`` to ``alpha_max``."""
        return np.linspace(-self.alpha_max, self.alpha_max, self.n_alpha)

    def x_edges(self) -> np.ndarray:
        """Spatial bin edges, one bin per dot (m)."""
        return -0.5 * self.width + np.arange(self.n_dots + 1) * self.dot


def surface(setup: Fig17Setup, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Height (m) and slope of the quadratic surface with one Eq. 7 bump per dot."""
    u = np.mod(x + 0.5 * setup.width, setup.dot) - 0.5 * setup.dot
    p = setup.curvature
    z = 0.5 * p * x * x + bump_height_1d(u, setup.beta, setup.dot, "uniform")
    s = p * x + bump_slope_1d(u, setup.beta, setup.dot, "uniform")
    return z, s


def slm_phase(setup: Fig17Setup, x: np.ndarray, pitch: float) -> np.ndarray:
    """The phase an SLM of ``pitch`` shows at the simulation samples ``x`` (rad).

    Pixels tile the surface from its left edge; each shows its centre's
    phase ``4π z/λ`` wrapped modulo the phase range and quantised to the
    nearest of 256 levels over it, held constant across the pixel.
    """
    if pitch < setup.dx:
        raise WaveError(f"pitch {pitch} m is finer than the simulation sampling {setup.dx} m")
    x_left = -0.5 * setup.width
    idx = np.floor((x - x_left) / pitch).astype(np.intp)
    centres = x_left + (np.arange(idx.max() + 1) + 0.5) * pitch
    zc, _ = surface(setup, centres)
    period = wrap_period(setup.phase_range)
    lut = Lut.for_range(setup.phase_range)
    shown = lut.phases[quantise(wrap(4 * math.pi * zc / setup.wavelength, period), lut)]
    return shown[idx]


@dataclass(frozen=True)
class Fig17Result:
    """Lightfields and agreement of every case (keys ``"continuous"`` and ``"<pitch> um"``)."""

    setup: Fig17Setup
    geometric: Lightfield
    wave: dict = field(default_factory=dict)
    geometric_fine: Lightfield | None = None
    wave_fine: dict = field(default_factory=dict)
    distance: dict = field(default_factory=dict)
    stray: dict = field(default_factory=dict)
    phases: dict = field(default_factory=dict)


def pitch_label(pitch: float) -> str:
    """The key of a pitch (m) in the result's dicts, e.g. ``"8 um"``."""
    return f"{pitch * 1e6:g} um"


def run(setup: Fig17Setup = Fig17Setup(), workers: int = -1, fine_per_dot: int = 1) -> Fig17Result:
    """Compute the Fig. 17 study: geometric and wave lightfields and their distances.

    The distances use one x bin per dot (the viewer's pixel). With
    ``fine_per_dot > 1`` the lightfields are also binned finer, for figures.
    """
    x = setup.x()
    z, s = surface(setup, x)
    alpha = setup.alpha()
    edges = setup.x_edges()
    geo = geometric_lightfield_1d(x, s, setup.delta_a, alpha, edges, setup.alpha_in, deflection=2.0)
    phases = {"continuous": 4 * math.pi * z / setup.wavelength}
    for p in setup.pitches:
        phases[pitch_label(p)] = slm_phase(setup, x, p)
    fine = np.linspace(edges[0], edges[-1], setup.n_dots * fine_per_dot + 1)
    geo_fine = geometric_lightfield_1d(x, s, setup.delta_a, alpha, fine, setup.alpha_in, deflection=2.0)
    wave, wave_fine, dist, stray = {}, {}, {}, {}
    for key, ph in phases.items():
        a = modulation(ph)
        lf = wave_lightfield_1d(a, setup.dx, setup.wavelength, setup.delta_a, alpha, edges,
                                setup.alpha_in, x0=float(x[0]), workers=workers)
        wave[key] = lf
        dist[key] = lightfield_distance(lf, geo)
        stray[key] = stray_fraction(lf, geo)
        if fine_per_dot > 1:
            wave_fine[key] = wave_lightfield_1d(a, setup.dx, setup.wavelength, setup.delta_a, alpha, fine,
                                                setup.alpha_in, x0=float(x[0]), workers=workers)
    return Fig17Result(setup, geo, wave, geo_fine, wave_fine, dist, stray, phases)
