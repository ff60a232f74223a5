"""The viewer's converged pair: cold and warm target + display, new path beside the old one.

Run: ``python benchmarks/bench_viewer_pair.py [--designs NAME ...] [--reps N]``.

The converged pair is what the viewer shows once the pointer is released:
``LiveRenderer.render(side, light, camera, "paraxial", "fine")`` for the
target and the display, i.e. ``render.image(..., estimator="auto")`` from the
renderer's own ``HitCache``. *Cold*: a fresh renderer (its hit tables built
in the call; the compiled kernels already loaded by a warm-up on a 4 x 4
grid, whose time is printed apart). *Warm*: the same renderer under another
light (tables kept, only the per-image gathers run).

Designs: the gallery's ``synthetic-step`` and ``step-edge-logos`` by
Algorithm 1 and ``bunny-behind`` by Claim 1 (folded bumps), each on its
viewer grid (one pixel per dot). *Old path*: the front layer's coarse copy
checked by interpolating the whole layer with numpy
(``coarse_front(..., engine="numpy")``), the viewer's fit check
(``HitCache.keeps``) sizing a table with both layers packed, and every
display image integrated over all its cells (no camera weights kept,
``CAMERA_SUMS_KEPT = 0``); *new path*: the compiled scan that stops at the
first miss (the same copy, to the bit), the size from the front layer
alone, and the warm pair's display integrating only the cells that can
reach the new light under the camera weights the cold pair kept. The
images are the same (values bit-equal, checked here). Old and new
alternate in the same run.

Each line splits a side's time into the hit table's build, the per-image
kernel (the gather over hit samples) and the rest (Python around them). The
machine may be shared and loaded; compare old and new in the same run.
"""

from __future__ import annotations

import argparse
import os
import time
from contextlib import contextmanager
from functools import partial

import numpy as np

from passive3d.design.methods import get_method
from passive3d.grid import Grid
from passive3d.render import CollimatedLight, OrthographicCamera, hitimage, hitplane, hittable
from passive3d.scene.gallery import load
from passive3d.viewer.live import LiveRenderer

DESIGNS = {"synthetic-step": "algorithm1", "step-edge-logos": "algorithm1", "bunny-behind": "claim1"}
COLD_LIGHT = CollimatedLight((0.01, 0.004))
WARM_LIGHT = CollimatedLight((-0.02, 0.01))
CAMERA = OrthographicCamera((0.0, 0.0))


def packed_nbytes(obj, side, grid, max_tangent, sampling=None) -> int:
    """``hit_table_nbytes`` as it was: the table's lattice found with both layers packed."""
    ty, tx, *_ = hittable._lattice(obj, side, grid, max_tangent, sampling or hittable.HitSampling(), pack=True)
    return int(ty.size) * int(tx.size) * (2 * 8 + 1 + 4 * 8 + (8 if side == "target" else 0))


@contextmanager
def old_path():
    """The path before: the front copy checked by numpy over the whole layer, the fit check packing both layers."""
    new, nbytes, kept = hittable.coarse_front, hitimage.hit_table_nbytes, hitplane.CAMERA_SUMS_KEPT
    hittable.coarse_front = partial(new, engine="numpy")
    hitimage.hit_table_nbytes = packed_nbytes
    hitplane.CAMERA_SUMS_KEPT = 0
    try:
        yield
    finally:
        hittable.coarse_front, hitimage.hit_table_nbytes, hitplane.CAMERA_SUMS_KEPT = new, nbytes, kept


def pair(renderer: LiveRenderer, light) -> tuple[float, dict, dict]:
    """Wall time of one converged pair, each side's (table, kernel, rest) seconds, and its images."""
    parts, images = {}, {}
    t_pair = time.perf_counter()
    for side in ("target", "display"):
        t0 = time.perf_counter()
        im = renderer.render(side, light, CAMERA, "paraxial", "fine")
        wall = time.perf_counter() - t0
        parts[side] = (im.trace_seconds, im.shade_seconds, wall - im.trace_seconds - im.shade_seconds)
        images[side] = im
    return time.perf_counter() - t_pair, parts, images


def fmt(parts: dict) -> str:
    return "  ".join(f"{s} table {t:5.2f} kernel {k:5.2f} rest {r:4.2f}" for s, (t, k, r) in parts.items())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", nargs="+", choices=sorted(DESIGNS), default=list(DESIGNS))
    ap.add_argument("--reps", type=int, default=1, help="old/new alternations per design")
    args = ap.parse_args()
    print(f"viewer converged pair (machine may be shared: {os.cpu_count()} CPUs visible, "
          f"load average {os.getloadavg()[0]:.1f})")
    for name in args.designs:
        t0 = time.perf_counter()
        scene, geometry = load(name)
        design = get_method(DESIGNS[name])(scene, geometry)
        print(f"\n{name} ({DESIGNS[name]}, {design.bump_profile} bumps), designed in "
              f"{time.perf_counter() - t0:.1f} s")
        t0 = time.perf_counter()
        tiny = LiveRenderer(design, grid=Grid((4, 4), (80e-6, 80e-6), (0.0, 0.0)))
        pair(tiny, COLD_LIGHT)
        pair(tiny, WARM_LIGHT)
        print(f"  kernel load + 4 x 4 warm-up pairs (cold, warm): {time.perf_counter() - t0:.2f} s")
        results = {"old": [], "new": []}
        for _ in range(args.reps):
            for path in ("old", "new"):
                with old_path() if path == "old" else _nothing():
                    r = LiveRenderer(design)
                    cold, pc, ic = pair(r, COLD_LIGHT)
                    warm, pw, iw = pair(r, WARM_LIGHT)
                results[path].append((cold, warm, ic, iw))
                print(f"  {path} cold pair {cold:6.2f} s: {fmt(pc)}")
                print(f"  {path} warm pair {warm:6.2f} s: {fmt(pw)}")
        g = r.grid
        same = all(np.array_equal(a[k][s].values, b[k][s].values)
                   for a, b in zip(results["old"], results["new"]) for k in (2, 3) for s in ("target", "display"))
        # the missed fraction of a warm display is W - lost - hit, to round-off
        missed = max(float(np.abs(a[k]["display"].missed - b[k]["display"].missed).max())
                     for a, b in zip(results["old"], results["new"]) for k in (2, 3))
        med = {p: (np.median([x[0] for x in v]), np.median([x[1] for x in v])) for p, v in results.items()}
        print(f"  {g.nx} x {g.ny} pixels; median cold pair old {med['old'][0]:.2f} s / new {med['new'][0]:.2f} s, "
              f"warm old {med['old'][1]:.2f} s / new {med['new'][1]:.2f} s; images bit-equal: {same} "
              f"(missed fractions within {missed:.1e})")


@contextmanager
def _nothing():
    yield


if __name__ == "__main__":
    main()
