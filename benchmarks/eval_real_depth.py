"""Real depth that looks right in both axes, judged by physics: one table and one figure per scene.

Per scene and design method (the measures of :mod:`passive3d.experiments.realdepth`):

1. depth gain along x and y (traced disparity between the views ±Ω_M against
   the target's 2 z Ω_M), at margin 0 and at view_disparity's default margin;
2. lobe-centroid offsets (dots, median and 90th percentile) along x and y:
   flatland rows / columns through dot centres, 21 incidence tangents over
   [-Ω_M, Ω_M];
3. image errors over the lit pairs of lights x views on square grids spanning
   ±Ω_M/2 (5 x 5 lights x 3 x 3 views; lit: target mean >= 5 % of the
   brightest target): relative L1 (median, worst) and the mean brightness ratio,
   for the geometric display (``estimator="auto"``) and the wave display
   (:func:`passive3d.wave.display_images`, the values ``render.image(...,
   estimator="wave")`` returns, one propagation per light shared by its views);
4. uniformity: the coefficient of variation of a one-material plane's display
   (the scene's commonest material at its median depth, designed by Claim 1 and
   by Algorithm 1) at the central mirror pair, away from its border.

The wave display follows benchmarks/judge_wave.py: prototype scenes 16
directions per light (the direction sampling's own rel. L1 is about 4 % at 16
on bunny-front, docs/wave-display.md), the encoded frames; synthetic scenes 8
directions on the design's continuous phase (their frames cannot be encoded),
and only the pairs whose view lies within 0.3 Ω_M of the mirror direction (the
window needs 2.3 GiB there, 7.0 GiB at 0.71 Ω_M and 15.5 GiB at Ω_M; and on their
10 µm cells, whose phase steps reach 16π, it shows the aliased display, not the design:
``benchmarks/wave_reach_synthetic.py``). ``--wave-lights N`` judges N
of the grid's lights (the centre first, then the corners, then the rest; with
one view, those nearest the centre);
``--lights`` / ``--views`` shrink the grid where its cost is too high (the
geometric display costs 1-20 s per image here, the synthetic targets more).

Targets (the issue's): depth gain >= 0.9 along both axes at margin 0;
centroid offset median <= 0.5 dot, 90th percentile <= 1.5 dot; rel. L1
median <= 0.12 and worst <= 0.25 for real depth, worst <= 0.10 and mean
brightness within 5 % for bas-reliefs; CV <= 3 %.

Run ``PYTHONPATH=src python benchmarks/eval_real_depth.py -o out/real-depth``
(``--quick``: 3 x 3 lights x the central view, geometric only, one plane per
scene: Claim 1 for bas-reliefs, Algorithm 1 for real depth; ``--scenes``, ``--methods algorithm1 refined`` for the real-depth
scenes; ``--replot`` redoes table and figures from the saved results).

``--workers N`` (a local cluster of N single-threaded worker processes) or
``--scheduler tcp://host:8786`` runs each scene and method as one Dask task
through :func:`passive3d.sweep.run_tasks` (:func:`evaluate_unit`: the worker
loads the scene by its name and designs it; the images, measures and curves
come back), the same numbers as the serial run. Every output of a run (per
scene and method a figure, ``.json`` and ``.npz``; ``table.md``,
``results.json``) is written at the end as one set
(:func:`passive3d.io.atomic_write_set`): an interrupted run leaves the old
results whole or the new ones.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from passive3d.design.methods import get_method
from passive3d.errors import Passive3DError
from passive3d.experiments import Context, render
from passive3d.experiments.realdepth import (
    CV_BORDER,
    LIT_FRACTION,
    LOBE_ANGLES,
    depth_gains,
    direction_grid,
    grid_errors,
    interior_cv,
    lobe_offsets,
    uniform_plane,
)
from passive3d.grid import Grid
from passive3d.io import atomic_write_set, figure_bytes
from passive3d.render import CollimatedLight, OrthographicCamera, Sampling
from passive3d.scene import gallery
from passive3d.sweep import dask_client, run_tasks
from passive3d.wave import WaveSettings, display_images, phases_from_design

REAL_DEPTH = ("step-edge-logos", "step-edge-mirror", "synthetic-step", "synthetic-relief", "synthetic-tilt",
              "synthetic-character")
BAS_RELIEF = ("bunny-front", "bunny-behind", "bunny-glossy", "character-stage")
SYNTHETIC = ("synthetic-step", "synthetic-relief", "synthetic-tilt", "synthetic-character")
#: the synthetic targets' reference sampling (wide lobes: the policy picks the reference), as judge_wave
TARGET_SAMPLING = Sampling(2, 8)
MEMORY = 6 * 2 ** 30
#: largest |v + l| / Ω_M judged in wave optics on the synthetic scenes (memory), as judge_wave
SYNTHETIC_WAVE_OFFSET = 0.3
#: margins of the depth gains: 0 and view_disparity's default (depth_gains returns x at each, then y)
GAIN_MARGINS = (0.0, None)
TARGETS = {"gain": 0.9, "centroid_median": 0.5, "centroid_p90": 1.5, "l1_median": 0.12, "l1_worst": 0.25,
           "bas_l1_worst": 0.10, "bas_ratio": 0.05, "cv": 0.03}


def log(msg: str, t0: float) -> None:
    print(f"[{time.perf_counter() - t0:7.1f} s] {msg}", flush=True)


def deg(t: float) -> float:
    return float(np.degrees(np.arctan(t)))


def light_order(lights: list, views: list) -> list[int]:
    """Indices of the lights for the ``--wave-lights`` subset: with one view, nearest the centre
    first (the others light its lobe edges or nothing); with a grid of views, the centre, the
    corners (each has its mirror view), then the rest."""
    r = [float(np.hypot(*l)) for l in lights]
    if len(views) == 1:
        return sorted(range(len(lights)), key=lambda i: (round(r[i], 12), i))
    centre = int(np.argmin(r))
    far = max(r)
    corners = [i for i in range(len(lights)) if abs(r[i] - far) < 1e-12 and i != centre]
    rest = [i for i in range(len(lights)) if i != centre and i not in corners]
    return [centre, *corners, *rest]


def wave_settings(name: str, directions: int | None) -> WaveSettings:
    if name in SYNTHETIC:
        return WaveSettings(phases="design", n_directions=directions or 8, max_memory=MEMORY)
    return WaveSettings(n_directions=directions or 16, max_memory=MEMORY)


def images_of(name: str, design, lights, views, wave_lights: int, directions: int | None, t0: float) -> list[dict]:
    """Target, geometric display and (for the chosen lights) wave display of every pair."""
    ctx = Context(sampling=TARGET_SAMPLING)
    om = design.geometry.angular_range
    wave_set = set(light_order(lights, views)[:wave_lights]) if wave_lights else set()
    settings = wave_settings(name, directions)
    phases = phases_from_design(design, settings.phases) if wave_set else None
    rows = []
    for i, l in enumerate(lights):
        light = CollimatedLight(l)
        cams = [OrthographicCamera(v) for v in views]
        waves = [None] * len(views)
        if i in wave_set:
            keep = [k for k, v in enumerate(views) if name not in SYNTHETIC
                    or np.hypot(v[0] + l[0], v[1] + l[1]) / om <= SYNTHETIC_WAVE_OFFSET + 1e-9]
            if keep:
                t = time.perf_counter()
                got = display_images(design, light, [cams[k] for k in keep], settings=settings, phases=phases)
                for k, w in zip(keep, got):
                    waves[k] = w.values
                log(f"  light ({deg(l[0]):+.3f}, {deg(l[1]):+.3f}) deg: wave {len(keep)} views "
                    f"{time.perf_counter() - t:.1f} s", t0)
        for cam, w in zip(cams, waves):
            tgt = render(design, light, cam, "target", ctx)
            geo = render(design, light, cam, "display", ctx)
            rows.append({"light": l, "view": cam.direction, "target": tgt.values, "geometric": geo.values,
                         "wave": w, "estimators": [tgt.meta["estimator"], geo.meta["estimator"]]})
    return rows


def uniformity(scene, geometry, methods: tuple[str, ...]) -> dict:
    """CV of a one-material plane's target and displays at the central mirror pair."""
    plane = uniform_plane(scene)
    ctx = Context(sampling=TARGET_SAMPLING)
    light, cam = CollimatedLight((0.0, 0.0)), OrthographicCamera((0.0, 0.0))
    out = {"material": plane.brdfs[int(plane.materials[0, 0])].name, "depth_mm": float(plane.depth[0, 0] * 1e3)}
    for m in methods:
        d = get_method(m)(plane, geometry)
        if "target" not in out:
            tgt = render(d, light, cam, "target", ctx).values
            out["target"] = interior_cv(tgt)
        im = render(d, light, cam, "display", ctx)
        disp = im.values
        out[m] = interior_cv(disp)
        out[f"{m}_estimator"] = im.meta["estimator"]
        out[f"{m}_ratio"] = interior_mean(disp) / interior_mean(tgt)
    return out


def interior_mean(values: np.ndarray) -> float:
    """Mean of an image over the interior :func:`interior_cv` reads."""
    b = [max(1, int(round(CV_BORDER * n))) for n in values.shape]
    return float(values[b[0]:values.shape[0] - b[0], b[1]:values.shape[1] - b[1]].mean())


def plane_methods(name: str, quick: bool) -> tuple[str, ...]:
    """Designs of the uniformity plane: both, or (quick) the one the scene's kind uses for a plane."""
    if not quick:
        return ("claim1", "algorithm1")
    return ("claim1",) if name in BAS_RELIEF else ("algorithm1",)


def summarise(rows: list[dict]) -> dict:
    """Image errors of the geometric display (all pairs) and of the wave display (its pairs), lit by the target."""
    tm = np.array([r["target"].mean() for r in rows])
    lit = tm >= LIT_FRACTION * tm.max()
    for r, on in zip(rows, lit):
        r["lit"] = bool(on)
    geo = grid_errors([r["target"] for r in rows], [r["geometric"] for r in rows], lit)
    out = {"geometric": vars(geo) | {"l1": None, "lit_mask": None}}
    wv = [(r, on) for r, on in zip(rows, lit) if r["wave"] is not None]
    if wv:
        w = grid_errors([r["target"] for r, _ in wv], [r["wave"] for r, _ in wv], np.array([on for _, on in wv]))
        g = grid_errors([r["target"] for r, _ in wv], [r["geometric"] for r, _ in wv], np.array([on for _, on in wv]))
        out["wave"] = vars(w) | {"l1": None, "lit_mask": None}
        out["geometric_on_wave_pairs"] = vars(g) | {"l1": None, "lit_mask": None}
    return out


def traced(design, res: dict, args) -> dict:
    """Depth gains and lobe offsets into ``res``; returns the curves the figure draws."""
    dot = design.scene.dot_size
    gains = depth_gains(design, margins=GAIN_MARGINS)
    # tagged by which margin was asked for: without points the default margin is reported as 0 too
    res["gain"] = [{"axis": g.axis, "margin_mm": g.margin * 1e3, "default_margin": GAIN_MARGINS[i % 2] is None,
                    "gain": g.gain if g.points else None, "ratio": g.ratio if g.points else None,
                    "points": g.points, "contrast_dots": float(np.ptp(g.disparity.target) / dot)
                    if g.points else 0.0} for i, g in enumerate(gains)]
    curves = {f"{g.axis}{'d' if GAIN_MARGINS[i % 2] is None else '0'}": (g.disparity.target, g.disparity.display)
              for i, g in enumerate(gains)}
    res["lobes"] = {}
    for ax in ("x", "y"):
        lo = lobe_offsets(design, ax, n_angles=LOBE_ANGLES, n_rows=args.lobe_rows)
        res["lobes"][ax] = {"median": lo.median, "p90": lo.p90, "lobes": lo.lobes, "dark": lo.dark}
        per = [float(np.median(np.abs(lo.offset[np.isclose(lo.incidence, a)]))) if np.isclose(lo.incidence, a).any()
               else float("nan") for a in np.unique(lo.incidence)]
        curves[f"lobe_{ax}"] = (np.unique(lo.incidence), np.array(per))
    return curves


def design_of(method: str, scene, geo):
    """Design ``scene`` by ``method``: a method name, or ``name:key=value,...`` (e.g. ``refined:axes=x-weighted``)."""
    name, _, opts = method.partition(":")
    kw = {}
    for item in filter(None, opts.split(",")):
        key, _, value = item.partition("=")
        try:
            kw[key] = float(value) if value.replace(".", "", 1).isdigit() else value
        except ValueError:
            kw[key] = value
    return get_method(name)(scene, geo, **kw)


def resolve(spec) -> tuple[str, object, object]:
    """``(name, scene, geometry)`` of a gallery name or of a ``(Scene, DisplayGeometry)`` pair (small scenes)."""
    if isinstance(spec, str):
        return (spec, *gallery.load(spec))
    scene, geo = spec
    return scene.name, scene, geo


def redo(name: str, method: str, res: dict, curves: dict, args, t0: float) -> None:
    """Recompute the ``--redo`` measures of saved results in place (the images are kept)."""
    scene, geo = gallery.load(name)
    if "traced" in args.redo:
        design = design_of(method, scene, geo)
        curves.update(traced(design, res, args))
        log(f"{name} ({method}): depth gains and lobe offsets redone", t0)
    if "uniformity" in args.redo:
        res["uniformity"] = uniformity(scene, geo, plane_methods(name, args.quick))
        log(f"{name}: uniformity redone", t0)


def evaluate(spec, method: str, args, t0: float) -> tuple[dict, list[dict], dict]:
    name, scene, geo = resolve(spec)
    t = time.perf_counter()
    design = design_of(method, scene, geo)
    res = {"scene": name, "method": method, "design_s": time.perf_counter() - t,
           "kind": "bas-relief" if name in BAS_RELIEF else "real depth",
           "depth_range_mm": [v * 1e3 for v in scene.depth_range], "dot_mm": scene.dot_size * 1e3,
           "omega": geo.angular_range}
    log(f"{name} ({method}): designed in {res['design_s']:.1f} s", t0)
    curves = traced(design, res, args)
    log(f"{name}: depth gains and lobe offsets", t0)
    lights, views = direction_grid(geo.angular_range, *((3, 1) if args.quick else (args.lights, args.views)))
    rows = images_of(name, design, lights, views, 0 if args.quick else args.wave_lights, args.wave_directions, t0)
    res["images"] = summarise(rows)
    res["images"]["grid"] = f"{len(lights)} lights x {len(views)} views over +-Omega_M/2"
    log(f"{name}: {len(rows)} pairs rendered", t0)
    res["uniformity"] = uniformity(scene, geo, plane_methods(name, args.quick))
    log(f"{name}: uniformity", t0)
    return res, rows, curves


def evaluate_unit(item: tuple, args) -> dict:
    """One scene and method (``item = (spec, method)``, spec as :func:`resolve`): a sweep task.

    Returns ``{"res", "rows", "curves", "grid"}``, or ``{"error"}`` where the scene or its design
    refuses (the run goes on with the others, as the serial loop does).
    """
    spec, method = item
    try:
        res, rows, curves = evaluate(spec, method, args, time.perf_counter())
    except (Passive3DError, FileNotFoundError) as exc:
        return {"error": str(exc)}
    return {"res": res, "rows": rows, "curves": curves, "grid": resolve(spec)[1].dot_grid}


def evaluate_all(units: list[tuple], args, client=None, progress=None) -> list[dict]:
    """:func:`evaluate_unit` of every unit: serially (``client`` None) or as Dask tasks, in order."""
    return run_tasks(evaluate_unit, units, client, progress=progress, common={"args": args})


# --------------------------------------------------------------------------- saving, table, figure

def encoded(key: str, res: dict, rows: list[dict], curves: dict, grid: Grid) -> dict[str, bytes]:
    """A scene-method unit's results as files (``KEY.npz``: images and curves, ``KEY.json``: the measures)."""
    import io
    buf = io.BytesIO()
    arrays = {f"{k}_{i}": r[k] for i, r in enumerate(rows) for k in ("target", "geometric", "wave")
              if r[k] is not None}
    arrays.update({f"curve_{k}_{j}": v for k, pair in curves.items() for j, v in enumerate(pair)})
    facts = [{k: r[k] for k in ("light", "view", "estimators", "lit")} for r in rows]
    np.savez_compressed(buf, **arrays, grid=np.array([*grid.shape, *grid.pitch, *grid.origin]),
                        facts=json.dumps(facts))
    return {f"{key}.npz": buf.getvalue(), f"{key}.json": json.dumps(res, indent=1).encode()}


def load(out: Path, key: str) -> tuple[dict, list[dict], dict, Grid]:
    z = np.load(out / f"{key}.npz")
    gv = z["grid"]
    grid = Grid((int(gv[0]), int(gv[1])), (gv[2], gv[3]), (gv[4], gv[5]))
    rows = []
    for i, f in enumerate(json.loads(str(z["facts"]))):
        rows.append({**f, **{k: (z[f"{k}_{i}"] if f"{k}_{i}" in z else None) for k in ("target", "geometric", "wave")}})
    curves = {}
    for k in z.files:
        if k.startswith("curve_"):
            name, j = k[6:].rsplit("_", 1)
            curves.setdefault(name, [None, None])[int(j)] = z[k]
    return json.loads((out / f"{key}.json").read_text()), rows, curves, grid


def fmt(v, p=3):
    return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else f"{v + 0.0:.{p}f}".replace("-0.000", "0.000")


def gain_entries(res: dict) -> dict:
    """``{(axis, at margin 0): entry}`` of a result's depth gains.

    Keyed by the margin asked for, not the one used: a scene with no measured points reports its
    default margin as 0 as well (results saved before the ``default_margin`` tag follow
    :data:`GAIN_MARGINS`' order). A missing entry reads as no points.
    """
    out = {(ax, m0): {"axis": ax, "gain": None, "ratio": None, "points": 0, "contrast_dots": 0.0}
           for ax in ("x", "y") for m0 in (True, False)}
    for i, e in enumerate(res["gain"]):
        out[e["axis"], not e.get("default_margin", GAIN_MARGINS[i % 2] is None)] = e
    return out


def table(results: list[dict]) -> str:
    T = TARGETS
    lines = [f"Targets: depth gain >= {T['gain']} (x and y, margin 0); centroid offset median <= "
             f"{T['centroid_median']} dot, 90th <= {T['centroid_p90']} dot; real depth: rel. L1 median <= "
             f"{T['l1_median']}, worst <= {T['l1_worst']}; bas-relief: worst <= {T['bas_l1_worst']}, mean "
             f"brightness ratio within {T['bas_ratio']:.0%}; plane CV <= {T['cv']:.0%}.", "",
             "| scene | method | target contrast (dots) | gain x m0 / dflt (>= 0.9) | gain y m0 / dflt (>= 0.9) | "
             "depth ratio x / y | centroid x med / p90 (<= 0.5 / 1.5 dot) | centroid y med / p90 | lobes dark x / y |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        g = gain_entries(r)
        lx, ly = r["lobes"]["x"], r["lobes"]["y"]
        contrast = g["x", True].get("contrast_dots")
        lines.append(f"| {r['scene']} | {r['method']} | {fmt(contrast, 2)} | "
                     f"{fmt(g['x', True]['gain'])} / {fmt(g['x', False]['gain'])} | "
                     f"{fmt(g['y', True]['gain'])} / {fmt(g['y', False]['gain'])} | "
                     f"{fmt(g['x', True]['ratio'])} / {fmt(g['y', True]['ratio'])} | "
                     f"{fmt(lx['median'], 2)} / {fmt(lx['p90'], 2)} | {fmt(ly['median'], 2)} / {fmt(ly['p90'], 2)} | "
                     f"{lx['dark']}/{lx['lobes']} / {ly['dark']}/{ly['lobes']} |")
    lines += ["", "| scene | method | pairs lit | geometric rel. L1 median / worst | geometric mean ratio | "
              "wave pairs lit | wave rel. L1 median / worst | wave mean ratio | geometric on wave pairs median / worst | "
              "target (median / worst; ratio) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        im = r["images"]
        geo, w, gw = im["geometric"], im.get("wave"), im.get("geometric_on_wave_pairs")
        aim = (f"<= {T['bas_l1_worst']} worst; within {T['bas_ratio']:.0%}" if r["kind"] == "bas-relief"
               else f"<= {T['l1_median']} / {T['l1_worst']}")
        lines.append(f"| {r['scene']} | {r['method']} | {geo['lit']}/{geo['pairs']} | {fmt(geo['l1_median'])} / "
                     f"{fmt(geo['l1_worst'])} | {fmt(geo['ratio_total'])} | "
                     + (f"{w['lit']}/{w['pairs']} | {fmt(w['l1_median'])} / {fmt(w['l1_worst'])} | "
                        f"{fmt(w['ratio_total'])} | {fmt(gw['l1_median'])} / {fmt(gw['l1_worst'])} | "
                        if w else "- | - | - | - | ") + f"{aim} |")
    lines += ["", "| scene | plane (material, depth) | CV target | CV Claim 1 (<= 0.03) | CV Algorithm 1 (<= 0.03) | "
              "plane mean ratio Claim 1 / Algorithm 1 |", "|---|---|---|---|---|---|"]
    for r in results:
        u = r["uniformity"]
        est = {m: f" ({u[m + '_estimator']})" if m + "_estimator" in u else "" for m in ("claim1", "algorithm1")}
        lines.append(f"| {r['scene']} | {u['material']}, {u['depth_mm']:.2f} mm | {fmt(u['target'], 4)} | "
                     f"{fmt(u.get('claim1'), 4)}{est['claim1']} | {fmt(u.get('algorithm1'), 4)}{est['algorithm1']} | "
                     f"{fmt(u.get('claim1_ratio'))} / {fmt(u.get('algorithm1_ratio'))} |")
    return "\n".join(lines)


def _extent_mm(g: Grid) -> list[float]:
    return [1e3 * (g.origin[1] - g.pitch[1] / 2), 1e3 * (g.origin[1] + (g.nx - 0.5) * g.pitch[1]),
            1e3 * (g.origin[0] - g.pitch[0] / 2), 1e3 * (g.origin[0] + (g.ny - 0.5) * g.pitch[0])]


def pick_pairs(rows: list[dict]) -> list[int]:
    """The central mirror pair, the brightest other lit pair, and the worst lit geometric pair."""
    lit = [i for i, r in enumerate(rows) if r["lit"]]
    if not lit:
        return [0]
    mirror = [i for i in lit if np.hypot(rows[i]["light"][0] + rows[i]["view"][0],
                                         rows[i]["light"][1] + rows[i]["view"][1]) < 1e-12]
    centre = min(mirror or lit, key=lambda i: np.hypot(*rows[i]["light"]))
    waved = [i for i in lit if rows[i]["wave"] is not None and i != centre]
    pool = waved or [i for i in lit if i != centre]
    out = [centre]
    if pool:
        out.append(max(pool, key=lambda i: rows[i]["target"].mean()))
        rel = lambda i: float(np.abs(rows[i]["geometric"] - rows[i]["target"]).sum() / rows[i]["target"].sum())  # noqa: E731
        worst = max(pool, key=rel)
        if worst not in out:
            out.append(worst)
    return out


def figure(res: dict, rows: list[dict], curves: dict, grid: Grid) -> bytes:
    """A unit's figure (PNG): target | geometric | wave display per shown pair, disparities, lobes, facts."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    show = pick_pairs(rows)
    n = len(show)
    fig, axes = plt.subplots(n + 1, 3, figsize=(13, 3.6 * (n + 1)), squeeze=False)
    ext = _extent_mm(grid)
    for a_row, i in zip(axes, show):
        r = rows[i]
        top = max(float(r["target"].max()), float(r["geometric"].max()), 1e-12)
        for ax, k in zip(a_row, ("target", "geometric", "wave")):
            if r[k] is None:
                ax.text(0.5, 0.5, "wave display not simulated\nfor this pair", ha="center", va="center",
                        transform=ax.transAxes)
                ax.set_axis_off()
                continue
            vmax = max(top, float(r[k].max())) if k == "wave" else top
            im = ax.imshow(r[k], origin="lower", extent=ext, cmap="gray", vmin=0, vmax=vmax)
            l1 = "" if k == "target" else f", rel. L1 {np.abs(r[k] - r['target']).sum() / r['target'].sum():.3f}"
            lab = {"target": f"target ({r['estimators'][0]})", "geometric": f"display, geometric ({r['estimators'][1]})",
                   "wave": "display, wave"}[k]
            if k == "target":
                # three short lines: one long line ran over the colour bar's label
                lab = (f"light ({deg(r['light'][0]):+.3f}, {deg(r['light'][1]):+.3f}) deg\n"
                       f"view ({deg(r['view'][0]):+.3f}, {deg(r['view'][1]):+.3f}) deg, {'lit' if r['lit'] else 'dark'}"
                       f"\n{lab}")
            ax.set_title(lab + l1, fontsize=9)
            ax.set_xlabel("x (mm)")
            ax.set_ylabel("y (mm)")
            fig.colorbar(im, ax=ax, shrink=0.8, label="radiance / light's")
    dot = res["dot_mm"]
    ax = axes[n][0]
    for k, c in (("x0", "C0"), ("y0", "C1")):
        if k in curves:
            t, d = curves[k]
            sub = slice(None, None, max(1, len(t) // 3000))
            ax.plot(1e3 * t[sub] / dot, 1e3 * d[sub] / dot, ".", ms=2, color=c, label=f"along {k[0]} (margin 0)")
    lim = ax.get_xlim()
    ax.plot(lim, lim, "k--", lw=0.8, label="target (gain 1)")
    ax.ticklabel_format(useOffset=False)
    ax.set_xlabel("target disparity 2 z Omega_M (dots)")
    ax.set_ylabel("display disparity (dots)")
    ax.set_title("disparity between the views +-Omega_M", fontsize=9)
    ax.legend(fontsize=8)
    ax = axes[n][1]
    for k, c in (("lobe_x", "C0"), ("lobe_y", "C1")):
        if k in curves:
            a, m = curves[k]
            ax.plot([deg(v) for v in a], m, "o-", ms=3, color=c, label=f"along {k[-1]}")
    ax.axhline(TARGETS["centroid_median"], color="k", ls="--", lw=0.8, label="target median 0.5 dot")
    ax.set_xlabel("incidence (deg)")
    ax.set_ylabel("median |lobe-centroid offset| (dots)")
    ax.set_title("where each dot's lobe appears, display - target", fontsize=9)
    ax.legend(fontsize=8)
    ax = axes[n][2]
    im_ = res["images"]
    txt = [f"{res['scene']}, {res['method']} ({res['kind']})",
           f"depths {res['depth_range_mm'][0]:.3f}-{res['depth_range_mm'][1]:.3f} mm, dot {dot:.3f} mm",
           *(f"gain {e['axis']} margin {e['margin_mm']:.2f} mm: {fmt(e['gain'])} (ratio {fmt(e['ratio'])}, "
             f"{e['points']} points)" for e in res["gain"]),
           *(f"centroid {a}: median {v['median']:.2f}, p90 {v['p90']:.2f} dots" for a, v in res["lobes"].items()),
           f"geometric: rel. L1 {fmt(im_['geometric']['l1_median'])} / {fmt(im_['geometric']['l1_worst'])}, "
           f"ratio {fmt(im_['geometric']['ratio_total'])} ({im_['geometric']['lit']} lit)"]
    if "wave" in im_:
        w = im_["wave"]
        txt.append(f"wave: rel. L1 {fmt(w['l1_median'])} / {fmt(w['l1_worst'])}, ratio {fmt(w['ratio_total'])} "
                   f"({w['lit']} lit)")
    u = res["uniformity"]
    txt.append(f"plane CV: target {fmt(u['target'], 4)}, Claim 1 {fmt(u.get('claim1'), 4)}, "
               f"Algorithm 1 {fmt(u.get('algorithm1'), 4)}")
    ax.text(0.0, 1.0, "\n".join(txt), va="top", fontsize=8, family="monospace", transform=ax.transAxes)
    ax.set_axis_off()
    fig.suptitle(f"{res['scene']} ({res['method']}): target | geometric display | wave display", fontsize=12)
    fig.tight_layout()
    return figure_bytes(fig, tight=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--out", default="out/real-depth")
    ap.add_argument("--scenes", nargs="*", default=None, help="default: every real-depth and bas-relief scene")
    ap.add_argument("--methods", nargs="*", default=["refined"], help="design methods of the real-depth scenes "
                    "(bas-reliefs: Claim 1, as the gallery says)")
    ap.add_argument("--quick", action="store_true", help="3 x 3 lights x the central view, geometric only")
    ap.add_argument("--lights", type=int, default=5, help="lights per axis (n x n), full run")
    ap.add_argument("--views", type=int, default=3, help="views per axis (n x n), full run")
    ap.add_argument("--wave-lights", type=int, default=25, help="lights judged in wave optics (the centre, "
                    "the corners, then the rest)")
    ap.add_argument("--wave-directions", type=int, default=None, help="default 16 prototype, 8 synthetic")
    ap.add_argument("--lobe-rows", type=int, default=9, help="rows (columns) of the lobe study")
    ap.add_argument("--replot", action="store_true", help="table and figures from the results saved in --out")
    ap.add_argument("--redo", nargs="*", choices=("traced", "uniformity"), default=None,
                    help="redo these measures of the results saved in --out (traced: depth gains and lobe "
                    "offsets; uniformity: the planes, with --quick the quick run's), keeping the images")
    ap.add_argument("--workers", type=int, default=None, help="run each scene and method as a Dask task on a "
                    "local cluster of N single-threaded worker processes")
    ap.add_argument("--scheduler", default=None, help="run the tasks on an existing Dask scheduler (tcp://host:8786)")
    args = ap.parse_args()
    out = Path(args.out)
    names = args.scenes or list(REAL_DEPTH + BAS_RELIEF)
    for n in names:
        if n not in REAL_DEPTH + BAS_RELIEF:
            raise SystemExit(f"error: unknown scene {n!r}; choose from {', '.join(REAL_DEPTH + BAS_RELIEF)}")
    t0 = time.perf_counter()
    results = []
    files: dict[str, bytes] = {}  # every output of the run, written as one set at the end
    units = [(name, method) for name in names for method in (args.methods if name in REAL_DEPTH else ["claim1"])]
    if args.replot or args.redo:
        for name, method in units:
            key = f"{name}-{method}"
            try:
                res, rows, curves, grid = load(out, key)
                if args.redo:
                    redo(name, method, res, curves, args, t0)
                    files.update(encoded(key, res, rows, curves, grid))
            except (Passive3DError, FileNotFoundError) as exc:
                print(f"error: {key}: {exc}")
                continue
            files[f"{key}.png"] = figure(res, rows, curves, grid)
            results.append(res)
    else:
        def arrived(done, total):
            log(f"{done}/{total} scene-method units done", t0)

        if args.workers is None and args.scheduler is None:
            outs = evaluate_all(units, args, progress=arrived)
        else:
            with dask_client(args.workers, args.scheduler) as client:
                outs = evaluate_all(units, args, client, arrived)
        for (name, method), o in zip(units, outs):
            key = f"{name}-{method}"
            if "error" in o:
                print(f"error: {key}: {o['error']}")
                continue
            files.update(encoded(key, o["res"], o["rows"], o["curves"], o["grid"]))
            files[f"{key}.png"] = figure(o["res"], o["rows"], o["curves"], o["grid"])
            results.append(o["res"])
    text = table(results)
    print("\n" + text)
    files["table.md"] = (text + "\n").encode()
    files["results.json"] = json.dumps(results, indent=1).encode()
    # one set: an interrupted run leaves the folder's old results whole, or the new ones
    atomic_write_set(out, files)
    print(f"\n{len(results)} evaluations in {time.perf_counter() - t0:.0f} s; wrote {out}/table.md, results.json, "
          "one figure, .json and .npz per scene and method")


if __name__ == "__main__":
    main()
