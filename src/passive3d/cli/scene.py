"""Commands of the scene stage: ``scene list``, ``scene validate FILE``, ``scene show FILE|NAME``."""

from __future__ import annotations

from pathlib import Path

import click

from ..errors import ConfigError, SceneError
from ..geometry import PRESETS
from ..scene import gallery
from ..scene.config import LoadedScene, open_scene_file
from .paths import OUT_FILE


def _resolve(spec: str) -> tuple[LoadedScene, str | None]:
    """A gallery name or a ``.toml`` scene file -> the loaded scene and its preferred method."""
    if spec in gallery.GALLERY:
        entry = gallery.GALLERY[spec]
        scene, geometry = gallery.load(spec)
        from ..scene.occlusion import occlusion_report

        occ = occlusion_report(scene.depth, scene.grid, geometry.angular_range)
        notes = (f"gallery scene ({entry.figure}); designed with {entry.method}", occ.line())
        return LoadedScene(scene, geometry, entry.method, notes, occ), entry.method
    path = Path(spec)
    if path.suffix.lower() != ".toml":
        raise SceneError(f"{spec!r} is neither a gallery scene (see 'passive3d scene list') nor a .toml scene file")
    loaded = open_scene_file(path)
    return loaded, loaded.method


def _display(loaded: LoadedScene, preset: str | None):
    if preset is None:
        return loaded.geometry
    if preset not in PRESETS:
        raise ConfigError(f"--display must be one of {', '.join(sorted(PRESETS))}, got {preset!r}")
    return PRESETS[preset]()


@click.group("scene")
def scene_group() -> None:
    """Built-in scenes and scene files: list, validate, preview."""


@scene_group.command("list")
def list_cmd() -> None:
    """List the built-in gallery, one line each."""
    width = max(len(n) for n in gallery.GALLERY)
    for name, entry in gallery.GALLERY.items():
        click.echo(f"{name:<{width}}  [{entry.method}] {entry.description}")


@scene_group.command("validate")
@click.argument("file")
@click.option("--display", "preset", default=None, help="Check against this display preset instead of the file's.")
@click.option("--no-design", is_flag=True, help="Skip the trial design (Claim 2 check only).")
def validate_cmd(file: str, preset: str | None, no_design: bool) -> None:
    """Check a scene file (or gallery name): schema, sources, size, occlusion, feasibility.

    Exits 0 when the scene is valid and FEASIBLE on the display, 1 when it is
    valid but NOT FEASIBLE (the verdict says why), 2 when it is not valid.
    """
    from ..viz.scene_figures import scene_verdict

    loaded, method = _resolve(file)
    geometry = _display(loaded, preset)
    s = loaded.scene
    click.echo(f"{file}: scene {s.name!r} is valid")
    for line in loaded.notes:
        click.echo(f"  {line}")
    click.echo("  BRDFs: " + ", ".join(f"{b.name} ({b.lobe} {b.beta_x:g} x {b.beta_y:g})" for b in s.brdfs))
    verdict = scene_verdict(s, geometry, method, design=not no_design)
    for line in verdict.lines():
        click.echo(f"  {line}")
    if not verdict.feasible:
        raise click.exceptions.Exit(1)


@scene_group.command("show")
@click.argument("scene")
@click.option("-o", "--out", "out", default=None, type=OUT_FILE,
              help="Preview PNG to write (default: <name>-preview.png).")
@click.option("--display", "preset", default=None, help="Judge feasibility for this display preset.")
@click.option("--method", default=None, help="Design method for the verdict (default: the scene's).")
@click.option("--no-design", is_flag=True, help="Skip the trial design (Claim 2 check only).")
def show_cmd(scene: str, out: str | None, preset: str | None, method: str | None, no_design: bool) -> None:
    """Write a preview figure: depth, materials, BRDF lobes and the feasibility verdict."""
    from ..io import save_figure
    from ..viz.scene_figures import PREVIEW_DPI, plot_scene_preview, scene_verdict

    loaded, scene_method = _resolve(scene)
    geometry = _display(loaded, preset)
    verdict = scene_verdict(loaded.scene, geometry, method or scene_method, design=not no_design)
    path = Path(out) if out else Path(f"{loaded.scene.name}-preview.png")
    if path.suffix.lower() != ".png":
        raise ConfigError(f"--out must end in .png, got {str(path)!r}")
    fig, _ = plot_scene_preview(loaded.scene, geometry, verdict, loaded.notes)
    save_figure(fig, path, dpi=PREVIEW_DPI, tight=False)
    click.echo(f"wrote {path}")
    click.echo(f"  {verdict.lines()[0]}")


COMMANDS = [scene_group]
