"""What leaves the simulated display: the outgoing field of one coherent sample, and the lightfield of a row.

The lightfield is the wave counterpart of :func:`passive3d.render.lightfield`:
a collimated light whose directions spread along x only (``α_in + ε``,
``|ε| <= tan(Δa/2)``, as the renderer's flatland light) enters the whole
display; the outgoing field of each direction is split into bands of
outgoing direction ``α_x`` (the bins of ``a_range``) and each band's power is
collected over the strip ``|y - y0| < strip/2`` in bins of ``x``: the
band-limited rows of Eq. 42, one inverse transform per band. ``α_x`` is read
from ``f_x`` alone (``λ f_x / sqrt(1 - λ² f_x²)``), which is the tangent to
second order in ``α_y``. Values are power per unit x and α relative to the
incident irradiance, averaged over the light's directions, so a flat mirror
gives ``Σ_α values Δα = 1`` per x bin, as the renderer's. A bin of outgoing
directions of width Δα band-limits the field, so its power is spread over
about ``λ/Δα`` in x (the window of Eq. 42): fine α bins see a blurred x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

from ..design.core import Design
from ..lightfield import Lightfield
from .display import Energy, Sample, resolve_inputs, run_samples, source_samples
from .farfield import WaveError
from .layers import LayerPhases
from .lightfield import _bin_sum
from .plan import WavePlan, WaveSettings, make_plan
from .propagate import Window, tangent_of_frequency
from .sources import Collimated, Telecentric

#: direction bands inverse-transformed together (memory: chunk x rows x window width)
BAND_CHUNK = 16


@dataclass(frozen=True)
class OutgoingField:
    """The outgoing field of one coherent sample at z = 0, as its spectrum.

    Parameters
    ----------
    spectrum : ndarray, complex, shape window.shape, FFT order
        ``fft2`` of the demodulated field ``ũ`` (the physical field is
        ``ũ · exp(2πi f_c · x)``, ``f_c = window.carrier``).
    window : Window
        Its samples and the physical frequencies (``window.frequencies()``).
    incident : float
        ``Σ|u|²`` the sample brought onto the front SLM (same units as ``Σ|ũ|²``).
    energy : Energy
        Where the sample's power went.
    plan : WavePlan
        The run's sampling, padding and memory.
    """

    spectrum: np.ndarray
    window: Window
    incident: float
    energy: Energy
    plan: WavePlan

    def power(self) -> np.ndarray:
        """``|U|² / (Ny Nx)``: the power per frequency bin (sums to ``Σ|ũ|²``)."""
        U = self.spectrum
        return (U.real.astype(np.float64) ** 2 + U.imag.astype(np.float64) ** 2) / U.size


def outgoing_field(design: Design, light, *, offset: tuple[float, float] = (0.0, 0.0),
                   settings: WaveSettings | None = None, phases: LayerPhases | None = None,
                   reach: Telecentric | None = None) -> OutgoingField:
    """The coherent outgoing field of one member of a light (one direction, or one emitter).

    Parameters
    ----------
    design : Design
        The display.
    light : CollimatedLight or PointLight (or :mod:`.sources`' own)
        The light.
    offset : (float, float)
        The member: a tangent offset from the light's central direction
        (collimated) or an emitter's offset from the light's centre (m).
    settings : WaveSettings, optional
        ``wavelengths`` must hold at most one wavelength.
    phases : LayerPhases, optional
        The phases to show; default from ``design``.
    reach : Telecentric, optional
        Directions the outgoing field must resolve (default: the light's disc).

    Returns
    -------
    OutgoingField
        The field's spectrum on its window, the incident power and the energy accounting.

    Raises
    ------
    WaveError
        For more than one wavelength (and as :func:`passive3d.wave.plan.make_plan`).
    """
    settings, phases, source = resolve_inputs(design, light, phases, settings)
    if settings.wavelengths is not None and len(settings.wavelengths) != 1:
        raise WaveError("an outgoing field is coherent: give one wavelength")
    if reach is None:
        c = source.centre if isinstance(source, Collimated) else (0.0, 0.0)
        reach = Telecentric(c, source.radius if isinstance(source, Collimated) else 0.0)
    plan = make_plan(phases, design.geometry.layer_distance, source, (reach,), settings)
    kept = {}

    def visit(li, window, weight, U, p_in, j):
        kept.update(U=U.copy(), window=window, p_in=p_in)

    energy = run_samples(phases, plan, source, [Sample(tuple(map(float, offset)), 1.0)], settings, visit)
    return OutgoingField(kept["U"], kept["window"], kept["p_in"], energy, plan)


def _band_columns(window: Window, a_edges: np.ndarray) -> np.ndarray:
    """Per column of the window's spectrum: the α bin its ``f_x`` falls in (-1 outside)."""
    _, fx = window.frequencies()
    ax, _ = tangent_of_frequency(fx, np.zeros_like(fx), window.wavelength)
    b = np.searchsorted(a_edges, ax, side="right") - 1
    b[(ax < a_edges[0]) | (ax >= a_edges[-1]) | ~np.isfinite(ax)] = -1
    return b


def display_lightfield(design: Design, alpha_in: float, *, angular_size: float = 0.0, y0: float = 0.0,
                       x_range: tuple[float, float] | None = None, a_range: tuple[float, float] = (-0.06, 0.06),
                       bins: tuple[int, int] = (96, 120), strip: float | None = None,
                       settings: WaveSettings | None = None, phases: LayerPhases | None = None) -> Lightfield:
    """The wave lightfield ``L(x_out, α_out)`` of the display's row ``y = y0`` (module docstring).

    Parameters
    ----------
    design : Design
        The display.
    alpha_in : float
        Central incident tangent along x (``α_in = -l``).
    angular_size : float
        Full width of the light's directions along x (rad); 0 = one direction.
    y0 : float
        The row (m).
    x_range : (x_min, x_max), optional
        Binning window (m); default the scene's x extent.
    a_range : (a_min, a_max)
        Binning window of ``α_x``.
    bins : (n_x, n_alpha)
        Bins along x_out and α_x.
    strip : float, optional
        Height of the strip collected around ``y0`` (m); default one dot.
    settings : WaveSettings, optional
        ``n_directions`` samples the light's width; one wavelength.
    phases : LayerPhases, optional
        The phases to show; default from ``design``.

    Returns
    -------
    Lightfield
        ``values[α, x]``, shape (n_alpha, n_x), relative to the incident power per
        unit x (as :func:`passive3d.render.lightfield`); ``lost`` the fraction of the
        incident power that never left toward the viewer; ``optics="wave"``.

    Raises
    ------
    WaveError
        For more than one wavelength, a strip with no simulated row, or x bins
        finer than the simulation's samples.
    """
    settings, phases, _ = resolve_inputs(design, Collimated((-alpha_in, 0.0), 0.0), phases, settings)
    if settings.wavelengths is not None and len(settings.wavelengths) != 1:
        raise WaveError("the lightfield is computed at one wavelength; give one")
    radius = math.tan(angular_size / 2) if angular_size > 0 else 0.0
    source = Collimated((-alpha_in, 0.0), radius)
    if x_range is None:
        l, r, _, _ = design.scene.footprint
        x_range = (l, r)
    nx, na = bins
    xe = np.linspace(x_range[0], x_range[1], nx + 1)
    ae = np.linspace(a_range[0], a_range[1], na + 1)
    view = Telecentric((0.5 * (ae[0] + ae[-1]), 0.0), 0.5 * (ae[-1] - ae[0]))
    plan = make_plan(phases, design.geometry.layer_distance, source, (view,), settings)
    window = plan.windows[0]
    strip = strip or design.scene.dot_size
    g = window.grid
    rows = np.nonzero(np.abs(g.y - y0) < 0.5 * strip)[0]
    if rows.size == 0:
        raise WaveError(f"the strip of {strip * 1e6:.4g} um around y0 = {y0 * 1e3:.4g} mm holds no simulated row")
    ny = window.shape[0]
    Ey = np.exp(2j * math.pi * np.outer(rows, np.arange(ny)) / ny).astype(settings.dtype) / ny
    band = _band_columns(window, ae)
    acc = np.zeros((na, nx))
    samples = [Sample((0.0, 0.0), 1.0)] if radius == 0 else source_samples(source, settings.n_directions, True)

    def visit(li, win, weight, U, p_in, j):
        R = Ey @ U  # rows of the strip, still transformed along x
        for b0 in range(0, na, BAND_CHUNK):
            sel = np.arange(b0, min(b0 + BAND_CHUNK, na))
            Z = np.where(band[None, None, :] == sel[:, None, None], R[None, :, :], 0)
            u = sfft.ifft(Z, axis=-1, workers=settings.workers)
            power = (u.real.astype(np.float64) ** 2 + u.imag.astype(np.float64) ** 2).sum(axis=1)
            acc[sel] += weight * _bin_sum(power, g.x, xe)

    energy = run_samples(phases, plan, source, samples, settings, visit)
    # each x bin holds the samples whose centres fall in it: divide by their count, not the bin's width
    counts = _bin_sum(np.ones(g.nx), g.x, xe)
    if np.any(counts == 0):
        raise WaveError(f"x bins of {np.diff(xe).min() * 1e6:.4g} um are finer than the simulation's "
                        f"{window.pitch * 1e6:.4g} um samples; use fewer x bins")
    values = acc / (counts[None, :] * rows.size * np.diff(ae)[:, None])
    # the one lightfield type of render and wave; ``lost`` is the fraction of the incident power that
    # never left toward the viewer (the SLMs' gaps, beyond the band, missing a layer)
    return Lightfield(values, xe, ae, alpha_in=float(alpha_in), delta_a=float(angular_size),
                      lost=float(sum(energy.lost.values())), side="display", optics="wave")
