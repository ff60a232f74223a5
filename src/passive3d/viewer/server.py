"""The viewer's HTTP server: stdlib ``ThreadingHTTPServer`` on the loopback interface.

The stdlib server is kept over a web framework: the viewer has five GET
endpoints, no templates and no sessions, and this module is all the routing
glue it needs without another dependency. Its bounds:

* every connection has a socket timeout (:data:`CONNECTION_TIMEOUT`): a
  client that sends half a request, or nothing, is dropped after it;
* at most :data:`MAX_CONNECTIONS` connections are served at once; one more
  is answered ``503`` at once and closed (no thread piles up behind it);
* every method other than GET and HEAD, including ones the stdlib does not
  know (TRACE, CONNECT, made-up words), is answered ``405``;
* a request body is read only when its ``Content-Length`` is a plain decimal
  number of at most :data:`MAX_BODY` bytes, else ``400`` and the connection
  is closed;
* renders wait in the app's bounded :class:`~.queue.RenderQueue` (``503``
  with ``Retry-After`` beyond it, ``409`` for a client's superseded ones).
"""

from __future__ import annotations

import signal
import sys
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from ..errors import ConfigError
from .app import Response, ViewerApp, text

# The stdlib server is kept, measured (benchmarks/bench_handwritten.py, one keep-alive client,
# the same ViewerApp behind each, wall time on a shared 2-core machine): a framework would add
# 835 kB (werkzeug + markupsafe) or 1.7 MB (Flask and its five dependencies) and 0.3-0.7 s of
# import time (http.server 0.22 s, werkzeug 0.55 s, Flask 0.91 s), for seven paths that
# ViewerApp._dispatch routes in an if-chain (7-23 us a request, answer included). werkzeug's
# server answered in 0.65-2.2 ms a request, Flask in 1.2-5.1 ms; this server in 45-52 ms: the
# handler sends headers and body in two writes and, on a kept-alive connection, the second waits
# for the client's delayed ACK (Nagle). With TCP_NODELAY on its connections
# (disable_nagle_algorithm = True on _Handler, a StreamRequestHandler option, now set) it took
# 0.25 ms, faster than either framework.

#: The only interface the viewer listens on.
HOST = "127.0.0.1"
#: Seconds a connection may stay idle or take to send its request line and headers.
CONNECTION_TIMEOUT = 10.0
#: Connections served at once (each holds one thread); more are answered 503.
MAX_CONNECTIONS = 64
#: Largest request body read (and discarded) before answering 405 (bytes).
MAX_BODY = 1 << 16


class ViewerServer(ThreadingHTTPServer):
    """A threading HTTP server that answers with one :class:`ViewerApp`."""

    daemon_threads = True
    allow_reuse_address = True
    request_queue_size = 64

    def __init__(self, app: ViewerApp, port: int = 0, verbose: bool = False,
                 max_connections: int = MAX_CONNECTIONS, timeout: float = CONNECTION_TIMEOUT) -> None:
        self.app = app
        self.verbose = verbose
        self.connection_timeout = float(timeout)
        self.slots = threading.BoundedSemaphore(max_connections)
        super().__init__((HOST, port), _Handler)

    def process_request(self, request, client_address) -> None:
        """Serve in a thread while a slot is free; else answer 503 in this thread and close."""
        if not self.slots.acquire(blocking=False):
            try:
                request.settimeout(1.0)
                request.sendall(_BUSY)
            except OSError:
                pass
            self.shutdown_request(request)
            return
        try:
            super().process_request(request, client_address)
        except BaseException:
            self.slots.release()
            raise

    def process_request_thread(self, request, client_address) -> None:  # noqa: D102 (stdlib hook)
        try:
            super().process_request_thread(request, client_address)
        finally:
            self.slots.release()

    def handle_error(self, request, client_address) -> None:
        """One line, not a traceback, for a connection that broke (only with ``verbose``)."""
        if self.verbose:
            exc = sys.exc_info()[1]
            sys.stderr.write(f"{client_address[0]} connection error: {type(exc).__name__}: {exc}\n")

    def server_close(self) -> None:
        """Close the socket and stop the app's render worker (once its waiting renders are done)."""
        super().server_close()
        queue = getattr(self.app, "queue", None)
        if queue is not None:
            queue.close()

    @property
    def url(self) -> str:
        """The address the viewer listens on, ``http://host:port/``."""
        host, port = self.server_address[:2]
        return f"http://{host}:{port}/"


_BUSY = (b"HTTP/1.1 503 Service Unavailable\r\nContent-Type: text/plain; charset=utf-8\r\n"
         b"Content-Length: 36\r\nRetry-After: 1\r\nConnection: close\r\n\r\n"
         b"viewer busy: too many connections\r\n")


class _Handler(BaseHTTPRequestHandler):
    server: ViewerServer
    server_version = "passive3d-viewer"
    sys_version = ""
    protocol_version = "HTTP/1.1"
    timeout = CONNECTION_TIMEOUT
    # headers and body go out in two writes: no waiting for the client's delayed ACK (above)
    disable_nagle_algorithm = True

    def setup(self) -> None:
        """Apply the server's connection timeout before the stdlib wraps the socket."""
        self.timeout = self.server.connection_timeout
        super().setup()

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
        raw = (self.headers.get("Content-Length") or "0").strip()
        if not (raw.isascii() and raw.isdigit()):
            self.close_connection = True
            self._send_text(400, f"bad Content-Length {raw[:20]!r}: must be a decimal byte count")
            return
        length = int(raw)
        if 0 < length <= MAX_BODY:
            try:
                self.rfile.read(length)
            except OSError:  # includes the connection timeout: drop a client that stalls mid-body
                self.close_connection = True
                return
        elif length:
            self.close_connection = True
        self._answer(self.command)

    def _send_text(self, status: int, message: str) -> None:
        try:
            self._send(text(status, message))
        except (BrokenPipeError, ConnectionResetError):
            self.close_connection = True

    def __getattr__(self, name: str):
        # every method the stdlib would answer 501 (TRACE, CONNECT, unknown words) gets 405
        if name.startswith("do_"):
            return self._not_allowed
        raise AttributeError(name)

    def log_message(self, format: str, *args) -> None:  # noqa: A002 (stdlib signature)
        if self.server.verbose:
            sys.stderr.write(f"{self.address_string()} {format % args}\n")


def make_server(app: ViewerApp, port: int = 0, verbose: bool = False, max_connections: int = MAX_CONNECTIONS,
                timeout: float = CONNECTION_TIMEOUT) -> ViewerServer:
    """Bind the viewer to ``127.0.0.1:port`` (0 picks a free port).

    Parameters
    ----------
    app : ViewerApp
        What answers the requests.
    port : int
        TCP port in [0, 65535]; 0 picks a free one.
    verbose : bool
        Log every request and broken connection to stderr, one line each.
    max_connections : int
        Connections served at once; more are answered 503.
    timeout : float
        Seconds a connection may stay idle or stall mid-request.

    Returns
    -------
    ViewerServer

    Raises
    ------
    ConfigError
        If the port is out of range or already taken.
    """
    if not (isinstance(port, int) and 0 <= port <= 65535):
        raise ConfigError(f"port must be an integer in [0, 65535], got {port!r}")
    if not (isinstance(max_connections, int) and max_connections >= 1):
        raise ConfigError(f"max_connections must be a positive integer, got {max_connections!r}")
    if not (isinstance(timeout, (int, float)) and 0 < timeout < float("inf")):
        raise ConfigError(f"timeout must be a positive number of seconds, got {timeout!r}")
    try:
        return ViewerServer(app, port, verbose, max_connections, timeout)
    except OSError as exc:
        raise ConfigError(f"cannot listen on {HOST}:{port}: {exc.strerror or exc}") from None


def serve_in_thread(server: ViewerServer) -> threading.Thread:
    """Run ``server`` in a daemon thread (for tests and benchmarks); stop with ``server.shutdown()``.

    Parameters
    ----------
    server : ViewerServer
        A server from :func:`make_server`.

    Returns
    -------
    threading.Thread
        The started thread.
    """
    th = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    th.start()
    return th


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def serve_forever(server: ViewerServer, echo=print) -> None:
    """Serve until Ctrl-C (or SIGTERM), then shut down cleanly (closing the socket).

    Parameters
    ----------
    server : ViewerServer
        A server from :func:`make_server`.
    echo : callable(str)
        Where the start and stop lines go (default :func:`print`).
    """
    echo(f"passive3d viewer at {server.url}  (Ctrl-C stops it)")
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _interrupt)
    try:
        server.serve_forever(poll_interval=0.2)
    except KeyboardInterrupt:
        echo("stopping the viewer")
    finally:
        server.server_close()
