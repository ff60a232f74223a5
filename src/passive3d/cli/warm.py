"""``passive3d warm``: compile the command line's numba kernels once, into the on-disk cache."""

from __future__ import annotations

import time

import click

from .progress import bar


@click.command("warm")
def warm_cmd() -> None:
    """Compile and cache every numba kernel the commands use (small inputs; ``make demo`` runs it)."""
    from ..warm import warm_kernels

    t0 = time.perf_counter()
    with bar("kernels", "part") as progress:
        seconds = warm_kernels(progress)
    for name, s in seconds.items():
        click.echo(f"  {name}: {s:.1f} s")
    click.echo(f"kernels compiled or loaded from the cache in {time.perf_counter() - t0:.1f} s")


COMMANDS = [warm_cmd]
