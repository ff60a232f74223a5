"""The viewer's server: validation, asset confinement, methods, load, and a clean Ctrl-C."""

from __future__ import annotations

import io
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

from passive3d.brdf import isotropic
from passive3d.design.basrelief import claim1
from passive3d.designfile import save_design
from passive3d.errors import ConfigError
from passive3d.geometry import prototype
from passive3d.grid import Grid
from passive3d.scene import make_scene
from passive3d.viewer import LiveRenderer, ViewerApp, make_server, serve_in_thread

#: Resident-memory growth allowed over the load test after warm-up. The
#: renderer's bounded ray cache is full after warm-up; what remains is the
#: allocator's per-thread arena fragmentation (tens of MB with 8 threads).
#: A leak of even one traced bundle (~2.5 MB) per request would grow by
#: ~500 MB over the 200 requests, far above this limit.
RSS_GROWTH_LIMIT_MB = 64.0


#: Test images use 160 um pixels (96 x 54) to keep the suite fast.
TEST_GRID = Grid.centered((54, 96), 160e-6)


#: The test plane's footprint (m): 800 x 600 cells of 8 um, centred.
PLANE_FOOTPRINT = (-3.2e-3, 3.2e-3, -2.4e-3, 2.4e-3)


def plane_design(slm_shape=(1080, 1920), slm_pitch=8e-6):
    grid = Grid.centered((600, 800), 8e-6)
    scene = make_scene("plane", np.full(grid.shape, 33e-3), grid, None, (isotropic(0.008),), 80e-6)
    return claim1(scene, prototype(slm_shape=slm_shape, slm_pitch=slm_pitch))


@pytest.fixture(scope="module")
def design():
    return plane_design()


@pytest.fixture(scope="module")
def server(design):
    srv = make_server(ViewerApp(design, name="plane", renderer=LiveRenderer(design, grid=TEST_GRID)), port=0)
    serve_in_thread(srv)
    yield srv
    srv.shutdown()
    srv.server_close()


def get(server, path, method="GET", data=None):
    req = urllib.request.Request(server.url.rstrip("/") + path, method=method, data=data)
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, dict(r.headers), r.read()
    except urllib.error.HTTPError as e:
        return e.code, dict(e.headers), e.read()


def test_binds_loopback_on_a_free_port(server):
    host, port = server.server_address[:2]
    assert host == "127.0.0.1" and port > 0
    assert server.url == f"http://127.0.0.1:{port}/"


def test_page_assets_and_info(server, design):
    st_, h, body = get(server, "/")
    assert st_ == 200 and h["Content-Type"].startswith("text/html") and b"disc-light" in body
    for name, ctype in (("viewer.js", "text/javascript"), ("viewer.css", "text/css")):
        st_, h, body = get(server, f"/static/{name}")
        assert st_ == 200 and h["Content-Type"].startswith(ctype) and len(body) > 100
    st_, h, body = get(server, "/api/info")
    info = json.loads(body)
    assert info["display"]["angular_range"] == design.geometry.angular_range
    assert info["image"]["shape"] == list(TEST_GRID.shape)
    assert LiveRenderer(design).grid.shape == (108, 192)  # default: the prototype's 80 um dots


def test_render_png_is_the_image_grid(server):
    # the draft (2 x 2 positions, one direction per pixel) samples a glossy lobe at a few
    # points only; the converged image after release is certain to show the lit plane, as
    # bright as the target's over the plane's footprint (the image spans the whole layer;
    # beyond the footprint the target has nothing and the display is dark)
    grey = {}
    for side in ("target", "display"):
        for quality in ("draft", "fine"):
            st_, h, body = get(server, f"/api/render.png?side={side}&lx=0.004&vx=-0.004&quality={quality}")
            assert st_ == 200 and h["Content-Type"] == "image/png"
            im = Image.open(io.BytesIO(body))
            assert im.size == (TEST_GRID.nx, TEST_GRID.ny)
        grey[side] = np.asarray(im.convert("L"), dtype=float)
    X, Y = TEST_GRID.mesh()
    x0, x1, y0, y1 = PLANE_FOOTPRINT
    pitch = TEST_GRID.pitch[0]
    inside = (X > x0 + pitch) & (X < x1 - pitch) & (Y > y0 + pitch) & (Y < y1 - pitch)
    assert grey["target"][inside].mean() > 20
    assert grey["display"][inside].mean() == pytest.approx(grey["target"][inside].mean(), rel=0.1)


@pytest.mark.parametrize("path", [
    "/static/../app.py", "/static/%2e%2e/app.py", "/static/..%2fapp.py", "/static//etc/passwd",
    "/static/viewer.js/../../app.py", "/../../etc/passwd", "/static/%2F..%2F..%2Fapp.py",
    "/static/", "/static/index.html%00", "/viewer/app.py", "/etc/passwd",
])
def test_no_path_reaches_outside_the_assets(server, path):
    st_, _, body = get(server, path)
    assert st_ == 404
    assert b"import" not in body and b"root:" not in body


@pytest.mark.parametrize("query, word", [
    ("side=display&lx=abc", "'lx'"), ("side=display&lx=nan", "'lx'"), ("side=display&lx=inf", "'lx'"),
    ("side=display&vy=2", "'vy'"), ("side=sideways", "'side'"), ("lx=0.01", "'side'"),
    ("side=target&foo=1", "'foo'"), ("side=target&lx=1&lx=2", "2 times"),
    ("side=target&light=laser", "'light'"), ("side=target&optics=wave", "'optics'"),
    ("side=target&h_mm=0", "'h_mm'"), ("side=target&exposure=-1", "'exposure'"),
    ("side=target&quality=ultra", "'quality'"), ("side=target&size_deg=", "'size_deg'"),
    ("side=target&light=point&h_mm=1&radius_mm=50", "radius"),
    ("side=target&" + "a" * 3000, "longer"),
])
def test_bad_render_parameters_are_400_with_a_message(server, query, word):
    st_, h, body = get(server, "/api/render.png?" + query)
    assert st_ == 400, body
    assert h["Content-Type"].startswith("text/plain")
    assert word.encode() in body and b"Traceback" not in body


@pytest.mark.parametrize("path", ["/api/slopes.png?layer=middle&axis=x", "/api/slopes.png?layer=front",
                                  "/api/frame.png?layer=front&axis=x", "/api/info?x=1", "/?q=1"])
def test_other_endpoints_validate_too(server, path):
    assert get(server, path)[0] == 400


def test_slope_maps_and_frames(server):
    st_, h, body = get(server, "/api/slopes.png?layer=back&axis=x")
    assert st_ == 200 and Image.open(io.BytesIO(body)).size[0] <= 480
    st_, h, body = get(server, "/api/frame.png?layer=front")
    assert st_ in (200, 409)  # 409: the SLM stage says this design cannot be sampled
    if st_ == 200:
        assert Image.open(io.BytesIO(body)).size == (1920, 1080)


@pytest.mark.parametrize("method", ["POST", "PUT", "DELETE", "PATCH"])
def test_only_get_and_head(server, method):
    st_, h, _ = get(server, "/api/info", method=method, data=b"x=1" if method != "DELETE" else None)
    assert st_ == 405 and "GET" in h["Allow"]
    assert get(server, "/api/info", method="HEAD")[0] == 200


_NAMES = st.sampled_from(["side", "lx", "ly", "vx", "vy", "light", "h_mm", "size_deg", "optics",
                          "quality", "exposure", "radius_mm", "zz", "%00", ""])
_VALUES = st.one_of(st.sampled_from(["target", "display", "point", "collimated", "exact", "fine",
                                     "nan", "-inf", "1e309", "0", "", "%", "&", "=="]),
                    st.floats(-3, 3, allow_nan=False).map(lambda v: f"{v:.4g}"),
                    st.text(max_size=8))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(_NAMES, _VALUES), max_size=6))
def test_fuzzed_queries_never_fail_the_server(server, pairs):
    from urllib.parse import quote
    q = "&".join(f"{quote(k)}={quote(v)}" for k, v in pairs if not (k == "optics" and v == "exact"))
    st_, _, body = get(server, "/api/render.png?" + q)
    assert st_ in (200, 400), body[:200]


def _rss_mb() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def test_load_200_requests_8_concurrent(server):
    rng = np.random.default_rng(7)

    def one(i: int) -> tuple[int, int]:
        kind = i % 5
        if kind == 0:
            return 200, get(server, "/static/viewer.js")[0]
        if kind == 1:
            return 400, get(server, f"/api/render.png?side=target&lx={rng.uniform(2, 9):.3f}")[0]
        side = "target" if kind == 2 else "display"
        lx, ly = rng.uniform(-0.04, 0.04, 2)
        v = (i // 50) * 0.002  # a few viewpoints: traces and cache hits
        return 200, get(server, f"/api/render.png?side={side}&lx={lx:.5f}&ly={ly:.5f}&vx={v}")[0]

    # warm-up with the same request mix (every viewpoint traced once, allocator
    # arenas of all 8 threads populated), so the measured run is steady state
    with ThreadPoolExecutor(8) as pool:
        for _ in range(2):
            list(pool.map(one, range(200)))
    before = _rss_mb()
    with ThreadPoolExecutor(8) as pool:
        results = list(pool.map(one, range(200)))
    after = _rss_mb()
    bad = [(want, got) for want, got in results if want != got]
    assert not bad, bad[:5]
    assert server.app.errors_5xx == 0
    assert after - before < RSS_GROWTH_LIMIT_MB, (before, after)


def _cli(*args, **kw):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-c", "import sys; from passive3d.cli import main; sys.exit(main())",
                             *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, **kw)


def test_cli_view_serves_and_stops_cleanly_on_ctrl_c(tmp_path):
    # a coarse SLM keeps the file small; the command only has to serve it
    path = save_design(plane_design((270, 480), 32e-6), tmp_path / "plane.npz")
    proc = _cli("view", str(path))
    try:
        line = proc.stdout.readline()
        assert "http://127.0.0.1:" in line, line + proc.stderr.read()
        url = line.split()[3]
        with urllib.request.urlopen(url + "api/info", timeout=30) as r:
            assert json.loads(r.read())["name"] == "plane.npz"
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "stopping" in out and "Traceback" not in err


def test_cli_view_bad_file_is_one_line_error(tmp_path):
    bad = tmp_path / "broken.npz"
    bad.write_bytes(b"not a zip")
    proc = _cli("view", str(bad))
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert err.startswith("error:") and len(err.strip().splitlines()) == 1


def test_port_in_use_is_a_clear_error(server, design):
    from passive3d.errors import ConfigError
    with pytest.raises(ConfigError, match="cannot listen"):
        make_server(ViewerApp(design), port=server.server_address[1])


# -- hostile clients (regressions: each failed before the connection bounds) -------------------



def _raw(server, payload: bytes, timeout: float = 10.0) -> bytes:
    """Send raw bytes, read until the server closes or answers one response."""
    host, port = server.server_address[:2]
    with socket.create_connection((host, port), timeout=timeout) as s:
        s.sendall(payload)
        chunks = []
        try:
            while True:
                b = s.recv(65536)
                if not b:
                    break
                chunks.append(b)
                if b"\r\n\r\n" in b"".join(chunks):
                    head, _, body = b"".join(chunks).partition(b"\r\n\r\n")
                    n = [int(v) for k, v in (ln.split(b":", 1) for ln in head.split(b"\r\n")[1:] if b":" in ln)
                         if k.strip().lower() == b"content-length"]
                    if n and len(body) >= n[0]:
                        break
        except socket.timeout:
            pass
    return b"".join(chunks)


def test_non_numeric_content_length_is_400_not_a_dropped_connection(server):
    resp = _raw(server, b"POST /api/info HTTP/1.1\r\nHost: x\r\nContent-Length: abc\r\n\r\n")
    assert resp.startswith(b"HTTP/1.1 400"), resp[:80]
    assert b"Content-Length" in resp.partition(b"\r\n\r\n")[2]


@pytest.mark.parametrize("method", ["TRACE", "CONNECT", "BREW", "OPTIONS"])
def test_every_other_method_is_405(server, method):
    resp = _raw(server, f"{method} /api/info HTTP/1.1\r\nHost: x\r\nContent-Length: 0\r\n\r\n".encode())
    assert resp.startswith(b"HTTP/1.1 405"), resp[:80]
    assert b"Allow: GET, HEAD" in resp


@pytest.mark.parametrize("value", ["\u0661", "\uff11", "1\u0660", "nan", "inf", "0x1", "1_0"])
def test_numbers_are_ascii_decimals(server, value):
    from urllib.parse import quote
    st_, _, body = get(server, "/api/render.png?side=target&lx=" + quote(value))
    assert st_ == 400 and b"lx" in body


@pytest.fixture()
def small_server(design):
    srv = make_server(ViewerApp(design, name="plane", renderer=LiveRenderer(design, grid=TEST_GRID)), port=0,
                      max_connections=4, timeout=0.5)
    serve_in_thread(srv)
    yield srv
    srv.shutdown()
    srv.server_close()


def test_half_sent_requests_time_out_and_threads_stay_bounded(small_server):
    host, port = small_server.server_address[:2]
    # the page's info is computed once (the slope report: over a second in a fresh process);
    # the timed request below measures the server's recovery, not that first computation
    assert get(small_server, "/api/info")[0] == 200
    before = threading.active_count()
    socks = []
    for _ in range(40):  # ten times the bound: 4 served (and timed out), the rest answered 503
        s = socket.create_connection((host, port), timeout=5)
        s.sendall(b"GET /api/info HTTP/1.1\r\nHost: x\r\n")  # never finished
        socks.append(s)
    time.sleep(0.2)
    assert threading.active_count() - before <= 4
    busy = 0
    for s in socks:
        try:
            data = s.recv(200)
        except OSError:
            data = b""
        busy += data.startswith(b"HTTP/1.1 503")
        s.close()
    assert busy >= 36  # every connection past the bound was told at once
    time.sleep(0.8)  # the four held ones time out
    t0 = time.perf_counter()
    st_, _, _ = get(small_server, "/api/info")
    assert st_ == 200 and time.perf_counter() - t0 < 2.0


def test_idle_connection_is_closed_after_the_timeout(small_server):
    host, port = small_server.server_address[:2]
    with socket.create_connection((host, port), timeout=5) as s:
        t0 = time.perf_counter()
        assert s.recv(10) == b""  # closed by the server, no request ever sent
        assert 0.3 < time.perf_counter() - t0 < 3.0


def test_bad_server_bounds_are_one_line_errors(design):
    app = ViewerApp(design, name="plane", renderer=LiveRenderer(design, grid=TEST_GRID))
    with pytest.raises(ConfigError, match="max_connections"):
        make_server(app, max_connections=0)
    with pytest.raises(ConfigError, match="timeout"):
        make_server(app, timeout=float("nan"))
