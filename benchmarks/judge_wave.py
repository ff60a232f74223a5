"""The physical judge: gallery displays in wave optics against their geometric targets.

For each scene a grid of collimated lights x telecentric views spanning the
design's angular range Ω (1 deg light and camera, the defaults):

* lights ``(g_i Ω, 0.2 Ω)``, views ``(-g_j Ω, -0.2 Ω)``, ``g = (-G, 0, G)``, so the
  diagonal i = j holds the three mirror pairs and the others have half-vectors
  ``(v + l)/2`` of ``G Ω/2`` and ``G Ω`` along x;
* per pair: the target (geometric, ``estimator="auto"``), the geometric
  display (``auto``: the hit-plane estimator) and the wave display
  (:func:`passive3d.wave.display_images`, one propagation per light shared by
  its views; the values ``render.image(..., estimator="wave")`` returns).

A pair is *lit* when its target's mean is at least ``LIT_FRACTION`` of the
brightest target of the scene, else *dark*. Lit pairs give the relative L1
of each display to the target and the mean ratio (display / target); dark
pairs give the stray light: the display's mean over the mean of the scene's
lit targets.

Then three questions, each on the scenes where it shows:

1. **Moiré.** The coefficient of variation (std / mean) of each image over
   the target's uniform regions (pixels whose 3 x 3 neighbourhood in the
   target varies by < 3 % of the target's mean, eroded by one pixel), on
   the lit pairs: stripes and rings raise it.
2. **Kink restoration.** Algorithm 1 scenes redesigned with
   ``design_back_layer(restore_peaks=0)`` (same front layer) and judged by
   both estimators on the same grid.
3. **Realism costs.** One lit pair, the default wave image (frames: LUT, wrap
   at the phase range, 8 bits) against: the wrapped unquantised phase, the
   continuous design phase, a 0.93 fill factor, fringing of 8 and 4 um FWHM,
   and a 20 nm LED (5 lines over ±1.5 FWHM); and 4x the directions, to size
   the judge's own direction sampling.

Choices made to fit the run in ~25 min on a shared 2-core machine (all printed):

* prototype scenes: ``G = 0.7``, 16 directions per light (the direction
  sampling's own rel. L1 is ~4 % at 16 on bunny-front, docs/wave-display.md);
* the four synthetic scenes (Sec. 6.1 display: 2000 x 2000 cells of 10 um,
  slopes to S_M = 0.25): their frames cannot be encoded (the front layer
  steps by more than π per cell), so the wave judge shows the design's
  continuous phase (``phases="design"``) on those cells, 8 directions,
  ``G = 0.3`` (0.06), and the pairs whose camera lies farther than 0.3 Ω
  from the mirror direction are left out: the window that holds them
  exceeds the memory budget;
* the synthetic targets (wide lobes) use the reference at Sampling(2, 8).

Run ``PYTHONPATH=src python benchmarks/judge_wave.py -o out/judge-wave``
(``--quick``: two scenes, 4 directions, no studies). Writes one figure and
one ``.npz`` of images per scene and ``judge.json`` there; ``--replot``
redoes the figures and tables from those files without simulating.

``--workers N`` (a local cluster of N single-threaded worker processes) or
``--scheduler tcp://host:8786`` runs the judge as Dask tasks through
:func:`passive3d.sweep.run_tasks`, in three rounds: each scene (and its
``restore_peaks=0`` variant) designed (:func:`design_unit`: the design and
the phases its wave images show come back); then every grid, one task per
light for its wave images (:func:`grid_unit`: one propagation per light,
shared by its views, as the wave simulation runs it) and one per pair for
its target and geometric display; then each pair of the studies
(:func:`pair_unit`: the moire check's 4x directions, every realism
variant), a spectrum's lines each a task (the LED variants: 5), summed here
in line order as :func:`passive3d.wave.display_images` sums them. A scene's
design, phases and hit cache go to each worker once (``run_tasks(shared=)``)
for all its tasks; only images come back. On Dask the wave runs use one FFT
thread (each worker is single-threaded; the images do not depend on it). The numbers are the serial run's
(:func:`judge`: the whole judge, nothing written: the same tasks in this
process); every figure, image file and ``judge.json`` of a run is written
after all results are in, as one file set (``passive3d.io.atomic_write_set``:
a reader sees the previous run's set or this one's, never a mix).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy import ndimage

from passive3d.design.backlayer import design_back_layer
from passive3d.design.core import Layer
from passive3d.design.methods import get_method
from passive3d.errors import Passive3DError
from passive3d.grid import Grid
from passive3d.io import atomic_write_set, check_output, figure_bytes
from passive3d.metrics import rel_l1
from passive3d.render import CollimatedLight, HitCache, OrthographicCamera, Sampling, image
from passive3d.scene import gallery
from passive3d.sweep import dask_client, run_tasks
from passive3d.wave import (
    SlmRealism,
    WaveSettings,
    display_images,
    display_line_sums,
    phases_from_design,
    sum_line_sums,
)
from passive3d.wave.spectra import led

PROTOTYPE = ("bunny-front", "bunny-behind", "bunny-glossy", "character-stage", "step-edge-logos",
             "step-edge-mirror")
SYNTHETIC = ("synthetic-step", "synthetic-relief", "synthetic-tilt", "synthetic-character")
LIT_FRACTION = 0.05
Y_FRACTION = 0.2
MEMORY = 6 * 2 ** 30
UNIFORM_TOL = 0.03
MIN_REGION = 9
#: a wave image brighter than this many times its row's target and geometric images gets its own grey scale
OWN_SCALE = 1.5
#: the synthetic targets' reference sampling (wide lobes: the policy picks the reference)
TARGET_SAMPLING = Sampling(2, 8)
KINK_SCENES = ("step-edge-logos", "synthetic-step")
#: scenes whose central pair is rendered again at 4x the directions (variation from the direction sampling)
MOIRE_CHECK = ("bunny-front", "step-edge-logos", "step-edge-mirror")
REALISM_SCENE = "bunny-front"
DEFAULT_VARIANT = "frames (default)"


@dataclass(frozen=True)
class Plan:
    """How one scene is judged: grid fraction G, wave settings, pair cut, target sampling."""

    fraction: float
    settings: WaveSettings
    max_offset: float | None  # largest |v + l| / Ω kept (None: all)
    target_sampling: Sampling | None


def plan_for(name: str, n_proto: int, n_syn: int) -> Plan:
    if name in SYNTHETIC:
        return Plan(0.3, WaveSettings(phases="design", n_directions=n_syn, max_memory=MEMORY), 0.3 + 1e-9,
                    TARGET_SAMPLING)
    return Plan(0.7, WaveSettings(n_directions=n_proto, max_memory=MEMORY), None, None)


def log(msg: str, t0: list) -> None:
    print(f"[{time.perf_counter() - t0[0]:7.1f} s] {msg}", flush=True)


def design_of(name: str):
    scene, geom = gallery.load(name)
    return get_method(gallery.GALLERY[name].method)(scene, geom)


def scene_name(spec) -> str:
    """The name of a unit's scene: a gallery name, or a ``(Scene, DisplayGeometry, method)`` triple's scene."""
    return spec if isinstance(spec, str) else spec[0].name


def designed(spec, tag: str = "", memo: dict | None = None):
    """The design of a unit's scene (``tag`` "-restore0": its back layer without kink restoration).

    ``memo`` keeps designs between the units of one process (the serial run passes one dict to
    every design task; on Dask each task gets its own copy: :func:`design_all` hands a variant its scene's design).
    """
    key = (scene_name(spec), tag)
    if memo is not None and key in memo:
        return memo[key]
    if tag:
        design = without_kink_restoration(designed(spec, "", memo))
    elif isinstance(spec, str):
        t = time.perf_counter()
        design = design_of(spec)
        print(f"{spec}: designed ({gallery.GALLERY[spec].method}) in {time.perf_counter() - t:.1f} s", flush=True)
    else:
        scene, geom, method = spec
        design = get_method(method)(scene, geom)
    if memo is not None:
        memo[key] = design
    return design


def without_kink_restoration(design):
    """The design with its back layer redone by ``design_back_layer(restore_peaks=0)`` (same front layer)."""
    b = design_back_layer(design.scene, design.geometry, design.front.height, design.front.grid, design.back.grid,
                          restore_peaks=0.0)
    return replace(design, back=Layer(b.height, b.grid), params={**design.params, "back": b.report()})


def grid_pairs(design, plan: Plan):
    """``[(light, [views])]`` of the scene's grid (views beyond ``max_offset`` left out) and the count left out."""
    om = design.geometry.angular_range
    g = (-plan.fraction, 0.0, plan.fraction)
    out, skipped = [], 0
    for gi in g:
        light = CollimatedLight((gi * om, Y_FRACTION * om))
        views = []
        for gj in g:
            if plan.max_offset is not None and abs(gi - gj) > plan.max_offset:
                skipped += 1
                continue
            views.append(OrthographicCamera((-gj * om, -Y_FRACTION * om)))
        out.append((light, views))
    return out, skipped


def pattern_l1(display: np.ndarray, target: np.ndarray) -> float:
    """Relative L1 of the images each over its own mean: the pattern, not the level."""
    return rel_l1(display / display.mean(), target / target.mean())


def summarise(rows: list[dict]) -> dict:
    """Lit/dark split and the judge's numbers for one scene."""
    tmeans = np.array([r["target"].mean() for r in rows])
    lit = tmeans >= LIT_FRACTION * tmeans.max()
    ref = float(tmeans[lit].mean())
    out = {"pairs": len(rows), "lit": int(lit.sum()), "lit_mean": ref}
    for k in ("wave", "geometric"):
        l1 = [rel_l1(r[k], r["target"]) for r, on in zip(rows, lit) if on]
        shape = [pattern_l1(r[k], r["target"]) for r, on in zip(rows, lit) if on]
        ratio = [float(r[k].mean() / r["target"].mean()) for r, on in zip(rows, lit) if on]
        stray = [float(r[k].mean() / ref) for r, on in zip(rows, lit) if not on]
        out[k] = {"l1_median": float(np.median(l1)), "l1_worst": float(np.max(l1)),
                  "pattern_median": float(np.median(shape)),
                  "ratio_median": float(np.median(ratio)),
                  "stray_median": float(np.median(stray)) if stray else None,
                  "stray_worst": float(np.max(stray)) if stray else None,
                  "stray_target": float(np.median([r["target"].mean() / ref for r, on in zip(rows, lit) if not on]))
                  if stray else None}
    for r, on in zip(rows, lit):
        r["lit"] = bool(on)
    return out


def uniform_mask(target: np.ndarray) -> np.ndarray:
    """Pixels in the target's uniform regions (3 x 3 range < UNIFORM_TOL of the mean, eroded by 1),
    without the regions of fewer than ``MIN_REGION`` pixels."""
    m = target.mean()
    rng = ndimage.maximum_filter(target, 3) - ndimage.minimum_filter(target, 3)
    mask = ndimage.binary_erosion((rng < UNIFORM_TOL * m) & (target > 0.2 * m), iterations=1)
    lab, n = ndimage.label(mask)
    sizes = ndimage.sum(mask, lab, index=np.arange(1, n + 1))
    return np.isin(lab, 1 + np.flatnonzero(sizes >= MIN_REGION))


def region_residual(values: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """``values / (its mean over each connected region of mask) - 1`` on the mask, 0 elsewhere."""
    lab, n = ndimage.label(mask)
    means = np.zeros(n + 1)
    means[1:] = ndimage.mean(values, lab, index=np.arange(1, n + 1))
    safe = np.where(means[lab] > 0, means[lab], 1.0)
    return np.where(mask, values / safe - 1.0, 0.0)


def stripe_peak(resid: np.ndarray) -> tuple[int, int]:
    """Frequency bin (ky, kx) of the strongest periodic component of a residual (the DC 3 x 3 left out)."""
    P = np.abs(np.fft.fft2(resid))
    P[np.ix_([0, 1, -1], [0, 1, -1])] = 0.0
    return np.unravel_index(int(np.argmax(P)), P.shape)


def stripe_amplitude(resid: np.ndarray, k: tuple[int, int], n: int) -> float:
    """Amplitude (relative to the mean) of the cosine at bin ``k`` (largest of its 3 x 3 bins) over ``n`` pixels."""
    P = np.abs(np.fft.fft2(resid))
    ky, kx = k
    near = [P[(ky + a) % P.shape[0], (kx + b) % P.shape[1]] for a in (-1, 0, 1) for b in (-1, 0, 1)]
    return float(2.0 * max(near) / n)


def moire(rows: list[dict]) -> dict:
    """Variation of each image over the target's uniform regions, lit pairs (medians).

    ``cov``: rms of ``value / region mean - 1`` (the coefficient of variation
    within each region); ``stripe``: amplitude, relative to the mean, of the
    geometric display's strongest periodic component (its period in pixels
    ``period_px``), measured at that same frequency in every image.
    """
    keys = ("target", "geometric", "wave")
    cov = {k: [] for k in keys}
    amp = {k: [] for k in keys}
    pixels, periods = [], []
    for r in rows:
        mask = uniform_mask(r["target"])
        if not r["lit"] or mask.sum() < 4 * MIN_REGION:
            continue
        res = {k: region_residual(r[k], mask) for k in keys}
        peak = stripe_peak(res["geometric"])
        f = np.hypot(np.fft.fftfreq(mask.shape[0])[peak[0]], np.fft.fftfreq(mask.shape[1])[peak[1]])
        pixels.append(int(mask.sum()))
        periods.append(float(1.0 / f))
        for k in keys:
            cov[k].append(float(np.sqrt(np.mean(res[k][mask] ** 2))))
            amp[k].append(stripe_amplitude(res[k], peak, int(mask.sum())))
    med = lambda v: float(np.median(v)) if v else None  # noqa: E731
    return {"pairs": len(pixels), "pixels": med(pixels), "period_px": med(periods),
            "cov": {k: med(v) for k, v in cov.items()}, "stripe": {k: med(v) for k, v in amp.items()}}


def _extent_mm(g) -> list[float]:
    return [1e3 * (g.origin[1] - g.pitch[1] / 2), 1e3 * (g.origin[1] + (g.nx - 0.5) * g.pitch[1]),
            1e3 * (g.origin[0] - g.pitch[0] / 2), 1e3 * (g.origin[0] + (g.ny - 0.5) * g.pitch[0])]


def _figure_row(fig, ax_row, r: dict, plan: Plan, lit_mean: float) -> None:
    """One pair: target and geometric display on one grey scale, the wave display on it too unless
    it is more than ``OWN_SCALE`` times brighter (then on its own, said in its title)."""
    ext = _extent_mm(r["grid"])
    top = max(float(r["target"].max()), float(r["geometric"].max()), 1e-12)
    wtop = float(r["wave"].max())
    own = wtop > OWN_SCALE * top
    if r["lit"]:
        sw, sg = (f"rel. L1 {rel_l1(r[k], r['target']):.2f}" for k in ("wave", "geometric"))
    else:
        sw, sg = (f"stray {r[k].mean() / lit_mean:.3f}" for k in ("wave", "geometric"))
    labels = (f"target ({r['estimators'][0]})" + ("" if r["lit"] else f", {r['target'].mean() / lit_mean:.3f}"),
              f"geometric display ({r['estimators'][1]}), {sg}",
              f"wave display ({plan.settings.n_directions} dirs, {plan.settings.phases}), {sw}"
              + (", own scale" if own else ""))
    for ax, k, lab in zip(ax_row, ("target", "geometric", "wave"), labels):
        vmax = wtop if (k == "wave" and own) else top
        im = ax.imshow(r[k], origin="lower", extent=ext, cmap="gray", vmin=0, vmax=vmax)
        ax.set_title(lab, fontsize=8)
        ax.set_xlabel("x (mm)")
        if k == "geometric" or (k == "wave" and own):
            fig.colorbar(im, ax=ax, shrink=0.8, label="radiance / light's" if k == "geometric" else "wave (own)")
    if not own:
        fig.colorbar(im, ax=ax_row[2], shrink=0.8, label="radiance / light's")
    ax_row[0].set_ylabel("y (mm)")
    ax_row[0].annotate(f"light ({r['light'][0]:+.4f}, {r['light'][1]:+.4f}), view ({r['view'][0]:+.4f}, "
                       f"{r['view'][1]:+.4f}) tangents, {'lit' if r['lit'] else 'dark'} pair",
                       (0, 1.13), xycoords="axes fraction", fontsize=10)


def figure(name: str, rows: list[dict], summary: dict, plan: Plan) -> bytes:
    """target | geometric display | wave display, for the central mirror pair and the brightest other pair (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    mirror = [r for r in rows if abs(r["light"][0] + r["view"][0]) < 1e-12]
    other = [r for r in rows if abs(r["light"][0] + r["view"][0]) >= 1e-12]
    show = [mirror[len(mirror) // 2]]
    if other:
        show.append(max(other, key=lambda r: r["target"].mean()))
    fig, axes = plt.subplots(len(show), 3, figsize=(14, 4.0 * len(show)), squeeze=False)
    fig.subplots_adjust(hspace=0.45, wspace=0.3)
    for ax_row, r in zip(axes, show):
        _figure_row(fig, ax_row, r, plan, summary["lit_mean"])
    fig.suptitle(f"{name}: target | geometric display | wave display ({summary['lit']}/{summary['pairs']} pairs lit)")
    return figure_bytes(fig, dpi=80, tight=True)


def npz_bytes(**arrays) -> bytes:
    """``np.savez_compressed`` of ``arrays`` into bytes (for one file set)."""
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def rows_npz(rows: list[dict], skipped: int, notes: list[str]) -> bytes:
    """The images and per-pair facts of one scene (so ``--replot`` redoes figures and tables without simulating)."""
    g = rows[0]["grid"]
    stack = {k: np.stack([r[k] for r in rows]) for k in ("target", "geometric", "wave")}
    facts = [{k: r[k] for k in ("light", "view", "estimators", "oversample", "window", "pupil", "outgoing")}
             for r in rows]
    return npz_bytes(**stack, grid=np.array([*g.shape, *g.pitch, *g.origin]),
                     facts=json.dumps({"pairs": facts, "skipped": skipped, "notes": notes}))


def load_rows(path: Path) -> tuple[list[dict], int, list[str]]:
    """Inverse of :func:`rows_npz` (the file it was written to)."""
    z = np.load(path)
    gv = z["grid"]
    grid = Grid((int(gv[0]), int(gv[1])), (gv[2], gv[3]), (gv[4], gv[5]))
    facts = json.loads(str(z["facts"]))
    rows = [{**f, "light": tuple(f["light"]), "view": tuple(f["view"]), "window": tuple(f["window"]),
             "target": z["target"][i], "geometric": z["geometric"][i], "wave": z["wave"][i], "grid": grid}
            for i, f in enumerate(facts["pairs"])]
    return rows, facts["skipped"], facts["notes"]


def design_unit(item: tuple, nd: int, ns: int, memo: dict | None = None, base=None) -> dict:
    """One scene's design (``item = (spec, tag)``, spec as :func:`scene_name`): a sweep task of the first round.

    ``base``: the scene's own design, for a variant's tag (else the variant designs it, or takes it
    from ``memo``). Returns the ``design``, the ``phases`` its wave images show (its plan's
    ``settings.phases``) and the ``notes`` (where its frames cannot be encoded), for the grid's tasks
    (:func:`grid_unit`).
    """
    spec, tag = item
    design = without_kink_restoration(base) if tag and base is not None else designed(spec, tag, memo)
    phases_kind = plan_for(scene_name(spec), nd, ns).settings.phases
    notes, frames = [], None
    try:
        frames = phases_from_design(design, "frames")
    except Passive3DError as exc:
        notes.append(f"frames refused: {exc}")
    phases = frames if phases_kind == "frames" and frames is not None else phases_from_design(design, phases_kind)
    return {"design": design, "phases": phases, "notes": notes}


def grid_unit(item: tuple, design, phases, cache: HitCache, nd: int, ns: int, fft_threads: int | None = None) -> dict:
    """One light's wave images, or one pair's ray images, of a scene's grid: a sweep task of the second round.

    ``item = (name, tag, light index, view index or None)``, the indices in :func:`grid_pairs`' order for
    the scene's plan (:func:`plan_for` with ``nd``, ``ns`` directions). View
    None: the wave display of every view of the light (:func:`passive3d.wave.display_images`: one
    propagation per light, shared by its views; ``phases`` shown); a view: the target and the geometric
    display of that pair (``estimator="auto"``, the hit tables from ``cache``). ``fft_threads``: the
    wave run's FFT threads in place of the settings' (:func:`with_fft_threads`).

    Returns ``{"wave": [per view: values, grid, pupil, outgoing], "seconds", "window", "oversample"}``,
    or ``{"target", "geometric", "estimators"}``.
    """
    name, _, li, vi = item
    plan = plan_for(name, nd, ns)
    light, views = grid_pairs(design, plan)[0][li]
    if vi is None:
        t = time.perf_counter()
        waves = display_images(design, light, views, settings=with_fft_threads(plan.settings, fft_threads),
                               phases=phases)
        return {"wave": [{"values": w.values, "grid": w.grid, "pupil": w.energy.pupil[i], "outgoing": w.energy.outgoing}
                         for i, w in enumerate(waves)], "seconds": time.perf_counter() - t,
                "window": waves[0].plan.shape, "oversample": waves[0].plan.oversample}
    cam = views[vi]
    tgt = image(design, light, cam, side="target", estimator="auto", sampling=plan.target_sampling, cache=cache)
    geo = image(design, light, cam, side="display", estimator="auto", cache=cache)
    return {"target": tgt.values, "geometric": geo.values, "estimators": (tgt.meta["estimator"], geo.meta["estimator"])}


def grid_rows(pairs: list, waves: list[dict], rays: list[dict], t0, label: str = "") -> list[dict]:
    """A scene's rows (one per pair, :func:`grid_pairs`' order) from its :func:`grid_unit` results:
    ``waves`` one per light, ``rays`` one per pair."""
    rows, k = [], 0
    for (light, views), w in zip(pairs, waves):
        for cam, wv in zip(views, w["wave"]):
            r = rays[k]
            k += 1
            rows.append({"light": light.direction, "view": cam.direction, "target": r["target"],
                         "geometric": r["geometric"], "wave": wv["values"], "grid": wv["grid"],
                         "estimators": r["estimators"], "oversample": w["oversample"], "window": w["window"],
                         "pupil": wv["pupil"], "outgoing": wv["outgoing"]})
        log(f"  {label}light ({light.direction[0]:+.4f}, {light.direction[1]:+.4f}): {len(views)} views, wave "
            f"{w['seconds']:.1f} s (window {w['window']}, q = {w['oversample']})", t0)
    return rows


def n_lines(settings: WaveSettings) -> int:
    """Lines of a run's spectrum (1: the design wavelength)."""
    return 1 if settings.wavelengths is None else len(settings.wavelengths)


def with_fft_threads(settings: WaveSettings, threads: int | None) -> WaveSettings:
    """``settings`` with ``threads`` FFT threads (None: as they are). The images do not depend on it (each
    transform of a batch is computed alone); on a single-threaded Dask worker one thread is faster
    (bunny-front, one light at 4 directions, NUMBA_NUM_THREADS=1: 9.5-9.8 s at 1, 12.3-14.5 s at -1)."""
    return settings if threads is None else replace(settings, workers=threads)


def pair_unit(item: tuple, design, fft_threads: int | None = None) -> dict:
    """One pair in wave optics, or one line of its spectrum: a sweep task of the studies.

    ``item = (label, light, view, settings, line)``; ``line`` None: the whole run
    (:func:`passive3d.wave.display_images`), returning the wave image's ``values``; an index:
    that line of the spectrum (:func:`passive3d.wave.display_line_sums`), returning its ``sums`` (:func:`pair_results`
    adds them up). Both give the ``seconds`` and the ``oversample`` the plan chose. ``fft_threads``: as
    :func:`grid_unit`'s.
    """
    _, light, view, settings, line = item
    settings = with_fft_threads(settings, fft_threads)
    t = time.perf_counter()
    if line is not None:
        sums, q = display_line_sums(design, CollimatedLight(light), [OrthographicCamera(view)], line,
                                    settings=settings)
        return {"sums": sums[0], "seconds": time.perf_counter() - t, "oversample": q}
    im = display_images(design, CollimatedLight(light), [OrthographicCamera(view)], settings=settings)[0]
    return {"values": im.values, "seconds": time.perf_counter() - t, "oversample": im.plan.oversample}


def pair_items(pair: tuple) -> list[tuple]:
    """The :func:`pair_unit` items of one study pair ``(label, light, view, settings)``: the whole run, or one
    per line of a spectrum of several."""
    k = n_lines(pair[3])
    return [(*pair, None)] if k == 1 else [(*pair, i) for i in range(k)]


def pair_results(pairs: list[tuple], got: list[dict]) -> list[dict]:
    """Each study pair's ``values``, ``seconds`` and ``oversample`` from the results of its :func:`pair_items`
    (a spectrum's lines summed in line order; seconds: the lines' sum)."""
    out, k = [], 0
    for pair in pairs:
        n = len(pair_items(pair))
        part, k = got[k:k + n], k + n
        if part[0].get("values") is not None:
            out.append(part[0])
            continue
        out.append({"values": sum_line_sums([p["sums"] for p in part], OrthographicCamera(pair[2])),
                    "seconds": sum(p["seconds"] for p in part), "oversample": part[0]["oversample"]})
    return out


def judge_scene(name: str, simulated, plan: Plan, files: dict, tag: str = "", replot: Path | None = None) -> dict:
    """Judge one design over its grid from its :func:`simulate_all` result (or reload its images from the
    folder ``replot``); its figure and images go into ``files`` (name: bytes, one file set)."""
    if replot is not None:
        rows, skipped, notes = load_rows(replot / f"{name}{tag}.npz")
    else:
        rows, skipped, notes = simulated
        files[f"{name}{tag}.npz"] = rows_npz(rows, skipped, notes)
    summary = summarise(rows)
    summary.update(moire=moire(rows), skipped_pairs=skipped, notes=notes, fraction=plan.fraction,
                   directions=plan.settings.n_directions, phases=plan.settings.phases,
                   oversample=sorted({r["oversample"] for r in rows}), windows=sorted({r["window"] for r in rows}))
    summary["per_pair"] = [{"light": r["light"], "view": r["view"], "lit": r["lit"],
                            "target_mean": float(r["target"].mean()),
                            "wave_l1": rel_l1(r["wave"], r["target"]) if r["lit"] else None,
                            "geometric_l1": rel_l1(r["geometric"], r["target"]) if r["lit"] else None,
                            "wave_mean": float(r["wave"].mean()), "geometric_mean": float(r["geometric"].mean()),
                            "pupil": r["pupil"], "outgoing": r["outgoing"]} for r in rows]
    files[f"{name}{tag}.png"] = figure(name + tag, rows, summary, plan)
    summary["_rows"] = rows
    return summary


def realism_variants(base: WaveSettings, lam0: float, labels=None) -> list[tuple[str, WaveSettings, str]]:
    """``(label, settings, reference label)`` of the realism study; each is compared with its reference.

    ``labels``: only these variants (None: all; a variant's reference must be kept with it)."""
    lam, w = led(lam0, 20e-9, 5)
    spectrum = {"wavelengths": tuple(float(v) for v in lam), "weights": tuple(float(v) for v in w)}
    d = DEFAULT_VARIANT
    every = [("wrapped (no 8-bit/LUT)", replace(base, phases="wrapped"), d),
            ("design phase (no wrap, no 8-bit)", replace(base, phases="design"), d),
            ("fill factor 0.93, gaps absorb", replace(base, realism=SlmRealism(fill_factor=0.93)), d),
            ("fill factor 0.93, gaps reflect unmodulated",
             replace(base, realism=SlmRealism(fill_factor=0.93, gap_amplitude=1.0)), d),
            ("fringing 8 um", replace(base, realism=SlmRealism(fringing=8e-6)), d),
            ("frames at q = 4", replace(base, oversample=4), d),
            ("fringing 4 um (q = 4)", replace(base, realism=SlmRealism(fringing=4e-6)), "frames at q = 4"),
            ("LED 20 nm (5 lines)", replace(base, **spectrum), d),
            ("LED 20 nm, design phase (no wrap)", replace(base, phases="design", **spectrum), "LED 20 nm (5 lines)"),
            (f"{4 * base.n_directions} directions", replace(base, n_directions=4 * base.n_directions), d)]
    return [v for v in every if labels is None or v[0] in labels]


def realism_pairs(name: str, rows: list[dict], plan: Plan, lam0: float, labels=None) -> list[tuple]:
    """Study pairs (:func:`pair_items`) of the realism study: every variant (of ``labels``) on the central mirror
    pair."""
    r = central_pair(rows)
    return [(name, r["light"], r["view"], st) for _, st, _ in realism_variants(plan.settings, lam0, labels)]


def realism(rows: list[dict], plan: Plan, lam0: float, done: list[dict], files: dict, t0,
            labels=None) -> list[dict]:
    """The realism switches on the central mirror pair, each against its reference (the default: frames),
    from their :func:`pair_unit` results ``done`` (in :func:`realism_variants`' order).

    The images go into ``files`` as ``realism.npz`` (``variant_<i>`` in the order of the returned list, and
    ``target``).
    """
    r = central_pair(rows)
    images = {DEFAULT_VARIANT: r["wave"]}
    mask = uniform_mask(r["target"])
    measured = mask.sum() >= 4 * MIN_REGION  # as moire(): else no stripe amplitude
    peak = stripe_peak(region_residual(r["geometric"], mask)) if measured else None

    def stripe(values):
        return stripe_amplitude(region_residual(values, mask), peak, int(mask.sum())) if measured else None

    out = [{"variant": DEFAULT_VARIANT, "reference": "-", "vs_reference": 0.0, "vs_target": rel_l1(r["wave"], r["target"]),
            "ratio": float(r["wave"].mean() / r["target"].mean()), "seconds": None, "oversample": r["oversample"],
            "stripe": stripe(r["wave"]), "stripe_geometric": stripe(r["geometric"]), "light": r["light"],
            "view": r["view"]}]
    for (label, _, ref), got in zip(realism_variants(plan.settings, lam0, labels), done):
        values = got["values"]
        images[label] = values
        out.append({"variant": label, "reference": ref, "vs_reference": rel_l1(values, images[ref]),
                    "vs_target": rel_l1(values, r["target"]), "ratio": float(values.mean() / r["target"].mean()),
                    "seconds": got["seconds"], "oversample": got["oversample"], "stripe": stripe(values)})
        log(f"  realism {label}: {got['seconds']:.1f} s, q = {got['oversample']}, rel. L1 to {ref} "
            f"{out[-1]['vs_reference']:.4f}", t0)
    files["realism.npz"] = npz_bytes(target=r["target"], **{f"variant_{i}": images[v["variant"]]
                                                             for i, v in enumerate(out)})
    return out


def fmt(v, p=3):
    return "-" if v is None else f"{v:.{p}f}"


def print_tables(results: dict, kinks: dict, real: list) -> None:
    print("\n| scene | pairs lit | wave rel. L1 median / worst | geometric rel. L1 median / worst | pattern rel. L1 "
          "wave / geometric | mean ratio wave / geometric | stray on dark pairs wave / geometric / target (median) |")
    print("|---|---|---|---|---|---|---|")
    for name, s in results.items():
        w, g = s["wave"], s["geometric"]
        print(f"| {name} | {s['lit']}/{s['pairs']} | {fmt(w['l1_median'])} / {fmt(w['l1_worst'])} | "
              f"{fmt(g['l1_median'])} / {fmt(g['l1_worst'])} | {fmt(w['pattern_median'])} / {fmt(g['pattern_median'])} | "
              f"{fmt(w['ratio_median'])} / {fmt(g['ratio_median'])} | "
              f"{fmt(w['stray_median'])} / {fmt(g['stray_median'])} / {fmt(w['stray_target'])} |")
    print("\n| scene | uniform pixels | CoV target / geometric / wave | stripe period (px) | stripe amplitude "
          "target / geometric / wave |\n|---|---|---|---|---|")
    for name, s in results.items():
        m = s["moire"]
        if not m["pairs"]:
            print(f"| {name} | no uniform region | - | - | - |")
            continue
        c, a = m["cov"], m["stripe"]
        print(f"| {name} | {m['pixels']:.0f} | {fmt(c['target'])} / {fmt(c['geometric'])} / {fmt(c['wave'])} | "
              f"{m['period_px']:.2f} | {fmt(a['target'], 4)} / {fmt(a['geometric'], 4)} / {fmt(a['wave'], 4)} |")
    if kinks:
        print("\n| scene, restore_peaks | wave rel. L1 median | geometric rel. L1 median | wave ratio | geometric ratio |"
              "\n|---|---|---|---|---|")
        for name, pair in kinks.items():
            for rp, s in pair.items():
                print(f"| {name}, {rp} | {fmt(s['wave']['l1_median'])} | {fmt(s['geometric']['l1_median'])} | "
                      f"{fmt(s['wave']['ratio_median'])} | {fmt(s['geometric']['ratio_median'])} |")
    if real:
        print(f"\nrealism on {REALISM_SCENE}, light {real[0].get('light')}, view {real[0].get('view')}; the "
              f"geometric display's stripe amplitude there {fmt(real[0]['stripe_geometric'], 4)}")
        print("| variant | q | rel. L1 to its reference | reference | rel. L1 to target | mean ratio | stripe amplitude "
              "| seconds |\n|---|---|---|---|---|---|---|---|")
        for v in real:
            print(f"| {v['variant']} | {v['oversample']} | {fmt(v['vs_reference'], 4)} | {v['reference']} | "
                  f"{fmt(v['vs_target'])} | {fmt(v['ratio'])} | {fmt(v['stripe'], 4)} | {fmt(v['seconds'], 1)} |")


def central_pair(rows: list[dict]) -> dict:
    """The lit mirror pair of the light at the centre of the grid."""
    return next(r for r in rows if r["lit"] and abs(r["light"][0]) < 1e-12 and abs(r["view"][0]) < 1e-12)


def moire_pair(name: str, rows: list[dict], plan: Plan) -> tuple:
    """Study pair ``(name, light, view, settings)`` of the moire check (:func:`pair_items`): the central pair at
    4x the directions."""
    r = central_pair(rows)
    return (name, r["light"], r["view"], replace(plan.settings, n_directions=4 * plan.settings.n_directions))


def moire_check(rows: list[dict], plan: Plan, fine: dict, t0) -> dict:
    """The central pair's wave image at 4x the directions (``fine``, its :func:`pair_unit` result):
    variation that is the direction sampling shrinks.

    Returns the coefficient of variation and the stripe amplitude (at the geometric
    display's strongest periodic component) of target, geometric, wave and wave at 4x.
    """
    r = central_pair(rows)
    n4 = 4 * plan.settings.n_directions
    mask = uniform_mask(r["target"])
    log(f"  moire check at {n4} directions: {fine['seconds']:.1f} s", t0)
    if mask.sum() < 4 * MIN_REGION:  # as moire(): too few uniform pixels to measure a variation
        return {"light": r["light"], "view": r["view"], "directions": [plan.settings.n_directions, n4],
                "pixels": int(mask.sum()), "period_px": None, "cov": None, "stripe": None}
    res = {k: region_residual(v, mask) for k, v in (("target", r["target"]), ("geometric", r["geometric"]),
                                                     ("wave", r["wave"]), ("wave_4x", fine["values"]))}
    peak = stripe_peak(res["geometric"])
    f = np.hypot(np.fft.fftfreq(mask.shape[0])[peak[0]], np.fft.fftfreq(mask.shape[1])[peak[1]])
    return {"light": r["light"], "view": r["view"], "directions": [plan.settings.n_directions, n4],
            "pixels": int(mask.sum()), "period_px": float(1 / f),
            "cov": {k: float(np.sqrt(np.mean(v[mask] ** 2))) for k, v in res.items()},
            "stripe": {k: stripe_amplitude(v, peak, int(mask.sum())) for k, v in res.items()}}


def print_checks(checks: dict) -> None:
    if not checks:
        return
    print("\n| scene (central pair) | directions | stripe period (px) | CoV target / geometric / wave / wave 4x | "
          "stripe amplitude target / geometric / wave / wave 4x |\n|---|---|---|---|---|")
    for name, c in checks.items():
        if c["cov"] is None:
            print(f"| {name} | {c['directions'][0]} / {c['directions'][1]} | no uniform region | - | - |")
            continue
        cv, a = c["cov"], c["stripe"]
        ks = ("target", "geometric", "wave", "wave_4x")
        print(f"| {name} | {c['directions'][0]} / {c['directions'][1]} | {c['period_px']:.2f} | "
              + " / ".join(fmt(cv[k]) for k in ks) + " | " + " / ".join(fmt(a[k], 4) for k in ks) + " |")


def run_studies(results: dict, sims: dict, contexts: dict, nd: int, ns: int, files: dict, t0,
                replot: Path | None, client=None, kink_scenes=KINK_SCENES, moire_scenes=MOIRE_CHECK,
                realism_scene: str | None = REALISM_SCENE, realism_labels=None) -> tuple[dict, list, dict]:
    """The kink restoration (from its grid's results in ``sims``), the realism costs and the moire check
    (their pairs as :func:`pair_unit` tasks on ``client``, a spectrum's lines each a task; reloaded from
    judge.json in the folder ``replot`` where they are there). ``contexts``: the :func:`design_all`
    results by ``(name, tag)`` (the designs)."""
    kinks = {}
    for name in [n for n in kink_scenes if n in results]:
        off = judge_scene(name, sims.get((name, "-restore0")), plan_for(name, nd, ns), files, tag="-restore0",
                          replot=replot)
        kinks[name] = {"1.0": results[name], "0.0": off}
        log(f"{name}: judged with restore_peaks = 0", t0)
    previous = json.loads((replot / "judge.json").read_text()) if replot is not None else {}
    moire_names = [] if previous.get("moire_check") else [n for n in moire_scenes if n in results]
    real_on = realism_scene in results and replot is None
    lam0 = contexts[(realism_scene, "")]["design"].geometry.wavelength if real_on else 0.0
    pairs = [moire_pair(n, results[n]["_rows"], plan_for(n, nd, ns)) for n in moire_names]
    if real_on:
        pairs += realism_pairs(realism_scene, results[realism_scene]["_rows"], plan_for(realism_scene, nd, ns),
                               lam0, realism_labels)
    items = [it for pair in pairs for it in pair_items(pair)]
    shared = {n: {"design": contexts[(n, "")]["design"]} for n in {p[0] for p in pairs}}  # one per scene
    got = run_tasks(pair_unit, items, client, progress=lambda k, n: log(f"  study tasks {k}/{n}", t0),
                    common={"fft_threads": fft_threads(client)}, shared=[shared[it[0]] for it in items]) if items else []
    done = pair_results(pairs, got)
    checks = previous.get("moire_check") or {
        n: moire_check(results[n]["_rows"], plan_for(n, nd, ns), got, t0) for n, got in zip(moire_names, done)}
    if realism_scene not in results:
        return kinks, [], checks
    if replot is not None:
        return kinks, previous["realism"], checks
    return kinks, realism(results[realism_scene]["_rows"], plan_for(realism_scene, nd, ns), lam0,
                          done[len(moire_names):], files, t0, realism_labels), checks


def fft_threads(client) -> int | None:
    """FFT threads of the wave runs: one on Dask (single-threaded workers), the settings' own serially."""
    return None if client is None else 1


def unit_label(unit: tuple) -> str:
    """``name`` + ``tag`` of a ``(spec, tag)`` unit (its files' stem)."""
    return scene_name(unit[0]) + unit[1]


def design_all(units: list[tuple], nd: int, ns: int, client=None, memo: dict | None = None, progress=None) -> dict:
    """:func:`design_unit` of every ``(spec, tag)``: serially (``client`` None) or as Dask tasks; by
    ``(name, tag)``.

    The scenes first, then the variants (``restore_peaks=0``), each from its scene's design where
    that is among the units (sent to the workers once), so no scene is designed twice.
    """
    common = {"nd": nd, "ns": ns, "memo": memo}
    first = [u for u in units if not u[1]]
    got = run_tasks(design_unit, first, client, progress=progress and (lambda k, n: progress(k, len(units))),
                    common=common)
    out = {(scene_name(spec), tag): g for (spec, tag), g in zip(first, got)}
    rest = [u for u in units if u[1]]
    bases = {k: {"base": v["design"]} for k, v in out.items()}
    got = run_tasks(design_unit, rest, client, progress=progress and (lambda k, n: progress(len(first) + k, len(units))),
                    common=common, shared=[bases.get((scene_name(spec), ""), {}) for spec, _ in rest]) if rest else []
    out.update({(scene_name(spec), tag): g for (spec, tag), g in zip(rest, got)})
    return {(scene_name(spec), tag): out[(scene_name(spec), tag)] for spec, tag in units}


def simulate_all(units: list[tuple], nd: int, ns: int, client=None, memo: dict | None = None, progress=None,
                 contexts: dict | None = None, t0: list | None = None) -> dict:
    """Every ``(spec, tag)`` unit's grid: ``(rows, skipped, notes)`` by ``(name, tag)``.

    Two rounds of tasks (serially with ``client`` None, else on Dask): each unit designed
    (:func:`design_all`; skipped where ``contexts`` holds its results), then its grid as
    :func:`grid_unit` tasks, one per light (its wave images) and one per pair (target and geometric
    display), all units' tasks in one sweep. A unit's design, phases and hit cache are shared by its
    tasks (``run_tasks(shared=)``: sent to each worker once); serially its tasks share one hit cache.
    """
    t0 = [time.perf_counter()] if t0 is None else t0
    if contexts is None:
        contexts = design_all(units, nd, ns, client, memo, progress)
    keys = [(scene_name(spec), tag) for spec, tag in units]
    labels = dict(zip(keys, map(unit_label, units)))
    grids = {k: grid_pairs(contexts[k]["design"], plan_for(k[0], nd, ns)) for k in keys}
    shared = {k: {"design": contexts[k]["design"], "phases": contexts[k]["phases"], "cache": HitCache(cover="range")}
              for k in keys}
    waves = [(k, (*k, li, None)) for k in keys for li in range(len(grids[k][0]))]  # the long tasks first
    rays = [(k, (*k, li, vi)) for k in keys for li, (_, views) in enumerate(grids[k][0]) for vi in range(len(views))]
    tasks = waves + rays
    got = run_tasks(grid_unit, [it for _, it in tasks], client, progress=progress,
                    common={"nd": nd, "ns": ns, "fft_threads": fft_threads(client)}, shared=[shared[k] for k, _ in tasks])
    out = {}
    for k in keys:
        w = [g for (kk, _), g in zip(waves, got) if kk == k]
        r = [g for (kk, _), g in zip(rays, got[len(waves):]) if kk == k]
        log(f"{labels[k]}: grid of {len(r)} pairs, {len(w)} lights", t0)
        out[k] = (grid_rows(grids[k][0], w, r, t0, f"{labels[k]} "), grids[k][1], contexts[k]["notes"])
    return out


def judge(specs: dict, nd: int, ns: int, client=None, studies: bool = True, replot: Path | None = None,
          kink_scenes=KINK_SCENES, moire_scenes=MOIRE_CHECK, realism_scene: str | None = REALISM_SCENE,
          realism_labels=None, t0: list | None = None) -> tuple[dict, dict]:
    """The whole judge: every scene's grid, then the studies; nothing written.

    ``specs`` maps scene names to unit specs (:func:`scene_name`: a gallery name or a
    ``(Scene, DisplayGeometry, method)`` triple). Three rounds of tasks, serially (``client``
    None) or on Dask: the designs (:func:`design_unit`; serially a ``restore_peaks=0`` variant
    starts from its scene's design, on Dask its task designs the scene itself), the grids
    (:func:`grid_unit`: per light its wave images, per pair its ray images), then the study pairs
    (:func:`pair_unit`: per pair, or per line of a spectrum). ``replot``: the folder of an
    earlier run, whose images are judged again without simulating. ``kink_scenes``,
    ``moire_scenes``, ``realism_scene`` and ``realism_labels`` (:func:`realism_variants`) pick
    the studies.

    Returns ``(record, files)``: the record (``scenes``, ``kinks``, ``realism``, ``moire_check``;
    the scenes' ``_rows`` hold their images) and the run's file set (name: bytes, ``judge.json``
    included), for one :func:`passive3d.io.atomic_write_set`.
    """
    t0 = [time.perf_counter()] if t0 is None else t0
    files: dict = {}
    units = [(spec, "") for spec in specs.values()]
    if studies:
        units += [(specs[n], "-restore0") for n in kink_scenes if n in specs]
    memo = None if client is not None else {}  # serially: a scene designed once for its variants
    contexts, sims = {}, {}
    if replot is None:
        contexts = design_all(units, nd, ns, client, memo, lambda k, n: log(f"{k}/{n} scenes designed", t0))
        sims = simulate_all(units, nd, ns, client, contexts=contexts, t0=t0,
                            progress=lambda k, n: log(f"  grid tasks {k}/{n}", t0))
    results = {name: judge_scene(name, sims.get((name, "")), plan_for(name, nd, ns), files, replot=replot)
               for name in specs}
    kinks, real, checks = ({}, [], {}) if not studies else run_studies(
        results, sims, contexts, nd, ns, files, t0, replot, client, kink_scenes, moire_scenes, realism_scene,
        realism_labels)
    record = {"scenes": results, "kinks": kinks, "realism": real, "moire_check": checks}
    drop = lambda d: {k: v for k, v in d.items() if k != "_rows"}  # noqa: E731
    files["judge.json"] = json.dumps(
        {"scenes": {k: drop(v) for k, v in results.items()},
         "kinks": {k: {rp: drop(s) for rp, s in p.items()} for k, p in kinks.items()}, "realism": real,
         "moire_check": checks},
        indent=1, default=lambda o: list(o) if isinstance(o, tuple) else str(o)).encode()
    return record, files


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--out", default="out/judge-wave")
    ap.add_argument("--directions", type=int, default=16, help="per light, prototype scenes")
    ap.add_argument("--synthetic-directions", type=int, default=8)
    ap.add_argument("--scenes", nargs="*", default=None)
    ap.add_argument("--quick", action="store_true", help="two scenes, 4 directions, no studies")
    ap.add_argument("--replot", action="store_true", help="figures and tables from the images saved in --out")
    ap.add_argument("--workers", type=int, default=None, help="run the units as Dask tasks on a local cluster of "
                    "N single-threaded worker processes")
    ap.add_argument("--scheduler", default=None, help="run the units on an existing Dask scheduler (tcp://host:8786)")
    args = ap.parse_args()
    out = check_output(args.out, kind="folder")
    t0 = [time.perf_counter()]
    names = args.scenes or (["bunny-front", "synthetic-step"] if args.quick else list(PROTOTYPE + SYNTHETIC))
    nd, ns = (4, 4) if args.quick else (args.directions, args.synthetic_directions)
    with (dask_client(args.workers, args.scheduler) if args.workers is not None or args.scheduler is not None
          else contextlib.nullcontext()) as client:
        record, files = judge({n: n for n in names}, nd, ns, client, studies=not args.quick,
                              replot=out if args.replot else None, t0=t0)
    results, kinks, real, checks = (record[k] for k in ("scenes", "kinks", "realism", "moire_check"))
    print(f"\njudge_wave: {len(names)} scenes, lights x views grid (module docstring), lit = target mean >= "
          f"{LIT_FRACTION} x the scene's brightest; {time.perf_counter() - t0[0]:.0f} s in all")
    for name, s in results.items():
        print(f"  {name}: G = {s['fraction']}, {s['directions']} directions, phases {s['phases']}, q {s['oversample']}, "
              f"windows {s['windows']}, pairs left out {s['skipped_pairs']}" + "".join(f"; {n}" for n in s["notes"]))
    print_tables(results, kinks, real)
    print_checks(checks)
    atomic_write_set(out, files)  # every figure, image file and judge.json of the run: one set
    print(f"wrote {out}/judge.json, one figure and one .npz of images per scene ({len(files)} files, one set)")


if __name__ == "__main__":
    main()
