"""Where the wave display's light goes, against the ray model: an energy budget and the images it explains.

step-edge-logos, Algorithm 1 (one front solution; the back layer redesigned per
variant, ``--gains``: the folded bumps' kink-restoration gain ``restore_peaks``).

**Budget** (``--budget``): one on-axis plane wave (light (0, 0)) through the
display, the wave simulator's four steps on the encoded frames, and the same
incidence traced as rays through the sampled layers (central-difference
slopes, bilinear between cells: ``optics.paraxial.trace_display``) and onto
the analytic target (``trace_target``). Printed:

* the wave run's accounting (fractions of the incident power): outgoing,
  lost at the back SLM (light that misses it) and on the way out (missing
  the front SLM); its residual is round-off;
* over the interior of the scene (0.5 mm from its border, the step's ramp
  ±0.6 mm left out), the power that leaves through that region per unit of
  incident power there, split by the angle from the mirror direction into
  bands: wave (the outgoing field masked to the region, its spectrum by
  Parseval) and rays (exit tangents of the rays leaving there);
* the mean image value that incidence gives at three views: (0, 0) (the
  mirror pair), (Ω/2, 0) and (0, Ω/2): each outgoing direction weighted by
  the overlap of a 1 deg light disc shifted by it with a 1 deg pupil (the
  image of a unit-radiance light disc when the display's response does not
  change across the disc), for the wave, the rays through the display and
  the target.

**One dot** (``--dot``): one periodic dot of the background's lobe (80 um,
β = 0.01 along x, 0.002 across), its reflected field's orders exactly (FFT of
the continuous profile on 400 samples, or held on 10 cells per dot at q
samples each) against the ray lobe of the same profile, weighted by the same
disc overlap at the three views: Eq. (7)'s parabola, the folded bump, the
folded bump on cells.

**Images** (``--images``): the judge of ``benchmarks/eval_real_depth.py``
(16 directions, frames; lit pairs: target mean >= 5 % of the brightest) on
``--pairs central``, the central view under the 6 lights of the 3 x 3 grid over
±Ω_M/2 nearest the centre (5 lit), or ``--pairs mirror``, the views (0, 0),
(±Ω/2, 0), (0, ±Ω/2), (Ω/2, -Ω/2) each at its mirror light: per pair the mean ratios wave / target, geometric /
target and wave / geometric, and over the lit pairs the rel. L1 and the mean
ratio (sum of means over sum of target means).

    PYTHONPATH=src python benchmarks/wave_energy.py --budget --gains 1 0.5 0
    PYTHONPATH=src python benchmarks/wave_energy.py --dot
    PYTHONPATH=src python benchmarks/wave_energy.py --images --gains 1 0.5
    PYTHONPATH=src python benchmarks/wave_energy.py --images --pairs mirror --gains 1 0.5

(budget ~1 min per gain; images ~10 min per gain on the shared 2-core machine.)
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from passive3d.brdf import bump_height_1d, bump_slope_1d, display_bump_height_1d, display_bump_slope_1d
from passive3d.design.backlayer import design_back_layer
from passive3d.design.core import Layer
from passive3d.design.methods import get_method
from passive3d.experiments import Context, render
from passive3d.experiments.realdepth import LIT_FRACTION, direction_grid
from passive3d.metrics import rel_l1
from passive3d.optics.paraxial import Rays, sampled_surface, trace_display, trace_target
from passive3d.render import CollimatedLight, OrthographicCamera
from passive3d.scene import gallery, target_surface
from passive3d.wave import WaveSettings, display_images, phases_from_design
from passive3d.wave.display import Sample, run_samples
from passive3d.wave.plan import make_plan
from passive3d.wave.sources import pupil_of, source_of

SCENE = "step-edge-logos"
#: angle bands from the mirror direction (tangent): the pupil's radius, its diameter (the reach of a
#: light disc and a pupil of 1 deg), the display's in-range deflections, the slope bound's 2 S_M, beyond
BANDS = ((0.0, 0.0087), (0.0087, 0.0175), (0.0175, 0.03), (0.03, 0.045), (0.045, 0.06), (0.06, 1.0))
#: region of the budget: inset from the scene's border, and the step's ramp left out (m)
INSET, STEP = 0.5e-3, 0.6e-3
RAYS = 2_000_000
TARGET_RAYS = 500_000
WAVE_LIGHTS = 6
DIRECTIONS = 16
ACCEPTANCE = np.radians(1.0)


def overlap(d: np.ndarray, r: float) -> np.ndarray:
    """Overlap of two discs of radius ``r`` whose centres are ``d`` apart, over one disc's area."""
    d = np.minimum(np.asarray(d, dtype=float), 2 * r)
    return (2 * r * r * np.arccos(d / (2 * r)) - 0.5 * d * np.sqrt(4 * r * r - d * d)) / (np.pi * r * r)


def variant(design, gain: float):
    """The design with its back layer redesigned at kink-restoration gain ``gain`` (same front layer)."""
    if gain == design.params["back"].get("restore_peaks"):
        return design
    bl = design_back_layer(design.scene, design.geometry, design.front.height, design.front.grid,
                           restore_peaks=gain)
    return dataclasses.replace(design, back=Layer(bl.height, bl.grid))


def budget(design) -> dict:
    """The energy budget of one on-axis plane wave (module docstring)."""
    geo, scene = design.geometry, design.scene
    lam, om = geo.wavelength, geo.angular_range
    r = np.tan(ACCEPTANCE / 2)
    views = [(0.0, 0.0), (om / 2, 0.0), (0.0, om / 2)]
    settings = WaveSettings(n_directions=1, max_memory=6 * 2 ** 30)
    ph = phases_from_design(design, settings.phases)
    src = source_of(CollimatedLight((0.0, 0.0)))
    plan = make_plan(ph, geo.layer_distance, src, tuple(pupil_of(OrthographicCamera(v)) for v in views), settings)
    x0, x1, y0, y1 = scene.footprint

    def inside(x, y):
        return (x > x0 + INSET) & (x < x1 - INSET) & (y > y0 + INSET) & (y < y1 - INSET) & (np.abs(x) > STEP)

    out = {}

    def visit(li, win, weight, U, p_in, j):
        u = np.fft.ifft2(U)
        g = win.grid
        mask = inside(g.x[None, :], g.y[:, None])
        # power through the region per incident sample there (unit plane wave: 1 per sample), by Parseval
        P = np.abs(np.fft.fft2(u * mask)) ** 2 / (u.size * mask.sum())
        ax = lam * (np.fft.fftfreq(win.shape[1], g.pitch[1]) + win.carrier[0])[None, :]
        ay = lam * (np.fft.fftfreq(win.shape[0], g.pitch[0]) + win.carrier[1])[:, None]
        rr = np.hypot(ax, ay)
        out["wave_bands"] = [float(P[(rr >= a) & (rr < b)].sum()) for a, b in BANDS]
        out["wave_views"] = [float((P * overlap(np.hypot(ax - v[0], ay - v[1]), r)).sum()) for v in views]

    energy = run_samples(ph, plan, src, [Sample((0.0, 0.0), 1.0)], settings, visit)
    out["energy"] = {"outgoing": energy.outgoing, **energy.lost, "residual": energy.residual}
    rng = np.random.default_rng(0)
    g = design.front.grid
    xs, ys = rng.uniform(g.x[0], g.x[-1], RAYS), rng.uniform(g.y[0], g.y[-1], RAYS)
    o = trace_display(sampled_surface(design.front.height, design.front.grid),
                      sampled_surface(design.back.height, design.back.grid), geo.layer_distance,
                      Rays(xs, ys, np.zeros(RAYS), np.zeros(RAYS), np.ones(RAYS, bool))).out
    seen = o.alive & inside(o.x, o.y)
    density = seen.sum() / inside(xs, ys).sum()
    rr = np.hypot(o.ax[seen], o.ay[seen])
    out["ray_bands"] = [float(np.mean((rr >= a) & (rr < b)) * density) for a, b in BANDS]
    out["ray_views"] = [float(np.mean(overlap(np.hypot(o.ax[seen] - v[0], o.ay[seen] - v[1]), r)) * density)
                        for v in views]
    tx, ty = rng.uniform(x0, x1, TARGET_RAYS), rng.uniform(y0, y1, TARGET_RAYS)
    keep = inside(tx, ty)
    n = int(keep.sum())
    t = trace_target(target_surface(scene), Rays(tx[keep], ty[keep], np.zeros(n), np.zeros(n), np.ones(n, bool))).out
    out["target_views"] = [float(np.mean(t.alive * overlap(np.hypot(t.ax - v[0], t.ay - v[1]), r))) for v in views]
    return out


def print_budget(gain: float, b: dict) -> None:
    e = b["energy"]
    print(f"\n== kink gain {gain:g}: wave accounting (fractions of the incident power): outgoing {e['outgoing']:.4f}, "
          f"missed the back SLM {e['back']:.4f}, missed the front SLM outward {e['front_return']:.4f}, "
          f"band {e['band']:.1e}, gaps {e['front_gaps']:.1e}, residual {e['residual']:.1e}")
    print("   power leaving the region per unit incident there, by angle from the mirror direction:")
    print("   band       " + " ".join(f"[{a:.4f},{b:.3f})" for a, b in BANDS) + "      all")
    for k in ("wave", "ray"):
        v = b[f"{k}_bands"]
        print(f"   {k:5s}      " + " ".join(f"{x:15.3f}" for x in v) + f" {sum(v):8.3f}")
    print("   image value, views (0,0) / (Om/2,0) / (0,Om/2):")
    for k in ("wave", "ray", "target"):
        print(f"   {k:6s}     " + " / ".join(f"{x:.4f}" for x in b[f"{k}_views"]))
    print("   wave/target " + " / ".join(f"{a / c:.3f}" for a, c in zip(b["wave_views"], b["target_views"]))
          + "   rays/target " + " / ".join(f"{a / c:.3f}" for a, c in zip(b["ray_views"], b["target_views"]))
          + "   wave/rays " + " / ".join(f"{a / c:.3f}" for a, c in zip(b["wave_views"], b["ray_views"])), flush=True)


def pairs_of(om: float, kind: str) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """``(light, view)`` pairs: ``"central"``, the 6 lights of the 3 x 3 grid over ±Ω_M/2 nearest the centre
    with the central view; ``"mirror"``, the views (0, 0), (±Ω/2, 0), (0, ±Ω/2), (Ω/2, -Ω/2) each at its
    mirror light (half-vector 0)."""
    if kind == "mirror":
        h = om / 2
        return [((-v[0], -v[1]), v) for v in ((0.0, 0.0), (h, 0.0), (-h, 0.0), (0.0, h), (0.0, -h), (h, -h))]
    lights, _ = direction_grid(om, 3, 1)
    order = sorted(range(len(lights)), key=lambda i: (round(float(np.hypot(*lights[i])), 12), i))[:WAVE_LIGHTS]
    return [(lights[i], (0.0, 0.0)) for i in order]


def one_dot(geo) -> None:
    """The one-dot comparison (module docstring), printed."""
    lam, om, dot = geo.wavelength, geo.angular_range, 80e-6
    r = np.tan(ACCEPTANCE / 2)
    views = [(0.0, 0.0), (om / 2, 0.0), (0.0, om / 2)]
    n = 400
    u = (np.arange(n) + 0.5) / n * dot - dot / 2

    def orders(h, samples):
        c = np.fft.fft(np.exp(4j * np.pi * h / lam)) / samples
        return np.fft.fftfreq(samples, 1 / samples) * lam / dot, np.abs(c) ** 2

    print("\n== one periodic dot (80 um, beta 0.01 x 0.002): wave / rays under 1 deg discs, views "
          "(0,0) / (Om/2,0) / (0,Om/2); power beyond |a_x| > 0.05")
    cases = [("parabola (Eq. 7)", bump_height_1d, bump_slope_1d, None), ("folded", display_bump_height_1d,
             display_bump_slope_1d, None)] + [(f"folded on 10 cells, q = {q}", display_bump_height_1d,
                                               display_bump_slope_1d, q) for q in (2, 8, 40)]
    for name, height, slope, q in cases:
        if q is None:
            hx, hy, m = height(u, 0.01, dot, "uniform"), height(u, 0.002, dot, "uniform"), n
        else:
            uc = (np.arange(10) + 0.5) / 10 * dot - dot / 2
            hx = np.repeat(height(uc, 0.01, dot, "uniform"), q)
            hy = np.repeat(height(uc, 0.002, dot, "uniform"), q)
            m = 10 * q
        ax, px = orders(hx, m)
        ay, py = orders(hy, m)
        gx, gy = 2 * slope(u, 0.01, dot, "uniform"), 2 * slope(u, 0.002, dot, "uniform")
        ratios = []
        for v in views:
            wave = float(np.sum(px[None, :] * py[:, None] * overlap(np.hypot(ax[None, :] - v[0], ay[:, None] - v[1]), r)))
            ray = float(np.mean(overlap(np.hypot(gx[None, :] - v[0], gy[:, None] - v[1]), r)))
            ratios.append(wave / ray)
        print(f"   {name:28s} " + " / ".join(f"{x:.3f}" for x in ratios) + f"   {px[np.abs(ax) > 0.05].sum():.3f}")


def images(design, kind: str = "central") -> dict:
    """The judge's images over ``pairs_of(kind)`` (module docstring)."""
    ctx = Context()
    settings = WaveSettings(n_directions=DIRECTIONS, max_memory=6 * 2 ** 30)
    ph = phases_from_design(design, settings.phases)
    rows = []
    for l, v in pairs_of(design.geometry.angular_range, kind):
        light, cam = CollimatedLight(l), OrthographicCamera(v)
        w = display_images(design, light, [cam], settings=settings, phases=ph)[0].values
        rows.append(((l, v), render(design, light, cam, "target", ctx).values,
                     render(design, light, cam, "display", ctx).values, w))
    tm = np.array([t.mean() for _, t, _, _ in rows])
    lit = tm >= LIT_FRACTION * tm.max()
    return {"rows": rows, "lit": lit}


def print_images(gain: float, res: dict, kind: str) -> None:
    print(f"\n== kink gain {gain:g}: images, {kind} pairs, 16 directions, frames")
    lw, lg, sw, sg, st = [], [], 0.0, 0.0, 0.0
    for ((l, v), t, g, w), on in zip(res["rows"], res["lit"]):
        print(f"   light ({l[0]:+.4f}, {l[1]:+.4f}) view ({v[0]:+.4f}, {v[1]:+.4f}) {'lit ' if on else 'dark'} target {t.mean():.4f}  "
              f"wave/target {w.mean() / t.mean():.3f}  geometric/target {g.mean() / t.mean():.3f}  "
              f"wave/geometric {w.mean() / g.mean():.3f}  rel. L1 wave {rel_l1(w, t):.3f} geometric {rel_l1(g, t):.3f}")
        if on:
            lw.append(rel_l1(w, t)); lg.append(rel_l1(g, t))
            sw, sg, st = sw + w.mean(), sg + g.mean(), st + t.mean()
    print(f"   lit pairs {len(lw)}: rel. L1 wave median / worst {np.median(lw):.3f} / {max(lw):.3f}, "
          f"geometric {np.median(lg):.3f} / {max(lg):.3f}; mean ratio wave {sw / st:.3f}, geometric {sg / st:.3f}",
          flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gains", type=float, nargs="*", default=[1.0, 0.5, 0.0],
                    help="kink-restoration gains of the back layer's folded bumps")
    ap.add_argument("--budget", action="store_true", help="the energy budget of one on-axis plane wave")
    ap.add_argument("--dot", action="store_true", help="one periodic dot, exactly")
    ap.add_argument("--images", action="store_true", help="the judge's images (--pairs)")
    ap.add_argument("--pairs", choices=("central", "mirror"), default="central",
                    help="central view under the 6 lights nearest the centre, or 6 mirror pairs")
    args = ap.parse_args()
    if not (args.budget or args.images or args.dot):
        args.budget = True
    t0 = time.perf_counter()
    scene, geo = gallery.load(SCENE)
    if args.dot:
        one_dot(geo)
        if not (args.budget or args.images):
            return
    base = get_method("algorithm1")(scene, geo)
    print(f"{SCENE}: Algorithm 1 designed in {time.perf_counter() - t0:.0f} s "
          f"(back layer: {base.params['back']['bump_profile']} bumps, kink gain {base.params['back']['restore_peaks']:g})")
    for gain in args.gains:
        d = variant(base, gain)
        if args.budget:
            print_budget(gain, budget(d))
        if args.images:
            print_images(gain, images(d, args.pairs), args.pairs)
        print(f"   [{time.perf_counter() - t0:.0f} s]", flush=True)


if __name__ == "__main__":
    main()
