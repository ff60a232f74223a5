"""Claim 1's micro-bumps on the SLM cells, judged three ways against the target.

For each bas-relief scene and each bump layout of the back layer (``parabola``:
Eq. 7 copied through the mapping; ``folded:G``: the folded profile with its
kinks restored at gain G, ``passive3d.design.basrelief.folded_height_on_cells``)
over a grid of collimated lights x telecentric views within ±Ω_M/2 (lights
``(g Ω, 0.2 Ω)``, ``g = -0.4, 0, 0.4``; views at the mirror direction and
0.2 Ω beside it along x, so half-vectors 0 and 0.1 Ω, inside the glossy
lobes; 1 deg light and camera):

* **geometric renderer**: target and display by ``render.image(...,
  estimator="auto")``; rel. L1 and mean ratio display / target;
* **Monte Carlo**: the mean image value by brute force, independent of the
  renderer's estimators: rays aimed at points uniform over the target's
  footprint (0.2 mm inset, away from the border's lost rays), incident
  directions uniform over the light's disc, traced paraxially through the
  target's analytic bumps (``optics.paraxial.trace_target``) and through the
  display's two sampled layers (``trace_display``: central-difference slopes,
  bilinear between cells); the share of each whose exit tangent lies in the
  camera's pupil is the mean image value (1: a mirror sending the whole
  light disc into the camera). The ratio display / target, overall and per
  material;
* **wave judge** (``--wave N``): ``wave.display_images`` with N directions per
  light (the frames the SLMs show, 8 bits, LUT); rel. L1 and mean ratio
  against the geometric target.

A pair is lit when its target's mean is at least 5 % of the scene's
brightest. Summary per scene and layout: worst rel. L1 and mean of the
ratios over the lit pairs, over the whole image and over its **interior**:
the pixels whose camera rays meet the target inside its footprint (a pixel
at x sees the target point x + z v; the strip of ``ceil(z_max |v| / Δd) + 1``
dots along each border is left out). In that strip the target is dark (its
rays leave the footprint: nothing is there) while the display continues the
target's border, lit.

    PYTHONPATH=src python benchmarks/claim1_bumps.py --layouts parabola,folded:0.5 --wave 16 -o out.json

(~1 min per scene and layout without the wave judge; the wave judge adds
~30-45 s per light on 2 cores.)
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from passive3d.brdf import local_coordinates
from passive3d.design.basrelief import claim1
from passive3d.io import atomic_write_bytes
from passive3d.metrics import rel_l1
from passive3d.optics.paraxial import Rays, sampled_surface, trace_display, trace_target
from passive3d.render import CollimatedLight, HitCache, OrthographicCamera, image
from passive3d.scene import gallery, target_surface
from passive3d.wave import WaveSettings, display_images

SCENES = ("bunny-front", "bunny-behind", "bunny-glossy", "character-stage")
LIGHTS = (-0.4, 0.0, 0.4)
OFFSETS = (0.0, 0.2)
Y_FRACTION = 0.2
LIT_FRACTION = 0.05
INSET = 0.2e-3
MEMORY = 6 * 2 ** 30


def layout(spec: str) -> dict:
    """``"parabola"`` or ``"folded:G"``, optionally ``"/continued"`` (border continued, not dark), as ``claim1`` keyword arguments."""
    spec, _, border = spec.partition("/")
    prof, _, gain = spec.partition(":")
    return {"bump_profile": prof, "restore_peaks": float(gain) if gain else 0.0,
            "dark_outside": border != "continued"}


def pairs(om: float):
    for g in LIGHTS:
        light = CollimatedLight((g * om, Y_FRACTION * om))
        yield light, [OrthographicCamera((-(g + o) * om, -Y_FRACTION * om)) for o in OFFSETS]


def incident_tangents(rng, light, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Tangents of ``n`` incoming rays, uniform over the light's disc (they travel toward +z)."""
    rho = light.radius * np.sqrt(rng.uniform(0.0, 1.0, n))
    th = rng.uniform(0.0, 2 * np.pi, n)
    return -(light.direction[0] + rho * np.cos(th)), -(light.direction[1] + rho * np.sin(th))


def traced(design, rays) -> tuple[Rays, Rays]:
    """The rays leaving the analytic target and the display's two sampled layers."""
    tgt = trace_target(target_surface(design.scene), rays)
    disp = trace_display(sampled_surface(design.front.height, design.front.grid),
                         sampled_surface(design.back.height, design.back.grid),
                         design.geometry.layer_distance, rays)
    return tgt.out, disp.out


def monte_carlo(design, light, cam, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean image values ``(target, display)`` per material and overall (last entry)."""
    scene = design.scene
    rng = np.random.default_rng(seed)
    x0, x1, y0, y1 = scene.footprint
    hx = rng.uniform(x0 + INSET, x1 - INSET, n)
    hy = rng.uniform(y0 + INSET, y1 - INSET, n)
    rl, rc = light.radius, cam.radius
    ax, ay = incident_tangents(rng, light, n)
    zc = float(np.median(scene.depth))
    rays = Rays.make(hx - zc * ax, hy - zc * ay, ax, ay)
    di, dj, _, _ = local_coordinates(hx, hy, scene.dot_origin, scene.dot_size)
    mat = scene.materials[np.clip(di, 0, scene.materials.shape[0] - 1),
                          np.clip(dj, 0, scene.materials.shape[1] - 1)]
    v = cam.direction

    def values(out) -> np.ndarray:
        seen = out.alive & (np.hypot(out.ax - v[0], out.ay - v[1]) < rc)
        # a unit-radiance light disc of radius rl into a pupil of radius rc
        w = (rl * rl) / (rc * rc)
        return np.array([seen[mat == k].mean() * w if np.any(mat == k) else np.nan
                         for k in range(len(scene.brdfs))] + [seen.mean() * w])

    tgt, disp = traced(design, rays)
    return values(tgt), values(disp)


def monte_carlo_whole(design, light, cam, n: int, seed: int) -> tuple[float, float]:
    """Mean image values ``(target, display)`` over the whole image, by brute force.

    Rays enter z = 0 uniformly over the image window grown by every ray's walk
    (``2 z_max (Ω_M + light radius)``), directions uniform over the light's
    disc; a pixel sees the rays leaving z = 0 inside the window (the default
    pixel grid: one pixel per dot) with exit tangents in the camera's pupil.
    """
    scene, geom = design.scene, design.geometry
    rng = np.random.default_rng(seed)
    x0, x1, y0, y1 = scene.footprint
    zmax = scene.depth_range[1]
    m = 2.0 * zmax * (geom.angular_range + light.radius)
    ex0, ex1, ey0, ey1 = x0 - m, x1 + m, y0 - m, y1 + m
    ex = rng.uniform(ex0, ex1, n)
    ey = rng.uniform(ey0, ey1, n)
    rl, rc = light.radius, cam.radius
    rays = Rays.make(ex, ey, *incident_tangents(rng, light, n))
    v = cam.direction
    w = (rl * rl) / (rc * rc) * ((ex1 - ex0) * (ey1 - ey0)) / ((x1 - x0) * (y1 - y0))

    def value(out) -> float:
        seen = (out.alive & (np.hypot(out.ax - v[0], out.ay - v[1]) < rc)
                & (out.x >= x0) & (out.x <= x1) & (out.y >= y0) & (out.y <= y1))
        return float(seen.mean() * w)

    tgt, disp = traced(design, rays)
    return value(tgt), value(disp)


def interior(values: np.ndarray, scene, cam) -> np.ndarray:
    """The pixels whose camera rays meet the target inside its footprint (module docstring)."""
    zmax = scene.depth_range[1]
    kx = int(np.ceil(zmax * abs(cam.direction[0]) / scene.dot_size)) + 1
    ky = int(np.ceil(zmax * abs(cam.direction[1]) / scene.dot_size)) + 1
    return values[ky:values.shape[0] - ky, kx:values.shape[1] - kx]


def judge(name: str, spec: str, n_mc: int, n_wave: int) -> dict:
    scene, geom = gallery.load(name)
    d = claim1(scene, geom, **layout(spec))
    cache = HitCache(cover="range")
    rows = []
    for k, (light, views) in enumerate(pairs(geom.angular_range)):
        waves = (display_images(d, light, views, settings=WaveSettings(n_directions=n_wave, max_memory=MEMORY))
                 if n_wave else [None] * len(views))
        for j, (cam, w) in enumerate(zip(views, waves)):
            t = image(d, light, cam, side="target", estimator="auto", cache=cache).values
            g = image(d, light, cam, side="display", estimator="auto", cache=cache).values
            mt, md = monte_carlo(d, light, cam, n_mc, seed=10 * k + j)
            wt, wd = monte_carlo_whole(d, light, cam, n_mc, seed=1000 + 10 * k + j)
            ti, gi = interior(t, scene, cam), interior(g, scene, cam)
            row = {"light": list(light.direction), "view": list(cam.direction), "target_mean": float(t.mean()),
                   "geometric_l1": rel_l1(g, t), "geometric_ratio": float(g.mean() / t.mean()),
                   "interior_geometric_l1": rel_l1(gi, ti), "interior_geometric_ratio": float(gi.mean() / ti.mean()),
                   "mc_target": mt.tolist(), "mc_display": md.tolist(), "mc_ratio": float(md[-1] / mt[-1]),
                   "mc_whole_target": wt, "mc_whole_display": wd, "mc_whole_ratio": wd / wt,
                   "mc_ratio_per_material": (md[:-1] / mt[:-1]).tolist()}
            if w is not None:
                wi = interior(w.values, scene, cam)
                row.update(wave_l1=rel_l1(w.values, t), wave_ratio=float(w.values.mean() / t.mean()),
                           interior_wave_l1=rel_l1(wi, ti), interior_wave_ratio=float(wi.mean() / ti.mean()))
            rows.append(row)
    top = max(r["target_mean"] for r in rows)
    lit = [r for r in rows if r["target_mean"] >= LIT_FRACTION * top]
    summary = {"lit": len(lit), "pairs": len(rows)}
    for key in ("geometric", "wave", "interior_geometric", "interior_wave"):
        if f"{key}_l1" in lit[0]:
            summary[f"{key}_l1_worst"] = float(max(r[f"{key}_l1"] for r in lit))
            summary[f"{key}_ratio_mean"] = float(np.mean([r[f"{key}_ratio"] for r in lit]))
    summary["mc_ratio_mean"] = float(np.mean([r["mc_ratio"] for r in lit]))
    summary["mc_whole_ratio_mean"] = float(np.mean([r["mc_whole_ratio"] for r in lit]))
    summary["mc_whole_ratio_worst"] = float(max(abs(r["mc_whole_ratio"] - 1.0) for r in lit)) + 1.0
    summary["mc_ratio_per_material"] = np.nanmean([r["mc_ratio_per_material"] for r in lit], axis=0).tolist()
    return {"summary": summary, "rows": rows, "materials": [b.name for b in scene.brdfs]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--layouts", default="parabola,folded:0.5")
    ap.add_argument("--mc", type=int, default=1_000_000, help="Monte Carlo rays per pair")
    ap.add_argument("--wave", type=int, default=0, help="wave-judge directions per light (0: no wave judge)")
    ap.add_argument("-o", "--out", default=None, help="JSON of every pair's numbers")
    a = ap.parse_args()
    print(f"lights g = {LIGHTS} x Omega_M, views at the mirror and {OFFSETS[1]} Omega_M beside it; "
          f"MC {a.mc} rays per pair; wave {a.wave or 'off'} directions per light", flush=True)
    out = {}
    for name in a.scenes.split(","):
        for spec in a.layouts.split(","):
            t0 = time.perf_counter()
            res = judge(name, spec, a.mc, a.wave)
            s = res["summary"]
            mats = ", ".join(f"{m} {v:.3f}" for m, v in zip(res["materials"], s["mc_ratio_per_material"]))
            wave = (f" | wave: worst L1 {s['wave_l1_worst']:.3f}, ratio {s['wave_ratio_mean']:.3f}"
                    f" (interior {s['interior_wave_l1_worst']:.3f}, {s['interior_wave_ratio_mean']:.3f})"
                    if "wave_l1_worst" in s else "")
            print(f"{name:16s} {spec:12s} lit {s['lit']}/{s['pairs']} | geometric: worst L1 "
                  f"{s['geometric_l1_worst']:.3f}, ratio {s['geometric_ratio_mean']:.3f} (interior "
                  f"{s['interior_geometric_l1_worst']:.3f}, {s['interior_geometric_ratio_mean']:.3f}) | MC ratio "
                  f"{s['mc_ratio_mean']:.3f} ({mats}), whole {s['mc_whole_ratio_mean']:.3f}{wave}  [{time.perf_counter() - t0:.0f} s]", flush=True)
            out[f"{name} {spec}"] = res
    if a.out:
        atomic_write_bytes(a.out, json.dumps(out, indent=1).encode())


if __name__ == "__main__":
    main()
