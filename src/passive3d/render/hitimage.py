"""The hit-plane estimator as :func:`passive3d.render.image` runs it: kept tables and emulated focus.

:func:`passive3d.render.hitplane.fast_image` renders a telecentric camera
focused on z = 0 from a hit table that depends on the surface only.
:func:`hitplane_image` adds two things on top:

* **Kept tables.** A :class:`HitCache` holds the tables already built, one
  per (design, side, pixel grid, padding, hit sampling), and the seconds
  spent building them, so every light and view of one design reuses one
  table. It is an explicit object the caller owns (no global state).
* **Emulated focus.** A telecentric camera focused at depth ``f`` with view
  tangent ``v`` collects the rays leaving z = 0 at ``x_f + f α ≈ x_f + f v``;
  its image is the z = 0 image on the pixel grid moved by ``f v`` (labelled
  with the requested grid). Only the depth-of-field blur of a camera focused
  on z = 0 remains (the acceptance disc spreads a pixel over ``|z - f| r_c``
  instead of ``|z| r_c``). The table then covers the grid padded by the
  largest shift, :func:`focus_pad`.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from dataclasses import dataclass, field, replace

from ..design.core import Design
from ..errors import ConfigError
from ..grid import Grid
from ..progress import Steps
from ..scene import Scene
from .cameras import OrthographicCamera
from .core import Image, RenderRequest, default_grid, pad_grid, resolve, shift_grid
from .hitplane import DISPLAY_MAX_LOBE_SLOPE, HitSampling, HitTable, fast_image, hit_table, supported
from .hittable import hit_table_nbytes
from .lights import Light

#: Smallest view tangent a hit table is built for: it covers the rays of
#: cameras up to this tangent (plus their acceptance); larger views rebuild it.
MIN_TABLE_TANGENT = 0.05
#: How far a table reaches in camera tangents: ``"view"`` the camera's own view
#: (plus its disc), ``"range"`` every view of the design's angular range (the
#: diagonal ``(±Ω, ±Ω)``), so one table serves every view and light of a figure.
COVERS = ("view", "range")


@dataclass
class HitCache:
    """Hit tables of the hit-plane estimator kept across images, and the time spent building them.

    Keyed by the design (or scene) object itself, the side, the pixel grid,
    the padding (pixels, for emulated focus) and the hit sampling; each entry
    holds a reference to its object, so no other object can take its
    identity while the entry lives. A table is reused while it reaches the
    tangent a camera needs; a wider view rebuilds it. With ``max_bytes`` the
    kept tables hold at most that many bytes: the least recently used go
    first, and a table larger than the bound alone is returned but not kept.
    Not thread-safe: callers that render from several threads serialise
    their calls.

    Parameters
    ----------
    cover : {"view", "range"}
        See :data:`COVERS`.
    max_bytes : int or None
        Most bytes of tables kept (None: no bound).
    seconds : float
        Wall time spent building tables through this cache (s; starts at 0).
    built : int
        Tables built through this cache (starts at 0).
    """

    cover: str = "view"
    max_bytes: int | None = None
    seconds: float = 0.0
    built: int = 0
    _tables: OrderedDict = field(default_factory=OrderedDict, repr=False, init=False)

    def __post_init__(self) -> None:
        if self.cover not in COVERS:
            raise ConfigError(f"hit cache cover must be one of {COVERS}, got {self.cover!r}")
        if self.max_bytes is not None and not (isinstance(self.max_bytes, int) and self.max_bytes >= 0):
            raise ConfigError(f"hit cache max_bytes must be a non-negative integer or None, got {self.max_bytes!r}")

    def __len__(self) -> int:
        return len(self._tables)

    @property
    def nbytes(self) -> int:
        """Memory the kept tables' arrays hold (bytes)."""
        return sum(tab.nbytes for _, tab in self._tables.values())

    def keeps(self, obj: Scene | Design, side: str, grid: Grid, pad: int, max_tangent: float,
              sampling: HitSampling | None = None) -> bool:
        """Whether :meth:`table` with these arguments would return a kept table (or keep the one it builds).

        Parameters
        ----------
        obj, side, grid, pad, max_tangent, sampling
            As :meth:`table`.

        Returns
        -------
        bool
            True if the table is kept and reaches ``max_tangent``, or if a new
            one (its size from :func:`~passive3d.render.hittable.hit_table_nbytes`)
            fits in ``max_bytes``; always True without a bound.
        """
        sampling = sampling or HitSampling()
        entry = self._tables.get((id(obj), side, grid, int(pad), sampling))
        if self.max_bytes is None or (entry is not None and entry[0] is obj and entry[1].max_tangent >= max_tangent):
            return True
        return hit_table_nbytes(obj, side, pad_grid(grid, pad), max_tangent, sampling) <= self.max_bytes

    def table(self, obj: Scene | Design, side: str, grid: Grid, pad: int, max_tangent: float,
              sampling: HitSampling | None = None) -> tuple[HitTable, float]:
        """The table of ``side`` of ``obj`` over ``grid`` padded by ``pad`` pixels, built if needed.

        Parameters
        ----------
        obj : Scene or Design
        side : {"target", "display"}
        grid : Grid
            The pixel grid the table serves (before padding).
        pad : int
            Pixels added on every side (:func:`focus_pad`).
        max_tangent : float
            Largest camera tangent the table must reach.
        sampling : HitSampling, optional
            Hit samples per dot (None: the default).

        Returns
        -------
        (HitTable, float)
            The table and the seconds spent building it in this call (0 when kept).
        """
        sampling = sampling or HitSampling()
        key = (id(obj), side, grid, int(pad), sampling)
        entry = self._tables.get(key)
        if entry is not None and entry[0] is obj and entry[1].max_tangent >= max_tangent:
            self._tables.move_to_end(key)
            return entry[1], 0.0
        self._tables.pop(key, None)  # a narrower table is replaced, and freed before the new one is built
        entry = None
        t0 = time.perf_counter()
        tab = hit_table(obj, side, pad_grid(grid, pad), max_tangent, sampling)
        dt = time.perf_counter() - t0
        self.seconds += dt
        self.built += 1
        if self.max_bytes is None or tab.nbytes <= self.max_bytes:
            self._tables[key] = (obj, tab)
            while self.max_bytes is not None and self.nbytes > self.max_bytes:
                self._tables.popitem(last=False)
        return tab, dt


def table_tangent(obj: Scene | Design, camera: OrthographicCamera, cover: str = "view") -> float:
    """The camera tangent a hit table must reach for ``camera``: its view plus its disc radius.

    Parameters
    ----------
    obj : Scene or Design
    camera : OrthographicCamera
    cover : {"view", "range"}
        ``"range"``: at least the diagonal of the design's angular range
        (a bare scene has none: its camera's view only).

    Returns
    -------
    float
        ``max(max(c, |v|) + r_c, MIN_TABLE_TANGENT)`` with ``c`` the covered
        range's diagonal (0 for ``"view"``).
    """
    vx, vy = camera.direction
    om = obj.geometry.angular_range if cover == "range" and isinstance(obj, Design) else 0.0
    return max(max(math.hypot(om, om), math.hypot(vx, vy)) + camera.radius, MIN_TABLE_TANGENT)


def focus_pad(focus_depth: float, max_tangent: float, grid: Grid) -> int:
    """Pixels a table's grid is padded by so that a grid moved by ``focus_depth · v`` stays inside.

    Parameters
    ----------
    focus_depth : float
        The camera's focus depth ``f`` (m).
    max_tangent : float
        The table's reach in camera tangents (bounds ``|v|``).
    grid : Grid

    Returns
    -------
    int
        0 at ``f = 0``, else ``ceil(|f| max_tangent / min pitch) + 1``.
    """
    if focus_depth == 0.0:
        return 0
    return int(math.ceil(abs(focus_depth) * max_tangent / min(grid.pitch))) + 1


def _check(obj: Scene | Design, camera, req: RenderRequest) -> None:
    """Refuse what the hit-plane estimator does not render, before any table is built."""
    if req.optics != "paraxial" or not isinstance(camera, OrthographicCamera) or camera.acceptance <= 0.0:
        raise ConfigError("the hitplane estimator needs paraxial optics and an OrthographicCamera with a "
                          "positive acceptance (a focus other than z = 0 is emulated)")
    resolve(obj, req.side)
    if not supported(replace(camera, focus_depth=0.0), "paraxial", obj, req.side):
        lobe = (obj.scene if isinstance(obj, Design) else obj).max_bump_slope()
        raise ConfigError(f"the hit-plane estimator renders displays only for lobes narrower than "
                          f"S_BRDF = {DISPLAY_MAX_LOBE_SLOPE} (this scene: {lobe:.3g}) or for back layers "
                          "with folded bumps (Algorithm 1); use the reference estimator")


def hitplane_image(obj: Scene | Design, light: Light, camera: OrthographicCamera, req: RenderRequest) -> Image:
    """The hit-plane estimator's image, from a kept table, with the camera's focus emulated.

    Parameters
    ----------
    obj : Scene or Design
    light : Light
    camera : OrthographicCamera
        Positive acceptance, any focus depth (emulated, see the module).
    req : RenderRequest
        Reads ``side``, ``optics`` (paraxial only), ``grid``, ``hit_sampling``,
        ``cache`` (None: a table built for this image alone) and ``progress``
        (told ``(0, ny)`` before and ``(ny, ny)`` after: the rows are summed in one pass).

    Returns
    -------
    Image
        On the requested grid, with ``meta`` from
        :func:`~passive3d.render.hitplane.fast_image` plus ``"focus_emulated"``
        (the focus depth ``f``, m) and ``"table_built_seconds"`` (0 when the
        table was kept); ``seconds`` include building the table.
    """
    _check(obj, camera, req)
    rows = Steps(req.progress, (req.grid or default_grid(obj)).ny)
    cache = req.cache if req.cache is not None else HitCache()
    grid = req.grid or default_grid(obj)
    f = float(camera.focus_depth)
    tangent = table_tangent(obj, camera, cache.cover)
    tab, dt = cache.table(obj, req.side, grid, focus_pad(f, tangent, grid), tangent, req.hit_sampling)
    vx, vy = camera.direction
    shifted = grid if f == 0.0 else shift_grid(grid, f * vx, f * vy)
    cam0 = camera if f == 0.0 else replace(camera, focus_depth=0.0)
    im = fast_image(obj, light, cam0, side=req.side, grid=shifted, sampling=req.hit_sampling, table=tab)
    rows.finish()
    meta = dict(im.meta, focus_emulated=f, table_built_seconds=dt)
    return replace(im, grid=grid, camera=camera, seconds=im.seconds + dt, meta=meta)
