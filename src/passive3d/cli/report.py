"""``passive3d report DIR``: the paper's figures as a self-contained HTML report."""

from __future__ import annotations

import contextlib
from pathlib import Path

import click

from .paths import OutputPath


@click.command("report")
@click.argument("outdir", type=OutputPath("folder", path_type=Path))
@click.option("--only", multiple=True, help="Run only these sections (repeatable), e.g. --only fig3 --only fig17.")
@click.option("--quick", is_flag=True, help="Reduced sampling, fewer lights, views and scenes (a preview).")
@click.option("--workers", default=None, type=click.IntRange(1, 256),
              help="Run the sections as Dask tasks on a local cluster of N worker processes.")
@click.option("--scheduler", default=None, help="Run the sections on an existing Dask scheduler (tcp://host:8786).")
def report(outdir: Path, only: tuple[str, ...], quick: bool, workers: int | None, scheduler: str | None) -> None:
    """Build the figure report into OUTDIR (index.html, one PNG per figure, report.json)."""
    from ..report import build_report

    on_dask = workers is not None or scheduler is not None
    with contextlib.ExitStack() as stack:
        client = None
        if on_dask:
            from ..sweep import dask_client

            client = stack.enter_context(dask_client(workers, scheduler))
        word = "sections done" if on_dask else "building"
        index = build_report(outdir, only=only or None, quick=quick, client=client,
                             progress=lambda key: click.echo(f"{word} {key} ...", err=True))
    click.echo(f"report written to {index}")


COMMANDS = [report]
