"""Dynamic content at the SLM's refresh rate: sustained frames/s and latency per frame.

1. Bas-relief sequence (the gallery rabbit rising and drifting, 1920 x 1080 per layer), both
   layers encoded to 8-bit frames: the streaming path (:class:`passive3d.dynamic.stream.Claim1Stream`,
   one fused pass per layer, tables kept while the base depth stays) against the
   one-frame-at-a-time path (:func:`passive3d.design.claim1` + :func:`passive3d.slm.encode_design`)
   measured in the same run. Target: >= 60 frames/s on 2 cores.
2. Algorithm-1 sequence (step-edge logos drifting, front 108 x 192 nodes, back 1920 x 1080):
   warm-started frames (:func:`passive3d.dynamic.design_sequence`) against cold single-frame
   designs, each frame's stages timed, and a profile of the back layer (what bounds the rate).
   Target: >= 10 frames/s.

Wall-clock rates depend on what else runs on the machine: the load average is printed, and for
the bas-relief paths the CPU seconds per frame beside it (``time.process_time``, all threads),
which depend on it far less.

    python benchmarks/bench_sequence.py [--frames 60] [--alg1-frames 4]
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import time

import numba
import numpy as np

from passive3d.design import claim1
from passive3d.design.backlayer import design_back_layer
from passive3d.dynamic import Motion, Pose, design_sequence, scene_sequence
from passive3d.dynamic.stream import Claim1Stream
from passive3d.scene import gallery
from passive3d.slm.frames import SlmSettings, encode_design


def rate(latencies: list[float], cpu: float) -> str:
    lat = np.asarray(latencies)
    n = len(lat)
    return (f"{n / lat.sum():7.1f} frames/s, latency median {np.median(lat) * 1e3:7.1f} ms, "
            f"p95 {np.percentile(lat, 95) * 1e3:7.1f} ms, CPU {cpu / n * 1e3:7.1f} ms/frame")


def timed(fn, items):
    lat = []
    c0 = time.process_time()
    for it in items:
        t = time.perf_counter()
        fn(it)
        lat.append(time.perf_counter() - t)
    return lat, time.process_time() - c0


def bas_relief(frames: int, baseline_frames: int) -> None:
    scene, geom = gallery.load("bunny-front")
    motion = Motion(((0.0, Pose(amplitude=0.2, shift=(-0.5e-3, 0.0))),
                     (1.0, Pose(amplitude=1.0, shift=(0.5e-3, 0.2e-3)))), "smooth")
    scenes = list(scene_sequence(scene, motion, frames))
    stream = Claim1Stream(geom)
    out = np.empty(geom.slm_shape, dtype=np.uint8)
    stream.frame(scenes[0], out=out)  # compile and build the tables
    settings = SlmSettings.from_design(claim1(scenes[0], geom))

    def one_at_a_time(s):
        encode_design(claim1(s, geom), settings)

    one_at_a_time(scenes[0])
    lat_s, cpu_s = timed(lambda s: stream.frame(s, out=out), scenes)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    stream.frame(scenes[0], out=out)
    lat_1, cpu_1 = timed(lambda s: stream.frame(s, out=out), scenes)
    numba.set_num_threads(threads)
    lat_b, cpu_b = timed(one_at_a_time, scenes[:baseline_frames])
    ny, nx = geom.slm_shape
    print(f"bas-relief sequence, {nx}x{ny} per layer, both layers to 8-bit frames:")
    print(f"  streaming (Claim1Stream), {frames} frames, {threads} threads: {rate(lat_s, cpu_s)}")
    print(f"  streaming (Claim1Stream), {frames} frames, 1 thread:  {rate(lat_1, cpu_1)}")
    print(f"  one frame at a time (claim1 + encode_design), {baseline_frames}: {rate(lat_b, cpu_b)}")
    print(f"  speed-up {np.sum(lat_b) / len(lat_b) / (np.sum(lat_s) / len(lat_s)):.1f}x; "
          f"one free core gives about {1 / (cpu_1 / frames):.0f} frames/s at the 1-thread CPU cost")


def algorithm1_sequence(frames: int, cold_frames: int) -> None:
    scene, geom = gallery.load("step-edge-logos")
    # a drift at a fixed base depth (the full ADMM state is carried) and a drift with a depth
    # change (the base depth moves: only the heights are carried)
    drift = Motion(((0.0, Pose()), (1.0, Pose(shift=(0.16e-3, 0.0)))))
    motion = Motion(((0.0, Pose()), (1.0, Pose(depth_offset=0.2e-3, shift=(0.16e-3, 0.0)))))
    drifting = list(scene_sequence(scene, drift, frames))
    scenes = list(scene_sequence(scene, motion, frames))
    shape = (108, 192)
    ny, nx = geom.slm_shape
    print(f"Algorithm-1 sequence, front {shape[1]}x{shape[0]} nodes, back {nx}x{ny}:")
    for label, warm, carry, seq in (("warm (heights), drift", True, "heights", drifting),
                                    ("warm (state), drift", True, "state", drifting),
                                    ("warm (heights), drift+depth", True, "heights", scenes),
                                    ("cold, one frame at a time", False, "heights", scenes[:cold_frames])):
        rows = []
        for fd in design_sequence(seq, geom, "algorithm1", warm_start=warm, front_shape=shape, carry=carry):
            t = fd.design.provenance["timings_s"]
            rows.append((fd.seconds, t["problem_s"], t["front_qp_s"], t["back_layer_s"],
                         fd.front.iterations))
        # frame 0 of the warm run is cold (nothing to start from): rate over the warm frames
        body = rows[1:] if warm and len(rows) > 1 else rows
        lat = [r[0] for r in body]
        lat_a = np.asarray(lat)
        print(f"  {label:28s} {len(lat) / lat_a.sum():7.2f} frames/s, latency median {np.median(lat_a) * 1e3:8.1f} ms")
        for name, k in (("problem", 1), ("front QP", 2), ("back layer", 3)):
            print(f"      {name:11s} median {np.median([r[k] for r in body]) * 1e3:8.1f} ms")
        print(f"      QP iterations per frame: {[r[4] for r in rows]}")
    # what bounds the rate: the back layer's stages
    fd = next(design_sequence(scenes[:1], geom, "algorithm1", front_shape=shape))
    front = fd.front
    prof = cProfile.Profile()
    prof.enable()
    design_back_layer(scenes[0], geom, front.height, front.grid)
    prof.disable()
    stats = pstats.Stats(prof)
    rows = sorted(((v[3], f"{k[2]} ({os.path.basename(k[0])})") for k, v in stats.stats.items()
                   if "backlayer" in k[0] or "poisson" in k[0]), reverse=True)[:6]
    print("  back-layer profile (cumulative s):")
    for cum, name in rows:
        print(f"      {cum:7.3f}  {name}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--baseline-frames", type=int, default=8)
    ap.add_argument("--alg1-frames", type=int, default=4)
    ap.add_argument("--alg1-cold-frames", type=int, default=2)
    args = ap.parse_args()
    print(f"numba threads {numba.get_num_threads()}, cores {os.cpu_count()}, "
          f"load average {os.getloadavg()[0]:.1f}")
    bas_relief(args.frames, args.baseline_frames)
    algorithm1_sequence(args.alg1_frames, args.alg1_cold_frames)
    print(f"load average at the end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
