"""``passive3d report DIR``: the paper's figures as a self-contained HTML report."""

from __future__ import annotations

from pathlib import Path

import click

from .paths import OutputPath


@click.command("report")
@click.argument("outdir", type=OutputPath("folder", path_type=Path))
@click.option("--only", multiple=True, help="Run only these sections (repeatable), e.g. --only fig3 --only fig17.")
@click.option("--quick", is_flag=True, help="Reduced sampling, fewer lights, views and scenes (a preview).")
def report(outdir: Path, only: tuple[str, ...], quick: bool) -> None:
    """Build the figure report into OUTDIR (index.html, one PNG per figure, report.json)."""
    from ..report import build_report

    index = build_report(outdir, only=only or None, quick=quick,
                         progress=lambda key: click.echo(f"building {key} ...", err=True))
    click.echo(f"report written to {index}")


COMMANDS = [report]
