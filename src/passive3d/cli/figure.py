"""The ``figure`` group: the renderer's figures of a design.

Other stages attach their own subcommands with
``from passive3d.cli.figure import figure; figure.add_command(...)``; importing
this module has no side effects beyond defining the group.
"""

from __future__ import annotations

import json
from pathlib import Path

import click
from tqdm import tqdm

from ..geometry import synthetic
from ..render import Sampling

_SAMPLES = click.option("--samples", nargs=2, type=int, default=(4, 16), show_default=True,
                        help="positions and directions per pixel axis")
_OUT = click.option("-o", "--output", "out_dir", type=click.Path(file_okay=False), required=True,
                    help="output folder")


@click.group("figure")
def figure() -> None:
    """Figures and animations (PNG, GIF and MP4) of a design or gallery scene."""


def _run(builder, design_spec, out_dir, total, desc, **kw):
    from .render import load_design_or_gallery

    design = load_design_or_gallery(design_spec)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with tqdm(total=total, desc=desc, unit="view") as bar:
        res = builder(design, out, progress=bar.update, **kw)
    click.echo(json.dumps({"output": str(out), **res}, default=float))


@figure.command("lighting-grid")
@click.argument("design")
@click.option("--n", type=int, default=7, show_default=True)
@_SAMPLES
@_OUT
def lighting_grid_cmd(design, n, samples, out_dir):
    """Target vs display over an n x n grid of lights (Fig. 15) and a light-sweep GIF + MP4 (Fig. 10)."""
    from ..viz.render_build import lighting_grid

    _run(lighting_grid, design, out_dir, n * n, "lighting grid", n=n, sampling=Sampling(*samples))


@figure.command("view-sweep")
@click.argument("design")
@click.option("--n", type=int, default=7, show_default=True)
@_SAMPLES
@_OUT
def view_sweep_cmd(design, n, samples, out_dir):
    """Target and display across the viewing range."""
    from ..viz.render_build import view_sweep

    _run(view_sweep, design, out_dir, n, "view sweep", n=n, sampling=Sampling(*samples))


@figure.command("parallax")
@click.argument("design")
@_SAMPLES
@_OUT
def parallax_cmd(design, samples, out_dir):
    """Red/cyan fusion of the extreme views with the measured disparity (Figs. 9, 14d)."""
    from ..viz.render_build import parallax

    _run(parallax, design, out_dir, 4, "parallax", sampling=Sampling(*samples))


@figure.command("lightfield")
@click.argument("design")
@_OUT
def lightfield_cmd(design, out_dir):
    """Flatland lightfield overlay, target green, display red (Figs. 6, 16)."""
    from ..viz.render_build import lightfield_figure

    _run(lightfield_figure, design, out_dir, 1, "lightfield")


@figure.command("point-source")
@click.argument("design")
@_SAMPLES
@_OUT
def point_source_cmd(design, samples, out_dir):
    """A point source moving in height (Fig. 11): PNG strip, GIF and MP4."""
    from ..viz.render_build import point_source

    _run(point_source, design, out_dir, 5, "point source", sampling=Sampling(*samples))


@figure.command("paraxial-vs-exact")
@click.argument("design", required=False)
@_OUT
def paraxial_vs_exact_cmd(design, out_dir):
    """Appendix B / Fig. 16 on plane targets (synthetic display unless DESIGN gives the geometry)."""
    from ..viz.render_build import paraxial_vs_exact

    geom = synthetic()
    if design:
        from .render import load_design_or_gallery

        geom = load_design_or_gallery(design).geometry
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with tqdm(total=6, desc="paraxial vs exact", unit="case") as bar:
        res = paraxial_vs_exact(geom, out, progress=bar.update)
    click.echo(json.dumps({"output": str(out), **res}, default=float, indent=1))


COMMANDS = [figure]
