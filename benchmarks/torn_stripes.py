"""The horizontal stripes of the torn front layer's images: where they come from.

The torn design (``refined(..., tear=True)``) gives dot images on the back
layer of D/z of a dot in y as in x (10.29 / 9.72 SLM cells of 8 um on
step-edge-logos' two plateaus, against 10.12 / 9.88 in y for the smooth
design), and its geometric images show horizontal stripes. Two sampling beats
can make them, and they predict different periods:

* **the SLM cells** (the back layer's folded bumps read on its cells: the
  phase of each dot image on the cells drifts by the fractional part of its
  width in cells per dot): ``|N - round(N)|`` cycles per dot, N the dot image
  in cells (from the mapping's Jacobian on each plateau);
* **the hit-plane estimator's table** (``render.hittable``: the display's hit
  samples on a lattice of ``h = dot (D / c) / per_dot`` on the back layer, not
  aligned with the dot images): ``|M - round(M)|`` cycles per dot with ``M =
  N p / h`` samples per dot image.

Per design (the smooth default and the tear; ``--snap``: both again with
the back layer's kinks snapped onto cell edges, ``snap_kinks=True``) at one
lit pair, the script renders the target and the display by the hit-plane
estimator at each ``--per-dot`` (changes the table's beat, not the cells'),
and by a brute-force Monte Carlo of the same pixels (rays uniform over the
window and the light's disc, traced paraxially through the two sampled layers
with the torn front read one-sided, binned by exit pixel if their exit
tangent lies in the camera's pupil; no table, so only the cells' beat can
show). For each plateau it takes the row profile (row means of the display
over the target's), high-passed by a 9-row running mean, its standard
deviation and the amplitude of its spectrum at each predicted beat.

    PYTHONPATH=src python benchmarks/torn_stripes.py -o out/torn-stripes [--snap] [--rays 1e8]
    PYTHONPATH=src python benchmarks/torn_stripes.py --saved out/real-depth --methods refined refined:tear=1

(the second reads the geometric and wave images of a saved ``eval_real_depth.py`` run's first pair)

(~1 min per design for the designs and hit-plane images; the Monte Carlo
~1.5 s per million rays and design on the shared 2-core machine.)
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from passive3d.design.backlayer import inverse_map
from passive3d.design.methods import get_method
from passive3d.experiments import Context, render
from passive3d.grid import Grid
from passive3d.io import atomic_write_set, figure_bytes
from passive3d.optics.paraxial import Rays, sampled_surface, trace_display
from passive3d.render import CollimatedLight, HitSampling, OrthographicCamera, Sampling, image
from passive3d.scene import gallery

#: rows (pixels) of the running mean the row profiles are high-passed by
HIGH_PASS = 9
#: pixels left out along the image border and beside the step
INSET = 5
#: half-width (cycles per dot) of the spectral band read at each predicted beat
BAND = 0.02
#: rays per traced chunk of the Monte Carlo
CHUNK = 2_000_000


def monte_carlo_image(design, light, cam, grid, n: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """The display's image on ``grid`` by brute force: ``(values, seen counts)`` (module docstring).

    A unit-radiance light disc of radius r_l sent into a pupil of radius r_c
    gives ``(r_l / r_c)^2`` times the share of the rays entering a pixel's
    area that leave it inside the pupil (the renderer's normalisation).
    """
    scene, geo = design.scene, design.geometry
    rng = np.random.default_rng(seed)
    zmax = scene.depth_range[1]
    m = 2.0 * zmax * (geo.angular_range + light.radius)
    x0, x1 = grid.x[0] - grid.pitch[1] / 2, grid.x[-1] + grid.pitch[1] / 2
    y0, y1 = grid.y[0] - grid.pitch[0] / 2, grid.y[-1] + grid.pitch[0] / 2
    ex0, ex1, ey0, ey1 = x0 - m, x1 + m, y0 - m, y1 + m
    front = sampled_surface(design.front.height, design.front.grid, design.front.cuts)
    back = sampled_surface(design.back.height, design.back.grid)
    rl, rc = light.radius, cam.radius
    counts = np.zeros(grid.shape)
    done = 0
    while done < n:
        k = min(CHUNK, n - done)
        done += k
        ex, ey = rng.uniform(ex0, ex1, k), rng.uniform(ey0, ey1, k)
        rho = rl * np.sqrt(rng.uniform(0.0, 1.0, k))
        th = rng.uniform(0.0, 2 * np.pi, k)
        rays = Rays.make(ex, ey, -(light.direction[0] + rho * np.cos(th)),
                         -(light.direction[1] + rho * np.sin(th)))
        out = trace_display(front, back, geo.layer_distance, rays).out
        seen = out.alive & (np.hypot(out.ax - cam.direction[0], out.ay - cam.direction[1]) < rc)
        j = np.floor((out.x[seen] - x0) / grid.pitch[1]).astype(int)
        i = np.floor((out.y[seen] - y0) / grid.pitch[0]).astype(int)
        ok = (i >= 0) & (i < grid.ny) & (j >= 0) & (j < grid.nx)
        np.add.at(counts, (i[ok], j[ok]), 1.0)
    per_pixel = n * grid.pitch[0] * grid.pitch[1] / ((ex1 - ex0) * (ey1 - ey0))
    return counts / per_pixel * (rl * rl) / (rc * rc), counts


def plateaus(design, grid) -> dict[str, tuple[slice, slice, float]]:
    """``{name: (rows, cols, depth)}``: the image's columns over each plateau of the target, inset."""
    scene = design.scene
    z = scene.depth[scene.depth.shape[0] // 2]
    xs = scene.grid.x
    out = {}
    for name, level in (("near", z.min()), ("far", z.max())):
        on = xs[np.isclose(z, level)]
        cols = np.nonzero((grid.x >= on.min()) & (grid.x <= on.max()))[0]
        out[name] = (slice(INSET, grid.ny - INSET), slice(cols[0] + INSET, cols[-1] + 1 - INSET), float(level))
    return out


def cells_per_dot(design, depth: float, xc: float) -> tuple[float, float]:
    """The dot image in back-layer cells ``(N_x, N_y)`` at target point x = xc, median over y."""
    D = design.geometry.layer_distance
    bg = design.back.grid
    ys = np.linspace(*sorted(design.scene.footprint[2:]), 15)[1:-1]
    xb = np.full_like(ys, xc * D / depth)
    yb = ys * D / depth
    h = 1e-6
    args = (design.front.height, design.front.grid, D)
    X, Y = inverse_map(*args, xb, yb, cuts=design.front.cuts)
    X1, _ = inverse_map(*args, xb + h, yb, cuts=design.front.cuts)
    _, Y2 = inverse_map(*args, xb, yb + h, cuts=design.front.cuts)
    dot = design.scene.dot_size
    return (float(np.median(dot * h / ((X1 - X) * bg.pitch[1]))),
            float(np.median(dot * h / ((Y2 - Y) * bg.pitch[0]))))


def beat(n: float) -> float:
    """Cycles per dot of the beat of a pattern repeating every ``n`` samples against the samples."""
    return abs(n - round(n))


def profile(values: np.ndarray, target: np.ndarray, rows: slice, cols: slice) -> np.ndarray:
    """Row means of the display over the target's, high-passed by a :data:`HIGH_PASS`-row running mean."""
    p = values[rows, cols].mean(axis=1) / target[rows, cols].mean(axis=1)
    k = HIGH_PASS // 2
    return p[k:-k] - np.convolve(p, np.ones(HIGH_PASS) / HIGH_PASS, mode="valid")


def spectrum(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Amplitude spectrum (Hann window, zero-padded to 1024) of a profile: ``(cycles per dot, |F|)``."""
    f = np.fft.rfftfreq(1024)
    return f, np.abs(np.fft.rfft((p - p.mean()) * np.hanning(p.size), n=1024))


def band(f: np.ndarray, amp: np.ndarray, at: float) -> float:
    """Largest spectral amplitude within :data:`BAND` of ``at`` cycles per dot."""
    return float(amp[np.abs(f - at) <= BAND].max())


def saved(folder: str, scene_name: str, methods: list[str], beats: list[float]) -> None:
    """Row-profile stripes of the images a saved ``eval_real_depth.py`` run holds (its first pair).

    Prints, per method and plateau, the row std of the geometric and wave images and their spectral
    amplitude at ``beats`` (cycles per dot, one per plateau: near, far).
    """
    scene, _ = gallery.load(scene_name)

    class _Design:  # plateaus() reads the scene only
        pass

    stub = _Design()
    stub.scene = scene
    for m in methods:
        z = np.load(f"{folder}/{scene_name}-{m}.npz")
        gv = z["grid"]

        grid = Grid((int(gv[0]), int(gv[1])), (gv[2], gv[3]), (gv[4], gv[5]))
        target = z["target_0"]
        for (pname, (rows, cols, _)), b in zip(plateaus(stub, grid).items(), beats):
            line = []
            for est in ("geometric", "wave"):
                if f"{est}_0" not in z.files:
                    continue
                p = profile(z[f"{est}_0"], target, rows, cols)
                f, amp = spectrum(p)
                line.append(f"{est}: row std {p.std():.4f}, |F| at {b:.3f} {band(f, amp, b):.3f}")
            print(f"{m:32s} {pname}: " + "; ".join(line))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-o", "--out", default="out/torn-stripes")
    ap.add_argument("--scene", default="step-edge-logos")
    ap.add_argument("--light", type=float, nargs=2, default=(0.0, 0.0), help="light tangents, fractions of Omega_M")
    ap.add_argument("--view", type=float, nargs=2, default=(0.0, 0.0), help="view tangents, fractions of Omega_M")
    ap.add_argument("--per-dot", type=int, nargs="*", default=[8, 16], help="hit-plane samples per dot")
    ap.add_argument("--rays", type=float, default=1e8, help="Monte Carlo rays per design (0: none)")
    ap.add_argument("--snap", action="store_true", help="also both designs with snap_kinks=True")
    ap.add_argument("--saved", default=None, help="only read the first pair of a saved eval_real_depth.py run")
    ap.add_argument("--methods", nargs="*", default=["refined", "refined:tear=1"], help="with --saved")
    ap.add_argument("--beats", type=float, nargs=2, default=(0.301, 0.279),
                    help="with --saved: cycles per dot read on the near and far plateau (the tear's cell beats)")
    args = ap.parse_args()
    if args.saved:
        saved(args.saved, args.scene, args.methods, args.beats)
        return
    t0 = time.perf_counter()
    scene, geo = gallery.load(args.scene)
    om = geo.angular_range
    light = CollimatedLight((args.light[0] * om, args.light[1] * om))
    cam = OrthographicCamera((args.view[0] * om, args.view[1] * om))
    variants = [("smooth", {}), ("tear", {"tear": True})]
    if args.snap:
        variants += [("smooth, snapped", {"snap_kinks": True}), ("tear, snapped", {"tear": True, "snap_kinks": True})]
    ctx = Context(sampling=Sampling(2, 8))
    results, images = {}, {}
    target = grid = parts = None
    for name, kw in variants:
        d = get_method("refined")(scene, geo, **kw)
        if target is None:
            tg = render(d, light, cam, "target", ctx)
            target, grid = tg.values, tg.grid
            parts = plateaus(d, grid)
        res = {"options": kw, "plateaus": {}}
        ests = {f"hit plane {p}/dot": image(d, light, cam, side="display", estimator="hitplane",
                                            hit_sampling=HitSampling(p)).values for p in args.per_dot}
        counts = None
        if args.rays > 0:
            ests["Monte Carlo"], counts = monte_carlo_image(d, light, cam, grid, int(args.rays))
        c = d.base_depth
        back_dot = scene.dot_size * (geo.layer_distance / c if c else 1.0)
        for pname, (rows, cols, depth) in parts.items():
            nx, ny = cells_per_dot(d, depth, float(np.mean(grid.x[cols])))
            pr = {"depth_mm": depth * 1e3, "cells_per_dot": [nx, ny], "cell_beat_y": beat(ny),
                  "table_beat_y": {p: beat(ny * d.back.grid.pitch[0] / (back_dot / p)) for p in args.per_dot},
                  "estimators": {}}
            for ename, v in ests.items():
                p = profile(v, target, rows, cols)
                f, amp = spectrum(p)
                e = {"std": float(p.std()), "at_cell_beat": band(f, amp, pr["cell_beat_y"])}
                if ename.startswith("hit plane"):
                    e["at_table_beat"] = band(f, amp, pr["table_beat_y"][int(ename.split()[2].split("/")[0])])
                else:
                    # the Poisson noise of the row means (their high-pass keeps (1 - 1/HIGH_PASS) of it)
                    n_row = counts[rows, cols].sum(axis=1)
                    e["poisson_std"] = float(np.sqrt(np.mean(1.0 / n_row) * (1 - 1 / HIGH_PASS)))
                    e["at_table_beat"] = {p: band(f, amp, pr["table_beat_y"][p]) for p in args.per_dot}
                e["peak_cycles_per_dot"] = float(f[np.argmax(amp * (f > 0.05))])
                pr["estimators"][ename] = e
            res["plateaus"][pname] = pr
        res["images"] = {k: {"rel_l1": float(np.abs(v - target).sum() / np.abs(target).sum()),
                             "mean_ratio": float(v.mean() / target.mean())} for k, v in ests.items()}
        results[name] = res
        images[name] = ests
        print(f"[{time.perf_counter() - t0:6.1f} s] {name}: " + ", ".join(
            f"{k} rel L1 {v['rel_l1']:.4f}" for k, v in res["images"].items()), flush=True)
        for pname, pr in res["plateaus"].items():
            print(f"    {pname} ({pr['depth_mm']:.0f} mm): N = {pr['cells_per_dot'][0]:.3f} x "
                  f"{pr['cells_per_dot'][1]:.3f} cells; beat y: cells {pr['cell_beat_y']:.3f}, table "
                  + ", ".join(f"{p}/dot {b:.3f}" for p, b in pr["table_beat_y"].items()) + " cycles/dot")
            for ename, e in pr["estimators"].items():
                print(f"      {ename:16s} row std {e['std']:.4f}  peak {e['peak_cycles_per_dot']:.3f}/dot  "
                      f"|F| at cell beat {e['at_cell_beat']:.3f}  at table beat {e['at_table_beat']}"
                      + (f"  (Poisson std {e['poisson_std']:.4f})" if "poisson_std" in e else ""))
    fig = figure(target, grid, images, results, parts, light, cam, om)
    atomic_write_set(args.out, {"stripes.png": figure_bytes(fig, tight=True),
                                "stripes.json": json.dumps({"scene": args.scene, "light": light.direction,
                                                            "view": cam.direction, "rays": args.rays,
                                                            "results": results}, indent=1).encode()})
    print(f"[{time.perf_counter() - t0:6.1f} s] wrote {args.out}/stripes.png, stripes.json")


def figure(target, grid, images, results, parts, light, cam, om):
    """Images (target; each design by the first hit-plane sampling, and by the Monte Carlo), and per
    plateau the tear's row profiles and every design's spectra with the two predicted beats."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(images)
    ests = list(next(iter(images.values())))
    ncol = max(1 + len(names), 4)
    fig = plt.figure(figsize=(3.4 * ncol, 11.5), layout="constrained")
    gs = fig.add_gridspec(3, ncol)
    ext = np.array(grid.extent) * 1e3
    vmax = float(np.percentile(target, 99.5)) * 1.1
    panels = [(0, 0, "target", target)] + [(0, 1 + k, f"{n}: {ests[0]}", images[n][ests[0]])
                                            for k, n in enumerate(names)]
    if len(ests) > 1:
        panels += [(1, 1 + k, f"{n}: {ests[-1]}", images[n][ests[-1]]) for k, n in enumerate(names)]
    for r, c, title, v in panels:
        a = fig.add_subplot(gs[r, c])
        h = a.imshow(v, extent=ext, cmap="gray", vmin=0, vmax=vmax)
        a.set_title(title, fontsize=8)
        a.set_xlabel("x (mm)")
        a.set_ylabel("y (mm)")
        fig.colorbar(h, ax=a, shrink=0.8, label="image value")
    low = gs[2, :].subgridspec(1, 4)
    for k, (pname, (rows, cols, depth)) in enumerate(parts.items()):
        a = fig.add_subplot(low[0, 2 * k])
        s = fig.add_subplot(low[0, 2 * k + 1])
        y = grid.y[rows][HIGH_PASS // 2:-(HIGH_PASS // 2)] * 1e3
        for n in names:
            for e in ests:
                p = profile(images[n][e], target, rows, cols)
                if "tear" in n and e in (ests[0], ests[-1]):
                    a.plot(y, p, lw=0.9, label=f"{n}: {e}")
                f, amp = spectrum(p)
                s.plot(f, amp, lw=0.9, label=f"{n}: {e}")
        pr = results[names[-1]]["plateaus"][pname]
        s.axvline(pr["cell_beat_y"], color="k", ls=":", label=f"SLM-cell beat, tear ({pr['cell_beat_y']:.2f})")
        for pd, tb in pr["table_beat_y"].items():
            s.axvline(tb, color="r", ls="--", lw=0.8, label=f"hit-table beat, tear, {pd}/dot ({tb:.2f})")
        a.set_title(f"{pname} plateau ({depth * 1e3:.0f} mm): row profile, torn designs", fontsize=9)
        a.set_xlabel("y (mm)")
        a.set_ylabel("row mean display / target, high-passed")
        s.set_title(f"{pname} plateau: spectrum of the row profile", fontsize=9)
        s.set_xlabel("cycles per dot (dot = %.0f um)" % (grid.pitch[0] * 1e6))
        s.set_ylabel("amplitude (a.u.)")
        s.set_xlim(0, 0.5)
        a.legend(fontsize=6)
        s.legend(fontsize=6)
    fig.suptitle(f"Stripes of the torn layer: light {np.round(np.array(light.direction) / om, 2)} Ω_M, "
                 f"view {np.round(np.array(cam.direction) / om, 2)} Ω_M", fontsize=11)
    return fig


if __name__ == "__main__":
    main()
