"""Viewer load test: N mixed requests at C concurrent over loopback against a started ``passive3d view``.

Run: ``python benchmarks/load_viewer.py [-n 1000] [-c 32] [--design FILE.npz] [--seed 1]``.

The server is a separate process (``python -m passive3d view FILE --port 0``),
so its resident memory is the server's alone. Without ``--design`` a small
Claim 1 design of a plane (480 x 270 SLM pixels of 32 um, images of 192 x 108
dots) is made and saved first. After a warm-up (kernels loaded, one draft and
one converged image per side) the run sends ``N`` requests from ``C``
threads, each thread a client of its own (its ``client=`` token on its renders):

* draft renders (random lights from a small set, so that equal requests
  meet, and a few viewpoints), ``optics=paraxial``;
* fine renders: paraxial (the hit-plane estimator), some at large view
  tangents (wide hit tables), and exact optics (the reference estimator);
* ``/api/info`` and a static asset;
* bad parameters (must be 400) and path escapes (must be 404).

Every ``burst``-th draft is sent as two overlapping requests of the same
client (a dragged pointer): the older one may be answered 409 (superseded).
A render may be answered 503 with ``Retry-After`` when the server's render
queue is full; the client asks again after that many seconds (``--retries``
times at most, as the page does), and its latency includes the waits. Any
other status, or a dropped connection, is an error.

Prints the status counts per kind, the latency median / p90 / p99 (all
requests, and renders answered 200), and the server's resident memory after
the warm-up, after the run, and its peak. Timings come from a shared
machine: compare runs made back to back.
"""

from __future__ import annotations

import argparse
import http.client
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

#: Statuses each kind of request may get (anything else counts as an error).
EXPECTED = {
    "draft": {200, 409, 503}, "fine": {200, 409, 503}, "exact": {200, 409, 503}, "wide": {200, 409, 503},
    "info": {200}, "asset": {200}, "bad": {400}, "escape": {404},
}
#: Share of each kind in the mix (sums to 1).
MIX = {"draft": 0.45, "fine": 0.08, "wide": 0.02, "exact": 0.05, "info": 0.1, "asset": 0.05,
       "bad": 0.15, "escape": 0.1}
BAD = ["side=display&lx=abc", "side=target&vy=2", "side=sideways", "side=target&foo=1", "side=target&lx=%D9%A1",
       "side=target&quality=ultra", "side=display&lx=nan", "side=target&client=%00"]
ESCAPES = ["/static/../app.py", "/static/%2e%2e/server.py", "/static/..%2fapp.py", "/../../etc/passwd",
           "/static//etc/passwd", "/static/viewer.js/../../app.py"]


def small_design(folder: Path) -> Path:
    """A Claim 1 design of a plane on a coarse SLM, saved as ``folder/plane.npz``."""
    from passive3d.brdf import isotropic
    from passive3d.design.basrelief import claim1
    from passive3d.designfile import save_design
    from passive3d.geometry import prototype
    from passive3d.grid import Grid
    from passive3d.scene import make_scene

    grid = Grid.centered((600, 800), 8e-6)
    scene = make_scene("plane", np.full(grid.shape, 33e-3), grid, None, (isotropic(0.008),), 80e-6)
    return save_design(claim1(scene, prototype(slm_shape=(270, 480), slm_pitch=32e-6)), folder / "plane.npz")


def rss_mb(pid: int) -> tuple[float, float]:
    """(VmRSS, VmHWM) of process ``pid`` in MB."""
    out = {}
    with open(f"/proc/{pid}/status") as fh:
        for line in fh:
            if line.startswith(("VmRSS:", "VmHWM:")):
                out[line.split(":")[0]] = int(line.split()[1]) / 1024.0
    return out.get("VmRSS", float("nan")), out.get("VmHWM", float("nan"))


def request(port: int, path: str, timeout: float = 120.0, retries: int = 0) -> tuple[int, int]:
    """(status, 503s seen) of ``GET path`` on fresh connections; status -1 if a connection failed.

    A 503 is asked again after its ``Retry-After`` seconds, at most ``retries`` times (as the page does).
    """
    busy = 0
    while True:
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
        try:
            conn.request("GET", path)
            r = conn.getresponse()
            r.read()
            status, wait = r.status, float(r.getheader("Retry-After") or 1)
        except (OSError, http.client.HTTPException):
            return -1, busy
        finally:
            conn.close()
        if status != 503 or busy >= retries:
            return status, busy
        busy += 1
        time.sleep(wait)


def plan(n: int, seed: int, burst: int) -> list[tuple[str, list[str]]]:
    """``n`` requests: (kind, [path, ...]) — a burst has two paths of one client, sent overlapping.

    Paths carry ``client=CLIENT``, replaced by the sending thread's own token.
    """
    rng = np.random.default_rng(seed)
    kinds = rng.choice(list(MIX), size=n, p=list(MIX.values()))
    lights = np.round(np.linspace(-0.03, 0.03, 13), 4)
    views = [0.0, 0.004, -0.006, 0.01]
    out = []
    for i, kind in enumerate(kinds):
        client = "CLIENT"
        side = "target" if rng.random() < 0.5 else "display"
        lx, ly = rng.choice(lights, 2)
        v = views[int(rng.integers(len(views)))]
        base = f"/api/render.png?side={side}&lx={lx}&ly={ly}&vx={v}&client={client}&seq={i}"
        if kind == "draft":
            paths = [base]
            if burst and i % burst == 0:
                lx2 = rng.choice(lights)
                paths = [base, f"/api/render.png?side={side}&lx={lx2}&ly={ly}&vx={v}&client={client}&seq={i + 0.5}"]
        elif kind == "fine":
            paths = [base + "&quality=fine"]
        elif kind == "wide":
            w = float(rng.uniform(0.3, 0.9))
            paths = [f"/api/render.png?side={side}&lx={lx}&vx={w:.3f}&quality=fine&client={client}&seq={i}"]
        elif kind == "exact":
            paths = [base + "&quality=fine&optics=exact"]
        elif kind == "info":
            paths = ["/api/info"]
        elif kind == "asset":
            paths = ["/static/viewer.js"]
        elif kind == "bad":
            paths = ["/api/render.png?" + BAD[int(rng.integers(len(BAD)))]]
        else:
            paths = [ESCAPES[int(rng.integers(len(ESCAPES)))]]
        out.append((str(kind), paths))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=1000, help="requests")
    ap.add_argument("-c", type=int, default=32, help="concurrent clients")
    ap.add_argument("--design", type=Path, default=None, help="design file (default: a small plane design)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--burst", type=int, default=10, help="every k-th draft is two overlapping requests (0: none)")
    ap.add_argument("--no-client", action="store_true", help="send no client= (for a server that predates it)")
    ap.add_argument("--rounds", type=int, default=1, help="send the same requests this many times (memory per round)")
    ap.add_argument("--retries", type=int, default=8, help="times a 503 is asked again after its Retry-After")
    args = ap.parse_args()

    tmp = tempfile.TemporaryDirectory()
    path = args.design or small_design(Path(tmp.name))
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "passive3d", "view", str(path), "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        line = proc.stdout.readline()
        m = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
        if not m:
            raise SystemExit(f"the viewer did not start: {line}{proc.stderr.read()}")
        port = int(m.group(1))
        idle, _ = rss_mb(proc.pid)
        for side in ("target", "display"):  # warm-up: kernels, hit tables, ray cache
            for q in ("", "&quality=fine"):
                        assert request(port, f"/api/render.png?side={side}{q}")[0] == 200
        assert request(port, "/api/info")[0] == 200
        before, _ = rss_mb(proc.pid)

        results: list[tuple[str, int, int, float]] = []
        lock = threading.Lock()
        local = threading.local()
        tokens = iter(range(10**6))

        def run(item: tuple[str, list[str]]) -> None:
            if not hasattr(local, "client"):  # one client per sending thread, as one page per user
                with lock:
                    local.client = f"c{next(tokens)}"
            kind, paths = item
            paths = [p.replace("client=CLIENT", f"client={local.client}") for p in paths]
            if args.no_client:
                paths = [re.sub(r"&client=c\d+", "", p) for p in paths]
            got = []

            def one(p: str) -> None:
                t0 = time.perf_counter()
                s, busy = request(port, p, retries=args.retries)
                with lock:
                    got.append((s, busy, time.perf_counter() - t0))
            if len(paths) == 1:
                one(paths[0])
            else:  # two overlapping requests of one client: the second starts while the first waits
                th = threading.Thread(target=one, args=(paths[0],))
                th.start()
                time.sleep(0.005)
                one(paths[1])
                th.join()
            with lock:
                results.extend((kind, s, b, t) for s, b, t in got)

        work = plan(args.n, args.seed, args.burst)
        rounds = []
        for k in range(args.rounds):
            if k:
                results.clear()
            t0 = time.perf_counter()
            with ThreadPoolExecutor(args.c) as pool:
                list(pool.map(run, work))
            rounds.append(rss_mb(proc.pid)[0])
        wall = time.perf_counter() - t0
        after, peak = rss_mb(proc.pid)
    finally:
        proc.send_signal(2)
        try:
            _, err = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
        tmp.cleanup()

    lat = np.array([t for *_, t in results])
    ok_render = np.array([t for k, s, _, t in results if s == 200 and k in ("draft", "fine", "wide", "exact")])
    errors = [(k, s) for k, s, _, _ in results if s not in EXPECTED[k]]
    if args.rounds > 1:
        print(f"{args.rounds} rounds of the same requests; the counts and latencies below are the last round's")
    print(f"viewer load test: {len(results)} responses to {args.n} requests ({args.c} concurrent clients, "
          f"loopback, a 503 asked again after Retry-After up to {args.retries} times), {wall:.1f} s, "
          f"{os.cpu_count()} CPUs visible; design {path.name}")
    for kind in MIX:
        c = Counter(s for k, s, _, _ in results if k == kind)
        print(f"  {kind:6s}: " + ", ".join(f"{s}: {c[s]}" for s in sorted(c)))
    print(f"final statuses: {dict(sorted(Counter(s for _, s, _, _ in results).items()))}; 503 answers asked again: "
          f"{sum(b for _, _, b, _ in results)}; errors (not a designed status): {len(errors)} "
          f"{Counter(errors).most_common(4)}")
    print(f"latency (retries included), all: median {1e3 * np.median(lat):.0f} ms, "
          f"p90 {1e3 * np.percentile(lat, 90):.0f} ms, p99 {1e3 * np.percentile(lat, 99):.0f} ms")
    if ok_render.size:
        print(f"latency, renders answered 200 ({ok_render.size}): median {1e3 * np.median(ok_render):.0f} ms, "
              f"p90 {1e3 * np.percentile(ok_render, 90):.0f} ms, p99 {1e3 * np.percentile(ok_render, 99):.0f} ms")
    print(f"server resident memory: {idle:.0f} MB idle, {before:.0f} MB after warm-up, {after:.0f} MB after the run "
          f"(peak {peak:.0f} MB); after each round: {', '.join(f'{r:.0f}' for r in rounds)} MB")
    tb = err.count("Traceback")
    print(f"server stderr: {len(err.splitlines())} lines, {tb} tracebacks")
    if errors or tb:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
