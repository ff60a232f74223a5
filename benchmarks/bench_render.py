"""Renderer speed: rays per second of the compiled paraxial traces vs plain vectorised numpy.

Prints, for the display trace and the target trace of the bas-relief bunny
design (prototype, 1920x1080 SLM cells at 8 um), the rays per second of

* the compiled kernels (numba, parallel over all cores, fastmath off), and
* the foundation's vectorised numpy functions on the same rays,

measured in the same run, as ratios; and the time of a 192 x 108-dot image
of the whole layer at the default sampling (4x4 positions x 16x16 directions
per dot) with both engines, beside the hit-plane estimator
(:mod:`passive3d.render.hitplane`: converged at 2x2 hit samples per dot,
no per-direction rays) on the same image, with its hit table timed apart
and its rel. L1 distance to the reference image. Numbers depend on the machine and on its load:
the machine may be shared, say so when quoting them.
"""

from __future__ import annotations

import os
import time

import numba
import numpy as np

from passive3d.design.basrelief import claim1
from passive3d.optics.paraxial import Rays, trace_display, trace_target
from passive3d.render import CollimatedLight, OrthographicCamera, Sampling, image, kernels, layer_grid
from passive3d.render.surfaces import display_arrays, target_arrays
from passive3d.scene import target_surface
from passive3d.scene.gallery import load


def best(fn, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def coherent_rays(n_side: int, span=(4.8e-3, 6.4e-3)):
    """Pixel-ordered rays (as a renderer makes them) over the scene, with a small angular spread."""
    ys = np.linspace(-span[0] / 2, span[0] / 2, n_side)
    xs = np.linspace(-span[1] / 2, span[1] / 2, 2 * n_side)
    X, Y = np.meshgrid(xs, ys)
    x, y = X.ravel(), Y.ravel()
    rng = np.random.default_rng(0)
    ax = 0.01 + 0.005 * rng.standard_normal(x.size)
    ay = 0.005 * rng.standard_normal(x.size)
    return x, y, ax, ay


def main() -> None:
    print(f"cores: {os.cpu_count()}, numba threads: {numba.get_num_threads()} "
          f"(machine shared with other jobs; load average {os.getloadavg()[0]:.1f})")
    scene, geom = load("bunny-front")
    design = claim1(scene, geom)
    disp = display_arrays(design)
    targ = target_arrays(scene)
    surf = target_surface(scene)
    x, y, ax, ay = coherent_rays(1000)
    n = x.size
    kernels.trace_display_many(x[:8], y[:8], ax[:8], ay[:8], *disp.args())  # compile / load cache
    kernels.trace_target_many(x[:8], y[:8], ax[:8], ay[:8], *targ.args())
    rays = Rays.make(x, y, ax, ay)
    t_nd = best(lambda: kernels.trace_display_many(x, y, ax, ay, *disp.args()))
    t_pd = best(lambda: trace_display(disp.front, disp.back, disp.layer_distance, rays), 2)
    t_nt = best(lambda: kernels.trace_target_many(x, y, ax, ay, *targ.args()))
    t_pt = best(lambda: trace_target(surf, rays), 1)
    print(f"display trace: numba {n / t_nd / 1e6:7.2f} Mrays/s   numpy {n / t_pd / 1e6:7.2f} Mrays/s   "
          f"speed-up {t_pd / t_nd:5.1f}x   ({n} rays)")
    ax1 = np.full_like(ax, 0.01)
    ay1 = np.zeros_like(ay)
    t_nd1 = best(lambda: kernels.trace_display_many(x, y, ax1, ay1, *disp.args()))
    print(f"display trace, one direction (cache-friendly back-layer reads): numba {n / t_nd1 / 1e6:7.2f} Mrays/s")
    print(f"target trace:  numba {n / t_nt / 1e6:7.2f} Mrays/s   numpy {n / t_pt / 1e6:7.2f} Mrays/s   "
          f"speed-up {t_pt / t_nt:5.1f}x")
    grid = layer_grid(design)
    light = CollimatedLight((0.01, 0.005))
    cam = OrthographicCamera((-0.005, 0.0))
    s = Sampling()
    image(design, light, cam, side="display", grid=grid, sampling=Sampling(1, 1))  # warm
    t_img = best(lambda: image(design, light, cam, side="display", grid=grid, sampling=s), 1)
    rays_img = grid.ny * grid.nx * s.per_pixel
    small = Sampling(4, 2)
    t_np_small = best(lambda: image(design, light, cam, side="display", grid=grid, sampling=small,
                                    engine="numpy"), 1)
    t_nb_small = best(lambda: image(design, light, cam, side="display", grid=grid, sampling=small), 1)
    print(f"{grid.nx}x{grid.ny}-dot display image, {s.per_pixel} samples/dot ({rays_img / 1e6:.1f} M rays): "
          f"numba {t_img:.2f} s ({rays_img / t_img / 1e6:.2f} Mrays/s incl. light test and footprints)")
    from passive3d.metrics import rel_l1
    from passive3d.render.hitplane import DEFAULT_PER_DOT, fast_image, hit_table

    ref_img = image(design, light, cam, side="display", grid=grid, sampling=s)
    for side in ("display", "target"):
        tab = hit_table(design, side, grid, 0.05)
        fast_image(design, light, cam, side=side, grid=grid, table=tab)  # compile / load cache
        t_tab = best(lambda: hit_table(design, side, grid, 0.05), 1)
        t_fast = best(lambda: fast_image(design, light, cam, side=side, grid=grid, table=tab), 2)
        line = (f"hit-plane estimator, {side} ({DEFAULT_PER_DOT[side]}x{DEFAULT_PER_DOT[side]} hit samples "
                f"per dot): {t_fast:.2f} s per image + {t_tab:.2f} s hit table "
                f"({tab.mx.size / 1e6:.2f} M samples, once per design)")
        if side == "display":
            f_img = fast_image(design, light, cam, side=side, grid=grid, table=tab)
            line += (f"; {t_img / t_fast:.0f}x faster than the reference at (4, 16); "
                     f"rel. L1 to it {rel_l1(f_img, ref_img):.3f}")
        print(line)
    from passive3d.render import shade, trace

    draft = Sampling(2, 1)
    bundle = trace(design, cam, side="display", grid=grid, sampling=draft)  # warm
    shade(bundle, light)
    t_tr = best(lambda: trace(design, cam, side="display", grid=grid, sampling=draft))
    t_sh = best(lambda: shade(bundle, light))
    t_im = best(lambda: image(design, light, cam, side="display", grid=grid, sampling=draft))
    print(f"trace once / shade many at {draft.per_pixel} samples/dot: trace {t_tr * 1e3:.0f} ms, "
          f"shade {t_sh * 1e3:.0f} ms, image() {t_im * 1e3:.0f} ms (light moves cost {t_sh / t_im:.2f}x an image)")
    print(f"same image at {small.per_pixel} samples/dot: numba {t_nb_small:.2f} s, numpy {t_np_small:.2f} s, "
          f"ratio {t_np_small / t_nb_small:.1f}x")


if __name__ == "__main__":
    main()
