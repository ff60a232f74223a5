"""Viewer benchmark: update rate at the prototype's resolution, and a bounded load test.

Run: ``python benchmarks/bench_viewer.py``. The design is the gallery's
``bunny-front`` made by Claim 1 on the prototype (1920 x 1080 SLMs, images of
192 x 108 dots). An *update* is what the page does per pointer move: one
target and one display image fetched concurrently over HTTP (draft quality).
The baseline is the renderer's own ``render.image.image`` for the same pair
and sampling, called directly (no HTTP, no ray reuse).

The load test sends 500 requests from 8 threads over loopback (renders with
random lights and a few viewpoints, assets, info, and bad queries that must
be refused with 400) and compares the process's resident memory after a
warm-up with the memory after the run.

Timings come from a shared 2-core machine; compare the ratios, not the
absolute numbers.
"""

from __future__ import annotations

import os
import time
import urllib.error
import urllib.request
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from passive3d.design.basrelief import claim1
from passive3d.render.cameras import OrthographicCamera
from passive3d.render.image import image
from passive3d.render.lights import CollimatedLight
from passive3d.scene.gallery import load
from passive3d.viewer import ViewerApp, make_server, serve_in_thread
from passive3d.viewer.live import QUALITY

UPDATES = 40
LOAD_REQUESTS = 500
LOAD_THREADS = 8


def rss_mb() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def fetch(url: str) -> int:
    try:
        with urllib.request.urlopen(url, timeout=120) as r:
            r.read()
            return r.status
    except urllib.error.HTTPError as e:
        e.read()
        return e.code


def pair_rate(base: str, queries: list[str], pool: ThreadPoolExecutor) -> tuple[float, list[float]]:
    """Updates per second: each update fetches target and display concurrently."""
    lat = []
    t0 = time.perf_counter()
    for q in queries:
        t = time.perf_counter()
        codes = list(pool.map(fetch, [f"{base}api/render.png?side={s}&{q}" for s in ("target", "display")]))
        assert codes == [200, 200], codes
        lat.append(time.perf_counter() - t)
    return len(queries) / (time.perf_counter() - t0), lat


def main() -> None:
    print(f"viewer benchmark (shared 2-core machine, {os.cpu_count()} CPUs visible)")
    scene, geo = load("bunny-front")
    design = claim1(scene, geo)
    app = ViewerApp(design, name="bunny-front")
    srv = make_server(app, port=0)
    serve_in_thread(srv)
    base = srv.url
    g = app.renderer.grid
    print(f"image grid {g.nx} x {g.ny} dots; draft sampling {QUALITY['draft'].per_pixel} rays/pixel, "
          f"fine (exact optics) {QUALITY['fine'].per_pixel}")
    pool = ThreadPoolExecutor(2)
    # warm-up: compile kernels, fill the ray cache for the axis camera
    pair_rate(base, ["lx=0&vx=0", "lx=0.01&vx=0"], pool)

    lights = np.linspace(-0.03, 0.03, UPDATES)
    rate_light, lat_l = pair_rate(base, [f"lx={lx:.5f}&ly=0.004&vx=0" for lx in lights], pool)
    views = np.linspace(-0.03, 0.03, UPDATES) + 1e-4  # new cameras: every update retraces
    rate_view, lat_v = pair_rate(base, [f"lx=0.01&vx={v:.5f}&vy=0.002" for v in views], pool)

    # baseline: the renderer's image() for the same pairs, without HTTP or ray reuse
    n_base = 6
    for side in ("target", "display"):  # compile / load the compiled kernels first
        image(design, CollimatedLight((0.0, 0.0)), OrthographicCamera((0.0, 0.0)), side=side,
              sampling=QUALITY["draft"], grid=g)
    t0 = time.perf_counter()
    for lx in np.linspace(-0.03, 0.03, n_base):
        for side in ("target", "display"):
            image(design, CollimatedLight((float(lx), 0.004)), OrthographicCamera((0.0, 0.0)), side=side,
                  sampling=QUALITY["draft"], grid=g)
    rate_base = n_base / (time.perf_counter() - t0)

    print(f"light drag    : {rate_light:6.1f} updates/s  (median {1e3 * np.median(lat_l):.0f} ms, "
          f"p90 {1e3 * np.percentile(lat_l, 90):.0f} ms)  = {rate_light / rate_base:.1f}x baseline")
    print(f"viewpoint drag: {rate_view:6.1f} updates/s  (median {1e3 * np.median(lat_v):.0f} ms, "
          f"p90 {1e3 * np.percentile(lat_v, 90):.0f} ms)  = {rate_view / rate_base:.1f}x baseline")
    print(f"baseline render.image pair (draft sampling, direct call): {rate_base:6.1f} pairs/s")
    # the converged image shown after release: the first one per side builds its hit table
    t0 = time.perf_counter()
    fetch(f"{base}api/render.png?side=target&lx=0.01&vx=0&quality=fine")
    fetch(f"{base}api/render.png?side=display&lx=0.01&vx=0&quality=fine")
    first = time.perf_counter() - t0
    fine = []
    for v in (0.0123, -0.0071, 0.0202):
        t0 = time.perf_counter()
        fetch(f"{base}api/render.png?side=target&lx=0.01&vx={v}&quality=fine")
        fetch(f"{base}api/render.png?side=display&lx=0.01&vx={v}&quality=fine")
        fine.append(time.perf_counter() - t0)
    print(f"converged pair after release (hit-plane estimator, new camera): median {1e3 * np.median(fine):.0f} ms "
          f"(first pair, building both hit tables and loading kernels: {1e3 * first:.0f} ms)")

    # -- load test ----------------------------------------------------------
    rng = np.random.default_rng(1)
    plan = []
    for i in range(LOAD_REQUESTS):
        k = i % 10
        if k == 0:
            plan.append(("/static/viewer.js", 200))
        elif k == 1:
            plan.append(("/api/info", 200))
        elif k == 2:
            plan.append((f"/api/render.png?side=display&lx={rng.uniform(2, 5):.2f}", 400))
        elif k == 3:
            plan.append(("/static/../app.py", 404))
        else:
            lx, ly = rng.uniform(-0.04, 0.04, 2)
            v = 0.002 * (i // 125)
            side = "target" if k % 2 else "display"
            plan.append((f"/api/render.png?side={side}&lx={lx:.5f}&ly={ly:.5f}&vx={v}", 200))

    def run(item):
        path, want = item
        t = time.perf_counter()
        got = fetch(base.rstrip("/") + path)
        return want, got, time.perf_counter() - t

    with ThreadPoolExecutor(LOAD_THREADS) as lp:
        # warm-up with the same request mix (every viewpoint traced once and the allocator
        # arenas of all threads populated), so the measured run shows steady-state growth
        list(lp.map(run, plan))
        before = rss_mb()
        t0 = time.perf_counter()
        res = list(lp.map(run, plan))
        wall = time.perf_counter() - t0
    after = rss_mb()
    wrong = [(w, g_) for w, g_, _ in res if w != g_]
    lat = np.array([t for *_, t in res])
    print(f"load test: {LOAD_REQUESTS} requests, {LOAD_THREADS} concurrent, loopback: "
          f"{len(wrong)} unexpected statuses, {app.errors_5xx} server errors, {wall:.1f} s "
          f"({LOAD_REQUESTS / wall:.0f} req/s), latency median {1e3 * np.median(lat):.0f} ms, "
          f"p99 {1e3 * np.percentile(lat, 99):.0f} ms")
    print(f"resident memory: {before:.0f} MB after warm-up, {after:.0f} MB after the run "
          f"(growth {after - before:+.1f} MB); ray cache {len(app.renderer.cache)} entries, "
          f"{app.renderer.cache.nbytes / 2**20:.0f} MB, hits {app.renderer.cache.hits}, "
          f"misses {app.renderer.cache.misses}")
    srv.shutdown()
    srv.server_close()
    pool.shutdown()
    if wrong or app.errors_5xx:
        raise SystemExit(f"load test failed: {wrong[:5]}")


if __name__ == "__main__":
    main()
