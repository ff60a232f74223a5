"""One wave-optics image of the whole prototype display (target <= 20 s and <= 4 GB on 2 cores).

Two 1920x1080 layers (the bunny-front design's frames: LUT, 6π wrap, 8 bits),
D = 35 mm, one collimated light of 1 deg, one telecentric view of 1 deg at the
light's mirror direction, 633 nm. The simulator picks 2 samples per cell (the
back layer deflects by up to 0.035, beyond what one sample per cell resolves)
and a 2904 x 4704 window. The light's disc: N_DIRECTIONS directions, each read
by the camera at the directions of its group on the spiral of
SUB_DIRECTIONS² times as many (the settings' rule).

Baseline, measured in the same run: the same algorithm in plain numpy
(``numpy.fft`` in complex128 on the whole window, one plane wave built and
transformed per direction, numpy products); it is timed on a few directions
and scaled to the same count. Memory is the peak traced by tracemalloc
(numpy's buffers included).

Convergence in the light's directions, on a crop to keep it cheap: the
central 400 x 400 cells of both frames (3.2 mm), imaged on its central
16 x 16 dots, against 256 directions on the plain spiral (each read at its own
direction only); this code's rule and the plain spiral at 32 directions and
at as many as this code beside it. ``--full`` adds the same at full
size (256 reference directions: minutes).
"""

from __future__ import annotations

import argparse
import math
import time
import tracemalloc

import numpy as np

from passive3d.design.basrelief import claim1
from passive3d.grid import Grid
from passive3d.metrics import rel_l1
from passive3d.render import CollimatedLight, OrthographicCamera
from passive3d.scene import gallery
from passive3d.slm.encoding import slm_grid
from passive3d.wave import LayerPhases, WaveSettings, display_image, make_plan, phases_from_design
from passive3d.wave.camera import pixel_values, pupil_crop
from passive3d.wave.display import source_samples
from passive3d.wave.layers import transmission
from passive3d.wave.propagate import frequency_of_tangent, transfer_function
from passive3d.wave.sources import pupil_of, source_of

N_DIRECTIONS = 48
SUB_DIRECTIONS = 2
BASELINE_DIRECTIONS = 2
REFERENCE_DIRECTIONS = 256
CROP_CELLS = 400
CROP_DOTS = 16
LIGHT = CollimatedLight((0.01, 0.005), math.radians(1.0))
CAMERA = OrthographicCamera((-0.01, -0.005), math.radians(1.0))


def traced(fn):
    tracemalloc.start()
    t, c = time.perf_counter(), time.process_time()
    out = fn()
    seconds, cpu = time.perf_counter() - t, time.process_time() - c
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return out, seconds, peak, cpu


def baseline(design, phases, settings, n):
    """The same physics in plain numpy: complex128, np.fft, a plane wave built per direction."""
    source, pupil = source_of(LIGHT), pupil_of(CAMERA)
    plan = make_plan(phases, design.geometry.layer_distance, source, (pupil,), settings)
    win = plan.windows[0]
    T1 = np.zeros(win.shape, np.complex128)
    R2 = np.zeros(win.shape, np.complex128)
    T1[win.aperture_slices] = transmission(phases.front, win.oversample, settings.realism, 1.0, phases.pitch,
                                           np.complex128)
    R2[win.aperture_slices] = transmission(phases.back, win.oversample, settings.realism, 1.0, phases.pitch,
                                           np.complex128)
    H = transfer_function(win, plan.distance, np.complex128)
    crop = pupil_crop(win, pupil)
    acc = np.zeros(crop.shape)
    X, Y = win.grid.mesh()
    for s in source_samples(source, settings.n_directions)[:n]:
        ac = source.centre
        f = frequency_of_tangent((ac[0] + s.offset[0], ac[1] + s.offset[1]), win.wavelength)
        u = T1 * np.exp(2j * math.pi * ((f[0] - win.carrier[0]) * X + (f[1] - win.carrier[1]) * Y))
        u = np.fft.ifft2(np.fft.fft2(u) * H) * R2
        u = np.fft.ifft2(np.fft.fft2(u) * H) * T1
        U = np.fft.fft2(u)
        Z = np.zeros(crop.shape, np.complex128)
        Z[np.ix_(crop.place_rows, crop.place_cols)] = U[np.ix_(crop.rows, crop.cols)] * crop.mask
        acc += s.weight * np.abs(np.fft.ifft2(Z) * crop.scale) ** 2
    return pixel_values(acc, win, design.scene.dot_grid) / (math.pi * pupil.radius ** 2)


def crop_phases(phases, cells):
    """The central ``cells x cells`` of both layers, as a smaller display of the same pitch."""
    ny, nx = phases.frame.shape
    r0, c0 = (ny - cells) // 2, (nx - cells) // 2
    cut = (slice(r0, r0 + cells), slice(c0, c0 + cells))
    return LayerPhases(phases.front[cut], phases.back[cut], slm_grid((cells, cells), phases.pitch),
                       phases.wavelength, phases.source)


def convergence(design, phases, grid, n, label):
    """Rel. L1 of this code's rule and of the spiral against many spiral directions."""
    def img(st):
        return display_image(design, LIGHT, CAMERA, grid=grid, settings=st, phases=phases).values

    t = time.perf_counter()
    ref = img(WaveSettings(n_directions=REFERENCE_DIRECTIONS, sub_directions=1))  # independent of the groups
    t_ref = time.perf_counter() - t
    ours = rel_l1(img(WaveSettings(n_directions=n, sub_directions=SUB_DIRECTIONS)), ref)
    spiral = {k: rel_l1(img(WaveSettings(n_directions=k, sub_directions=1)), ref)
              for k in (32, n)}
    print(f"  convergence ({label}): rel. L1 to {REFERENCE_DIRECTIONS} spiral directions ({t_ref:.0f} s): this code "
          f"({n}, {SUB_DIRECTIONS}x{SUB_DIRECTIONS} reads each) {ours:.4f}; plain spiral "
          + ", ".join(f"{k}: {v:.4f}" for k, v in spiral.items()))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--directions", type=int, default=N_DIRECTIONS)
    ap.add_argument("--full", action="store_true", help="the convergence at full size too (minutes)")
    args = ap.parse_args()
    scene, geom = gallery.load("bunny-front")
    design = claim1(scene, geom)
    phases = phases_from_design(design)
    settings = WaveSettings(n_directions=args.directions, sub_directions=SUB_DIRECTIONS)
    display_image(design, LIGHT, CAMERA, settings=WaveSettings(n_directions=1), phases=phases)  # compile
    im, t_ours, m_ours, c_ours = traced(lambda: display_image(design, LIGHT, CAMERA, settings=settings, phases=phases))
    base, t_base, m_base, c_base = traced(lambda: baseline(design, phases, settings, BASELINE_DIRECTIONS))
    t_base_all = t_base * args.directions / BASELINE_DIRECTIONS
    c_base_all = c_base * args.directions / BASELINE_DIRECTIONS
    plan = im.plan.to_json()
    print("bench_wave_display: wave image of the prototype display (bunny-front frames), shared 2-core machine")
    print(f"  window {plan['window_shape'][0]}x{plan['window_shape'][1]} samples of "
          f"{plan['sample_pitch_m'] * 1e6:.3g} um (oversample {plan['oversample']}), padding "
          f"{plan['padding_m'][0] * 1e3:.3g} x {plan['padding_m'][1] * 1e3:.3g} mm, {args.directions} directions "
          f"of a 1 deg light ({SUB_DIRECTIONS}x{SUB_DIRECTIONS} reads each), one 1 deg view, 633 nm")
    print(f"  this code (scipy.fft workers, complex64, aperture rows) {t_ours:7.2f} s  peak {m_ours / 2 ** 30:5.2f} GiB"
          f"   target <= 20 s, <= 4 GB; CPU {c_ours:.1f} s")
    print(f"  baseline (numpy.fft complex128, pupil read once), {BASELINE_DIRECTIONS} directions {t_base:7.2f} s  peak "
          f"{m_base / 2 ** 30:5.2f} GiB; CPU {c_base:.1f} s")
    print(f"  baseline scaled to {args.directions} directions                   {t_base_all:7.2f} s  CPU {c_base_all:.1f} s")
    print(f"  speed-up over baseline                                 {t_base_all / t_ours:7.2f} x  "
          f"(CPU time {c_base_all / c_ours:.2f} x)")
    print(f"  energy: outgoing {im.energy.outgoing:.4f}, through the pupil {im.energy.pupil[0]:.4f}, "
          f"balance residual {im.energy.residual:.1e}")
    crop = crop_phases(phases, CROP_CELLS)
    convergence(design, crop, Grid.centered((CROP_DOTS, CROP_DOTS), design.scene.dot_grid.pitch), args.directions,
                f"crop of {CROP_CELLS}x{CROP_CELLS} cells, {CROP_DOTS}x{CROP_DOTS} dots")
    if args.full:
        convergence(design, phases, None, args.directions, "full display")


if __name__ == "__main__":
    main()
