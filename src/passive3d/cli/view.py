"""``passive3d view DESIGN``: the interactive viewer on a local web page (DESIGN: a file or a folder of them)."""

from __future__ import annotations

import webbrowser
from pathlib import Path

import click


@click.command("view")
@click.argument("design", type=click.Path(path_type=Path))
@click.option("--port", type=click.IntRange(0, 65535), default=0, show_default=True,
              help="Port on 127.0.0.1 (0: a free one).")
@click.option("--open/--no-open", "open_browser", default=False, help="Open the page in a browser.")
@click.option("--verbose", is_flag=True, help="Log every request to stderr.")
def view(design: Path, port: int, open_browser: bool, verbose: bool) -> None:
    """Serve DESIGN (.npz, or a folder of them) in the browser: drag the light and the viewpoint.

    With a folder the page lists its design files and switches between them.
    """
    from ..designfile import load_design
    from ..viewer import FolderApp, ViewerApp, make_server, serve_forever

    if design.is_dir():
        app = FolderApp(design)
    else:
        app = ViewerApp(load_design(design), name=design.name)
    server = make_server(app, port=port, verbose=verbose)
    if open_browser:
        webbrowser.open(server.url)
    serve_forever(server, echo=lambda m: click.echo(m, err=False))


COMMANDS = [view]
