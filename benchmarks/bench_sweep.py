"""Sweeps on Dask against the serial loop, in the same run: the frames of a sequence and renders.

1. Frames: the gallery rabbit in motion, each frame designed by Claim 1 and encoded to both
   SLM layers at 1920 x 1080 (:func:`passive3d.sweep.sweep_sequence`).
2. Renders: the rabbit's display under lights x views (:func:`passive3d.sweep.sweep_renders`,
   hit-plane estimator).

Serial: this process (numba on every core). Dask: a local cluster of ``--workers`` single-threaded
worker processes, started and warmed (kernels loaded) before the clock starts. The results are
checked equal (grey frames, phase stacks and images, bit for bit). Prints seconds and the speed-up.

    python benchmarks/bench_sweep.py [--workers 2] [--frames 8]
"""

from __future__ import annotations

import argparse
import os
import time

import numba
import numpy as np

from passive3d.design import claim1
from passive3d.dynamic import Motion, Pose
from passive3d.scene import gallery
from passive3d.sweep import dask_client, sweep_renders, sweep_sequence


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--frames", type=int, default=8)
    ap.add_argument("--lights", type=int, default=4)
    ap.add_argument("--views", type=int, default=2)
    args = ap.parse_args()
    scene, geom = gallery.load("bunny-front")
    poses = Motion(((0.0, Pose(amplitude=0.2)), (1.0, Pose(shift=(0.5e-3, 0.0))))).poses(args.frames)
    design = claim1(scene, geom)
    lights = [(float(v), 0.0) for v in np.linspace(-0.012, 0.012, args.lights)]
    views = [(float(v), 0.0) for v in np.linspace(0.0, 0.006, args.views)]
    print(f"cores {os.cpu_count()}, numba threads (serial) {numba.get_num_threads()}, "
          f"load average {os.getloadavg()[0]:.1f}")
    sweep_sequence(scene, geom, poses[:1], "claim1", 60.0)  # compile / load kernels
    sweep_renders(design, lights[:1], views[:1], estimator="hitplane")
    t = time.perf_counter()
    ser_f = sweep_sequence(scene, geom, poses, "claim1", 60.0)
    t_ser_f = time.perf_counter() - t
    t = time.perf_counter()
    ser_r = sweep_renders(design, lights, views, estimator="hitplane")
    t_ser_r = time.perf_counter() - t
    with dask_client(args.workers) as client:
        sweep_sequence(scene, geom, poses[:args.workers], "claim1", 60.0, client=client)  # warm the workers
        sweep_renders(design, lights[:args.workers], views[:1], client=client, estimator="hitplane")
        t = time.perf_counter()
        par_f = sweep_sequence(scene, geom, poses, "claim1", 60.0, client=client)
        t_par_f = time.perf_counter() - t
        t = time.perf_counter()
        par_r = sweep_renders(design, lights, views, client=client, estimator="hitplane")
        t_par_r = time.perf_counter() - t
    same_f = all(a[0][k] == b[0][k] for a, b in zip(ser_f, par_f) for k in a[0] if k.endswith(".png")) and all(
        np.array_equal(a[2][layer], b[2][layer]) for a, b in zip(ser_f, par_f) for layer in a[2])
    same_r = bool(np.array_equal(ser_r, par_r))
    print(f"frames  ({args.frames} at 1920x1080, Claim 1 + both layers encoded): serial {t_ser_f:7.2f} s, "
          f"Dask {args.workers} workers {t_par_f:7.2f} s, speed-up {t_ser_f / t_par_f:4.2f}x, equal {same_f}")
    print(f"renders ({args.lights} lights x {args.views} views, hit plane): serial {t_ser_r:7.2f} s, "
          f"Dask {args.workers} workers {t_par_r:7.2f} s, speed-up {t_ser_r / t_par_r:4.2f}x, equal {same_r}")
    print(f"load average at the end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
