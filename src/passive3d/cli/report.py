"""``passive3d report DIR``: the paper's figures as a self-contained HTML report."""

from __future__ import annotations

from pathlib import Path

import click


@click.command("report")
@click.argument("outdir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--only", multiple=True, help="Run only these sections (e.g. fig3, claim2, fig12).")
def report(outdir: Path, only: tuple[str, ...]) -> None:
    """Build the figure report into OUTDIR (index.html plus one PNG per figure)."""
    from ..report import build_report

    index = build_report(outdir, only=only or None)
    click.echo(f"report written to {index}")


COMMANDS = [report]
