"""Commands of the design stage: ``design``, ``feasibility``, ``inspect``, ``demo``."""

from __future__ import annotations

import json
import time
from pathlib import Path

import click
import numpy as np

from ..design.feasibility import depth_interval, slope_report
from ..design.methods import METHODS, get_method
from ..designfile import design_bytes, load_design, save_design, timings
from ..errors import ConfigError, FeasibilityError, SceneError
from ..geometry import PRESETS
from ..io import atomic_write_bytes, atomic_write_set, save_figure
from ..scene import Scene, gallery
from ..units import parse_length, parse_slope
from .paths import OUT_DIR
from .progress import bar


def resolve_scene(spec: str) -> tuple[Scene, object]:
    """A gallery name or a scene file (``.toml``) -> (scene, display geometry)."""
    path = Path(spec)
    if spec in gallery.GALLERY:
        return gallery.load(spec)
    if path.suffix.lower() == ".toml":
        if not path.is_file():
            raise SceneError(f"{spec}: no such scene file")
        try:
            from ..scene import config as scene_config
        except ImportError:  # pragma: no cover - the scene-file module ships with the package
            raise SceneError("scene files are not supported by this installation") from None
        return scene_config.load_scene_file(path)
    raise SceneError(f"{spec!r} is neither a gallery scene ({', '.join(sorted(gallery.GALLERY))}) "
                     "nor a .toml scene file")


def choose_method(scene: Scene, requested: str) -> str:
    """``auto``: Claim 1 for bas-relief scenes, Algorithm 1 when the scene has real depth."""
    if requested != "auto":
        get_method(requested)
        return requested
    lo, hi = scene.depth_range
    relief = hi - lo
    # bas-relief if the depth variation is small against the depth (Sec. 3)
    if relief <= 0.02 * lo or "algorithm1" not in METHODS:
        return "claim1"
    return "algorithm1"


def _write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


@click.command("design")
@click.argument("scene")
@click.option("-o", "--out", "out_dir", required=True, type=OUT_DIR,
              help="Output folder for the design file and its slope report.")
@click.option("--method", default="auto", show_default=True,
              help="Design method: auto, claim1, algorithm1, refined (as installed).")
@click.option("--depth", "c", default=None, help="Claim 1 base-plane depth, e.g. '33 mm' (default: median depth).")
@click.option("--t1", nargs=2, type=float, default=(0.0, 0.0), show_default=True,
              help="Claim 1 free lens shift (t1x t1y), dimensionless.")
@click.option("--force", is_flag=True, help="Write the design even if it violates the slope bounds.")
def design_cmd(scene: str, out_dir: str, method: str, c: str | None, t1: tuple[float, float], force: bool) -> None:
    """Design both display layers for SCENE (a gallery name or a .toml scene file)."""
    sc, geom = resolve_scene(scene)
    name = choose_method(sc, method)
    opts: dict = {}
    if name == "claim1":
        opts = {"c": parse_length(c) if c is not None else None, "t1": t1}
    elif c is not None:
        raise ConfigError("--depth only applies to --method claim1")
    t0 = time.perf_counter()
    if name == "refined":
        with bar("refined", "step") as progress:
            d = get_method(name)(sc, geom, progress=progress, **opts)
    else:
        d = get_method(name)(sc, geom, **opts)
    elapsed = time.perf_counter() - t0
    rep = slope_report(d)
    click.echo(f"{sc.name}: method {name}, designed in {elapsed:.3f} s")
    click.echo(rep.summary())
    if not rep.feasible and not force:
        raise FeasibilityError("design violates the slope bounds (see the report above); "
                               "nothing written — fix the scene, or pass --force to write it anyway")
    out = Path(out_dir)
    # named after what the user asked for: the gallery name or the scene file's stem
    stem = scene if scene in gallery.GALLERY else Path(scene).stem
    # the design and its report land together (one atomic swap of the folder's set); the run's
    # timings go into the report, so that the design file is the same bytes for the same inputs
    report = {**rep.to_json(), "timings_s": timings(d)}
    path, _ = atomic_write_set(out, {f"{stem}.npz": design_bytes(d),
                                     f"{stem}.slopes.json": (json.dumps(report, indent=2) + "\n").encode()})
    click.echo(f"wrote {path}")


@click.command("feasibility")
@click.argument("target", required=False)
@click.option("--display", "preset", default="prototype", show_default=True,
              type=click.Choice(sorted(PRESETS)), help="Display preset for the Claim 2 interval.")
@click.option("--layer-distance", default=None, help="Override D, e.g. '35 mm'.")
@click.option("--width", default=None, help="Plane width W, e.g. '7.7 mm' (Claim 2 mode).")
@click.option("--brdf-slope", default="0", show_default=True, help="S_BRDF, the largest bump slope.")
@click.option("--slope-bound", default=None, help="Override S_M (a slope such as 0.02).")
def feasibility_cmd(target: str | None, preset: str, layer_distance: str | None, width: str | None,
                    brdf_slope: str, slope_bound: str | None) -> None:
    """Claim 2 depth interval (with --width), or the slope report of TARGET (a design file or scene)."""
    if target is None:
        if width is None:
            raise ConfigError("give a design file / scene, or --width for the Claim 2 interval")
        kw = {}
        if layer_distance:
            kw["layer_distance"] = parse_length(layer_distance)
        if slope_bound:
            kw["slope_bound_override"] = parse_slope(slope_bound)
        g = PRESETS[preset](**kw)
        w = parse_length(width)
        sb = parse_slope(brdf_slope)
        iv = depth_interval(g.layer_distance, w, g.slope_bound, sb)
        click.echo(f"D = {g.layer_distance * 1e3:.2f} mm, W = {w * 1e3:.2f} mm, S_M = {g.slope_bound:.5f}, "
                   f"S_BRDF = {sb:.4f}")
        click.echo(f"feasible plane depths: {iv}")
        return
    if target.endswith(".npz"):
        d = load_design(target)
    else:
        sc, geom = resolve_scene(target)
        d = get_method(choose_method(sc, "auto"))(sc, geom)
    click.echo(slope_report(d).summary())


@click.command("inspect")
@click.argument("file", type=click.Path())
def inspect_cmd(file: str) -> None:
    """Print a summary of a design file."""
    d = load_design(file)
    g = d.geometry
    s = d.scene
    lo, hi = s.depth_range
    click.echo(f"design file: {file}")
    click.echo(f"  scene: {s.name} — {s.description}")
    click.echo(f"  method: {d.method}  params: {json.dumps(d.params)}")
    click.echo(f"  display: D = {g.layer_distance * 1e3:.3f} mm, SLM {g.slm_shape[1]}x{g.slm_shape[0]} "
               f"@ {g.slm_pitch * 1e6:.2f} um, λ = {g.wavelength * 1e9:.1f} nm, "
               f"T = {g.phase_range / np.pi:.2f}π, Ω_M = {g.angular_range:.4f}, S_M = {g.slope_bound:.5f}")
    for name, layer in (("front", d.front), ("back", d.back)):
        gr = layer.grid
        click.echo(f"  {name} layer: {gr.nx}x{gr.ny} samples @ {gr.pitch[1] * 1e6:.2f} um, "
                   f"height span {np.ptp(layer.height) * 1e6:.3f} um")
    click.echo(f"  target: {s.grid.nx}x{s.grid.ny} samples @ {s.grid.pitch[1] * 1e6:.2f} um, depth "
               f"{lo * 1e3:.4f}-{hi * 1e3:.4f} mm, {s.materials.shape[1]}x{s.materials.shape[0]} dots of "
               f"{s.dot_size * 1e6:.1f} um")
    for k, b in enumerate(s.brdfs):
        n = int(np.count_nonzero(s.materials == k))
        click.echo(f"  brdf {k}: {b.name} ({b.lobe}, beta_x={b.beta_x:g}, beta_y={b.beta_y:g}) on {n} dots")
    click.echo(slope_report(d).summary())


@click.command("demo")
@click.option("-o", "--out", "out_dir", default="out/demo", show_default=True, type=OUT_DIR)
def demo_cmd(out_dir: str) -> None:
    """Design the built-in bas-relief in front of and behind the back layer; write files and Fig. 3."""
    from ..viz.design_figures import plot_fig3, plot_slope_maps

    out = Path(out_dir)
    designs, labels, reports = [], [], {}
    for name in ("bunny-front", "bunny-behind"):
        sc, geom = gallery.load(name)
        t0 = time.perf_counter()
        d = get_method("claim1")(sc, geom)
        dt = time.perf_counter() - t0
        rep = slope_report(d)
        c = d.params["c_m"]
        where = "in front of" if c < geom.layer_distance else "behind"
        click.echo(f"{name}: target at {c * 1e3:.2f} mm, {where} the back layer (D = "
                   f"{geom.layer_distance * 1e3:.1f} mm); designed in {dt * 1e3:.1f} ms")
        click.echo(rep.summary())
        path = save_design(d, out / f"{name}.npz")
        click.echo(f"  wrote {path}")
        fig, _ = plot_slope_maps(d, rep, name)
        _save_fig(fig, out / f"{name}-slopes.png")
        designs.append(d)
        labels.append(f"{name} (c {'<' if c < geom.layer_distance else '>'} D)")
        reports[name] = rep.to_json()
    _write_text(out / "slope-report.json", json.dumps(reports, indent=2))
    fig, _ = plot_fig3(designs, labels)
    _save_fig(fig, out / "fig3-basrelief.png")
    click.echo(f"wrote {out / 'fig3-basrelief.png'} and {out / 'slope-report.json'}")


#: Resolution of the demo's figures (dots per inch).
DEMO_DPI = 110


def _save_fig(fig, path: Path) -> None:
    save_figure(fig, path, dpi=DEMO_DPI, tight=False)


COMMANDS = [design_cmd, feasibility_cmd, inspect_cmd, demo_cmd]
