"""The ``passive3d`` command line: a thin layer over library calls.

Every module in this package that defines ``COMMANDS`` (a list of click
commands or groups) is registered on the top-level group, so each pipeline
stage keeps its commands beside its own code.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys

import click

from ..errors import Passive3DError


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="passive3d")
def cli() -> None:
    """Design and simulate a passive light- and viewpoint-sensitive 3D display."""


def _register() -> None:
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{__name__}.{info.name}")
        for command in getattr(module, "COMMANDS", []):
            cli.add_command(command)


_register()


def main(argv: list[str] | None = None) -> int:
    """Console entry point: project errors become a one-line message and exit code 2."""
    try:
        cli.main(args=argv, prog_name="passive3d", standalone_mode=False)
    except Passive3DError as exc:
        click.echo(f"error: {exc}", err=True)
        return 2
    except click.exceptions.Abort:
        click.echo("aborted", err=True)
        return 130
    except click.ClickException as exc:
        exc.show()
        return exc.exit_code
    except click.exceptions.Exit as exc:
        return exc.exit_code
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
