"""A viewer of every design file in one folder: ``passive3d view DIR``.

:class:`FolderApp` answers like :class:`~.app.ViewerApp` and adds a
``design`` query parameter to every request: the name of one design file in
the folder. ``/api/designs`` lists them. Names are validated strictly: a plain
file name of ASCII letters, digits, ``.``, ``_`` and ``-`` ending in ``.npz``
(no separator, no ``..``, nothing hidden), that names a regular file found
directly in the folder when it was last listed; anything else is a 400 with a
one-line message. Designs are loaded on first use and the
:data:`KEEP` most recently used are kept (each holds its packed layers and
its own hit tables); all of them render on one shared
:class:`~.queue.RenderQueue`, one render at a time.
"""

from __future__ import annotations

import json
import re
import sys
import threading
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path
from urllib.parse import unquote_plus, urlsplit

from ..design.core import Design
from ..designfile import load_design
from ..errors import ConfigError, Passive3DError
from .app import Response, ViewerApp, load_assets, static_response, text
from .live import LiveRenderer
from .params import MAX_QUERY_LENGTH, QueryError
from .queue import MAX_WAITING, RenderQueue

__all__ = ["FolderApp", "list_designs"]

#: A design file's name as the viewer accepts it.
DESIGN_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,119}\.npz", re.ASCII)
#: Most design files listed (the first ones by name).
MAX_DESIGNS = 500
#: Loaded designs kept (least recently used dropped first).
KEEP = 2


def list_designs(folder: Path) -> list[str]:
    """The design files directly in ``folder``, by name.

    Parameters
    ----------
    folder : Path
        A folder.

    Returns
    -------
    list of str
        Names of the regular files (not links) whose names match
        :data:`DESIGN_NAME`, sorted, at most :data:`MAX_DESIGNS`.

    Raises
    ------
    ConfigError
        If ``folder`` is not a readable folder.
    """
    try:
        entries = [e for e in Path(folder).iterdir()
                   if DESIGN_NAME.fullmatch(e.name) and e.is_file() and not e.is_symlink()]
    except OSError as exc:
        raise ConfigError(f"cannot list designs in {folder}: {exc.strerror or exc}") from None
    return sorted(e.name for e in entries)[:MAX_DESIGNS]


class FolderApp:
    """The viewer of the design files in one folder, switchable by name.

    Parameters
    ----------
    folder : Path
        The folder of ``.npz`` design files.
    first : str, optional
        The design shown when a request names none; default the first by name.
    renderer : callable(Design) -> LiveRenderer, optional
        Makes each design's renderer (default :class:`LiveRenderer` with its
        default grid).
    keep : int
        Loaded designs kept (:data:`KEEP`).
    max_waiting : int
        Renders allowed to wait on the shared queue.

    Raises
    ------
    ConfigError
        If the folder holds no design file, or ``first`` is not one of them.
    """

    def __init__(self, folder: Path, first: str | None = None,
                 renderer: Callable[[Design], LiveRenderer] | None = None, keep: int = KEEP,
                 max_waiting: int = MAX_WAITING) -> None:
        self.folder = Path(folder)
        self.names = list_designs(self.folder)
        if not self.names:
            raise ConfigError(f"no design files (*.npz) in {self.folder}")
        if first is not None and first not in self.names:
            raise ConfigError(f"{first!r} is not a design file in {self.folder}")
        self.first = first or self.names[0]
        self.make_renderer = renderer or LiveRenderer
        self.keep = max(1, int(keep))
        self.queue = RenderQueue(max_waiting)
        self.assets = load_assets()
        self._apps: OrderedDict[str, ViewerApp] = OrderedDict()
        self._lock = threading.Lock()
        self.requests = 0
        self.errors_5xx = 0

    def designs(self) -> dict:
        """The listing the page shows (re-read from the folder)."""
        with self._lock:
            self.names = list_designs(self.folder) or self.names
        return {"designs": list(self.names), "current": self.first, "switchable": True,
                "folder": self.folder.name}

    def app(self, name: str) -> ViewerApp:
        """The viewer of design ``name`` (loaded on first use).

        Raises
        ------
        QueryError
            If ``name`` is not a design file of the folder.
        DesignFileError
            If the file does not load.
        """
        if not DESIGN_NAME.fullmatch(name):
            raise QueryError(f"parameter 'design' must be a design file name (letters, digits, '.', '_', '-', "
                             f"ending in .npz); got {name[:60]!r}")
        with self._lock:
            if name not in self.names:
                self.names = list_designs(self.folder) or self.names
            if name not in self.names:
                raise QueryError(f"no design {name[:60]!r} in this viewer's folder")
            app = self._apps.get(name)
            if app is None:
                path = self.folder / name
                if path.is_symlink() or path.resolve().parent != self.folder.resolve():
                    raise QueryError(f"no design {name[:60]!r} in this viewer's folder")
                design = load_design(path)
                app = ViewerApp(design, name=name, renderer=self.make_renderer(design), queue=self.queue)
                self._apps[name] = app
                while len(self._apps) > self.keep:
                    self._apps.popitem(last=False)
            self._apps.move_to_end(name)
            return app

    def handle(self, method: str, target: str) -> Response:
        """Answer one request (the ``design`` parameter picks the viewer); never raises.

        Parameters
        ----------
        method : str
            The HTTP method.
        target : str
            The request target (path and query).

        Returns
        -------
        Response
        """
        self.requests += 1
        try:
            resp = self._dispatch(method, target)
        except Passive3DError as exc:
            resp = text(400, f"bad request: {exc}")
        except Exception as exc:  # a bug, not bad input: one line, no traceback
            print(f"passive3d view: internal error on {target[:200]!r}: {type(exc).__name__}: {exc}",
                  file=sys.stderr)
            resp = text(500, f"internal error ({type(exc).__name__}); see the server's log")
        if resp.status >= 500 and resp.status != 503:
            self.errors_5xx += 1
        return resp

    def _dispatch(self, method: str, target: str) -> Response:
        parts = urlsplit(target)
        if len(parts.query) > MAX_QUERY_LENGTH:
            raise QueryError(f"query string longer than {MAX_QUERY_LENGTH} characters")
        pieces = [q for q in parts.query.split("&") if q] if parts.query else []
        named = [q for q in pieces if q.split("=", 1)[0] == "design"]
        if len(named) > 1:
            raise QueryError(f"parameter 'design' given {len(named)} times")
        if method in ("GET", "HEAD") and not named:  # the page and its assets need no design loaded
            page = static_response(self.assets, parts.path, parts.query)
            if page is not None:
                return page
        if parts.path == "/api/designs" and method in ("GET", "HEAD"):
            if pieces:
                raise QueryError("unknown parameter(s); allowed: none")
            return Response(200, "application/json", json.dumps(self.designs()).encode(),
                            {"Cache-Control": "no-store"})
        name = self.first
        if named:
            try:
                name = unquote_plus(named[0].split("=", 1)[1] if "=" in named[0] else "", errors="strict")
            except UnicodeDecodeError:
                raise QueryError("parameter 'design' is not valid UTF-8") from None
        rest = "&".join(q for q in pieces if q not in named)
        return self.app(name).handle(method, parts.path + ("?" + rest if rest else ""))
