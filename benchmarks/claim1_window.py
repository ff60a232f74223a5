"""Claim 1's front window: rays that reach the target within ±Ω_M, traced through the display.

A mirror-rabbit bas-relief (``bas_relief_bunny(c, background_beta=0)``, no
micro-bumps, so display and target agree up to the relief's resampling) on
the prototype, lens shift ``t1 = (0.004, -0.002)``: 400 000 rays entering the
central half of the front layer with tangents uniform in ±Ω_M per axis, kept
where the target reflects them to a tangent within ±Ω_M. Each is traced
through the display's two sampled layers (``optics.paraxial.trace_display``)
and onto the target (``trace_target``); the exit tangent error is printed for
the former front layer (window = the footprint, slopes clipped to S_M beyond
it) and for ``claim1``'s (window = the footprint grown by ``z_max Ω_M``, 2 S_M
beyond), with the slope report of the design.

    PYTHONPATH=src python benchmarks/claim1_window.py 30.5 30.8
"""

from __future__ import annotations

import sys

import numpy as np

from passive3d.design.basrelief import _clipped_parabola_1d, _outer_sum, claim1, powers
from passive3d.design.core import Layer
from passive3d.design.feasibility import slope_report
from passive3d.geometry import prototype
from passive3d.optics.paraxial import Rays, sampled_surface, trace_display, trace_target
from passive3d.scene import target_surface
from passive3d.scene.gallery import bas_relief_bunny

T1 = (0.004, -0.002)
N_RAYS = 400_000
WRONG = 1e-4  # an exit tangent off by more than this counts as wrong


def main(depths_mm: list[float]) -> None:
    geom = prototype()
    rng = np.random.default_rng(0)
    h, w = geom.layer_size
    om = geom.angular_range
    rays = Rays.make(rng.uniform(-w / 4, w / 4, N_RAYS), rng.uniform(-h / 4, h / 4, N_RAYS),
                     rng.uniform(-om, om, N_RAYS), rng.uniform(-om, om, N_RAYS))
    for c_mm in depths_mm:
        scene = bas_relief_bunny(c_mm * 1e-3, background_beta=0.0)
        d = claim1(scene, geom, t1=T1)
        p1, _ = powers(d.base_depth, geom.layer_distance)
        x0, x1, y0, y1 = scene.footprint
        g = d.front.grid
        former = _outer_sum(_clipped_parabola_1d(g.y, p1, T1[1], y0, y1, geom.slope_bound),
                            _clipped_parabola_1d(g.x, p1, T1[0], x0, x1, geom.slope_bound))
        tgt = trace_target(target_surface(scene), rays).out
        seen = tgt.alive & (np.abs(tgt.ax) <= om) & (np.abs(tgt.ay) <= om)
        back = sampled_surface(d.back.height, d.back.grid)
        for label, front in (("footprint window, S_M beyond (former)", Layer(former, g)),
                             ("reach window, 2 S_M beyond (claim1)", d.front)):
            out = trace_display(sampled_surface(front.height, front.grid), back, geom.layer_distance, rays).out
            m = out.alive & seen
            err = np.hypot(out.ax - tgt.ax, out.ay - tgt.ay)[m]
            print(f"c = {c_mm} mm, {label}: {m.sum()} rays, {100 * (err > WRONG).mean():.2f} % off by more "
                  f"than {WRONG:g}, worst {err.max() * 1e3:.3f} mrad")
        print(slope_report(d).summary())


if __name__ == "__main__":
    main([float(a) for a in sys.argv[1:]] or [30.5, 30.8])
