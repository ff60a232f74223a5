"""Whether a real-depth scene's display can be judged in wave optics: its cells' phase steps and the run's memory.

For each scene (designed as ``benchmarks/eval_real_depth.py`` designs it) and layer, inside the
layer's active window:

* the largest surface slope (99.9th percentile over the cells and both axes, |dz/dx|, |dz/dy|)
  and the phase step per cell it asks for, ``k_layer s Δo`` with ``k_layer = 2π/λ`` on the
  front layer and ``4π/λ`` on the back (:mod:`passive3d.wave.layers`), in units of π;
* the fraction of cell-to-cell steps beyond π: a piecewise-constant phase cell holds its
  phase modulo 2π, so a step beyond π is seen by the light as the step minus 2π: the
  layer deflects by the wrong angle (aliasing), whatever the simulator's sampling;
* the cell pitch that would show the layer without aliasing, ``λ / (2 s)`` front and
  ``λ / (4 s)`` back.

Then the wave judge's plan (:func:`passive3d.wave.make_plan`, nothing large is allocated) on the
display's own cells at the pairs of the evaluation grid's offsets ``|v + l| / Ω_M`` (the judge's
settings: the design's continuous phase for the synthetic scenes, the frames for the prototype),
and the memory of an honest run: the layers as a continuous relief sampled finely enough for the
deflections the design asks for (``dx = λ / (2 (a_in + 2 g1 + g2))``, the sampling rule of
:mod:`passive3d.wave.plan` with the band at the Nyquist sine), over the whole SLM and over the least crop
that holds one target dot's rays: the dot grown on each side by the farther of ``z_max (Ω_M/2 + r)``
(r the 1° light's and camera's radius: how far a ray entering or leaving within the ±Ω_M/2 grid
walks between the target and z = 0) and the walk between the layers, ``D (a_in + g1)`` in and
``D (a_in + g1 + g2)`` back (capped at the SLM).

Run ``PYTHONPATH=src python benchmarks/wave_reach_synthetic.py [--scenes ...]`` (one design per
scene: about a minute each here).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from passive3d.design.methods import get_method
from passive3d.errors import Passive3DError
from passive3d.render import CollimatedLight, OrthographicCamera
from passive3d.scene import gallery
from passive3d.wave import WaveSettings, make_plan, phases_from_design
from passive3d.wave.plan import ARRAYS_PER_WINDOW
from passive3d.wave.sources import pupil_of, source_of

SYNTHETIC = ("synthetic-step", "synthetic-relief", "synthetic-tilt", "synthetic-character")
OFFSETS = (0.0, 0.3, 0.5, 1.0 / math.sqrt(2), 1.0)
QUANTILE = 0.999
BYTES = 8  # complex64


def layer_steps(layer, window, k: float, cell: float) -> dict:
    """Slopes (99.9th percentile), phase steps per SLM cell of pitch ``cell`` (units of π) and the
    aliased fraction of one layer (its own grid's neighbour slopes, inside ``window``)."""
    h = np.asarray(layer.height, float)
    mask = np.ones(h.shape, bool)
    if window is not None:  # (x_min, x_max, y_min, y_max), m
        X, Y = layer.grid.mesh()
        mask = (X >= window[0]) & (X <= window[1]) & (Y >= window[2]) & (Y <= window[3])
    slopes = []
    for axis in (0, 1):
        d = np.abs(np.diff(h, axis=axis)) / float(layer.grid.pitch[axis])
        m = mask[1:, :] & mask[:-1, :] if axis == 0 else mask[:, 1:] & mask[:, :-1]
        slopes.append(d[m])
    s = np.concatenate(slopes)
    phase = k * s * cell / math.pi  # per SLM cell, units of π
    top = float(np.quantile(s, QUANTILE))
    return {"slope": top, "step_pi": float(np.quantile(phase, QUANTILE)), "step_max_pi": float(phase.max()),
            "aliased": float(np.mean(phase > 1.0)), "grid_um": 1e6 * float(layer.grid.pitch[0]),
            "pitch_needed_um": 1e6 * math.pi / (k * top) if top > 0 else math.inf}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="*", default=list(SYNTHETIC))
    ap.add_argument("--method", default="refined")
    args = ap.parse_args()
    for name in args.scenes:
        t = time.perf_counter()
        scene, geo = gallery.load(name)
        design = get_method(args.method)(scene, geo)
        lam, om = geo.wavelength, geo.angular_range
        print(f"\n{name} ({args.method}): designed in {time.perf_counter() - t:.0f} s; cells {geo.slm_shape} of "
              f"{geo.slm_pitch * 1e6:.3g} um, lambda {lam * 1e9:.0f} nm, Omega_M {om}, cell Nyquist tangent "
              f"lambda/(2 pitch) = {lam / (2 * geo.slm_pitch):.4f}")
        rows = {}
        for lname, lay, win, k in (("front", design.front, design.active_front, 2 * math.pi / lam),
                                   ("back", design.back, design.active_back, 4 * math.pi / lam)):
            r = layer_steps(lay, win, k, geo.slm_pitch)
            rows[lname] = r
            print(f"  {lname} (grid {r['grid_um']:.3g} um): slope {r['slope']:.4f} (99.9 %), phase step per SLM cell {r['step_pi']:.2f} pi "
                  f"(max {r['step_max_pi']:.2f} pi), {100 * r['aliased']:.1f} % of steps beyond pi; "
                  f"no aliasing needs cells <= {r['pitch_needed_um']:.3g} um")
        synthetic = name in SYNTHETIC
        settings = WaveSettings(phases="design" if synthetic else "frames", n_directions=8 if synthetic else 16,
                                max_memory=1e15)
        try:
            phases = phases_from_design(design, settings.phases)
        except Passive3DError as exc:
            print(f"  phases: {exc}")
            continue
        for off in OFFSETS:
            # the centre light and a view off its mirror direction by off * Omega_M along x
            src = source_of(CollimatedLight((0.0, 0.0)))
            cam = pupil_of(OrthographicCamera((off * om, 0.0)))
            try:
                p = make_plan(phases, geo.layer_distance, src, (cam,), settings)
            except Passive3DError as exc:
                print(f"  |v + l| = {off:.2f} Omega_M: refused: {exc}")
                continue
            sh = p.windows[0].shape
            print(f"  |v + l| = {off:.2f} Omega_M, on the cells: q = {p.oversample}, window {sh[0]} x {sh[1]}, "
                  f"{p.memory / 2 ** 30:.1f} GiB (front deflection read mod 2 pi {p.angles['front']:.4f}, back "
                  f"{p.angles['back']:.4f})")
        # an honest run: the relief itself, sampled for the deflections the design asks for
        a_in = 0.5 * om + math.radians(0.5)  # the grid's farthest light and its 1 deg disc
        g1, g2 = rows["front"]["slope"], 2 * rows["back"]["slope"]
        dx = lam / (2 * (a_in + 2 * g1 + g2))
        size = geo.slm_shape[0] * geo.slm_pitch, geo.slm_shape[1] * geo.slm_pitch
        n_full = (size[0] / dx) * (size[1] / dx)
        zmax = max(scene.depth_range)
        # inside the display a ray walks D (a_in + g1) to the back layer and D (a_in + g1 + g2) back
        walk = geo.layer_distance * (2 * (a_in + g1) + g2)
        crop = min(scene.dot_size + 2 * max(zmax * a_in, walk), max(size))
        n_crop = (crop / dx) ** 2
        print(f"  honest sampling: dx = {dx * 1e9:.0f} nm (a_in {a_in:.3f}, front {g1:.3f}, back 2s {g2:.3f}); "
              f"whole {size[0] * 1e3:.0f} x {size[1] * 1e3:.0f} mm: {n_full:.2e} samples, "
              f"{ARRAYS_PER_WINDOW * BYTES * n_full / 2 ** 30:.0f} GiB; one dot's rays (walk between the layers up to "
              f"{walk * 1e3:.1f} mm: {crop * 1e3:.1f} mm square): "
              f"{n_crop:.2e} samples, {ARRAYS_PER_WINDOW * BYTES * n_crop / 2 ** 30:.0f} GiB")


if __name__ == "__main__":
    main()
