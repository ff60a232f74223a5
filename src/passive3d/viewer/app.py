"""The viewer's request handling, independent of sockets: ``(method, target) -> Response``.

Routes (GET and HEAD only)::

    /                      the page (static/index.html)
    /static/<name>         one of the packaged assets, by exact name
    /api/info              JSON: design, display, ranges, slope report, what is available
    /api/render.png        a target or display image (see params.RENDER)
    /api/slopes.png        a layer's slope map against its bound, 2 S_M front, S_M back (params.SLOPES)
    /api/frame.png         a layer's 8-bit SLM frame (params.FRAME; download=1 as an attachment)
    /api/range.json        JSON: whether a light and a view are inside the display's range Ω_M
    /api/designs           JSON: the designs this viewer can show (one here; see .folder)

Every query parameter is validated (:mod:`.params`); bad input is a 400
with a one-line message, unknown paths 404, other methods 405. Only the
files present in ``static/`` when the app starts can be served; names are
matched exactly, so no path reaches outside that folder.
"""

from __future__ import annotations

import json
import math
import re
import sys
import threading
import time
from dataclasses import dataclass, field
from importlib import resources
from urllib.parse import urlsplit

import numpy as np

from ..design.core import Design
from ..design.feasibility import slope_report
from ..errors import Passive3DError
from ..render.cameras import OrthographicCamera
from ..render.lights import CollimatedLight, PointLight
from ..slm import SlmSettings, encode_design_layer
from . import images, params
from .guide import check_range, degrees
from .live import QUALITY, LiveRenderer
from .queue import MAX_WAITING, RETRY_AFTER_S, Job, QueueFull, RenderQueue, Superseded

CONTENT_TYPES = {
    ".html": "text/html; charset=utf-8",
    ".js": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".svg": "image/svg+xml",
    ".png": "image/png",
}
_ASSET_NAME = re.compile(r"^[A-Za-z0-9_-]+(\.[A-Za-z0-9]+)+$")


@dataclass(frozen=True)
class Response:
    """An HTTP response: status, content type, body and extra headers."""

    status: int
    content_type: str
    body: bytes
    headers: dict = field(default_factory=dict)


def text(status: int, message: str) -> Response:
    """A plain-text response of ``message`` (one trailing newline) with HTTP ``status``."""
    return Response(status, "text/plain; charset=utf-8", (message.rstrip("\n") + "\n").encode())


def load_assets() -> dict[str, tuple[str, bytes]]:
    """The packaged static files by name: ``{name: (content type, bytes)}``."""
    out: dict[str, tuple[str, bytes]] = {}
    root = resources.files("passive3d.viewer") / "static"
    for item in root.iterdir():
        name = item.name
        ext = name[name.rfind("."):] if "." in name else ""
        if item.is_file() and _ASSET_NAME.match(name) and ext in CONTENT_TYPES:
            out[name] = (CONTENT_TYPES[ext], item.read_bytes())
    return out


def static_response(assets: dict[str, tuple[str, bytes]], path: str, query: str) -> Response | None:
    """The page or one packaged asset for ``path`` (404 for an unknown asset); None for any other path.

    Raises
    ------
    QueryError
        If the query is not empty.
    """
    if path in ("/", "/index.html"):
        params.parse_query(query, params.NONE)
        ctype, body = assets["index.html"]
        return Response(200, ctype, body)
    if path.startswith("/static/"):
        name = path[len("/static/"):]
        if name not in assets:
            return text(404, f"no such asset {name[:80]!r}")
        params.parse_query(query, params.NONE)
        ctype, body = assets[name]
        return Response(200, ctype, body)
    return None


def make_light(p: dict):
    """The renderer light of validated render parameters."""
    if p["light"] == "point":
        h = p["h_mm"] * 1e-3
        return PointLight((h * p["lx"], h * p["ly"], -h), radius=p["radius_mm"] * 1e-3)
    return CollimatedLight((p["lx"], p["ly"]), angular_size=math.radians(p["size_deg"]))


def make_camera(p: dict) -> OrthographicCamera:
    """The renderer camera (telecentric, the prototype's 1 degree acceptance) looking from ``v``."""
    return OrthographicCamera((p["vx"], p["vy"]))


class ViewerApp:
    """Everything one viewer serves for one design.

    Slope maps, SLM frames and the info page depend on the design only; they
    are computed on first request and kept (a fixed, small set). Renders go
    through one :class:`~.queue.RenderQueue` (one at a time, equal requests
    answered by one render, a client's superseded requests dropped, at most
    ``max_waiting`` waiting, then 503).

    Parameters
    ----------
    design : Design
        What the viewer shows.
    name : str
        The design's name on the page (e.g. its file name).
    renderer : LiveRenderer, optional
        Renders the live images; default a new one for ``design``.
    max_waiting : int
        Renders allowed to wait (:data:`~.queue.MAX_WAITING`).
    queue : RenderQueue, optional
        The queue renders run on; default a new one. Viewers of several designs
        in one server share one (the renderer's kernels run one at a time).
    """

    def __init__(self, design: Design, name: str = "design", renderer: LiveRenderer | None = None,
                 max_waiting: int = MAX_WAITING, queue: RenderQueue | None = None) -> None:
        self.design = design
        self.name = name
        self.renderer = renderer or LiveRenderer(design)
        self.queue = queue if queue is not None else RenderQueue(max_waiting)
        self.assets = load_assets()
        self._static: dict[tuple, bytes | str] = {}
        self._static_lock = threading.Lock()
        self.requests = 0
        self.errors_5xx = 0

    # -- design-only images -------------------------------------------------

    def _memo(self, key: tuple, make) -> bytes | str:
        with self._static_lock:
            if key not in self._static:
                try:
                    self._static[key] = make()
                except Passive3DError as exc:
                    self._static[key] = str(exc)
            return self._static[key]

    def _slopes(self, layer: str, axis: str) -> bytes | str:
        def make() -> bytes:
            lay = self.design.front if layer == "front" else self.design.back
            sx, sy = lay.slopes()
            g = self.design.geometry
            # each layer against its own bound: the front shows 2 S_M (ERRATA 7), the back S_M
            bound = g.front_slope_bound if layer == "front" else g.slope_bound
            return images.slope_png(sx if axis == "x" else sy, bound)
        return self._memo(("slopes", layer, axis), make)

    def _frame(self, layer: str) -> bytes | str:
        def make() -> bytes:
            fr = encode_design_layer(self.design, layer, SlmSettings.from_design(self.design))
            return images.grey_png(fr.grey)
        return self._memo(("frame", layer), make)

    def range_check(self, p: dict):
        """:func:`.guide.check_range` of validated render (or range) parameters on this viewer's image grid."""
        return check_range(self.design.geometry, self.renderer.grid, p["light"], (p["lx"], p["ly"]),
                           (p["vx"], p["vy"]), height=p["h_mm"] * 1e-3)

    def designs(self) -> dict:
        """The designs this viewer shows: this one, not switchable."""
        return {"designs": [self.name], "current": self.name, "switchable": False}

    def info(self) -> dict:
        """What the page needs to set itself up."""
        d, g = self.design, self.design.geometry
        grid = self.renderer.grid
        lay = g.slm_grid()
        out = {
            "name": self.name,
            "scene": {"name": d.scene.name, "description": d.scene.description,
                      "dot_size_m": d.scene.dot_size, "depth_range_m": list(d.scene.depth_range)},
            "method": d.method,
            "params": d.params,
            "display": {"layer_distance_m": g.layer_distance, "angular_range": g.angular_range,
                        "slope_bound": g.slope_bound, "wavelength_m": g.wavelength,
                        "slm_pitch_m": g.slm_pitch, "slm_shape": list(g.slm_shape)},
            "range": {"omega_m": g.angular_range, "omega_m_deg": degrees(g.angular_range),
                      "slope_bound": g.slope_bound, "slope_bound_deg": degrees(g.slope_bound),
                      "rule": "lighting and viewing tangents within [-Omega_M, Omega_M] in x and in y"},
            "image": images.grid_json(grid),
            "layer": {"shape": list(lay.shape), "pitch_m": list(lay.pitch),
                      "size_m": [lay.size[0], lay.size[1]]},
            "slope_map": {"palette": images.palette_stops(),
                          "bounds": {"front": g.front_slope_bound, "back": g.slope_bound},
                          "over_colour": images.hex_colour(images.slope_palette()[images.OVER_INDEX])},
            "qualities": {k: {"n_pos": s.n_pos, "n_dir": s.n_dir, "rays_per_pixel": s.per_pixel}
                          for k, s in QUALITY.items()},
            "limits": {"max_tangent": params.MAX_TANGENT},
            "axes": "image row 0 is the smallest y: +x right, +y down",
        }
        rep = slope_report(d)
        out["slope_report"] = {"summary": rep.summary(), **rep.to_json()}
        return out

    # -- dispatch -------------------------------------------------------------

    def handle(self, method: str, target: str) -> Response:
        """Answer one request; never raises."""
        self.requests += 1
        try:
            resp = self._dispatch(method, target)
        except params.QueryError as exc:
            resp = text(400, f"bad request: {exc}")
        except Passive3DError as exc:
            resp = text(400, f"bad request: {exc}")
        except Exception as exc:  # a bug, not bad input: say so without a traceback
            print(f"passive3d view: internal error on {target[:200]!r}: {type(exc).__name__}: {exc}",
                  file=sys.stderr)
            resp = text(500, f"internal error ({type(exc).__name__}); see the server's log")
        if resp.status >= 500 and resp.status != 503:  # 503: the designed answer of a full render queue
            self.errors_5xx += 1
        return resp

    def _dispatch(self, method: str, target: str) -> Response:
        if method not in ("GET", "HEAD"):
            r = text(405, f"method {method[:20]} not allowed; use GET")
            r.headers["Allow"] = "GET, HEAD"
            return r
        parts = urlsplit(target)
        path, query = parts.path, parts.query
        page = static_response(self.assets, path, query)
        if page is not None:
            return page
        if path == "/api/info":
            params.parse_query(query, params.NONE)
            body = self._memo(("info",), lambda: json.dumps(self.info()).encode())
            if isinstance(body, str):
                return text(409, f"not available for this design: {body}")
            return Response(200, "application/json", body, {"Cache-Control": "no-store"})
        if path == "/api/render.png":
            return self._render(params.parse_query(query, params.RENDER))
        if path == "/api/slopes.png":
            p = params.parse_query(query, params.SLOPES)
            return self._png_or_message(self._slopes(p["layer"], p["axis"]))
        if path == "/api/frame.png":
            p = params.parse_query(query, params.FRAME)
            resp = self._png_or_message(self._frame(p["layer"]))
            if p["download"] == "1" and resp.status == 200:
                resp.headers["Content-Disposition"] = f'attachment; filename="{self._stem()}-{p["layer"]}-slm.png"'
            return resp
        if path == "/api/range.json":
            check = self.range_check(params.parse_query(query, params.RANGE))
            return Response(200, "application/json", json.dumps(check.to_json()).encode(),
                            {"Cache-Control": "no-store"})
        if path == "/api/designs":
            params.parse_query(query, params.NONE)
            return Response(200, "application/json", json.dumps(self.designs()).encode(),
                            {"Cache-Control": "no-store"})
        return text(404, f"no such page {path[:80]!r}")

    def _stem(self) -> str:
        """The design's name as a file-name stem: ASCII letters, digits, '.', '_', '-' only."""
        stem = self.name[:-4] if self.name.endswith(".npz") else self.name
        return re.sub(r"[^A-Za-z0-9._-]", "_", stem)[:80] or "design"

    @staticmethod
    def _png_or_message(result: bytes | str) -> Response:
        if isinstance(result, bytes):
            return Response(200, "image/png", result, {"Cache-Control": "max-age=3600"})
        return text(409, f"not available for this design: {result}")

    def _render(self, p: dict) -> Response:
        """Hand the render to the queue; 503 when it is full, 409 when a newer request replaced it."""
        # the design's identity is part of the key: viewers of several designs may share one queue
        key = (id(self),) + tuple(sorted((k, v) for k, v in p.items() if k not in ("seq", "client")))
        job = Job(key, lambda j: self._render_now(p, j.check), client=p["client"] or None, side=p["side"],
                  quality=p["quality"], seq=p["seq"])
        try:
            resp = self.queue.submit(job)
        except QueueFull as exc:
            return Response(503, "text/plain; charset=utf-8", f"viewer busy: {exc}; try again\n".encode(),
                            {"Retry-After": str(RETRY_AFTER_S), "Cache-Control": "no-store"})
        except Superseded as exc:
            return Response(409, "text/plain; charset=utf-8", f"{exc}\n".encode(),
                            {"X-Superseded": "1", "Cache-Control": "no-store", "X-Seq": f"{p['seq']:.0f}"})
        return Response(resp.status, resp.content_type, resp.body, {**resp.headers, "X-Seq": f"{p['seq']:.0f}"})

    def _render_now(self, p: dict, check) -> Response:
        t0 = time.perf_counter()
        img = self.renderer.render(p["side"], make_light(p), make_camera(p), p["optics"], p["quality"],
                                   check=check)
        body = images.radiance_png(img.values, img.lost, p["exposure"])
        total = time.perf_counter() - t0
        hit = img.values[img.lost < 1.0]
        rng = self.range_check(p)
        return Response(200, "image/png", body, {
            "X-Range": "ok" if rng.ok else "outside",
            "X-Range-Warning": " | ".join(rng.messages),
            "Cache-Control": "no-store",
            "X-Render-Ms": f"{total * 1e3:.1f}",
            "X-Trace-Ms": f"{img.trace_seconds * 1e3:.1f}",
            "X-Shade-Ms": f"{img.shade_seconds * 1e3:.1f}",
            "X-Ray-Cache": "hit" if img.cached else "miss",
            "X-Mean-Radiance": f"{float(hit.mean()) if hit.size else 0.0:.6g}",
            "X-Lost-Fraction": f"{float(np.mean(img.lost)):.6g}",
        })
