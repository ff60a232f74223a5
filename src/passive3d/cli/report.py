"""``passive3d report DIR``: the paper's figures as a self-contained HTML report."""

from __future__ import annotations

from pathlib import Path

import click

from .paths import OutputPath
from .progress import nested_bars


@click.command("report")
@click.argument("outdir", type=OutputPath("folder", path_type=Path))
@click.option("--only", multiple=True, help="Run only these sections (repeatable), e.g. --only fig3 --only fig17.")
@click.option("--quick", is_flag=True, help="Reduced sampling, fewer lights, views and scenes (a preview).")
def report(outdir: Path, only: tuple[str, ...], quick: bool) -> None:
    """Build the figure report into OUTDIR (index.html, one PNG per figure, report.json)."""
    from ..report import build_report

    with nested_bars("report", "section") as (progress, on_section):
        if on_section is None:  # no bars (stderr is not a terminal): one line per section instead
            def on_section(key):
                click.echo(f"building {key} ...", err=True)
        index = build_report(outdir, only=only or None, quick=quick, progress=progress, on_section=on_section)
    click.echo(f"report written to {index}")


COMMANDS = [report]
