"""The whole two-layer display in wave optics, from the phases its SLMs show (paper Appendix C).

Path of the light (z into the display, the ray model's unfolded frame):

1. the incident field (a plane wave per direction of a collimated light, a
   spherical wave per emitter of a point light) meets the front SLM at z = 0
   and leaves it multiplied by the front layer's transmission
   (``exp(i φ1)``, zero outside the SLM);
2. free space over D (band-limited angular spectrum, :mod:`.propagate`);
3. the back SLM reflects it, multiplied by ``exp(i φ2)`` (zero outside);
4. free space back over D (a reflection keeps the lateral frequency, so the
   wave keeps walking the way it went, as a ray's α does);
5. the front SLM again (``exp(i φ1)``), toward the viewer;
6. a telecentric camera: pupil on the outgoing directions, focus, pixels
   (:mod:`.camera`).

A source sample's fields are coherent; the samples of a light add in
intensity (:mod:`.sources`). Where the window's frequency step ``λ/L`` is
below 1 % of a collimated light's radius (3.4e-5 rad on the prototype's
window, 0.4 % of a 1 deg light's), its directions are snapped to that grid,
so each plane wave's spectrum through the front SLM is a shifted copy of one
transform. Smaller windows build each plane wave exactly (a periodic window
always snaps, to stay periodic). Every step ends at an SLM, which is zero
outside its rows, so only those rows are carried and transformed along x,
and the last transform along y is done only at the columns a camera's pupil
reads (:class:`.propagate.RowStepper`). Every sample's energy is accounted for before
the pupil: ``incident = outgoing + lost`` (SLM gaps, the band limit, light
that misses the back SLM or the front SLM on its way out), to round-off.

Normalisation of an image (that of :class:`passive3d.render.Image`):
the camera collects the radiance within its pupil disc of tangent radius
``r_c``; a light of unit radiance over its disc delivers irradiance
``Σ_j w_j`` (the disc's tangent area ``π r²``, :mod:`.sources`), each sample
``j`` a unit plane wave of weight ``w_j``. The pixel value is

    value = Σ_j w_j <|u_j|²>_pixel / (π r_c²),

``u_j`` the field behind the pupil. A flat mirror whose light disc lies
inside the camera's then gives ``r²/r_c²`` (1 for equal discs), as the
renderer's disc overlap: 1 = a perfect mirror sending the whole light disc
into the camera.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Callable, Sequence

import numpy as np

from ..design.core import Design
from ..grid import Grid
from ..progress import Progress, Steps
from .camera import pixel_values, pupil_crop, pupil_field
from .farfield import WaveError
from .kernels import accumulate_power, plane_wave_into, spherical_wave_into
from .layers import LayerPhases, phases_from_design, transmission
from .plan import WavePlan, WaveSettings, make_plan
from .propagate import RowStepper, Window, band_is_whole_window, frequency_of_tangent, transfer_function_t
from .sources import (
    Collimated,
    Source,
    Spherical,
    angular_radius,
    disc_samples,
    line_samples,
    pupil_of,
    source_of,
    spiral_clusters,
)

#: energy terms of a sample, in the order they happen
ENERGY_TERMS = ("front_gaps", "band", "back", "front_return")
#: directions are snapped to the window's frequency grid when its step is below this fraction of the light's radius
SNAP_FRACTION = 0.01
#: grouped reads (``sub_directions``) shift spectra by whole bins: only where a bin is below this fraction of
#: the light's radius (the read directions then sit within 1 % of the radius of the spiral's)
READ_FRACTION = 0.02


@dataclass(frozen=True)
class Sample:
    """One coherent member of a light: a direction (collimated) or an emitter (point), and its weight.

    ``shifts``: tangent offsets from ``offset`` at which a camera reads the
    member's outgoing spectrum (its spectrum shifted by each), each for an
    equal part of the weight; empty: at ``offset`` only.
    """

    offset: tuple[float, float]
    weight: float
    shifts: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class Energy:
    """Where a light's power went, as fractions of the power incident on the front SLM.

    Parameters
    ----------
    outgoing : float
        Leaving the display toward the viewer (before any pupil).
    lost : dict
        ``front_gaps`` (absorbed by the front SLM's gaps on the way in), ``band``
        (beyond the propagator's band), ``back`` (missing the back SLM or
        absorbed by its gaps), ``front_return`` (missing the front SLM or its
        gaps on the way out).
    residual : float
        Largest ``|incident - outgoing - Σ lost| / incident`` over the samples (round-off).
    pupil : tuple of float
        Fraction through each camera's pupil.
    """

    outgoing: float
    lost: dict
    residual: float
    pupil: tuple[float, ...] = ()

    def to_json(self) -> dict:
        """The accounting as a JSON-ready dict."""
        return {"outgoing": self.outgoing, "lost": dict(self.lost), "residual": self.residual,
                "pupil": list(self.pupil)}


@dataclass(frozen=True)
class WaveImage:
    """A wave-optics image of the display at one camera.

    Parameters
    ----------
    values : ndarray, shape grid.shape
        Radiance toward the camera relative to the light's, averaged over the
        pixel and the pupil (the normalisation of :class:`passive3d.render.Image`).
    grid : Grid
        Pixel centres on the focus plane (m).
    light, camera : object
        The light and the camera, as given.
    plan : WavePlan
        Sampling, padding, memory of the run.
    energy : Energy
        Where the light's power went.
    seconds : float
        Wall time of the whole run (shared by the views of one run).
    settings : WaveSettings
        The settings of the run.
    meta : dict
        Run details (``"n_samples"``: coherent members of the light,
        ``"phases"``: where the layers' phases came from).
    """

    values: np.ndarray
    grid: Grid
    light: object
    camera: object
    plan: WavePlan
    energy: Energy
    seconds: float
    settings: WaveSettings
    meta: dict = field(default_factory=dict)

    def image_fields(self) -> dict:
        """Keyword arguments for :class:`passive3d.render.Image` (add ``sampling``).

        ``lost`` and ``missed`` are per-ray fractions in the ray renderer; the
        wave image's accounting is global (:attr:`energy`), so both are zero
        arrays and the accounting travels in ``meta["wave"]``.
        """
        z = np.zeros(self.grid.shape)
        return {"values": self.values, "grid": self.grid, "lost": z, "missed": z.copy(), "side": "display",
                "optics": "wave", "light": self.light, "camera": self.camera, "seconds": self.seconds,
                "meta": {"wave": {"plan": self.plan.to_json(), "energy": self.energy.to_json(), **self.meta}}}


def source_samples(source: Source, n: int, flatland: bool = False, sub: int = 1) -> list[Sample]:
    """The coherent members of a light (:mod:`.sources`): offsets, weights and the camera's shifts.

    Collimated: tangent offsets ``ε`` from ``-l`` on the sunflower spiral,
    weights summing to ``π r²``: ``n`` equal ones, or with ``sub > 1`` the
    spiral of ``n sub²`` points in ``n`` groups (:func:`.sources.spiral_clusters`),
    each member at its group's centre with the shifts to the group's points;
    ``flatland``: ``n`` tangents along x with weight ``1/n``. Point light:
    ``n`` emitter offsets (m) from its centre, weights ``π R²/(n H²)``.
    """
    if flatland:
        if not isinstance(source, Collimated):
            raise WaveError("a flatland lightfield needs a collimated light")
        return [Sample((float(a), float(b)), 1.0 / n) for a, b in line_samples(n, source.radius)]
    area = math.pi * angular_radius(source) ** 2
    if sub > 1 and isinstance(source, Collimated) and source.radius > 0:
        c, w, members = spiral_clusters(n, sub * sub, source.radius)
        return [Sample((float(p[0]), float(p[1])), float(area * wj / (math.pi * source.radius ** 2)),
                       tuple((float(a), float(b)) for a, b in m - p)) for p, wj, m in zip(c, w, members)]
    return [Sample((float(a), float(b)), area / n) for a, b in disc_samples(n, source.radius)]


def _shift_bins(source: Source, sample: Sample, window: Window) -> np.ndarray:
    """The sample's ``shifts`` as whole frequency bins ``(dky, dkx)`` of the window, shape (k, 2); ``[(0, 0)]`` if none."""
    if not sample.shifts:
        return np.zeros((1, 2), dtype=np.intp)
    ac = source.centre
    f0 = frequency_of_tangent((ac[0] + sample.offset[0], ac[1] + sample.offset[1]), window.wavelength)
    Ly, Lx = window.size
    out = []
    for dx, dy in sample.shifts:
        f = frequency_of_tangent((ac[0] + sample.offset[0] + dx, ac[1] + sample.offset[1] + dy), window.wavelength)
        out.append((int(round((f[1] - f0[1]) * Ly)), int(round((f[0] - f0[0]) * Lx))))
    return np.array(out, dtype=np.intp)


def _layer_arrays(phases: LayerPhases, window: Window, realisms, dtype, periodic: bool):
    """The front and back transmissions on the aperture's rows of the window (zero outside the SLMs)."""
    scale = phases.wavelength / window.wavelength
    rows, cols = window.aperture_slices
    out = []
    for ph, realism in zip((phases.front, phases.back), realisms):
        t = transmission(ph, window.oversample, realism, scale, phases.pitch, dtype)
        if periodic:
            out.append(t)
            continue
        full = np.zeros((t.shape[0], window.shape[1]), dtype=dtype)
        full[:, cols] = t
        out.append(full)
    return out


def _plane_wave_bins(source: Collimated, sample: Sample, window: Window) -> tuple[int, int]:
    """The sample's demodulated frequency in bins ``(ky, kx)`` of the window (its direction, snapped)."""
    ac = source.centre
    f = frequency_of_tangent((ac[0] + sample.offset[0], ac[1] + sample.offset[1]), window.wavelength)
    Ly, Lx = window.size
    return int(round((f[1] - window.carrier[1]) * Ly)), int(round((f[0] - window.carrier[0]) * Lx))


def _plane_wave(source: Collimated, sample: Sample, window: Window, T1: np.ndarray, u: np.ndarray) -> float:
    """Write ``T1 ×`` the sample's plane wave (unsnapped) into ``u`` (aperture rows); return the power after T1."""
    ac = source.centre
    f = frequency_of_tangent((ac[0] + sample.offset[0], ac[1] + sample.offset[1]), window.wavelength)
    g = window.grid
    ex = np.exp(2j * math.pi * (f[0] - window.carrier[0]) * g.x).astype(u.dtype)
    ey = np.exp(2j * math.pi * (f[1] - window.carrier[1]) * g.y[window.aperture_slices[0]]).astype(u.dtype)
    return plane_wave_into(T1, ey, ex, u)


def snaps(source: Source, window: Window, periodic: bool) -> bool:
    """Whether a collimated light's directions are snapped to the window's frequency grid."""
    if not isinstance(source, Collimated):
        return False
    step = window.wavelength / min(window.size)
    return periodic or source.radius == 0 or step <= SNAP_FRACTION * source.radius


def _spherical(source: Spherical, sample: Sample, window: Window, T1: np.ndarray, u: np.ndarray, periodic: bool
               ) -> tuple[float, float]:
    """Write ``T1 ×`` an emitter's spherical wave into ``u``; return (power onto the SLM, power after T1).

    Powers are ``Σ|u|²`` over the window's samples; the incident power is
    counted over the front SLM's samples (the whole window if periodic).
    """
    g = window.grid
    rows, cols = (slice(None), slice(None)) if periodic else window.aperture_slices
    x, y = g.x, g.y[window.aperture_slices[0]]
    px, py, pz = source.position
    ex_, ey_ = px + sample.offset[0], py + sample.offset[1]
    after = spherical_wave_into(T1, y, x, ex_, ey_, -pz, 2 * math.pi / window.wavelength,
                                window.carrier[0], window.carrier[1], u)
    c2 = pz * pz / ((x[cols] - ex_)[None, :] ** 2 + (y - ey_)[:, None] ** 2 + pz * pz)
    return float(np.sum(c2 * c2)), after


def run_samples(phases: LayerPhases, plan: WavePlan, source: Source, samples: Sequence[Sample],
                settings: WaveSettings, visit: Callable[[int, Window, float, np.ndarray, float], None],
                columns: Sequence[np.ndarray] | None = None) -> Energy:
    """Propagate every sample of a light through the display; hand each outgoing spectrum to ``visit``.

    Every step ends at an SLM, so only the aperture's rows are carried
    (:class:`passive3d.wave.propagate.RowStepper`); a collimated light's
    directions snapped to the window's frequency grid start from a shift of
    the front layer's spectrum (:func:`snaps`).

    Parameters
    ----------
    phases : LayerPhases
    plan : WavePlan
        From :func:`passive3d.wave.plan.make_plan`.
    source : Collimated or Spherical
    samples : sequence of Sample
        From :func:`source_samples`.
    settings : WaveSettings
    visit : callable(i_wavelength, window, weight, U, incident_power, i_sample)
        Called once per (wavelength, sample) with the outgoing field's
        spectrum ``U = fft2(ũ_out)`` (demodulated by ``window.carrier``), the
        sample's weight times the spectral weight, and the sample's power onto
        the front SLM (``Σ|u|²`` on the window's samples). ``U`` is the whole
        spectrum, shape ``window.shape``, or with ``columns`` only those
        columns, shape ``(ny, len(columns[i_wavelength]))``; it is reused
        after the call returns; ``i_sample`` indexes ``samples``.
    columns : sequence of ndarray of int, optional
        Per wavelength, the FFT-order columns of the spectrum ``visit`` needs
        (a camera's pupil needs a few hundred of thousands).

    Returns
    -------
    Energy
        Fractions of the incident power, averaged over the samples with their weights.
    """
    periodic = plan.boundary == "periodic"
    dtype = settings.dtype
    tot = {k: 0.0 for k in ENERGY_TERMS}
    out_sum, wsum, residual = 0.0, 0.0, 0.0
    D, w = plan.distance, settings.workers
    for li, (window, wl) in enumerate(zip(plan.windows, plan.weights)):
        T1, R2 = _layer_arrays(phases, window, settings.layer_realism(), dtype, periodic)
        step = RowStepper(window, transfer_function_t(window, D, dtype), window.aperture_slices[0], w)
        n = float(step.n)
        lossless = band_is_whole_window(window)
        N = step.new_rows()
        cols = None if columns is None else np.asarray(columns[li])
        snap = snaps(source, window, periodic)
        if isinstance(source, Collimated):
            p_in = float(window.shape[0] * window.shape[1] if periodic else window.aperture[0] * window.aperture[1])
            p0 = float(np.sum(np.abs(T1.astype(np.complex128)) ** 2))
            if snap:  # every plane wave's spectrum through the front SLM is a shift of this one
                step.from_field(T1.copy(), N)
                T1hat = step.spectrum_t(N)
        u = None if snap else np.empty_like(T1)
        for j, s in enumerate(samples):
            if snap:
                ky, kx = _plane_wave_bins(source, s, window)
                before, after = step.from_shifted(T1hat, kx, ky, N)           # front -> back
            else:
                if isinstance(source, Collimated):
                    _plane_wave(source, s, window, T1, u)
                else:
                    p_in, p0 = _spherical(source, s, window, T1, u, periodic)
                step.from_field(u, N)
                before, after = step.propagate(N)                             # front -> back
            band1 = 0.0 if lossless else (before - after) / n
            p1 = after / n                                                    # onto the back plane (Parseval)
            _, p2, _ = step.layer(N, R2)                                      # back SLM
            before, after = step.propagate(N)                                 # back -> front
            band2 = 0.0 if lossless else (before - after) / n
            p3 = after / n
            _, p4, got = step.layer(N, T1, cols)                              # front SLM, outward
            terms = {"front_gaps": p_in - p0, "band": band1 + band2, "back": p1 - p2, "front_return": p3 - p4}
            residual = max(residual, abs(p_in - p4 - sum(terms.values())) / p_in)
            ww = wl * s.weight
            for k in ENERGY_TERMS:
                tot[k] += ww * terms[k] / p_in
            out_sum += ww * p4 / p_in
            wsum += ww
            U = step.spectrum_t(N).T if cols is None else step.finish(got)
            visit(li, window, ww, U, p_in, j)
    return Energy(out_sum / wsum, {k: v / wsum for k, v in tot.items()}, residual)


def resolve_inputs(design: Design, light, phases: LayerPhases | None, settings: WaveSettings | None):
    """``(settings, phases, source)`` of a run: defaults filled in, the design's phases encoded if not given."""
    if not isinstance(design, Design):
        raise WaveError(f"a wave image of the display needs a Design, got {type(design).__name__}")
    settings = settings or WaveSettings()
    phases = phases if phases is not None else phases_from_design(design, settings.phases)
    return settings, phases, source_of(light)


def _run_inputs(design: Design, light, cameras: Sequence, settings: WaveSettings | None,
                phases: LayerPhases | None):
    """A run's settings, phases, source, pupils, plan and source samples (as :func:`display_images` forms them)."""
    settings, phases, source = resolve_inputs(design, light, phases, settings)
    pupils = tuple(pupil_of(c) for c in cameras)
    plan = make_plan(phases, design.geometry.layer_distance, source, pupils, settings)
    fine = isinstance(source, Collimated) and all(
        w.wavelength / min(w.size) <= READ_FRACTION * source.radius for w in plan.windows)
    samples = source_samples(source, settings.n_directions, sub=settings.sub_directions if fine else 1)
    return settings, phases, source, pupils, plan, samples


def _line_reader(source, samples, win, pupils):
    """One line's pupil crops, each sample's shift bins and the spectrum columns the pupils read."""
    crops = [pupil_crop(win, p) for p in pupils]
    shifts = [_shift_bins(source, s, win) for s in samples]
    # the spectrum is formed only at the columns the pupils read (at every shift of every sample)
    columns = np.unique(np.concatenate([(c.cols - dk) % win.shape[1] for c in crops
                                        for dk in np.unique(np.concatenate([b[:, 1] for b in shifts]))]))
    return crops, shifts, columns


def _read_pupils(U, window, weight, j, reader, accs, workers):
    """Add sample ``j``'s field ``U`` through every pupil of one line to ``accs``; yields ``(view, power, part)``."""
    crops, shifts, columns = reader
    n = window.shape[0] * window.shape[1]
    bins = shifts[j]
    part = weight / len(bins)
    for i, crop in enumerate(crops):
        for dky, dkx in bins:
            c = replace(crop, rows=(crop.rows - dky) % window.shape[0],
                        cols=np.searchsorted(columns, (crop.cols - dkx) % window.shape[1]))
            u, p = pupil_field(U, c, workers, n)
            accumulate_power(accs[i], u, part)
            yield i, p, part


def display_line_sums(design: Design, light, cameras: Sequence, line: int, *,
                      settings: WaveSettings | None = None) -> tuple[list[np.ndarray], int]:
    """One line of :func:`display_images`' spectrum, before the sum over lines: a task of its own.

    The run's plan is the whole spectrum's (one oversampling and window per
    line, as :func:`display_images` makes it); only line ``line``'s window is
    propagated. :func:`display_images`' values are :func:`sum_line_sums` of
    every line's, in line order, to the bit.

    Parameters
    ----------
    design, light, cameras, settings
        As :func:`display_images`.
    line : int
        Index of the spectrum's line (0 for a single wavelength).

    Returns
    -------
    sums : list of ndarray
        Per camera, the line's pixel sums on the scene's dot grid (not yet
        divided by the pupil's area).
    oversample : int
        The plan's oversampling.
    """
    settings, phases, source, pupils, plan, samples = _run_inputs(design, light, cameras, settings, None)
    if not 0 <= line < len(plan.windows):
        raise WaveError(f"line {line} is not one of the spectrum's {len(plan.windows)} lines")
    win = plan.windows[line]
    reader = _line_reader(source, samples, win, pupils)
    accs = [np.zeros(c.shape) for c in reader[0]]

    def visit(_, window, weight, U, p_in, j):
        for _ in _read_pupils(U, window, weight, j, reader, accs, settings.workers):
            pass

    one = replace(plan, windows=(win,), weights=plan.weights[line:line + 1])
    run_samples(phases, one, source, samples, settings, visit, [reader[2]])
    return [pixel_values(acc, win, design.scene.dot_grid) for acc in accs], plan.oversample


def sum_line_sums(sums: Sequence[np.ndarray], camera) -> np.ndarray:
    """One camera's wave image from its :func:`display_line_sums` of every line, in line order.

    Parameters
    ----------
    sums : sequence of ndarray
        The camera's sums, one per line.
    camera : OrthographicCamera (or Telecentric)
        Its pupil's area divides the sum.

    Returns
    -------
    ndarray
        The values :func:`display_images` gives that camera.
    """
    values = sum(sums)
    values /= math.pi * pupil_of(camera).radius ** 2
    return values


def display_images(design: Design, light, cameras: Sequence, *, grid: Grid | None = None,
                   settings: WaveSettings | None = None, phases: LayerPhases | None = None,
                   progress: Progress | None = None) -> list[WaveImage]:
    """Wave images of a design's display from several telecentric views under one light.

    The propagation through the display is shared by the views; each view
    costs a pupil cut and a small inverse FFT per sample.

    Parameters
    ----------
    design : Design
        Gives D, the SLMs (for ``settings.phases``) and the default pixel grid (its dots).
    light : CollimatedLight or PointLight (or :mod:`.sources`' own)
    cameras : sequence of OrthographicCamera (or Telecentric)
    grid : Grid, optional
        Pixel centres on the focus plane; default the scene's dot grid.
    settings : WaveSettings, optional
    phases : LayerPhases, optional
        The phases to show (e.g. frames read from files); default from ``design``.
    progress : callable(done, total), optional
        Told the coherent members (direction or emitter, per wavelength)
        propagated so far, of all the run propagates (:mod:`passive3d.progress`).
        The wave simulation's loop.

    Returns
    -------
    list of WaveImage
    """
    t0 = time.perf_counter()
    settings, phases, source, pupils, plan, samples = _run_inputs(design, light, cameras, settings, phases)
    grid = grid or design.scene.dot_grid
    readers = [_line_reader(source, samples, win, pupils) for win in plan.windows]
    columns = [r[2] for r in readers]
    accs = [[np.zeros(c.shape) for c in r[0]] for r in readers]  # per wavelength, per view
    members = Steps(progress, len(plan.windows) * len(samples))
    through = np.zeros(len(pupils))
    wsum = [0.0]

    def visit(li, window, weight, U, p_in, j):
        for i, p, part in _read_pupils(U, window, weight, j, readers[li], accs[li], settings.workers):
            through[i] += part * p / p_in
        wsum[0] += weight
        members.advance()

    energy = run_samples(phases, plan, source, samples, settings, visit, columns)
    members.finish()
    energy = Energy(energy.outgoing, energy.lost, energy.residual, tuple(float(t / wsum[0]) for t in through))
    seconds = time.perf_counter() - t0
    out = []
    for i, (cam, pupil) in enumerate(zip(cameras, pupils)):
        values = sum(pixel_values(acc[i], win, grid) for acc, win in zip(accs, plan.windows))
        values /= math.pi * pupil.radius ** 2
        out.append(WaveImage(values, grid, light, cam, plan, energy, seconds, settings,
                             {"n_samples": len(samples), "phases": phases.source}))
    return out


def display_image(design: Design, light, camera, *, side: str = "display", grid: Grid | None = None,
                  settings: WaveSettings | None = None, phases: LayerPhases | None = None,
                  progress: Progress | None = None) -> WaveImage:
    """The wave image of a design's display at one telecentric camera (see :func:`display_images`).

    The signature mirrors :func:`passive3d.render.image` so an ``estimator="wave"``
    can call it; :meth:`WaveImage.image_fields` converts the result.

    Parameters
    ----------
    design : Design
        Gives D, the SLMs and the default pixel grid (its dots).
    light : CollimatedLight or PointLight (or :mod:`.sources`' own)
        The light.
    camera : OrthographicCamera (or Telecentric)
        The camera.
    side : {"display"}
        The wave simulator images the display only (the target is a ray-model surface).
    grid : Grid, optional
        Pixel centres on the focus plane (m); default the scene's dot grid.
    settings : WaveSettings, optional
        Sampling, spectrum, SLM realism and limits of the run (default ``WaveSettings()``).
    phases : LayerPhases, optional
        The phases to show (e.g. frames read from files); default from ``design``.
    progress : callable(done, total), optional
        Told the coherent members propagated so far (:func:`display_images`).

    Returns
    -------
    WaveImage
        The camera's image and the run's energy accounting.

    Raises
    ------
    WaveError
        For ``side`` other than ``"display"``.
    """
    if side != "display":
        raise WaveError(f"the wave simulator images the display; side={side!r} needs a geometric estimator")
    return display_images(design, light, (camera,), grid=grid, settings=settings, phases=phases,
                          progress=progress)[0]


def n_members(settings: WaveSettings | None = None) -> int:
    """How many coherent members a run propagates (the ``total`` its ``progress`` callback is told).

    Parameters
    ----------
    settings : WaveSettings, optional

    Returns
    -------
    int
        ``n_directions`` times the number of wavelengths.
    """
    settings = settings or WaveSettings()
    return settings.n_directions * (1 if settings.wavelengths is None else len(settings.wavelengths))

