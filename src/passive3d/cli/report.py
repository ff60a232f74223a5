"""``passive3d report DIR``: the paper's figures as a self-contained HTML report."""

from __future__ import annotations

import contextlib
from pathlib import Path

import click

from .paths import OutputPath
from .progress import nested_bars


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
        progress, on_section = stack.enter_context(nested_bars("report", "section"))
        if on_section is None:  # no bars (stderr is not a terminal): one line per section instead
            if on_dask:
                def progress(done, total):
                    click.echo(f"sections done {done}/{total} ...", err=True)
            else:
                def on_section(key):
                    click.echo(f"building {key} ...", err=True)
        index = build_report(outdir, only=only or None, quick=quick, progress=progress, on_section=on_section,
                             client=client)
    click.echo(f"report written to {index}")


COMMANDS = [report]
