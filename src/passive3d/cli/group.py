"""The top-level ``passive3d`` click group and the registration of every stage's commands.

Every module in this package that defines ``COMMANDS`` (a list of click
commands or groups) is registered on the group, so each pipeline stage keeps
its commands beside its own code.
"""

from __future__ import annotations

import importlib
import pkgutil

import click

from . import __name__ as _package
from . import __path__ as _package_path
from .progress import META_KEY


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="passive3d")
@click.option("--progress/--no-progress", "progress", default=None,
              help="Draw progress bars on stderr (default: only when stderr is a terminal).")
@click.pass_context
def cli(ctx: click.Context, progress: bool | None) -> None:
    """Design and simulate a passive light- and viewpoint-sensitive 3D display."""
    ctx.meta[META_KEY] = progress


def get_cli() -> click.Group:
    """The top-level group with every stage's commands registered (once).

    Returns
    -------
    click.Group
    """
    if not cli.commands:
        for info in sorted(pkgutil.iter_modules(_package_path), key=lambda m: m.name):
            module = importlib.import_module(f"{_package}.{info.name}")
            for command in getattr(module, "COMMANDS", []):
                cli.add_command(command)
    return cli
