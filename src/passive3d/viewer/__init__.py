"""The interactive viewer: a local web page that renders target and display live.

``passive3d view DESIGN`` starts :func:`.server.make_server` on 127.0.0.1
with a :class:`.app.ViewerApp` (``passive3d view DIR``: a :class:`.folder.FolderApp`
of the folder's design files); images are rendered per request by
:class:`.live.LiveRenderer` (the renderer's physics with traced rays reused
while only the light moves).
"""

from .app import ViewerApp
from .folder import FolderApp, list_designs
from .guide import RangeCheck, check_range, degrees
from .live import LiveRenderer, RayCache
from .server import make_server, serve_forever, serve_in_thread

__all__ = ["FolderApp", "LiveRenderer", "RangeCheck", "RayCache", "ViewerApp", "check_range", "degrees",
           "list_designs", "make_server", "serve_forever", "serve_in_thread"]
