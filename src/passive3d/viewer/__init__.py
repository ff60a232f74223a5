"""The interactive viewer: a local web page that renders target and display live.

``passive3d view DESIGN`` starts :func:`.server.make_server` on 127.0.0.1
with a :class:`.app.ViewerApp`; images are rendered per request by
:class:`.live.LiveRenderer` (the renderer's physics with traced rays reused
while only the light moves).
"""

from .app import ViewerApp
from .live import LiveRenderer, RayCache
from .server import make_server, serve_forever, serve_in_thread

__all__ = ["LiveRenderer", "RayCache", "ViewerApp", "make_server", "serve_forever", "serve_in_thread"]
