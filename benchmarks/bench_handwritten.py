"""The three hand-written parts where a library exists, each timed beside the library in the same run.

Run: ``python benchmarks/bench_handwritten.py [--quick]``.

1. **PNG encoder** (:func:`passive3d.slm.png.encode_png`) against Pillow's
   encoder (already a dependency; imageio's PNG writer is Pillow underneath,
   timed too), on what the project writes: a 1920 x 1080 8-bit SLM frame
   (a wrapped lens with bumps, as Claim 1's back layer shows it), the
   palette-indexed Nyquist map of that frame, and a 640 x 480 RGB viewer
   image. Bytes written and a decode check beside each time.
2. **Mesh rasteriser** (:func:`passive3d.scene.mesh.rasterize_mesh`) against
   trimesh's ray caster (trimesh is the ``scenes`` extra the mesh loader
   already needs; its ray caster needs ``rtree`` besides, or ``embreex``),
   one axial ray per sample with every hit kept (the rasteriser's first hit,
   layer count and back-face flag need them all), on an icosphere and a
   torus (overhangs) over a 256 x 256 grid; agreement of depth and of the
   hole and overhang counts beside the times.
3. **HTTP layer** of the viewer (stdlib ``http.server`` with the app's own
   path dispatch) against werkzeug's server (Flask's) and Flask itself
   serving the same :class:`passive3d.viewer.ViewerApp`, one keep-alive
   client; plus each framework's import time and installed size. The
   libraries are optional here: a missing one is reported, not installed.

Times are the best of several repeats on a shared 2-core machine (other jobs
may run on its cores): CPU seconds for the single-threaded encoders and
rasterisers, wall seconds for HTTP. Compare the ratios of one run, not
numbers across runs.
"""

from __future__ import annotations

import argparse
import http.client
import importlib.metadata
import importlib.util
import io
import subprocess
import sys
import threading
import time

import numpy as np


def best(fn, repeats: int, clock=time.perf_counter) -> float:
    """Best time (s, of ``clock``) of ``repeats`` calls of ``fn``."""
    ts = []
    for _ in range(repeats):
        t = clock()
        fn()
        ts.append(clock() - t)
    return min(ts)


#: The PNG and mesh timings are CPU seconds of this process (single-threaded work: the number a
#: busy shared machine disturbs least); the HTTP timings are wall seconds (threads and sockets).
CPU = time.process_time


def have(name: str) -> bool:
    """Whether module ``name`` can be imported."""
    return importlib.util.find_spec(name) is not None


# -- 1. PNG --------------------------------------------------------------------------------------------------

def slm_frame(shape=(1080, 1920), pitch=8e-6) -> np.ndarray:
    """A wrapped lens (p = 1/0.03 m) with 80 um bumps, quantised to 256 levels over 2 pi (uint8)."""
    ny, nx = shape
    y = (np.arange(ny) - ny / 2) * pitch
    x = (np.arange(nx) - nx / 2) * pitch
    X, Y = np.meshgrid(x, y)
    k = 2 * np.pi / 633e-9
    z = -0.5 / 0.03 * (X * X + Y * Y) * 0.5 + 0.15e-6 * np.cos(2 * np.pi * X / 80e-6) * np.cos(2 * np.pi * Y / 80e-6)
    phase = np.mod(2 * k * z, 2 * np.pi)
    return np.round(phase / (2 * np.pi) * 255).astype(np.uint8)


def bench_png(repeats: int) -> None:
    from PIL import Image

    from passive3d.slm.frames import NYQUIST_PALETTE, nyquist_map_indexed
    from passive3d.slm.png import encode_png

    grey = slm_frame()
    ratio = np.abs(np.diff(grey.astype(float), axis=1, prepend=grey[:, :1])) / 128.0
    idx = nyquist_map_indexed(ratio)
    rgb = np.stack([grey[:480, :640], grey[300:780, 900:1540], grey[:480, 640:1280]], axis=-1)

    def pil(a, palette=None, **kw):
        img = Image.fromarray(a)
        if palette is not None:
            img = img.convert("P")
            img.putpalette(palette.tobytes())
        buf = io.BytesIO()
        img.save(buf, format="PNG", **kw)
        return buf.getvalue()

    def iio(a):
        import imageio.v3 as iio3

        return iio3.imwrite("<bytes>", a, extension=".png")

    print("1. PNG encoder: passive3d.slm.png.encode_png vs Pillow (CPU times, best of "
          f"{repeats}; bytes; decoded == input)")
    cases = [("SLM frame 1920x1080 grey", grey, None), ("Nyquist map 1920x1080 indexed", idx, NYQUIST_PALETTE),
             ("viewer image 640x480 RGB", rgb, None)]
    for name, a, pal in cases:
        own = "encode_png (Sub filter, zlib 1)" if pal is None else "encode_png (no filter, zlib 1)"
        coders = [(own, lambda a=a, pal=pal: encode_png(a, palette=pal)),
                  ("Pillow compress_level=1", lambda a=a, pal=pal: pil(a, pal, compress_level=1)),
                  ("Pillow default (level 6)", lambda a=a, pal=pal: pil(a, pal))]
        if pal is None and have("imageio"):
            coders.append(("imageio.v3 (Pillow plugin)", lambda a=a: iio(a)))
        print(f"  {name}")
        base = None
        for label, fn in coders:
            t = best(fn, repeats, CPU)
            data = fn()
            back = np.asarray(Image.open(io.BytesIO(data)))
            ok = np.array_equal(back, a)
            base = base or t
            print(f"    {label:34s} {t * 1e3:8.1f} ms  {len(data) / 1e3:8.0f} kB  {t / base:5.2f} x  "
                  f"decoded {'==' if ok else '!='} input")


# -- 2. mesh rasteriser --------------------------------------------------------------------------------------

def trimesh_raster(vertices, faces, grid):
    """First-hit depth, layer count and back-face flag per sample by trimesh's ray caster (all hits kept)."""
    import trimesh
    from trimesh.ray.ray_triangle import RayMeshIntersector

    mesh = trimesh.Trimesh(vertices, faces, process=False)
    X, Y = grid.mesh()
    n = X.size
    z0 = float(vertices[:, 2].min()) - 1.0
    origins = np.column_stack([X.ravel(), Y.ravel(), np.full(n, z0)])
    dirs = np.tile([0.0, 0.0, 1.0], (n, 1))
    loc, ray, tri = RayMeshIntersector(mesh).intersects_location(origins, dirs, multiple_hits=True)
    depth = np.full(n, np.inf)
    np.minimum.at(depth, ray, loc[:, 2])
    front = mesh.face_normals[tri, 2] < 0
    layers = np.zeros(n, np.int64)
    if ray.size:
        order = np.lexsort((loc[:, 2], ray))
        r, z, f = ray[order], loc[order, 2], front[order]
        rf, zf = r[f], z[f]
        tol = 1e-9 * max(float(np.abs(z).max()), 1e-300)
        distinct = np.concatenate([[True], (rf[1:] != rf[:-1]) | (np.diff(zf) > tol)]) if rf.size else rf
        np.add.at(layers, rf[distinct], 1)
    depth = np.where(np.isfinite(depth), depth, np.nan).reshape(grid.shape)
    return depth, layers.reshape(grid.shape)


def bench_mesh(repeats: int, n: int) -> None:
    from passive3d.grid import Grid
    from passive3d.scene.mesh import rasterize_mesh

    print(f"\n2. mesh rasteriser: passive3d.scene.mesh.rasterize_mesh vs trimesh ray casting ({n} x {n} "
          f"samples, CPU times, best of {repeats})")
    if not have("trimesh"):
        print("  trimesh is not installed (pip install 'passive3d[scenes]'): skipped")
        return
    import trimesh

    grid = Grid.centered((n, n), 2.4 / n)
    tilt = trimesh.transformations.rotation_matrix(np.radians(70), [1, 0, 0])
    meshes = [("icosphere, 5120 faces", trimesh.creation.icosphere(subdivisions=4, radius=1.0)),
              ("torus tilted 70 deg, 4096 faces (overhangs)",
               trimesh.creation.torus(0.8, 0.3, major_sections=64, minor_sections=32).apply_transform(tilt))]
    for name, m in meshes:
        v = np.asarray(m.vertices, float) + [0.0, 0.0, 5.0]
        f = np.asarray(m.faces, np.int64)
        t_own = best(lambda: rasterize_mesh(v, f, grid), repeats, CPU)
        r = rasterize_mesh(v, f, grid)
        print(f"  {name}")
        print(f"    rasterize_mesh (numpy)              {t_own * 1e3:8.1f} ms  holes {int(r.holes.sum())}, "
              f"overhangs {int(r.overhangs.sum())}")
        if not (have("rtree") or have("embreex")):
            print("    trimesh ray casting: needs rtree or embreex, neither installed (beyond the scenes extra): "
                  "not timed")
            continue
        t_tm = best(lambda: trimesh_raster(v, f, grid), max(1, repeats // 2), CPU)
        d, layers = trimesh_raster(v, f, grid)
        both = np.isfinite(d) & np.isfinite(r.depth)
        diff = float(np.abs(d[both] - r.depth[both]).max()) if both.any() else float("nan")
        print(f"    trimesh RayMeshIntersector (rtree)  {t_tm * 1e3:8.1f} ms  holes {int(np.isnan(d).sum())}, "
              f"overhangs {int((layers > 1).sum())}; {t_tm / t_own:5.1f} x the rasteriser's time; max |depth "
              f"difference| {diff:.2e} (mesh units)")


# -- 3. HTTP -------------------------------------------------------------------------------------------------

def _small_app():
    from passive3d.brdf import mirror
    from passive3d.design.basrelief import claim1
    from passive3d.geometry import DisplayGeometry
    from passive3d.grid import Grid
    from passive3d.scene import make_scene
    from passive3d.viewer import ViewerApp

    g = Grid.centered((60, 80), 50e-6)
    scene = make_scene("plane", np.full(g.shape, 33e-3), g, None, [mirror()], 200e-6)
    geom = DisplayGeometry(layer_distance=35e-3, slm_shape=(90, 120), slm_pitch=50e-6, angular_range=0.04)
    return ViewerApp(claim1(scene, geom), "plane")


def _wsgi(app):
    """A WSGI callable answering through ``app.handle`` (the viewer's own routing)."""
    from http import HTTPStatus

    def wsgi(environ, start_response):
        target = environ.get("PATH_INFO", "/") + ("?" + environ["QUERY_STRING"] if environ.get("QUERY_STRING") else "")
        resp = app.handle(environ["REQUEST_METHOD"], target)
        headers = [("Content-Type", resp.content_type), ("Content-Length", str(len(resp.body)))]
        headers += list(resp.headers.items())
        start_response(f"{resp.status} {HTTPStatus(resp.status).phrase}", headers)
        return [resp.body]

    return wsgi


def _flask(app):
    import flask

    fl = flask.Flask("passive3d-bench", static_folder=None)  # the app serves /static/ itself

    def answer(path=""):
        target = flask.request.full_path.rstrip("?")
        resp = app.handle(flask.request.method, target)
        return flask.Response(resp.body, status=resp.status, headers=resp.headers, content_type=resp.content_type)

    for rule in ("/", "/index.html", "/static/<path:path>", "/api/info", "/api/render.png", "/api/slopes.png",
                 "/api/frame.png"):
        fl.add_url_rule(rule, rule, answer, methods=["GET", "HEAD"])
    return fl


def _requests(port: int, paths: list[str], n: int) -> float:
    """Seconds per request over one keep-alive connection (best of three rounds of ``n``)."""
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)

    def round_():
        for k in range(n):
            conn.request("GET", paths[k % len(paths)])
            r = conn.getresponse()
            r.read()
            assert r.status in (200, 404), r.status

    round_()
    t = best(round_, 3) / n
    conn.close()
    return t


def _import_seconds(module: str) -> float:
    code = f"import time; t = time.perf_counter(); import {module}; print(time.perf_counter() - t)"
    out = [float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
           for _ in range(3)]
    return min(out)


def _installed_kb(dists: list[str]) -> float | None:
    total = 0
    for d in dists:
        try:
            files = importlib.metadata.distribution(d).files or []
        except importlib.metadata.PackageNotFoundError:
            return None
        total += sum((f.size or 0) for f in files if not str(f).endswith(".pyc"))
    return total / 1e3


def bench_http(n: int) -> None:
    from passive3d.viewer import make_server, serve_in_thread

    print(f"\n3. viewer HTTP layer: stdlib http.server + the app's dispatch vs werkzeug / Flask serving the same app "
          f"(one keep-alive client, {n} requests a round: asset, info, 404)")
    app = _small_app()
    paths = ["/static/viewer.css", "/api/info", "/no/such/page"]
    app.handle("GET", "/api/info")
    t = time.perf_counter()
    for k in range(20000):
        app.handle("GET", paths[k % 3])
    t_dispatch = (time.perf_counter() - t) / 20000
    print(f"  the app's own dispatch + answer (no HTTP)    {t_dispatch * 1e6:8.1f} us / request")
    srv = make_server(app, 0)
    serve_in_thread(srv)
    t_std = _requests(srv.server_address[1], paths, n)
    srv.shutdown()
    srv.socket.close()
    print(f"  stdlib ThreadingHTTPServer (this code)       {t_std * 1e6:8.1f} us / request   1.000 x (time / this code's)")
    # the same server with Nagle's algorithm on (the stdlib's default): the handler sends the
    # headers and the body in two writes, and on a kept-alive connection the second waits for
    # the client's delayed ACK of the first; the viewer's handler turns it off
    from passive3d.viewer import server as server_module

    handler = server_module._Handler
    old = handler.disable_nagle_algorithm
    handler.disable_nagle_algorithm = False
    try:
        srv = make_server(app, 0)
        serve_in_thread(srv)
        t_nd = _requests(srv.server_address[1], paths, n)
        srv.shutdown()
        srv.socket.close()
    finally:
        handler.disable_nagle_algorithm = old
    print(f"  the same with Nagle's algorithm on (stdlib default) {t_nd * 1e6:8.1f} us / request  {t_nd / t_std:6.3f} x")
    if have("werkzeug"):
        import logging

        from werkzeug.serving import make_server as wz_make_server

        logging.getLogger("werkzeug").setLevel(logging.ERROR)  # no line per request

        ws = wz_make_server("127.0.0.1", 0, _wsgi(app), threaded=True)
        th = threading.Thread(target=ws.serve_forever, daemon=True)
        th.start()
        t_wz = _requests(ws.server_port, paths, n)
        ws.shutdown()
        print(f"  werkzeug threaded server, same dispatch      {t_wz * 1e6:8.1f} us / request  {t_wz / t_std:6.3f} x")
    if have("flask"):
        from werkzeug.serving import make_server as wz_make_server

        fs = wz_make_server("127.0.0.1", 0, _flask(app), threaded=True)
        th = threading.Thread(target=fs.serve_forever, daemon=True)
        th.start()
        t_fl = _requests(fs.server_port, paths, n)
        fs.shutdown()
        print(f"  Flask routes -> the same app (werkzeug)      {t_fl * 1e6:8.1f} us / request  {t_fl / t_std:6.3f} x")
    app.queue.close()
    print("  import time (fresh interpreter, best of 3) and installed size (files of the distributions, no .pyc)")
    deps = {"http.server": (None, []), "werkzeug": ("werkzeug", ["werkzeug", "markupsafe"]),
            "flask": ("flask", ["flask", "werkzeug", "jinja2", "markupsafe", "itsdangerous", "blinker"]),
            "bottle": ("bottle", ["bottle"])}
    for mod, (spec, dists) in deps.items():
        if spec is not None and not have(spec):
            print(f"    {mod:12s} not installed")
            continue
        kb = _installed_kb(dists) if dists else 0.0
        size = "stdlib" if not dists else (f"{kb:7.0f} kB ({', '.join(dists)})" if kb is not None else "?")
        print(f"    {mod:12s} import {_import_seconds(mod) * 1e3:6.1f} ms   {size}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats and a smaller mesh grid")
    a = ap.parse_args()
    repeats = 3 if a.quick else 7
    print("bench_handwritten: shared 2-core machine; compare ratios within this run\n")
    bench_png(repeats)
    bench_mesh(repeats, 128 if a.quick else 256)
    bench_http(100 if a.quick else 400)


if __name__ == "__main__":
    main()
