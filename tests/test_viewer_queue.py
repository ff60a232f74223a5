"""The viewer under load: a bounded render queue, superseded work dropped, bounded caches and memory."""

from __future__ import annotations

import http.client
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from test_viewer_server import RSS_GROWTH_LIMIT_MB, TEST_GRID, _rss_mb, plane_design

from passive3d.errors import ConfigError
from passive3d.grid import Grid
from passive3d.render import HitCache
from passive3d.render.hitimage import table_tangent
from passive3d.render.hittable import hit_table, hit_table_nbytes
from passive3d.viewer import LiveRenderer, ViewerApp, make_server, serve_in_thread
from passive3d.viewer.app import make_camera, make_light
from passive3d.viewer.live import CACHE_ENTRIES, HIT_CACHE_BYTES, QUALITY
from passive3d.viewer.queue import Job, QueueFull, RenderQueue, Superseded

LIGHT = {"light": "collimated", "lx": 0.004, "ly": 0.0, "size_deg": 1.0, "h_mm": 100.0, "radius_mm": 0.5}


@pytest.fixture(scope="module")
def design():
    return plane_design((270, 480), 32e-6)


# -- the queue alone ---------------------------------------------------------------------------

class Gate:
    """A job body that blocks until released, counting its runs."""

    def __init__(self) -> None:
        self.go = threading.Event()
        self.started = threading.Event()
        self.runs = 0

    def __call__(self, job: Job):
        self.runs += 1
        self.started.set()
        while not self.go.wait(0.01):
            job.check()
        return ("done", job.key)


def _submit(q: RenderQueue, job: Job, out: list) -> threading.Thread:
    def run():
        try:
            out.append(q.submit(job))
        except Exception as exc:  # noqa: BLE001 (the test inspects what each request got)
            out.append(exc)
    th = threading.Thread(target=run)
    th.start()
    return th


def _until(pred, timeout=5.0):
    t0 = time.perf_counter()
    while not pred():
        assert time.perf_counter() - t0 < timeout, "timed out"
        time.sleep(0.005)


def test_queue_refuses_beyond_its_bound_at_once():
    q = RenderQueue(max_waiting=3)
    gate, out = Gate(), []
    ths = [_submit(q, Job(("k", 0), gate), out)]
    gate.started.wait(5)
    ths += [_submit(q, Job(("k", i), gate), out) for i in range(1, 4)]
    _until(lambda: q.waiting == 3)
    t0 = time.perf_counter()
    with pytest.raises(QueueFull, match="bound 3"):
        q.submit(Job(("k", 99), gate))
    assert time.perf_counter() - t0 < 0.5  # refused, not queued
    gate.go.set()
    for th in ths:
        th.join(5)
    assert sorted(out) == [("done", ("k", i)) for i in range(4)]
    assert q.counts["refused"] == 1 and q.counts["rendered"] == 4


def test_equal_requests_are_one_render():
    q = RenderQueue(max_waiting=2)
    gate, other, out = Gate(), Gate(), []
    ths = [_submit(q, Job("busy", other), out)]
    other.started.wait(5)
    ths += [_submit(q, Job("same", gate), out) for _ in range(10)]  # ten equal ones: one waiting job
    _until(lambda: q.counts["coalesced"] == 9)
    assert q.waiting == 1
    other.go.set()
    gate.go.set()
    for th in ths:
        th.join(5)
    assert gate.runs == 1 and out.count(("done", "same")) == 10


def test_newer_request_of_a_client_drops_its_waiting_and_cancels_its_running_fine():
    q = RenderQueue(max_waiting=4)
    fine, draft, other, out_fine, out_draft, out_other, out_new = Gate(), Gate(), Gate(), [], [], [], []
    t1 = _submit(q, Job("fine", fine, client="a", side="display", quality="fine", seq=1), out_fine)
    fine.started.wait(5)
    # the same client's other side, and another client's same side, are left alone
    t2 = _submit(q, Job("draft", draft, client="a", side="target", seq=1), out_draft)
    t3 = _submit(q, Job("b", other, client="b", side="display", seq=1), out_other)
    _until(lambda: q.waiting == 2)
    t4 = _submit(q, Job("new", lambda j: "new", client="a", side="display", seq=2), out_new)
    t1.join(5)
    assert isinstance(out_fine[0], Superseded) and q.counts["cancelled"] == 1
    assert q.counts["superseded"] == 0
    draft.go.set()
    other.go.set()
    for th in (t2, t3, t4):
        th.join(5)
    assert out_draft == [("done", "draft")] and out_other == [("done", "b")] and out_new == ["new"]
    # a waiting job of the same client and side is dropped without running
    gate, old, out_old, out_newer = Gate(), Gate(), [], []
    ta = _submit(q, Job("hold", gate), [])
    gate.started.wait(5)
    tb = _submit(q, Job("old", old, client="c", side="target", seq=1), out_old)
    _until(lambda: q.waiting == 1)
    tc = _submit(q, Job("newer", lambda j: "ok", client="c", side="target", seq=2), out_newer)
    tb.join(5)
    assert isinstance(out_old[0], Superseded) and old.runs == 0 and q.counts["superseded"] == 1
    gate.go.set()
    for th in (ta, tc):
        th.join(5)
    assert out_newer == ["ok"]
    q.close()


def test_bad_queue_bound_is_a_one_line_error():
    with pytest.raises(ConfigError, match="max_waiting"):
        RenderQueue(0)


# -- bounded caches ----------------------------------------------------------------------------

def test_hit_cache_keeps_at_most_its_bytes_least_recently_used_first(design):
    grids = [Grid.centered((20 + 4 * k, 30), 160e-6) for k in range(6)]
    one = hit_table(design, "target", grids[0], 0.05).nbytes
    cache = HitCache(max_bytes=3 * one + one // 2)
    for g in grids[:3]:
        cache.table(design, "target", g, 0, 0.05)
    cache.table(design, "target", grids[0], 0, 0.05)  # grids[0] now the most recently used
    for g in grids[3:]:
        cache.table(design, "target", g, 0, 0.05)
        assert cache.nbytes <= cache.max_bytes
    assert cache.built == 6
    _, dt = cache.table(design, "target", grids[-1], 0, 0.05)
    assert dt == 0.0  # kept
    assert cache.keeps(design, "target", grids[-1], 0, 0.05)
    # a table larger than the bound alone is returned, not kept
    small = HitCache(max_bytes=one // 2)
    tab, _ = small.table(design, "target", grids[0], 0, 0.05)
    assert tab.nbytes == one and len(small) == 0 and not small.keeps(design, "target", grids[0], 0, 0.05)
    with pytest.raises(ConfigError, match="max_bytes"):
        HitCache(max_bytes=-1)


@pytest.mark.parametrize("side", ["target", "display"])
def test_table_size_is_known_before_building(design, side):
    for t in (0.05, 0.3):
        assert hit_table_nbytes(design, side, TEST_GRID, t) == hit_table(design, side, TEST_GRID, t).nbytes


def test_banded_fine_trace_is_the_whole_trace(design):
    r = LiveRenderer(design, grid=TEST_GRID)
    cam = make_camera({"vx": 0.01, "vy": -0.004})
    whole = r._trace("display", "exact", cam, QUALITY["fine"])
    banded = r._trace_banded("display", "exact", cam, whole.sampling, lambda: None)
    for k in ("ex", "ey", "lx", "ly"):
        # the same rays to rounding: a band origin is y0 + r0 dy, the whole grid's row y0 + r0 dy too, summed
        # in another order (a few ulp of the positions, ~1e-12 of a tangent after the layers' slopes)
        np.testing.assert_allclose(getattr(banded, k), getattr(whole, k), rtol=1e-11, atol=1e-18)
    assert np.array_equal(banded.alive, whole.alive)


def test_fine_render_stops_at_the_next_band_when_cancelled(design):
    r = LiveRenderer(design, grid=TEST_GRID)
    calls = []

    def check():
        calls.append(1)
        if len(calls) > 2:
            raise Superseded("newer")
    with pytest.raises(Superseded):
        r.render("display", make_light(LIGHT), make_camera({"vx": 0.0, "vy": 0.0}), "exact", "fine", check=check)
    assert len(calls) == 3 and len(r.cache) == 0  # nothing half-traced was kept


def test_wide_views_keep_the_hit_cache_under_its_bound(design):
    r = LiveRenderer(design, grid=TEST_GRID)
    bound = min(HIT_CACHE_BYTES, 256 * 2**20)  # the renderer's own bound, or less (keeps the test light)
    r.hits = HitCache(max_bytes=bound)
    light = make_light(LIGHT)
    for v in np.linspace(0.0, 1.0, 9):
        cam = make_camera({"vx": float(v), "vy": float(v)})
        for side in ("target", "display"):
            img = r.render(side, light, cam, "paraxial", "fine")
            assert np.isfinite(img.values).all()
            assert r.hits.nbytes <= bound and len(r.cache) <= CACHE_ENTRIES
    # the widest view's table would exceed the bound: it was not built
    wide = make_camera({"vx": 1.0, "vy": 1.0})
    assert hit_table_nbytes(design, "target", TEST_GRID, table_tangent(design, wide)) > bound


# -- through HTTP ------------------------------------------------------------------------------

class SlowRenderer(LiveRenderer):
    """A renderer whose every render waits for a gate (to hold the queue full)."""

    gate: threading.Event | None = None
    #: set when the worker has taken a job (it is then running, not waiting)
    entered: threading.Event | None = None

    def render(self, *a, **kw):
        if self.entered is not None:
            self.entered.set()
        self.gate.wait(30)
        return super().render(*a, **kw)


def _get(port, path, timeout=60):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    try:
        c.request("GET", path)
        r = c.getresponse()
        return r.status, dict(r.getheaders()), r.read()
    finally:
        c.close()


def test_http_503_with_retry_after_beyond_the_queue_bound(design):
    rend = SlowRenderer(design, grid=TEST_GRID)
    rend.gate = threading.Event()
    rend.entered = threading.Event()
    srv = make_server(ViewerApp(design, renderer=rend, max_waiting=2), port=0)
    serve_in_thread(srv)
    port = srv.server_address[1]
    try:
        # one request through the open gate first: a first render compiles its kernels (up to a
        # minute on a cold cache, holding the interpreter), which is not what the waits below time
        rend.gate.set()
        assert _get(port, "/api/render.png?side=target&lx=0.007", timeout=600)[0] == 200
        rend.gate.clear()
        rend.entered.clear()
        with ThreadPoolExecutor(4) as pool:
            held = [pool.submit(_get, port, f"/api/render.png?side=target&lx=0.00{i}") for i in range(3)]
            # one running (held at the gate) and two waiting: the queue is full (two waiting
            # alone could be the first two before the worker took one)
            _until(lambda: rend.entered.is_set() and srv.app.queue.waiting == 2)
            st, h, body = _get(port, "/api/render.png?side=target&lx=0.009")
            assert st == 503 and h["Retry-After"] == "1" and b"bound 2" in body
            # an equal request joins a waiting one instead of being refused
            eq = pool.submit(_get, port, "/api/render.png?side=target&lx=0.002")
            _until(lambda: srv.app.queue.counts["coalesced"] == 1)
            assert not eq.done() and srv.app.queue.waiting == 2
            assert _get(port, "/api/info")[0] == 200  # other endpoints do not queue
            rend.gate.set()
            assert [f.result()[0] for f in held] == [200, 200, 200] and eq.result()[0] == 200
            assert eq.result()[2] == held[2].result()[2]
        assert srv.app.errors_5xx == 0 and srv.app.queue.counts["coalesced"] == 1
    finally:
        rend.gate.set()
        srv.shutdown()
        srv.server_close()


def test_superseded_request_is_409(design):
    rend = SlowRenderer(design, grid=TEST_GRID)
    rend.gate = threading.Event()
    srv = make_server(ViewerApp(design, renderer=rend), port=0)
    serve_in_thread(srv)
    port = srv.server_address[1]
    try:
        with ThreadPoolExecutor(3) as pool:
            first = pool.submit(_get, port, "/api/render.png?side=target&lx=0.001&client=x&seq=1")
            _until(lambda: srv.app.queue._running is not None)
            old = pool.submit(_get, port, "/api/render.png?side=display&lx=0.001&client=x&seq=1")
            _until(lambda: srv.app.queue.waiting == 1)
            new = pool.submit(_get, port, "/api/render.png?side=display&lx=0.002&client=x&seq=2")
            st, h, body = old.result(10)
            assert st == 409 and h["X-Superseded"] == "1" and b"superseded" in body
            rend.gate.set()
            assert first.result()[0] == 200 and new.result()[0] == 200
        assert _get(port, "/api/render.png?side=target&client=%00")[0] == 400
        assert _get(port, "/api/render.png?side=target&client=" + "a" * 40)[0] == 400
    finally:
        rend.gate.set()
        srv.shutdown()
        srv.server_close()


def test_32_concurrent_clients_get_only_designed_answers(design):
    srv = make_server(ViewerApp(design, renderer=LiveRenderer(design, grid=TEST_GRID)), port=0)
    serve_in_thread(srv)
    port = srv.server_address[1]
    rng = np.random.default_rng(5)
    paths = []
    for i in range(192):
        k = i % 6
        if k == 0:
            paths.append(("/api/info", {200}))
        elif k == 1:
            paths.append(("/static/..%2fapp.py", {404}))
        elif k == 2:
            paths.append((f"/api/render.png?side=target&lx={rng.uniform(2, 5):.2f}", {400}))
        else:
            lx = rng.choice(np.linspace(-0.02, 0.02, 5))
            q = "&quality=fine" if k == 5 else ""
            paths.append((f"/api/render.png?side={'target' if i % 2 else 'display'}&lx={lx}&client=c{i % 32}"
                          f"&seq={i}{q}", {200, 409, 503}))
    try:
        with ThreadPoolExecutor(32) as pool:
            # warm-up with the same mix (kernels, hit tables, the ray cache full), then the measured run
            list(pool.map(lambda p: _get(port, p[0]), paths))
            before = _rss_mb()
            got = list(pool.map(lambda p: (_get(port, p[0])[0], p[1]), paths))
            after = _rss_mb()
        wrong = [(s, want) for s, want in got if s not in want]
        assert not wrong, wrong[:5]
        assert srv.app.errors_5xx == 0
        assert srv.app.queue.waiting == 0
        assert sum(s == 200 for s, _ in got) > 60  # renders were answered with images, not only 503
        # renders run on the queue's one thread: the 32 request threads hold no render arrays
        assert after - before < RSS_GROWTH_LIMIT_MB, (before, after)
    finally:
        srv.shutdown()
        srv.server_close()
