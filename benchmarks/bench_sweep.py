"""Sweeps on Dask against the serial loop, in the same run: frames, previews, renders, report, evaluations.

1. Frames: the gallery rabbit in motion, each frame designed by Claim 1 and encoded to both
   SLM layers at 1920 x 1080 (:func:`passive3d.sweep.sweep_sequence`).
2. Animation: the same frames with their preview images rendered on the worker that designed
   them (:func:`passive3d.sweep.sweep_animation`, what ``passive3d animate --workers`` runs),
   with and without the phase stacks (without: the ~17 MB of wrapped phases per frame stay on
   the worker).
3. Renders: the rabbit's display under lights x views (:func:`passive3d.sweep.sweep_renders`,
   hit-plane estimator).
4. Report: sections of the quick report as tasks (:func:`passive3d.report.run_report`).
5. Real depth: scene x method units of ``benchmarks/eval_real_depth.py`` on a reduced grid
   (``--eval-scenes``; one light and view, one wave light at 4 directions, the planes).
6. Wave judge: the scene grids of ``benchmarks/judge_wave.py`` (``--judge-scenes``, 4 directions:
   each scene designed as a task, then per light its wave images and per pair its target and
   geometric display as tasks); and the whole judge (:func:`judge_wave.judge`: the grids, then the
   study phase's pairs as tasks: the kink variant where a scene has one, the moire check at 4x the
   directions, the realism variants on ``--judge-realism`` of them, a spectrum's lines each a task;
   its file set built, not written). ``--skip judge-studies`` leaves the second out.

Serial: this process (numba on every core). Dask: a local cluster of ``--workers`` single-threaded
worker processes, started and warmed (kernels loaded) before the clock starts. The results are
checked equal (grey frames, phase stacks, images and numbers, bit for bit). Prints seconds, the
speed-up and the megabytes each task sends back.

    python benchmarks/bench_sweep.py [--workers 2] [--frames 8] [--skip eval judge]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import pickle
import re
import sys
import time
from pathlib import Path

import numba
import numpy as np

from passive3d.design import claim1
from passive3d.dynamic import Motion, Pose
from passive3d.dynamic.preview import light_path
from passive3d.report import run_report
from passive3d.scene import gallery
from passive3d.sweep import dask_client, sweep_animation, sweep_renders, sweep_sequence

CASES = ("frames", "animation", "renders", "report", "eval", "judge", "judge-studies")
REPORT_SECTIONS = ("claim2", "fig5", "fig16", "fig3")


def bench(name: str):
    """A sibling benchmark script as a module (its task functions travel to the workers by value)."""
    spec = importlib.util.spec_from_file_location(name, Path(__file__).with_name(f"{name}.py"))
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def mb(obj) -> float:
    """Pickled size (MB)."""
    return len(pickle.dumps(obj, protocol=5)) / 1e6


def same(a, b) -> bool:
    """Nested results equal: arrays bit for bit (NaN where NaN), the rest ==; keys named *seconds*/*_s skipped."""
    if isinstance(a, dict):
        return set(a) == set(b) and all(same(a[k], b[k]) for k in a
                                        if not (isinstance(k, str) and ("seconds" in k or k.endswith("_s"))))
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=a.dtype.kind == "f"))
    if isinstance(a, float) and np.isnan(a):
        return isinstance(b, float) and np.isnan(b)
    return a == b


def untimed(text) -> str:
    """A report number with its timings ("1.2 s") masked."""
    return re.sub(r"\d+(\.\d+)? s\b", "<t> s", str(text))


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--frames", type=int, default=8)
    ap.add_argument("--lights", type=int, default=4)
    ap.add_argument("--views", type=int, default=2)
    ap.add_argument("--eval-scenes", nargs="*", default=["bunny-front", "step-edge-logos"])
    ap.add_argument("--judge-scenes", nargs="*", default=["bunny-front", "step-edge-mirror"])
    ap.add_argument("--judge-realism", type=int, default=3,
                    help="realism variants of the whole judge's study phase (of 10; 0: none)")
    ap.add_argument("--skip", nargs="*", default=[], choices=CASES)
    args = ap.parse_args()
    run = [c for c in CASES if c not in args.skip]
    scene, geom = gallery.load("bunny-front")
    poses = Motion(((0.0, Pose(amplitude=0.2)), (1.0, Pose(shift=(0.5e-3, 0.0))))).poses(args.frames)
    lpath = light_path(args.frames, 0.01)
    design = claim1(scene, geom)
    lights = [(float(v), 0.0) for v in np.linspace(-0.012, 0.012, args.lights)]
    views = [(float(v), 0.0) for v in np.linspace(0.0, 0.006, args.views)]
    ev, jw = bench("eval_real_depth"), bench("judge_wave")
    eval_args = argparse.Namespace(quick=False, lights=1, views=1, wave_lights=1, wave_directions=4, lobe_rows=9)
    eval_units = [(n, "claim1" if n in ev.BAS_RELIEF else "refined") for n in args.eval_scenes]
    judge_units = [(n, "") for n in args.judge_scenes]
    # the first variants of the realism study (each against the default frames)
    realism_labels = tuple(v[0] for v in jw.realism_variants(jw.WaveSettings(), 0.5e-6)[:args.judge_realism])
    print(f"cores {os.cpu_count()}, numba threads (serial) {numba.get_num_threads()}, "
          f"load average {os.getloadavg()[0]:.1f}; cases {', '.join(run)}")

    def cases(client):
        """Every case's callable on ``client`` (None: serially)."""
        return {
            "frames": lambda: sweep_sequence(scene, geom, poses, "claim1", 60.0, client=client),
            "animation": lambda: sweep_animation(scene, geom, poses, lpath, "claim1", 60.0, client=client),
            "animation, no phase stack": lambda: sweep_animation(scene, geom, poses, lpath, "claim1", 60.0,
                                                                 client=client, phase_stack=False),
            "renders": lambda: sweep_renders(design, lights, views, client=client, estimator="hitplane"),
            "report": lambda: {k: (o.status, {n: untimed(v) for n, v in o.figure.numbers.items()} if o.figure
                                   else o.reason)
                               for k, o in zip(REPORT_SECTIONS, run_report(REPORT_SECTIONS, True,
                                                                           client=client).outcomes)},
            "eval": lambda: ev.evaluate_all(eval_units, eval_args, client),
            "judge": lambda: jw.simulate_all(judge_units, 4, 4, client, None if client else {}),
            "judge-studies": lambda: jw.judge({n: n for n in args.judge_scenes}, 4, 4, client,
                                              realism_labels=realism_labels),
        }

    labels = {"frames": f"frames ({args.frames} at 1920x1080, Claim 1 + both layers encoded)",
              "animation": f"animation ({args.frames} frames + preview images)",
              "animation, no phase stack": f"animation ({args.frames} frames + preview, no phase stack)",
              "renders": f"renders ({args.lights} lights x {args.views} views, hit plane)",
              "report": f"report (quick sections {', '.join(REPORT_SECTIONS)})",
              "eval": f"real depth ({len(eval_units)} scene x method units: {', '.join(m for m, _ in eval_units)})",
              "judge": f"wave judge ({len(judge_units)} scene grids, 3 x 3 pairs, 4 directions; per grid 1 design, "
                       "3 light and 9 pair tasks; back per task: on average)",
              "judge-studies": f"wave judge end to end ({len(judge_units)} scenes + studies, {args.judge_realism} "
                               "realism variants)"}
    keys = [k for k in labels if k.split(",")[0] in run]
    # compile / load kernels in this process
    sweep_sequence(scene, geom, poses[:1], "claim1", 60.0)
    sweep_renders(design, lights[:1], views[:1], estimator="hitplane")
    serial, t_ser = {}, {}
    for k in keys:
        serial[k], t_ser[k] = timed(cases(None)[k])
        print(f"  serial {k}: {t_ser[k]:.2f} s", flush=True)
    with dask_client(args.workers) as client:
        sweep_sequence(scene, geom, poses[:args.workers], "claim1", 60.0, client=client)  # warm the workers
        sweep_renders(design, lights[:args.workers], views[:1], client=client, estimator="hitplane")
        par, t_par = {}, {}
        for k in keys:
            par[k], t_par[k] = timed(cases(client)[k])
    print()
    for k in keys:
        s, p = serial[k], par[k]
        if k == "frames":
            eq = all(a[0][n] == b[0][n] for a, b in zip(s, p) for n in a[0] if n.endswith(".png")) and same(
                [a[2] for a in s], [b[2] for b in p])
            per = mb(s[0])
        elif k.startswith("animation"):
            eq = all(a[0][n] == b[0][n] for a, b in zip(s[0], p[0]) for n in a[0] if n.endswith(".png")) and same(
                [a[2] for a in s[0]], [b[2] for b in p[0]]) and same(s[1], p[1])
            per = mb((s[0][0], s[1][0]))
        elif k == "eval":
            eq = same(s, p)
            per = mb(s[0])
        elif k == "judge":
            eq = same(s, p)
            rows = next(iter(s.values()))[0]  # a grid: one task per light and one per pair, on average
            per = mb(next(iter(s.values()))) / (len(rows) + len({r["light"] for r in rows}))
        elif k == "judge-studies":
            (rs, fs), (rp, fp) = s, p
            eq = same(rs, rp) and set(fs) == set(fp) and all(fs[n] == fp[n] for n in fs if n.endswith(".png"))
            per = None  # grid tasks as "judge"; a study pair sends one image
        elif k == "report":
            eq = same(s, p)
            per = None  # a section sends its result, caption, numbers and PNG: not measured here
        else:
            eq = same(s, p)
            per = mb(s) / (s.shape[0] * s.shape[1])
        back = "" if per is None else f", {per:.2f} MB back per task"
        print(f"{labels[k]}: serial {t_ser[k]:7.2f} s, Dask {args.workers} workers {t_par[k]:7.2f} s, "
              f"speed-up {t_ser[k] / t_par[k]:4.2f}x, equal {eq}{back}")
    print(f"load average at the end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
