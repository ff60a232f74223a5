"""Closed-form (Claim 1) design at the prototype's full back-layer resolution (1920 x 1080).

Prints designs per second for the production path and, as the baseline, a
plain vectorised-numpy evaluation of the same back layer (the target model
evaluated on the full mesh of mapped points), measured in the same run.

    python benchmarks/bench_claim1.py
"""

from __future__ import annotations

import os
import time

import numpy as np

from passive3d.design.basrelief import claim1, mapping_f
from passive3d.scene import gallery, target_surface


def best_of(fn, n):
    times = []
    for _ in range(n):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times), float(np.median(times))


def main() -> None:
    scene, geom = gallery.load("bunny-front")
    d = claim1(scene, geom)  # compile
    best, med = best_of(lambda: claim1(scene, geom), 30)
    c = d.params["c_m"]
    # dynamic content at a fixed base plane: no median of the scene per frame
    best_c, med_c = best_of(lambda: claim1(scene, geom, c=c), 30)
    bg = d.back.grid
    surf = target_surface(scene)

    def numpy_baseline():
        fx, fy = mapping_f(c, geom.layer_distance, np.zeros(2), bg.x, bg.y)
        FX, FY = np.meshgrid(fx, fy)
        X, Y = bg.mesh()
        p2 = d.params["p2_per_m"]
        return -0.5 * p2 * (X * X + Y * Y) + surf.height(FX, FY) - c

    ref = numpy_baseline()
    # the production path equals the baseline away from the clipped border
    l, r, b, t = d.active_back
    X, Y = bg.mesh()
    win = (X >= l) & (X <= r) & (Y >= b) & (Y <= t)
    err = float(np.abs((d.back.height - ref)[win]).max())
    nb, nmed = best_of(numpy_baseline, 3)
    print(f"Claim 1 design, front + back layers at {geom.slm_shape[1]}x{geom.slm_shape[0]} cells "
          f"(scene {scene.grid.nx}x{scene.grid.ny} samples, {len(scene.brdfs)} BRDFs)")
    print(f"  passive3d claim1       : best {best * 1e3:7.2f} ms, median {med * 1e3:7.2f} ms "
          f"-> {1 / best:6.1f} designs/s (aim 60/s)")
    print(f"  claim1 with c given    : best {best_c * 1e3:7.2f} ms, median {med_c * 1e3:7.2f} ms "
          f"-> {1 / best_c:6.1f} designs/s")
    print(f"  numpy baseline (back)  : best {nb * 1e3:7.2f} ms, median {nmed * 1e3:7.2f} ms "
          f"-> {1 / nb:6.1f} designs/s")
    print(f"  speed-up {nb / best:.1f}x; max |difference| in the active window {err:.2e} m")
    print(f"  load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores (other jobs inflate the times); "
          "limits: first-touch page faults of the two fresh 16.6 MB float64 layers, the scene median, "
          "the back layer's 2M-point gather")


if __name__ == "__main__":
    main()
