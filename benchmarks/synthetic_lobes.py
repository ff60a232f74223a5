"""Where the synthetic real-depth scenes' image error comes from: judges, lobes and cells.

``benchmarks/eval_real_depth.py`` finds the synthetic scenes' displays far from their
targets (synthetic-tilt: rel. L1 median 0.37, worst 0.79 over 3 x 3 lights x 3 x 3 views).
This script takes a few lit pairs of one scene (default synthetic-tilt, designed by
``refined``) on a crop of its pixel grid (default 16 x 16 pixels at the centre) and
separates the causes:

1. **The judges.** Each estimator against an independent brute force on the same
   pixels: camera rays uniform over each pixel (z = 0) and over the camera's pupil, traced
   backward (paraxial rays are reversible) through the analytic target
   (``optics.paraxial.trace_target``) or the display's two sampled layers
   (``trace_display``: central-difference slopes, bilinear between cells); a pixel's
   value is the share of its rays whose incidence lies in the light's disc (1: a mirror
   sending the whole disc into the pupil). The target by the sampled reference at the
   evaluation's ``Sampling(2, 8)`` and at ``(8, 32)``; the display by the hit-plane
   estimator at its default 8 and at 16 samples per dot. The Monte Carlo's own noise
   floor (the rel. L1 its binomial noise alone gives) is printed beside.
2. **The display against the target, both by Monte Carlo** (no estimator involved), for
   the back layer as designed and for variants: the kink-restoration gain of the folded
   bumps (``design_back_layer(..., restore_peaks=)``, default 1/2) and the back layer's
   cell pitch (10 µm as the preset; 5 µm, the same front layer).
3. **The lobes.** For dots at the centre of a matte and of a glossy check (central
   view), where the light must be to light the pixel: the distribution of the traced
   rays' incidence tangents (98 % width, display / target) — a uniform lobe narrowed by
   the cells' reading of the folded bumps is too bright inside and too dim at its edge.
4. **The mechanism in 1D** (:func:`lobe_1d`, no lens, no Poisson solve): Claim 1's folded
   profile on cells ``δ`` dots wide (``folded_height_on_cells``, random cell phases), read
   as the renderers read a layer (central differences, linear between cells): the lobe's
   98 % width against the ideal ``1 - (1 - g) 2 δ`` (the kinks lowered by half a cell's slope
   change ``4 β δ``, restored at gain g) and its peak density (the pile-up just inside the
   edges, where the smoothed kink turns).

``--full`` instead renders the chosen pairs over the whole image (the hit plane at its
default 8 per dot against the reference target at (4, 16)) and prints where the error sits:
the share of it within one dot of a change of material along y and along x, and the rel. L1
and brightness away from every boundary (:func:`boundary_shares`).

Writes ``lobes.png`` (per pair: target | display | difference by Monte Carlo, the
edge pair for the design and the best variant; the lobe marginals), ``lobes.json``.

    PYTHONPATH=src python benchmarks/synthetic_lobes.py -o out/synthetic-lobes
        [--scene synthetic-tilt] [--gains 0.5 1] [--pitches 10 5] [--rays 200000]
    PYTHONPATH=src python benchmarks/synthetic_lobes.py --full --pairs mirror edge

(~20 min on 2 shared cores with the defaults: the Monte Carlo is ~50 s per display
and pair, ~100 s per target and pair.)
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from passive3d.design.backlayer import design_back_layer
from passive3d.design.basrelief import folded_height_on_cells
from passive3d.design.core import Layer
from passive3d.design.methods import get_method
from passive3d.grid import Grid
from passive3d.io import atomic_write_bytes, save_figure
from passive3d.metrics import rel_l1
from passive3d.optics.paraxial import Rays, sampled_surface, trace_display, trace_target
from passive3d.render import CollimatedLight, HitSampling, OrthographicCamera, Sampling, image
from passive3d.scene import gallery, target_surface

#: (light, view) as fractions of Ω_M: the mirror pair; a pair inside the glossy lobe
#: (h = (0.25, 0) Ω_M); the evaluation's worst pair of synthetic-tilt (light (0, -5.7°),
#: view (5.7°, 0): h_y = -0.05 = -β of the glossy lobe, its edge).
PAIRS = {"mirror": ((0.0, 0.0), (0.0, 0.0)), "inside": ((0.5, 0.0), (0.0, 0.0)),
         "edge": ((0.0, -0.5), (0.5, 0.0))}
#: Dots (row, col) at the centre of a glossy and of a matte check of the synthetic scenes' 10-dot checker.
LOBE_DOTS = {"glossy": (65, 55), "matte": (65, 65)}


def log(msg: str, t0: float) -> None:
    print(f"[{time.perf_counter() - t0:7.1f} s] {msg}", flush=True)


def tracer(design, side: str):
    """Rays at z = 0 -> the rays leaving the target or the display at z = 0."""
    if side == "target":
        surf = target_surface(design.scene)
        return lambda r: trace_target(surf, r).out
    front = sampled_surface(design.front.height, design.front.grid, design.front.cuts)
    back = sampled_surface(design.back.height, design.back.grid)
    return lambda r: trace_display(front, back, design.geometry.layer_distance, r).out


def camera_rays(rng, cx: float, cy: float, pitch: tuple[float, float], view, rc: float, n: int) -> Rays:
    """``n`` camera rays of the pixel centred at (cx, cy), reversed: uniform over the pixel and the pupil."""
    x = cx + (rng.random(n) - 0.5) * pitch[1]
    y = cy + (rng.random(n) - 0.5) * pitch[0]
    rho = rc * np.sqrt(rng.random(n))
    th = rng.random(n) * 2 * np.pi
    return Rays.make(x, y, -(view[0] + rho * np.cos(th)), -(view[1] + rho * np.sin(th)))


def monte_carlo(design, side: str, light, cam, grid: Grid, n: int, seed: int) -> np.ndarray:
    """Pixel values by brute force (module docstring, 1): the share of reversed camera rays in the light's disc."""
    trace = tracer(design, side)
    rng = np.random.default_rng(seed)
    out = np.zeros(grid.shape)
    lx, ly = light.direction
    for i in range(grid.ny):
        for j in range(grid.nx):
            o = trace(camera_rays(rng, grid.origin[1] + j * grid.pitch[1], grid.origin[0] + i * grid.pitch[0],
                                  grid.pitch, cam.direction, cam.radius, n))
            out[i, j] = np.count_nonzero(o.alive & (np.hypot(o.ax - lx, o.ay - ly) < light.radius)) / n
    return out


def noise_floor(values: np.ndarray, n: int) -> float:
    """Expected rel. L1 of a binomial estimate of ``values`` from ``n`` rays per pixel against the truth."""
    sd = np.sqrt(np.maximum(values, 1.0 / n) * (1.0 - values) / n)
    return float(np.sqrt(2 / np.pi) * sd.sum() / max(values.sum(), 1e-300))


def lobe_samples(design, side: str, dot: tuple[int, int], n: int, seed: int) -> np.ndarray:
    """Incidence tangents (n, 2) that light the pixel over ``dot`` at the central view (alive rays only)."""
    g = design.scene.dot_grid
    cam = OrthographicCamera((0.0, 0.0))
    rng = np.random.default_rng(seed)
    o = tracer(design, side)(camera_rays(rng, g.origin[1] + dot[1] * g.pitch[1], g.origin[0] + dot[0] * g.pitch[0],
                                         g.pitch, cam.direction, cam.radius, n))
    return np.stack([o.ax[o.alive], o.ay[o.alive]], axis=1)


def width98(a: np.ndarray) -> float:
    lo, hi = np.percentile(a, [1.0, 99.0])
    return float(hi - lo)


def lobe_1d(delta: float, gain: float, phases: int = 32, seed: int = 0) -> tuple[float, float]:
    """98 % width and peak density of a uniform lobe's folded bump on cells ``delta`` dots wide, both / ideal."""
    rng = np.random.default_rng(seed)
    beta, vals = 1.0, []
    for ph in rng.random(phases):
        x = (np.arange(int(round(20 / delta))) + ph) * delta - 10.0
        h = folded_height_on_cells((x + 0.5) % 1.0 - 0.5, beta, 1.0, "uniform", delta, restore=gain)
        s = np.gradient(h, delta)
        vals.append(np.interp(np.linspace(x[1], x[-2], 50_000), x, s))
    v = np.concatenate(vals)
    lo, hi = np.percentile(v, [1.0, 99.0])
    hist, _ = np.histogram(v, bins=100, range=(-1.2 * beta, 1.2 * beta), density=True)
    return float((hi - lo) / (0.98 * 2 * beta)), float(hist.max() * 2 * beta)


def boundary_shares(design, target: np.ndarray, display: np.ndarray) -> dict:
    """Where a display image's error sits against the dots' materials (pixels = dots)."""
    m = design.scene.materials
    by = np.zeros(m.shape, bool)
    bx = np.zeros(m.shape, bool)
    dy, dx = m[1:] != m[:-1], m[:, 1:] != m[:, :-1]
    by[1:] |= dy
    by[:-1] |= dy
    bx[:, 1:] |= dx
    bx[:, :-1] |= dx
    e = np.abs(display - target)
    core = ~(by | bx)
    return {"rel_l1": float(e.sum() / target.sum()), "ratio": float(display.mean() / target.mean()),
            "y_boundary_pixels": float(by.mean()), "y_boundary_error": float(e[by].sum() / e.sum()),
            "x_boundary_pixels": float(bx.mean()), "x_boundary_error": float(e[bx].sum() / e.sum()),
            "core_rel_l1": float(e[core].sum() / target[core].sum()),
            "core_ratio": float(display[core].mean() / target[core].mean())}


def full_images(design, names: list[str], t0: float) -> None:
    """``--full``: the pairs over the whole image, and where their error sits."""
    om = design.geometry.angular_range
    for name in names:
        lf, vf = PAIRS[name]
        light = CollimatedLight((lf[0] * om, lf[1] * om))
        cam = OrthographicCamera((vf[0] * om, vf[1] * om))
        t = image(design, light, cam, side="target", estimator="reference", sampling=Sampling(4, 16)).values
        g = image(design, light, cam, side="display", estimator="hitplane").values
        r = boundary_shares(design, t, g)
        log(f"{name} (whole image, hit plane 8 per dot vs reference (4, 16) target): rel. L1 {r['rel_l1']:.3f}, "
            f"ratio {r['ratio']:.3f}; within one dot of a material change along y: {r['y_boundary_pixels']:.2f} of "
            f"the pixels, {r['y_boundary_error']:.2f} of the error; along x: {r['x_boundary_pixels']:.2f} / "
            f"{r['x_boundary_error']:.2f}; away from both: rel. L1 {r['core_rel_l1']:.3f}, ratio {r['core_ratio']:.3f}",
            t0)


def variant(design, gain: float, pitch: float):
    """The design with its back layer redone at kink gain ``gain`` on cells of ``pitch`` (m), same front."""
    geo = design.geometry
    size = geo.slm_shape[0] * geo.slm_pitch
    n = int(round(size / pitch))
    bg = Grid.centered((n, n), pitch)
    back = design_back_layer(design.scene, geo, design.front.height, design.front.grid, back_grid=bg,
                             restore_peaks=gain, cuts=design.front.cuts if design.front.cuts != (None, None) else None)
    return replace(design, back=Layer(back.height, bg))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-o", "--out", default="out/synthetic-lobes")
    ap.add_argument("--scene", default="synthetic-tilt")
    ap.add_argument("--gains", type=float, nargs="*", default=[0.5, 1.0], help="kink-restoration gains of the variants")
    ap.add_argument("--pitches", type=float, nargs="*", default=[10.0, 5.0], help="back-layer cell pitches (um)")
    ap.add_argument("--rays", type=int, default=200_000, help="Monte Carlo rays per pixel")
    ap.add_argument("--crop", type=int, default=16, help="pixels per side of the crop at the image centre")
    ap.add_argument("--pairs", nargs="*", default=list(PAIRS), choices=list(PAIRS))
    ap.add_argument("--full", action="store_true", help="whole images of the pairs and where their error sits, only")
    args = ap.parse_args()
    out = Path(args.out)
    t0 = time.perf_counter()
    scene, geo = gallery.load(args.scene)
    design = get_method("refined")(scene, geo)
    log(f"{args.scene} designed (refined)", t0)
    if args.full:
        full_images(design, args.pairs, t0)
        return
    out.mkdir(parents=True, exist_ok=True)
    om = geo.angular_range
    g = scene.dot_grid
    r0, c0 = (g.ny - args.crop) // 2, (g.nx - args.crop) // 2
    crop = Grid((args.crop, args.crop), g.pitch, (g.origin[0] + r0 * g.pitch[0], g.origin[1] + c0 * g.pitch[1]))
    designed_pitch = geo.slm_pitch
    variants = {}
    for p in args.pitches:
        for gain in args.gains:
            key = f"gain {gain:g}, {p:g} um"
            same = abs(p * 1e-6 - designed_pitch) < 1e-12 and gain == 0.5
            variants[key] = design if same else variant(design, gain, p * 1e-6)
    log(f"variants: {', '.join(variants)}", t0)
    res = {"scene": args.scene, "crop": [r0, c0, args.crop], "rays": args.rays, "pairs": {}, "lobes": {}}
    images = {}
    for k, name in enumerate(args.pairs):
        lf, vf = PAIRS[name]
        light = CollimatedLight((lf[0] * om, lf[1] * om))
        cam = OrthographicCamera((vf[0] * om, vf[1] * om))
        row = {"light": list(light.direction), "view": list(cam.direction), "judges": {}, "displays": {}}
        mt = monte_carlo(design, "target", light, cam, crop, args.rays, seed=100 + k)
        row["mc_target_mean"] = float(mt.mean())
        row["mc_target_floor"] = noise_floor(mt, args.rays)
        for key, s in (("target, reference (2, 8)", Sampling(2, 8)), ("target, reference (8, 32)", Sampling(8, 32))):
            v = image(design, light, cam, side="target", estimator="reference", sampling=s, grid=crop).values
            row["judges"][key] = {"rel_l1": rel_l1(v, mt), "ratio": float(v.mean() / mt.mean())}
        log(f"{name}: target by Monte Carlo and reference", t0)
        for vk, d in variants.items():
            md = monte_carlo(d, "display", light, cam, crop, args.rays, seed=200 + k)
            ent = {"rel_l1": rel_l1(md, mt), "ratio": float(md.mean() / mt.mean()),
                   "floor": noise_floor(md, args.rays)}
            if d is design:
                for per in (8, 16):
                    v = image(d, light, cam, side="display", estimator="hitplane", grid=crop,
                              hit_sampling=HitSampling(per)).values
                    row["judges"][f"display, hit plane {per} per dot"] = {"rel_l1": rel_l1(v, md),
                                                                          "ratio": float(v.mean() / md.mean())}
            v = image(d, light, cam, side="display", estimator="hitplane", grid=crop, hit_sampling=HitSampling(16)).values
            ent["hitplane16_vs_reference_target"] = rel_l1(v, image(design, light, cam, side="target",
                                                                      estimator="reference", sampling=Sampling(8, 32),
                                                                      grid=crop).values)
            ent["hitplane16_ratio"] = float(v.mean() / mt.mean())
            row["displays"][vk] = ent
            images[(name, vk)] = md
            log(f"{name}: display {vk}: MC rel. L1 {ent['rel_l1']:.3f}, ratio {ent['ratio']:.3f} (floor "
                f"{ent['floor']:.3f}); hit plane (16) vs reference target {ent['hitplane16_vs_reference_target']:.3f}",
                t0)
        images[(name, "target")] = mt
        res["pairs"][name] = row
    hists = {}
    for mat, dot in LOBE_DOTS.items():
        t = lobe_samples(design, "target", dot, 400_000, seed=7)
        ent = {}
        hists[(mat, "target")] = t
        for vk, d in variants.items():
            s = lobe_samples(d, "display", dot, 400_000, seed=7)
            hists[(mat, vk)] = s
            ent[vk] = [width98(s[:, a]) / width98(t[:, a]) for a in (0, 1)]
        res["lobes"][mat] = {"dot": list(dot), "width98_display_over_target_xy": ent}
    log("lobes measured", t0)
    dot_back = scene.dot_size * geo.layer_distance / float(np.median(scene.depth))
    res["lobe_1d"] = [{"delta": p * 1e-6 / dot_back, "gain": gain,
                       **dict(zip(("width", "peak"), lobe_1d(p * 1e-6 / dot_back, gain)))}
                      for p in args.pitches for gain in sorted({0.0, *args.gains})]
    report(res)
    atomic_write_bytes(out / "lobes.json", json.dumps(res, indent=1).encode())
    figure(res, images, hists, crop, list(variants), out / "lobes.png")
    log(f"wrote {out / 'lobes.png'} and {out / 'lobes.json'}", t0)


def report(res: dict) -> None:
    print(f"\n{res['scene']}: crop rows/cols {res['crop'][0]}..+{res['crop'][2]}, {res['rays']} rays per pixel")
    for name, row in res["pairs"].items():
        print(f"\n{name}: light {tuple(round(v, 3) for v in row['light'])}, view "
              f"{tuple(round(v, 3) for v in row['view'])}; Monte Carlo target mean {row['mc_target_mean']:.3e} "
              f"(noise floor {row['mc_target_floor']:.3f})")
        print("| judge (against the Monte Carlo of its side) | rel. L1 | mean ratio |\n|---|---|---|")
        for k, v in row["judges"].items():
            print(f"| {k} | {v['rel_l1']:.3f} | {v['ratio']:.3f} |")
        print("| back layer | MC display vs MC target rel. L1 (floor) | ratio | hit plane 16 vs reference (8, 32) "
              "target rel. L1 | ratio |\n|---|---|---|---|---|")
        for k, v in row["displays"].items():
            print(f"| {k} | {v['rel_l1']:.3f} ({v['floor']:.3f}) | {v['ratio']:.3f} | "
                  f"{v['hitplane16_vs_reference_target']:.3f} | {v['hitplane16_ratio']:.3f} |")
    print("\nlobe 98 % width, display / target (x, y), central view:")
    for mat, ent in res["lobes"].items():
        print(f"  {mat} dot {tuple(ent['dot'])}: " + "; ".join(
            f"{k} {v[0]:.3f} / {v[1]:.3f}" for k, v in ent["width98_display_over_target_xy"].items()))
    print("\n1D folded bump on cells delta dots wide (a dot's image on the back layer at the median depth):")
    print("| delta (dots) | gain | 98 % width / ideal | 1 - (1 - g) 2 delta | peak density / ideal |\n|---|---|---|---|---|")
    for e in res["lobe_1d"]:
        print(f"| {e['delta']:.4f} | {e['gain']:g} | {e['width']:.3f} | {1 - (1 - e['gain']) * 2 * e['delta']:.3f} | "
              f"{e['peak']:.2f} |")


def figure(res: dict, images: dict, hists: dict, grid: Grid, keys: list[str], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ext = [1e3 * (grid.origin[1] - grid.pitch[1] / 2), 1e3 * (grid.origin[1] + (grid.nx - 0.5) * grid.pitch[1]),
           1e3 * (grid.origin[0] - grid.pitch[0] / 2), 1e3 * (grid.origin[0] + (grid.ny - 0.5) * grid.pitch[0])]
    pairs = list(res["pairs"])
    shown = [keys[0], min(keys, key=lambda k: np.median([res["pairs"][p]["displays"][k]["rel_l1"] for p in pairs]))]
    shown = list(dict.fromkeys(shown))
    ncol = 1 + 2 * len(shown)
    fig, axes = plt.subplots(len(pairs) + 1, ncol, figsize=(3.6 * ncol, 3.3 * (len(pairs) + 1)), squeeze=False)
    for r, name in enumerate(pairs):
        t = images[(name, "target")]
        top = float(max(t.max(), max(images[(name, k)].max() for k in shown)))
        im = axes[r, 0].imshow(t, origin="lower", extent=ext, cmap="gray", vmin=0, vmax=top)
        axes[r, 0].set_title(f"{name}: target (MC)", fontsize=9)
        fig.colorbar(im, ax=axes[r, 0], shrink=0.8, label="value (1: mirror)")
        for c, k in enumerate(shown):
            d = images[(name, k)]
            e = res["pairs"][name]["displays"][k]
            im = axes[r, 1 + 2 * c].imshow(d, origin="lower", extent=ext, cmap="gray", vmin=0, vmax=top)
            axes[r, 1 + 2 * c].set_title(f"display (MC), {k}\nrel. L1 {e['rel_l1']:.2f}, ratio {e['ratio']:.2f}",
                                         fontsize=9)
            fig.colorbar(im, ax=axes[r, 1 + 2 * c], shrink=0.8, label="value (1: mirror)")
            lim = float(np.abs(d - t).max()) or 1.0
            im = axes[r, 2 + 2 * c].imshow(d - t, origin="lower", extent=ext, cmap="RdBu_r", vmin=-lim, vmax=lim)
            axes[r, 2 + 2 * c].set_title(f"display - target, {k}", fontsize=9)
            fig.colorbar(im, ax=axes[r, 2 + 2 * c], shrink=0.8, label="difference")
        for ax in axes[r]:
            ax.set_xlabel("x (mm)")
            ax.set_ylabel("y (mm)")
    last = axes[len(pairs)]
    for c, (mat, axis) in enumerate([("glossy", 0), ("glossy", 1), ("matte", 0), ("matte", 1)][:ncol]):
        ax = last[c]
        t = hists[(mat, "target")][:, axis]
        lo, hi = np.percentile(t, [0.1, 99.9])
        pad = 0.3 * (hi - lo)
        bins = np.linspace(lo - pad, hi + pad, 121)
        ax.hist(t, bins=bins, histtype="step", density=True, label="target", color="k")
        for k in keys:
            ax.hist(hists[(mat, k)][:, axis], bins=bins, histtype="step", density=True, label=k)
        ax.set_xlabel(f"light tangent {'xy'[axis]} that lights the pixel")
        ax.set_ylabel("density")
        ax.set_title(f"{mat} dot {tuple(LOBE_DOTS[mat])}, central view", fontsize=9)
        ax.legend(fontsize=7)
    for ax in last[4:]:
        ax.set_axis_off()
    fig.suptitle(f"{res['scene']} (refined): target and display by brute-force Monte Carlo on a "
                 f"{grid.ny} x {grid.nx}-pixel crop; the lobes", fontsize=11)
    fig.tight_layout()
    save_figure(fig, path)


if __name__ == "__main__":
    main()
