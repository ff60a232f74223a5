"""Where step-edge-mirror's wave rings come from: each layer's cells halved in turn.

The wave display of step-edge-mirror shows elliptical rings over both mirror planes
(docs/wave-display.md: the same with 4x the directions, with the frames or the design's
continuous phase, with more padding or more samples per cell), which the geometric display
does not have. A cell holds its phase over its whole width, so a layer of cells of pitch Δo is
the designed phase sampled at the cells plus its replicas tilted by ``m λ/Δo`` (the cells'
diffraction orders, amplitude about ``sinc(m + δ/2π)`` for a phase step δ per cell). Light
that takes a replica at one crossing of the layers and the opposite one at another leaves in
the designed direction but walked a different path between the layers: it interferes with the
designed light and can draw fringes.

Test: the central mirror pair in wave optics with the design's continuous phase (8 directions:
the rings do not change with the directions) on a frame of half-pitch cells (4 µm, 2160 x 3840),
each layer either

* ``8 um``: its 8 µm cells, each repeated 2 x 2 (exactly the 8 µm SLM; both layers at 8 µm run
  on the SLM's own frame), or
* ``4 um``: the design resampled on the 4 µm cells (replicas twice as far, steps half as large),

in the four combinations (``--runs``). Measures over each plane's interior (1 mm from the step,
10 % of the footprint from its border), :func:`ripple`: the fine ripple (the rings' arcs are 2-4
pixels apart), the broad ripple (blotches) and the plain CoV. The layer whose halving removes
the rings carries them.

Run ``PYTHONPATH=src python benchmarks/mirror_rings.py -o out/mirror-rings`` (four wave runs of
one light, 1-4 min each here; ``--replot`` redoes the measures and figure from the saved
images). Writes ``rings.png`` (target, geometric display and the four wave images),
``rings.json`` and the images in ``rings.npz``.
"""

from __future__ import annotations

import argparse
import io
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy import ndimage

from passive3d.design.methods import get_method
from passive3d.experiments import Context, render
from passive3d.grid import Grid
from passive3d.io import atomic_write_bytes, save_figure
from passive3d.render import CollimatedLight, OrthographicCamera
from passive3d.scene import gallery
from passive3d.slm.encoding import slm_grid
from passive3d.slm.frames import SlmSettings
from passive3d.wave import LayerPhases, WaveSettings, display_images, phases_from_design

SCENE = "step-edge-mirror"
#: Gaussian (sigma, m) of the broad ripple: keeps blotches, drops the rings and the direction sampling's speckle
SMOOTH = 0.12e-3
#: Gaussian (sigma, pixels) the fine ripple is taken against
FINE = 1.0
#: distance (m) from the step left out of each plane
STEP_CLEAR = 1.0e-3
BORDER = 0.1
MEMORY = 6 * 2 ** 30
RUNS = ("8/8", "4/8", "8/4", "4/4")


def blocks(phase: np.ndarray) -> np.ndarray:
    """Each cell as 2 x 2 cells of half the pitch (the same SLM on a finer frame)."""
    return np.kron(phase, np.ones((2, 2)))


def ripple(values: np.ndarray, grid: Grid, step_x: float) -> dict:
    """Fine ripple, broad ripple and CoV of each plane's interior (left: x < step, right: x > step).

    fine: the image less itself smoothed by a Gaussian of :data:`FINE` pixels, std over the mean;
    broad: the image smoothed by :data:`SMOOTH` less its least-squares quadratic over the region
    (without the planes' slow dimming toward the step), std over the mean; cov: std / mean.
    """
    X, Y = grid.mesh()
    ny, nx = values.shape
    by, bx = int(round(BORDER * ny)), int(round(BORDER * nx))
    inner = np.zeros(values.shape, bool)
    inner[by:ny - by, bx:nx - bx] = True
    smooth = ndimage.gaussian_filter(values, SMOOTH / grid.pitch[0], mode="nearest")
    fine = values - ndimage.gaussian_filter(values, FINE, mode="nearest")
    out = {}
    for side, m in (("left", X < step_x - STEP_CLEAR), ("right", X > step_x + STEP_CLEAR)):
        sel = inner & m
        x, y = X[sel] - X[sel].mean(), Y[sel] - Y[sel].mean()
        basis = np.stack([np.ones_like(x), x, y, x * x, x * y, y * y], axis=1)
        coef, *_ = np.linalg.lstsq(basis, smooth[sel], rcond=None)
        mean = float(values[sel].mean())
        out[side] = {"fine": float(fine[sel].std() / mean), "broad": float((smooth[sel] - basis @ coef).std() / mean),
                     "cov": float(values[sel].std() / mean), "mean": mean}
    return out


def line(key: str, r: dict) -> str:
    return (f"{key}: fine ripple {r['left']['fine']:.4f} / {r['right']['fine']:.4f}, broad {r['left']['broad']:.4f} / "
            f"{r['right']['broad']:.4f}, CoV {r['left']['cov']:.4f} / {r['right']['cov']:.4f} (left / right plane)")


def run_key(r: dict) -> str:
    return f"front_{r['front']}_back_{r['back']}".replace(" ", "_")


def replot(out: Path) -> None:
    z = np.load(out / "rings.npz")
    res = json.loads((out / "rings.json").read_text())
    g = res["grid"]
    grid = Grid((int(g[0]), int(g[1])), (g[2], g[3]), (g[4], g[5]))
    step_x = res["step_x_mm"] * 1e-3
    res["target"] = ripple(z["target"], grid, step_x)
    res["geometric"] = ripple(z["geometric"], grid, step_x)
    images = {}
    for r in res["runs"]:
        key = f"front {r['front']}, back {r['back']}"
        images[key] = z[run_key(r)]
        r.update(ripple(images[key], grid, step_x))
        print(line(key, r) + f", rel. L1 {r['rel_l1']:.3f}, ratio {r['ratio']:.3f}")
    print(line("geometric", res["geometric"]))
    atomic_write_bytes(out / "rings.json", json.dumps(res, indent=1).encode())
    figure(z["target"], z["geometric"], images, res, grid, out / "rings.png")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--out", default="out/mirror-rings")
    ap.add_argument("--directions", type=int, default=8)
    ap.add_argument("--runs", nargs="*", default=list(RUNS), choices=RUNS,
                    help="front/back cell pitch (um) of each wave run")
    ap.add_argument("--replot", action="store_true", help="measures and figure again from rings.npz / rings.json")
    args = ap.parse_args()
    out = Path(args.out)
    if args.replot:
        replot(out)
        return
    t0 = time.perf_counter()
    scene, geo = gallery.load(SCENE)
    design = get_method("refined")(scene, geo)
    light, cam = CollimatedLight((0.0, 0.0)), OrthographicCamera((0.0, 0.0))
    ctx = Context()
    target = render(design, light, cam, "target", ctx)
    geometric = render(design, light, cam, "display", ctx)
    grid = target.grid
    # the step: where the target's depth changes most along x
    col = int(np.argmax(np.abs(np.diff(scene.depth.mean(axis=0)))))
    step_x = float(scene.grid.origin[1] + (col + 0.5) * scene.grid.pitch[1])
    coarse = phases_from_design(design, "design")
    slm = SlmSettings.from_design(design)
    fine_slm = replace(slm, pitch=slm.pitch / 2, shape=(2 * slm.shape[0], 2 * slm.shape[1]))
    fine = phases_from_design(design, "design", slm=fine_slm)
    frame = slm_grid(fine_slm.shape, fine_slm.pitch)
    layers = {"8 um": (blocks(coarse.front), blocks(coarse.back)), "4 um": (fine.front, fine.back)}
    settings = WaveSettings(phases="design", n_directions=args.directions, max_memory=MEMORY)
    res = {"scene": SCENE, "pair": "light (0, 0), view (0, 0)", "directions": args.directions,
           "step_x_mm": 1e3 * step_x, "smooth_mm": 1e3 * SMOOTH, "grid": [*grid.shape, *grid.pitch, *grid.origin],
           "target": ripple(target.values, grid, step_x), "geometric": ripple(geometric.values, grid, step_x),
           "runs": []}
    images = {}
    for combo in args.runs:
        fname, bname = (f"{c} um" for c in combo.split("/"))
        t = time.perf_counter()
        # both on 8 um: the SLM's own frame (its 2 x 2 blocks on the fine frame are the same display)
        ph = coarse if combo == "8/8" else LayerPhases(layers[fname][0], layers[bname][1], frame,
                                                       coarse.wavelength, "design")
        w = display_images(design, light, [cam], settings=settings, phases=ph)[0]
        key = f"front {fname}, back {bname}"
        images[key] = w.values
        r = {"front": fname, "back": bname, "seconds": time.perf_counter() - t, "oversample": w.plan.oversample,
             "rel_l1": float(np.abs(w.values - target.values).sum() / target.values.sum()),
             "ratio": float(w.values.mean() / target.values.mean()), **ripple(w.values, grid, step_x)}
        res["runs"].append(r)
        print(f"[{time.perf_counter() - t0:6.0f} s] " + line(key, r) + f", rel. L1 {r['rel_l1']:.3f}, ratio "
              f"{r['ratio']:.3f} (q {r['oversample']}, {r['seconds']:.0f} s)", flush=True)
    print(line("geometric", res["geometric"]))
    atomic_write_bytes(out / "rings.json", json.dumps(res, indent=1).encode())
    buf = io.BytesIO()
    np.savez_compressed(buf, target=target.values, geometric=geometric.values,
                        **{run_key(r): images[f"front {r['front']}, back {r['back']}"] for r in res["runs"]})
    atomic_write_bytes(out / "rings.npz", buf.getvalue())
    figure(target.values, geometric.values, images, res, grid, out / "rings.png")


def figure(target, geometric, images: dict, res: dict, grid: Grid, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ext = [1e3 * (grid.origin[1] - grid.pitch[1] / 2), 1e3 * (grid.origin[1] + (grid.nx - 0.5) * grid.pitch[1]),
           1e3 * (grid.origin[0] - grid.pitch[0] / 2), 1e3 * (grid.origin[0] + (grid.ny - 0.5) * grid.pitch[0])]
    panels = [("target", target, res["target"]), ("geometric display", geometric, res["geometric"])] + [
        (f"wave, {k}", v, r) for (k, v), r in zip(images.items(), res["runs"])]
    rows = (len(panels) + 2) // 3
    fig, axes = plt.subplots(rows, 3, figsize=(14, 3.9 * rows), squeeze=False)
    top = max(float(target.max()), 1e-12)
    for ax in axes.flat[len(panels):]:
        ax.set_axis_off()
    for ax, (title, img, r) in zip(axes.flat, panels):
        im = ax.imshow(img, origin="lower", extent=ext, cmap="gray", vmin=0, vmax=1.2 * top)
        ax.set_title(f"{title}\nfine ripple {r['left']['fine']:.4f} / {r['right']['fine']:.4f}, CoV "
                     f"{r['left']['cov']:.3f} / {r['right']['cov']:.3f}", fontsize=9)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        fig.colorbar(im, ax=ax, shrink=0.8, label="radiance / light's")
    fig.suptitle(f"{res['scene']}, central mirror pair: wave display with each layer on 8 um or 4 um cells\n"
                 f"(fine ripple: std of the image less its {FINE:g}-pixel Gaussian blur / mean; CoV: std / mean; "
                 "left / right plane)", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)


if __name__ == "__main__":
    main()
