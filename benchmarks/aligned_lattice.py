"""The display hit table's lattice against the back layer's cells: stripes and error against a Monte Carlo.

The display's hit table (``render.hittable``) samples the back layer's
slopes, which the renderers read bilinearly between the SLM cells' centres
(a piecewise-bilinear field, kinks on the lines through the centres). Three
lattices (:class:`passive3d.render.HitSampling`'s ``lattice``):

* ``free``: spacing ``back dot / per_dot`` from the back grid's origin, minmod
  differences (the table's step beats against the cells);
* ``nodes``: spacing ``p / k`` (``p`` the cell pitch, ``k`` the smallest whole
  number at least as fine as ``back dot / per_dot``), samples on the cell
  centres (every kink on a node), minmod;
* ``cells``: the same spacing, samples between the centres (every kink on a
  table cell's edge), differences the exact gradient of the bilinear field.

Part 1 (``torn_stripes.py``'s measure): step-edge-logos at the mirror pair,
the smooth and the torn design; per plateau the row profile's std (display
over target, high-passed) for each lattice and for a brute-force Monte Carlo
of the same pixels (its Poisson std beside it), and each image's rel. L1
against the Monte Carlo. Part 2 (``synthetic_lobes.py``'s measure): a crop
of synthetic-tilt's display at its three pairs, rel. L1 of each lattice
against a per-pixel Monte Carlo (its binomial noise floor beside it). Part 3:
the table's cell count and one full display image's time
(:func:`passive3d.render.hitplane.fast_image`, warm, same process) per lattice.
``--parts checker``: the folded checker of tests/test_render_fast.py, the
cells lattice at k = 1 with its exact gradient and with minmod differences
instead, and the free lattice, each against the cells lattice at k = 3.

    PYTHONPATH=src python benchmarks/aligned_lattice.py [--rays 2e7] [--crop 8] [--crop-rays 40000]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import synthetic_lobes as sl  # noqa: E402
import torn_stripes as ts  # noqa: E402

from passive3d.design.methods import get_method  # noqa: E402
from passive3d.experiments import Context, render  # noqa: E402
from passive3d.grid import Grid  # noqa: E402
from passive3d.metrics import rel_l1  # noqa: E402
from passive3d.render import CollimatedLight, HitSampling, OrthographicCamera, Sampling, image  # noqa: E402
from passive3d.render.hitplane import fast_image, hit_table  # noqa: E402
from passive3d.scene import gallery  # noqa: E402

#: (label, per_dot, lattice)
LATTICES = [("free 8/dot", 8, "free"), ("free 16/dot", 16, "free"), ("nodes k=1", 8, "nodes"),
            ("cells k=1", 8, "cells"), ("cells k=2", 16, "cells")]


def log(msg: str, t0: float) -> None:
    print(f"[{time.perf_counter() - t0:7.1f} s] {msg}", flush=True)


def stripes(args, t0: float) -> None:
    scene, geo = gallery.load("step-edge-logos")
    light, cam = CollimatedLight((0.0, 0.0)), OrthographicCamera((0.0, 0.0))
    ctx = Context(sampling=Sampling(2, 8))
    target = grid = parts = None
    for name, kw in (("smooth", {}), ("tear", {"tear": True})):
        d = get_method("refined")(scene, geo, **kw)
        if target is None:
            tg = render(d, light, cam, "target", ctx)
            target, grid = tg.values, tg.grid
            parts = ts.plateaus(d, grid)
        ests = {lab: image(d, light, cam, side="display", estimator="hitplane",
                           hit_sampling=HitSampling(p, lattice=lat)).values for lab, p, lat in LATTICES}
        mc, counts = ts.monte_carlo_image(d, light, cam, grid, int(args.rays))
        log(f"step-edge-logos, {name}: images and Monte Carlo ({args.rays:.0e} rays)", t0)
        for pname, (rows, cols, _) in parts.items():
            pm = ts.profile(mc, target, rows, cols)
            pois = float(np.sqrt(np.mean(1.0 / counts[rows, cols].sum(axis=1)) * (1 - 1 / ts.HIGH_PASS)))
            print(f"  {pname}: Monte Carlo row std {pm.std():.4f} (Poisson {pois:.4f})")
            for lab, v in ests.items():
                p = ts.profile(v, target, rows, cols)
                sub = (slice(rows.start, rows.stop), cols)
                print(f"    {lab:12s} row std {p.std():.4f}  rel. L1 vs MC {rel_l1(v[sub], mc[sub]):.4f}  "
                      f"row-profile diff std vs MC {(p - pm).std():.4f}")


def crops(args, t0: float) -> None:
    scene, geo = gallery.load("synthetic-tilt")
    design = get_method("refined")(scene, geo)
    om = geo.angular_range
    g = scene.dot_grid
    r0, c0 = (g.ny - args.crop) // 2, (g.nx - args.crop) // 2
    crop = Grid((args.crop, args.crop), g.pitch, (g.origin[0] + r0 * g.pitch[0], g.origin[1] + c0 * g.pitch[1]))
    for k, (name, (lf, vf)) in enumerate(sl.PAIRS.items()):
        light = CollimatedLight((lf[0] * om, lf[1] * om))
        cam = OrthographicCamera((vf[0] * om, vf[1] * om))
        md = sl.monte_carlo(design, "display", light, cam, crop, args.crop_rays, seed=200 + k)
        line = [f"synthetic-tilt {name}: MC floor {sl.noise_floor(md, args.crop_rays):.3f}"]
        for lab, p, lat in LATTICES:
            v = image(design, light, cam, side="display", estimator="hitplane", grid=crop,
                      hit_sampling=HitSampling(p, lattice=lat)).values
            line.append(f"{lab} {rel_l1(v, md):.3f}")
        log(", ".join(line), t0)


def checker(t0: float) -> None:
    """tests/test_render_fast.py's folded checker: the cells lattice with its exact gradient or with minmod."""
    import dataclasses

    from passive3d.brdf import isotropic
    from passive3d.design.algorithm1 import algorithm1
    from passive3d.geometry import DisplayGeometry
    from passive3d.render import hittable
    from passive3d.scene import make_scene

    geo = DisplayGeometry(layer_distance=20e-3, slm_shape=(900, 900), slm_pitch=10e-6,
                          angular_range=0.2, slope_bound_override=0.25)
    grid = Grid.centered((60, 60), 0.05e-3)
    dots = np.indices((30, 30)).sum(axis=0) % 2
    sc = make_scene("checker", np.full(grid.shape, 15e-3), grid, dots, (isotropic(0.2), isotropic(0.05)), 0.1e-3)
    design = algorithm1(sc, geo, front_shape=(45, 45))
    cam = OrthographicCamera((0.06, 0.0))
    tab = hit_table(design, "display", sc.dot_grid, 0.2, HitSampling(8, lattice="cells"))
    d2 = np.empty_like(tab.diff)
    hittable._differences(tab.mx, tab.my, tab.alive, d2, 0, 0, 0)
    variants = {"cells k=1, exact gradient": {"table": tab},
                "cells k=1, minmod": {"table": dataclasses.replace(tab, diff=d2)},
                "free 8/dot": {"sampling": HitSampling(8, lattice="free")}}
    for light in (-0.02, 0.06):
        lit = CollimatedLight((light, 0.0))
        ref = fast_image(design, lit, cam, grid=sc.dot_grid, sampling=HitSampling(24, lattice="cells")).values
        for lab, kw in variants.items():
            v = fast_image(design, lit, cam, grid=sc.dot_grid, **kw).values
            log(f"folded checker, light {light}: {lab}: rel. L1 vs cells k=3 {rel_l1(v, ref):.4f}", t0)


def cost(t0: float) -> None:
    scene, geo = gallery.load("step-edge-logos")
    d = get_method("refined")(scene, geo)
    light, cam = CollimatedLight((0.0, 0.0)), OrthographicCamera((0.0, 0.0))
    grid = scene.dot_grid
    tan = max(cam.radius, 0.05)
    fast_image(d, light, cam, grid=grid, table=hit_table(d, "display", grid, tan, HitSampling(8)))  # compile
    for lab, p, lat in LATTICES:
        s = HitSampling(p, lattice=lat)
        tab = hit_table(d, "display", grid, tan, s)
        t = time.perf_counter()
        fast_image(d, light, cam, grid=grid, table=tab)
        first = time.perf_counter() - t
        nxt = []
        for lx in (0.01, 0.02):  # kept camera weights: the viewer's next light
            t = time.perf_counter()
            fast_image(d, CollimatedLight((lx, 0.0)), cam, grid=grid, table=tab)
            nxt.append(time.perf_counter() - t)
        log(f"step-edge-logos display, {lab}: table {tab.mx.shape[0]} x {tab.mx.shape[1]} = "
            f"{tab.mx.size / 1e6:.2f} M cells (h = {tab.spacing * 1e6:.2f} um, built in {tab.seconds:.2f} s); "
            f"image {first:.2f} s, next light {min(nxt):.2f} s (best of 2)", t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rays", type=float, default=2e7, help="Monte Carlo rays per step-edge-logos design")
    ap.add_argument("--crop", type=int, default=8, help="pixels per side of the synthetic-tilt crop")
    ap.add_argument("--crop-rays", type=int, default=40_000, help="Monte Carlo rays per crop pixel")
    ap.add_argument("--parts", nargs="*", default=["stripes", "crops", "cost"],
                    choices=["stripes", "crops", "cost", "checker"])
    args = ap.parse_args()
    t0 = time.perf_counter()
    for part in args.parts:
        {"stripes": lambda: stripes(args, t0), "crops": lambda: crops(args, t0), "cost": lambda: cost(t0),
         "checker": lambda: checker(t0)}[part]()


if __name__ == "__main__":
    main()
