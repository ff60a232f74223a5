"""The viewer's HTTP server: stdlib ``ThreadingHTTPServer`` on the loopback interface."""

from __future__ import annotations

import signal
import sys
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from ..errors import ConfigError
from .app import Response, ViewerApp

#: The only interface the viewer listens on.
HOST = "127.0.0.1"


class ViewerServer(ThreadingHTTPServer):
    """A threading HTTP server that answers with one :class:`ViewerApp`."""

    daemon_threads = True
    allow_reuse_address = True
    request_queue_size = 64

    def __init__(self, app: ViewerApp, port: int = 0, verbose: bool = False) -> None:
        self.app = app
        self.verbose = verbose
        super().__init__((HOST, port), _Handler)

    @property
    def url(self) -> str:
        host, port = self.server_address[:2]
        return f"http://{host}:{port}/"


class _Handler(BaseHTTPRequestHandler):
    server: ViewerServer
    server_version = "passive3d-viewer"
    sys_version = ""
    protocol_version = "HTTP/1.1"

    def _send(self, resp: Response, head: bool = False) -> None:
        self.send_response(resp.status)
        self.send_header("Content-Type", resp.content_type)
        self.send_header("Content-Length", str(len(resp.body)))
        self.send_header("X-Content-Type-Options", "nosniff")
        for k, v in resp.headers.items():
            self.send_header(k, v)
        self.end_headers()
        if not head:
            self.wfile.write(resp.body)

    def _answer(self, method: str) -> None:
        resp = self.server.app.handle(method, self.path)
        try:
            self._send(resp, head=(method == "HEAD"))
        except (BrokenPipeError, ConnectionResetError):
            self.close_connection = True  # the page dropped a superseded request

    def do_GET(self) -> None:  # noqa: N802 (stdlib naming)
        self._answer("GET")

    def do_HEAD(self) -> None:  # noqa: N802
        self._answer("HEAD")

    def _not_allowed(self) -> None:
        length = int(self.headers.get("Content-Length") or 0)
        if 0 < length <= 1 << 16:
            self.rfile.read(length)
        else:
            self.close_connection = True
        self._answer(self.command)

    do_POST = do_PUT = do_DELETE = do_PATCH = do_OPTIONS = _not_allowed  # noqa: N815

    def log_message(self, format: str, *args) -> None:  # noqa: A002 (stdlib signature)
        if self.server.verbose:
            sys.stderr.write(f"{self.address_string()} {format % args}\n")


def make_server(app: ViewerApp, port: int = 0, verbose: bool = False) -> ViewerServer:
    """Bind the viewer to ``127.0.0.1:port`` (0 picks a free port).

    Raises
    ------
    ConfigError
        If the port is out of range or already taken.
    """
    if not (isinstance(port, int) and 0 <= port <= 65535):
        raise ConfigError(f"port must be an integer in [0, 65535], got {port!r}")
    try:
        return ViewerServer(app, port, verbose)
    except OSError as exc:
        raise ConfigError(f"cannot listen on {HOST}:{port}: {exc.strerror or exc}") from None


def serve_in_thread(server: ViewerServer) -> threading.Thread:
    """Run ``server`` in a daemon thread (for tests and benchmarks); stop with ``server.shutdown()``."""
    th = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    th.start()
    return th


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def serve_forever(server: ViewerServer, echo=print) -> None:
    """Serve until Ctrl-C (or SIGTERM), then shut down cleanly (closing the socket)."""
    echo(f"passive3d viewer at {server.url}  (Ctrl-C stops it)")
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _interrupt)
    try:
        server.serve_forever(poll_interval=0.2)
    except KeyboardInterrupt:
        echo("stopping the viewer")
    finally:
        server.server_close()
