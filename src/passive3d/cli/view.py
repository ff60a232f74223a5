"""``passive3d view DESIGN``: the interactive viewer on a local web page."""

from __future__ import annotations

import webbrowser
from pathlib import Path

import click


@click.command("view")
@click.argument("design", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--port", type=click.IntRange(0, 65535), default=0, show_default=True,
              help="Port on 127.0.0.1 (0: a free one).")
@click.option("--open/--no-open", "open_browser", default=False, help="Open the page in a browser.")
@click.option("--verbose", is_flag=True, help="Log every request to stderr.")
def view(design: Path, port: int, open_browser: bool, verbose: bool) -> None:
    """Serve DESIGN (.npz) in the browser: drag the light and the viewpoint."""
    from ..designfile import load_design
    from ..viewer import ViewerApp, make_server, serve_forever

    d = load_design(design)
    server = make_server(ViewerApp(d, name=design.name), port=port, verbose=verbose)
    if open_browser:
        webbrowser.open(server.url)
    serve_forever(server, echo=lambda m: click.echo(m, err=False))


COMMANDS = [view]
