"""Dynamic content at the SLM's refresh rate: sustained frames/s and latency per frame.

1. Bas-relief sequence (the gallery rabbit rising and drifting, 1920 x 1080 per layer), both
   layers encoded to 8-bit frames: the streaming path (:class:`passive3d.dynamic.stream.Claim1Stream`,
   one fused pass per layer, tables kept while the base depth stays) against the
   one-frame-at-a-time path (:func:`passive3d.design.claim1` + :func:`passive3d.slm.encode_design`)
   measured in the same run. Target: >= 60 frames/s on 2 cores.
2. Algorithm-1 sequence (step-edge logos drifting, front 108 x 192 nodes, back 1920 x 1080):
   warm-started frames (:func:`passive3d.dynamic.design_sequence`) with the back layer
   incremental (:class:`passive3d.design.backlayer.BackLayerCache`) beside the same frames
   with the back layer from scratch, a drift with a depth change, a static scene, and cold
   single-frame designs; the front QP warm-started from the previous frame's whole ADMM state
   (the default) beside the heights alone (the drift and the static scene); each frame's stages
   timed, the incremental back layers' distance to the from-scratch ones (and their largest
   slope), and a profile of the back layer from scratch and incremental (what bounds the
   rate). Target: >= 10 frames/s.

Wall-clock rates depend on what else runs on the machine: the load average is printed, and for
the bas-relief paths the CPU seconds per frame beside it (``time.process_time``, all threads),
which depend on it far less.

    python benchmarks/bench_sequence.py [--frames 60] [--alg1-frames 4] [--skip-bas-relief]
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
from passive3d.design.algorithm1 import front_problem
from passive3d.design.backlayer import BackLayerCache, design_back_layer
from passive3d.design.qp import solve, solve_coarse_to_fine
from passive3d.dynamic import Motion, Pose, design_sequence, scene_sequence
from passive3d.dynamic.sequence import carried_state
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


def _alg1_rows(seq, geom, shape, warm, carry, incremental):
    """One row per frame: (wall s, CPU s, problem s, front QP s, back layer s, QP iterations, repeated)."""
    rows, designs = [], []
    frames = design_sequence(seq, geom, "algorithm1", warm_start=warm, front_shape=shape, carry=carry,
                             incremental=incremental)
    prev = None
    while True:
        c0 = time.process_time()
        fd = next(frames, None)
        cpu = time.process_time() - c0
        if fd is None:
            return rows, designs
        t = fd.design.provenance["timings_s"]
        repeated = prev is not None and fd.design.back.height is prev.back.height
        rows.append((fd.seconds, cpu, t["problem_s"], t["front_qp_s"], t["back_layer_s"],
                     fd.front.iterations, repeated))
        designs.append(fd.design)
        prev = fd.design


def _print_rows(label, rows, warm):
    # frame 0 of a warm run is cold (nothing to start from): rate over the warm frames
    body = rows[1:] if warm and len(rows) > 1 else rows
    lat_a = np.asarray([r[0] for r in body])
    cpu = np.median([r[1] for r in body])
    if all(r[6] for r in body):
        print(f"  {label:46s} every frame repeats the first: latency median {np.median(lat_a) * 1e6:6.1f} us, "
              f"CPU {cpu * 1e6:6.1f} us/frame")
        return len(lat_a) / lat_a.sum()
    print(f"  {label:46s} {len(lat_a) / lat_a.sum():7.2f} frames/s, latency median {np.median(lat_a) * 1e3:8.1f} ms, "
          f"CPU {cpu * 1e3:7.1f} ms/frame (all threads)")
    for name, k in (("problem", 2), ("front QP", 3), ("back layer", 4)):
        print(f"      {name:11s} median {np.median([r[k] for r in body]) * 1e3:8.1f} ms")
    print(f"      QP iterations per frame: {[r[5] for r in rows]}")
    return len(lat_a) / lat_a.sum()


def _stage_profile(call) -> dict[str, tuple[float, int]]:
    """Cumulative CPU seconds (all threads) and calls of the back layer's functions and kernels in one call."""
    prof = cProfile.Profile(time.process_time)
    prof.enable()
    call()
    prof.disable()
    stats = pstats.Stats(prof)
    return {f"{k[2]} ({os.path.basename(k[0])})": (v[3], v[1]) for k, v in stats.stats.items()
            if "backlayer" in k[0] or "poisson" in k[0]}


def _stage_cpu(scene, geom, design, cache, workers):
    """CPU seconds (all threads) of the back layer's stages in one call, from the profile."""
    prof = _stage_profile(lambda: design_back_layer(scene, geom, design.front.height, design.front.grid,
                                                    cache=cache, workers=workers))
    keys = {"map": "_coarse_map", "slopes": "_back_slopes", "least squares": "least_squares_height",
            "refine": "refine_height", "enforce": "enforce_slope_bound", "report": "_window_report",
            "tiles": "changed_tiles", "total": "design_back_layer"}
    return {label: sum(v[0] for k, v in prof.items() if k.startswith(fn + " ")) for label, fn in keys.items()}


def back_layer_ab(scenes, designs, geom, repeats: int) -> None:
    """The back layer alone, from scratch and incremental, interleaved so that both see the same load.

    Two drift frames a and b: each repeat designs b from scratch, b refined from a, a from
    scratch, a refined from b (one cache going back and forth: every incremental call is a
    genuine refined frame of the drift). Minimum and median wall and CPU seconds, with all
    threads and with one (numba and the DCTs: the CPU seconds of one thread are the work
    itself, without the waits of parallel passes on a shared machine).
    """
    threads = numba.get_num_threads()
    for n in (threads, 1):
        numba.set_num_threads(n)
        workers = None if n == threads else 1
        cache = BackLayerCache()
        design_back_layer(scenes[0], geom, designs[0].front.height, designs[0].front.grid, cache=cache,
                          workers=workers)
        res = {"scratch": [], "incremental": []}
        for _ in range(repeats):
            for k in (1, 0):
                s, d = scenes[k], designs[k]
                for key, c in (("scratch", None), ("incremental", cache)):
                    t0, c0 = time.perf_counter(), time.process_time()
                    design_back_layer(s, geom, d.front.height, d.front.grid, cache=c, workers=workers)
                    res[key].append((time.perf_counter() - t0, time.process_time() - c0))
                    if key == "incremental":
                        assert cache.last["path"] == "refined", cache.last
        print(f"  back layer alone, {n} thread(s), drift frames 1-2 interleaved, {2 * repeats} calls each "
              "(wall / CPU of all threads):")
        for key, v in res.items():
            a = np.asarray(v)
            print(f"      {key:12s} min {a[:, 0].min() * 1e3:7.1f} / {a[:, 1].min() * 1e3:7.1f} ms, "
                  f"median {np.median(a[:, 0]) * 1e3:7.1f} / {np.median(a[:, 1]) * 1e3:7.1f} ms")
        # one more pair for the stages (the profile's own overhead is small beside 10-100 ms kernels)
        sc = _stage_cpu(scenes[1], geom, designs[1], None, workers)
        inc = _stage_cpu(scenes[1], geom, designs[1], cache, workers)  # the cache holds a: b is refined
        assert cache.last["path"] == "refined", cache.last
        print("      stages, CPU ms:  " + ", ".join(f"{k} {sc[k] * 1e3:.0f}/{inc[k] * 1e3:.0f}" for k in sc)
              + "  (scratch/incremental)")
    numba.set_num_threads(threads)


def front_qp_ab(scenes, geom, shape, repeats: int) -> None:
    """The front QP alone, warm-started from the previous frame's whole state or its heights, interleaved.

    Frame 1 of the drift from frame 0's solution, and frame 0 from its own (a static
    scene); every start solved ``repeats`` times in turn, so all see the same load.
    """
    probs = [front_problem(s, geom, shape, {})[0] for s in scenes[:2]]
    prev, _ = solve_coarse_to_fine(scenes[0], geom, probs[0])
    starts = {"state": prev, "heights": carried_state(prev, "heights")}
    res: dict = {}
    for _ in range(max(repeats, 1)):
        for case, prob in (("drift", probs[1]), ("static", probs[0])):
            for carry, warm in starts.items():
                t0 = time.perf_counter()
                sol = solve(prob, warm=warm)
                res.setdefault((case, carry), []).append((time.perf_counter() - t0, sol.iterations))
    print(f"  front QP alone, warm from frame 0, {max(repeats, 1)} interleaved solves each (wall, all threads):")
    for (case, carry), v in res.items():
        a = np.asarray(v)
        print(f"      {case:6s} from the {carry:7s} min {a[:, 0].min() * 1e3:7.1f} ms, "
              f"median {np.median(a[:, 0]) * 1e3:7.1f} ms, iterations {int(a[0, 1])}")


def algorithm1_sequence(frames: int, cold_frames: int, repeats: int = 3) -> None:
    scene, geom = gallery.load("step-edge-logos")
    # a drift at a fixed base depth and a drift with a depth change (the base depth moves)
    drift = Motion(((0.0, Pose()), (1.0, Pose(shift=(0.16e-3, 0.0)))))
    motion = Motion(((0.0, Pose()), (1.0, Pose(depth_offset=0.2e-3, shift=(0.16e-3, 0.0)))))
    drifting = list(scene_sequence(scene, drift, frames))
    scenes = list(scene_sequence(scene, motion, frames))
    static = [scene] * frames
    shape = (108, 192)
    ny, nx = geom.slm_shape
    print(f"Algorithm-1 sequence, front {shape[1]}x{shape[0]} nodes, back {nx}x{ny}:")
    print("  (back layer from scratch: incremental=False; incremental: BackLayerCache, refined heights)")
    fps, cpus, runs = {}, {}, {}
    for key, label, warm, carry, inc, seq in (
            ("scratch", "warm (state), drift, back from scratch", True, "state", False, drifting),
            ("heights", "warm (heights only), drift, back from scratch", True, "heights", False, drifting),
            ("inc", "warm (state), drift, back incremental", True, "state", True, drifting),
            ("depth", "warm (state), drift+depth, back from scratch", True, "state", False, scenes),
            ("depth_inc", "warm (state), drift+depth, back incremental", True, "state", True, scenes),
            ("static", "static scene, warm (state), back from scratch", True, "state", False, static),
            ("static_h", "static scene, warm (heights only), back from scratch", True, "heights", False, static),
            ("static_inc", "static scene, incremental", True, "state", True, static),
            ("cold", "cold, one frame at a time", False, "heights", False, scenes[:cold_frames])):
        rows, designs = _alg1_rows(seq, geom, shape, warm, carry, inc)
        fps[key] = _print_rows(label, rows, warm)
        cpus[key] = float(np.median([r[1] for r in (rows[1:] if warm else rows)]))
        runs[key] = designs
    print(f"  drift: {fps['inc']:.2f} frames/s incremental vs {fps['scratch']:.2f} from scratch "
          f"(CPU {cpus['inc'] * 1e3:.0f} vs {cpus['scratch'] * 1e3:.0f} ms/frame); drift+depth {fps['depth_inc']:.2f} "
          f"vs {fps['depth']:.2f} (CPU {cpus['depth_inc'] * 1e3:.0f} vs {cpus['depth'] * 1e3:.0f} ms); static scene: "
          f"frames repeat (CPU {cpus['static_inc'] * 1e6:.0f} us) vs {fps['static']:.2f} frames/s; "
          f"the warm start's state against the heights alone: drift {fps['scratch']:.2f} vs {fps['heights']:.2f}, "
          f"static {fps['static']:.2f} vs {fps['static_h']:.2f} frames/s")
    # the tolerance: incremental back layers against the from-scratch ones of the same front layers
    S = float(geom.slope_bound)
    for key, ref in (("inc", "scratch"), ("depth_inc", "depth")):
        for k in range(1, frames):
            a, b = runs[key][k], runs[ref][k]
            same_front = np.array_equal(a.front.height, b.front.height)
            change = np.abs(b.back.height - runs[ref][k - 1].back.height).max()
            diff = np.abs(a.back.height - b.back.height).max()
            dy, dx = a.back.grid.pitch
            smax = max(np.abs(np.diff(a.back.height, axis=1)).max() / dx,
                       np.abs(np.diff(a.back.height, axis=0)).max() / dy)
            print(f"      {key} frame {k}: same front {same_front}, max|inc - scratch| {diff:.3g} m "
                  f"= {diff / change:.2e} of the frame's change ({change:.3g} m), max slope {smax / S:.5f} S_M, "
                  f"passes {a.params['back']['slope_bound_passes']} vs {b.params['back']['slope_bound_passes']}")
    front_qp_ab(drifting, geom, shape, 3 * repeats)
    back_layer_ab(drifting[1:3], runs["scratch"][1:3], geom, repeats)
    # where the back layer's time goes: a from-scratch call against an incremental one
    d0, d1 = runs["scratch"][1], runs["scratch"][2]
    cache = BackLayerCache()
    design_back_layer(drifting[1], geom, d0.front.height, d0.front.grid, cache=cache)
    scratch = _stage_profile(lambda: design_back_layer(drifting[2], geom, d1.front.height, d1.front.grid))
    inc = _stage_profile(lambda: design_back_layer(drifting[2], geom, d1.front.height, d1.front.grid,
                                                   cache=cache))
    print(f"  back-layer profile, drift frame 2 (cumulative CPU s, all threads; incremental path {cache.last['path']}, "
          f"changed tiles {cache.last['changed_tiles']:.2f}):")
    print(f"      {'from scratch':>12s} {'incremental':>12s}  function (calls scratch/incremental)")
    names = sorted(set(scratch) | set(inc), key=lambda n: -max(scratch.get(n, (0, 0))[0], inc.get(n, (0, 0))[0]))
    for n in names[:12]:
        a, b = scratch.get(n, (0.0, 0)), inc.get(n, (0.0, 0))
        print(f"      {a[0]:12.3f} {b[0]:12.3f}  {n} ({a[1]}/{b[1]})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--baseline-frames", type=int, default=8)
    ap.add_argument("--alg1-frames", type=int, default=4)
    ap.add_argument("--alg1-cold-frames", type=int, default=2)
    ap.add_argument("--skip-bas-relief", action="store_true", help="only the Algorithm-1 sequence")
    ap.add_argument("--back-repeats", type=int, default=3,
                    help="repeats of the interleaved back-layer comparison (4 calls each)")
    args = ap.parse_args()
    if args.alg1_frames < 3:
        ap.error("--alg1-frames must be at least 3 (the profile compares frame 2 with frame 1)")
    print(f"numba threads {numba.get_num_threads()}, cores {os.cpu_count()}, "
          f"load average {os.getloadavg()[0]:.1f}")
    if not args.skip_bas_relief:
        bas_relief(args.frames, args.baseline_frames)
    algorithm1_sequence(args.alg1_frames, args.alg1_cold_frames, args.back_repeats)
    print(f"load average at the end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
