"""The ``figure`` group: the renderer's figures of a design.

Each subcommand runs an experiment of :mod:`passive3d.experiments` (the same
as ``passive3d report``) and writes its files through a presenter of
:mod:`passive3d.viz.presenters`. Other stages attach their own subcommands
with ``from passive3d.cli.figure import figure; figure.add_command(...)``;
importing this module has no side effects beyond defining the group.
"""

from __future__ import annotations

import json
from pathlib import Path

import click

from ..geometry import synthetic
from ..render import Sampling
from .paths import OUT_DIR
from .progress import bar

_SAMPLES = click.option("--samples", nargs=2, type=int, default=(4, 16), show_default=True,
                        help="positions and directions per pixel axis")
_ESTIMATOR = click.option("--estimator", type=click.Choice(["reference", "auto"]), default="reference",
                          show_default=True,
                          help="reference: every image sampled at --samples; auto: the converged hit-plane "
                               "estimator where it applies (as passive3d report does), else the reference")
_OUT = click.option("-o", "--output", "out_dir", type=OUT_DIR, required=True,
                    help="output folder")


@click.group("figure")
def figure() -> None:
    """Figures and animations (PNG, GIF and MP4) of a design or gallery scene."""


def _context(samples, estimator: str):
    from ..experiments.context import Context

    return Context(sampling=Sampling(*samples), estimator=estimator)


def _run(experiment, writer, design_spec, out_dir, desc, unit, **kw):
    from .render import load_design_or_gallery

    design = load_design_or_gallery(design_spec)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with bar(desc, unit) as progress:
        res = writer(experiment(design, progress=progress, **kw), out)
    click.echo(json.dumps({"output": str(out), **res}, default=float))


@figure.command("lighting-grid")
@click.argument("design")
@click.option("--n", type=int, default=7, show_default=True)
@_SAMPLES
@_ESTIMATOR
@_OUT
def lighting_grid_cmd(design, n, samples, estimator, out_dir):
    """Target vs display over an n x n grid of lights (Fig. 15) and a light-sweep GIF + MP4 (Fig. 10)."""
    from ..experiments.lighting import lighting_grid
    from ..viz.presenters.lighting import write_lighting_grid
    from ..viz.render_figures import require_video

    require_video()  # the MP4 encoder before the renders, not after

    _run(lighting_grid, write_lighting_grid, design, out_dir, "lighting grid", "light",
         ctx=_context(samples, estimator), n=n, sampled=True)


@figure.command("view-sweep")
@click.argument("design")
@click.option("--n", type=int, default=7, show_default=True)
@_SAMPLES
@_ESTIMATOR
@_OUT
def view_sweep_cmd(design, n, samples, estimator, out_dir):
    """Target and display across the viewing range."""
    from ..experiments.parallax import view_sweep
    from ..viz.presenters.parallax import write_view_sweep

    _run(view_sweep, write_view_sweep, design, out_dir, "view sweep", "view", ctx=_context(samples, estimator), n=n)


@figure.command("parallax")
@click.argument("design")
@_SAMPLES
@_ESTIMATOR
@_OUT
def parallax_cmd(design, samples, estimator, out_dir):
    """Red/cyan fusion of the extreme views with the measured disparity (Figs. 9, 14d)."""
    from ..experiments.parallax import parallax
    from ..viz.presenters.parallax import write_parallax

    _run(parallax, write_parallax, design, out_dir, "parallax", "image", ctx=_context(samples, estimator))


@figure.command("lightfield")
@click.argument("design")
@_OUT
def lightfield_cmd(design, out_dir):
    """Flatland lightfield overlay, target green, display red (Figs. 6, 16)."""
    from ..experiments.lightfields import lightfield_pairs
    from ..viz.presenters.lightfields import write_lightfield_pairs

    _run(lightfield_pairs, write_lightfield_pairs, design, out_dir, "lightfield", "incidence")


@figure.command("point-source")
@click.argument("design")
@_SAMPLES
@_ESTIMATOR
@_OUT
def point_source_cmd(design, samples, estimator, out_dir):
    """A point source moving in height (Fig. 11): PNG strip, GIF and MP4."""
    from ..experiments.lighting import point_source
    from ..viz.presenters.lighting import write_point_source
    from ..viz.render_figures import require_video

    require_video()  # the MP4 encoder before the renders, not after

    _run(point_source, write_point_source, design, out_dir, "point source", "height", ctx=_context(samples, estimator))


@figure.command("paraxial-vs-exact")
@click.argument("design", required=False)
@_OUT
def paraxial_vs_exact_cmd(design, out_dir):
    """Appendix B / Fig. 16 on plane targets (synthetic display unless DESIGN gives the geometry)."""
    from ..experiments.lightfields import paraxial_vs_exact
    from ..viz.presenters.lightfields import write_paraxial_vs_exact

    geom = synthetic()
    if design:
        from .render import load_design_or_gallery

        geom = load_design_or_gallery(design).geometry
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with bar("paraxial vs exact", "case") as progress:
        res = write_paraxial_vs_exact(paraxial_vs_exact(geom, progress=progress), out)
    click.echo(json.dumps({"output": str(out), **res}, default=float, indent=1))


@figure.command("nyquist")
@click.argument("design")
@click.option("--pitch", default=None, help="SLM cell pitch, e.g. 8um (default: the design's).")
@click.option("--wavelength", default=None, help="Illumination wavelength, e.g. 633nm (default: the design's).")
@_OUT
def nyquist_cmd(design, pitch, wavelength, out_dir):
    """The labelled Nyquist figure of DESIGN's SLM frames: per-cell phase steps, aliased cells, verdict."""
    from ..slm import SlmSettings, encode_design
    from ..slm.frames import DEFAULT_MAX_ALIASED
    from ..units import parse_length
    from ..viz.slm_figures import write_nyquist
    from .render import load_design_or_gallery

    d = load_design_or_gallery(design)
    over = {"pitch": parse_length(pitch) if pitch else None,
            "wavelength": parse_length(wavelength) if wavelength else None}
    # every cell may alias here: the figure shows where, the slm command refuses such a pitch
    frames = encode_design(d, SlmSettings.from_design(d, max_aliased_fraction=1.0, **over))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res = write_nyquist(frames, out, DEFAULT_MAX_ALIASED, Path(design).stem)
    click.echo(json.dumps({"output": str(out), **res}, default=float))


COMMANDS = [figure]
