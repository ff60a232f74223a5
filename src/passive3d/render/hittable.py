"""The hit table of the hit-plane estimator: surface slopes tabulated where camera rays land.

:func:`hit_table` evaluates, once per object and side, the surface the
rays of a pixel grid hit (the target, or the display's back layer) on a
regular grid of hit samples: mirror slopes ``2 s``, heights (target), the
aperture test and the limited neighbour differences of the slopes per
table step. The gathers of :mod:`passive3d.render.hitplane` read it for
every pixel whose camera disc covers a sample. How many samples per dot
each side takes is decided here too (:class:`HitSampling`,
:func:`display_bumps`).
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from dataclasses import dataclass, field, replace

import numba as nb
import numpy as np

from .. import gridkernels as gk
from ..design.core import Design
from ..errors import ConfigError
from ..grid import Grid, bilinear
from ..jit import KERNEL_OPTIONS
from ..optics.paraxial import sampled_surface
from ..scene import Scene
from .core import resolve
from .kernels import limit, target_evaluate
from .surfaces import display_arrays, target_arrays

_JIT = KERNEL_OPTIONS

#: Largest slope error (rad) the display's front-layer lookups may take from a
#: coarser resampled copy of the layer (:func:`coarse_front`): 0.6 % of the
#: radius of a 0.5 deg light disc. A smooth lens (Claim 1's parabola) is
#: linear in its slopes, so a coarse copy is exact but along the clipped
#: window's edge; a table 16-64x smaller stays in cache.
FRONT_COARSE_TOL = 5e-5


#: Default hit samples per dot and side. Target: the table is aligned to the
#: dots and differenced inside each dot, so a uniform lobe (slope linear in
#: the dot) is integrated exactly from 2 samples. Display: the back layer's
#: dots (images of the target's, with their slopes smeared over two SLM
#: cells at every edge) are not on the table's lattice, so it takes the
#: plain minmod (folded bumps: the ``"cells"`` lattice of :class:`HitSampling`
#: and :data:`WIDE_LOBE_PER_DOT`). Convergence of both: tests/test_render_fast.py.
DEFAULT_PER_DOT = {"target": 2, "display": 2}


#: Display table lattices (:class:`HitSampling`).
LATTICES = ("free", "nodes", "cells")


@dataclass(frozen=True)
class HitSampling:
    """Hit samples per dot along each axis (target dots, or their images on the back layer).

    Parameters
    ----------
    per_dot : int or None
        Samples per dot and axis, in [2, 32]; None takes
        :data:`DEFAULT_PER_DOT` for the side rendered.
    lattice : {"free", "nodes", "cells"} or None
        Where the display's table samples sit on the back layer (the target
        ignores it); None: ``"cells"`` for a back layer of folded bumps
        (:func:`display_bumps`), else ``"free"``. ``"free"``, spacing ``back dot / per_dot`` from the back
        grid's origin (plain minmod differences); ``"nodes"``, spacing
        ``p / k`` (``p`` the back layer's cell pitch, ``k`` the smallest whole
        number at least as fine as ``back dot / per_dot``) with samples on the
        cells' centres (plain minmod); ``"cells"``, the same spacing with the
        samples between the centres, so every table cell lies inside one
        square of the bilinear slope field between four cell centres and its
        differences are that square's exact gradient (no limiter).
    """

    per_dot: int | None = None
    lattice: str | None = None

    def __post_init__(self) -> None:
        if self.per_dot is not None and not (
                isinstance(self.per_dot, (int, np.integer)) and 2 <= self.per_dot <= 32):
            raise ConfigError(f"hit sampling per_dot must be an integer in [2, 32], got {self.per_dot!r}")
        if self.lattice is not None and self.lattice not in LATTICES:
            raise ConfigError(f"hit sampling lattice must be one of {', '.join(LATTICES)}, got {self.lattice!r}")

    def for_side(self, side: str) -> int:
        """The samples per dot for ``side`` (``"target"`` or ``"display"``)."""
        return int(self.per_dot) if self.per_dot is not None else DEFAULT_PER_DOT[side]


#: Widest lobe (largest micro-bump slope S_BRDF of the scene) for which the
#: estimator renders the *display* of a back layer of Eq. (7)'s parabolic
#: bumps (Claim 1), at :data:`DEFAULT_PER_DOT`. Those bumps, sampled on SLM
#: cells and mapped through the front lens, are validated for narrow lobes
#: (the prototype's scenes, 1-3 % from the reference). Folded bumps
#: (Algorithm 1), narrow or wide: see :data:`WIDE_LOBE_PER_DOT`.
DISPLAY_MAX_LOBE_SLOPE = 0.05
#: Hit samples per back-layer dot for the display of any scene with bumps
#: whose back layer carries the folded bump profile of Algorithm 1
#: (``design.bump_profile == "folded"``, a continuous slope).
#: Against a 400 000-ray Monte Carlo of 10 pixels per view on the Sec. 6.1
#: step (10 um cells), on the free lattice (``HitSampling(lattice="free")``):
#: rel. L1 0.10-0.16 at 8 per dot, 0.06-0.10 at 12. By default these tables
#: take the ``"cells"`` lattice (:class:`HitSampling`): the step ``p / k``
#: with ``k`` the smallest whole number at least as fine as ``back dot / 8``
#: (1 where a dot image spans at least 8 cells: step-edge-logos'
#: 8 um cells, 10.3 / 9.7 per dot image, 1.55x the free table's cells), the
#: table's cells between the back layer's cell centres. The free lattice's
#: step beats against the dot images (the stripes of docs/global-design.md's
#: torn layer: row std 0.0104 / 0.0103 at 8 per dot, 0.0054 / 0.0021 on the
#: cells lattice at k = 1, 0.0055 / 0.0022 at k = 2); on synthetic-tilt's
#: crop it is 0.066 / 0.100 rel. L1 off a Monte Carlo at k = 1 (inside / edge
#: pairs; the Monte Carlo's noise floor 0.058 / 0.112) where the free lattice
#: was 0.180 / 0.285 at 8 per dot (benchmarks/aligned_lattice.py). The
#: sampled reference at (4, 8) is 2x off on these displays (the bumps are
#: far below its sample spacing), and displays of Eq. (7)'s parabola (slope
#: jumps at every dot edge, Claim 1) stay 6-40 % off at 8-12 per dot: those
#: are refused. Fewer than 8 per dot alias with the fold's quarter-dot kinks.
WIDE_LOBE_PER_DOT = 8


def display_bumps(obj: Scene | Design | None, side: str) -> str | None:
    """How the display side of ``obj`` must be sampled by the hit-plane estimator.

    Parameters
    ----------
    obj : Scene or Design or None
    side : {"display", "target"}

    Returns
    -------
    str or None
        ``"folded"``: a back layer of folded bumps, sampled at
        :data:`WIDE_LOBE_PER_DOT` whatever the lobes' width (fewer samples
        alias with the fold's kinks); ``"parabola"``: parabolic bumps of
        lobes at least :data:`DISPLAY_MAX_LOBE_SLOPE` wide (refused); None
        otherwise (the target, or narrow lobes).
    """
    if obj is None or side != "display":
        return None
    lobe = (obj.scene if isinstance(obj, Design) else obj).max_bump_slope()
    if isinstance(obj, Design) and obj.bump_profile == "folded" and lobe > 0:
        return "folded"
    return "parabola" if lobe >= DISPLAY_MAX_LOBE_SLOPE else None


def _per_dot(obj: Scene | Design, side: str, sampling: HitSampling) -> int:
    """Hit samples per dot for ``side`` of ``obj``.

    The default, or for a display with folded bumps at least
    :data:`WIDE_LOBE_PER_DOT` (an explicit smaller count is refused).
    """
    if display_bumps(obj, side) != "folded":
        return sampling.for_side(side)
    if sampling.per_dot is not None and sampling.per_dot < WIDE_LOBE_PER_DOT:
        raise ConfigError(f"a display with folded bumps needs at least {WIDE_LOBE_PER_DOT} hit samples "
                          f"per dot, got {sampling.per_dot}")
    return int(sampling.per_dot or WIDE_LOBE_PER_DOT)


def _display_lattice(obj: Scene | Design, side: str, sampling: HitSampling) -> str:
    """The lattice of ``side``'s table: the sampling's, or by default ``"cells"`` for folded bumps.

    The folded bumps' slopes are read bilinearly between the back layer's
    cell centres; a table whose cells lie between those centres integrates
    that field with exact differences, while a free lattice beats against
    the cells (stripes: docs/rendering.md). Other displays keep the free
    lattice of ``back dot / per_dot`` (2 per dot, far coarser than a cell).
    """
    if sampling.lattice is not None:
        return sampling.lattice
    return "cells" if display_bumps(obj, side) == "folded" else "free"


# -- tables -------------------------------------------------------------------

@nb.njit(**_JIT)
def _limited(q, alive, i, j, di, dj, fwd, bwd):
    """Minmod-limited neighbour difference of ``q[i, j]`` along one table axis (NaN-free).

    ``fwd`` / ``bwd``: whether the forward / backward neighbour may be
    used at all (a sample at the edge of its dot uses only the neighbour
    inside the dot, see :func:`_differences`).
    """
    n0, n1 = alive.shape
    if not alive[i, j]:
        return 0.0
    f = math.nan
    b = math.nan
    i1, j1 = i + di, j + dj
    i0, j0 = i - di, j - dj
    if fwd and 0 <= i1 < n0 and 0 <= j1 < n1 and alive[i1, j1]:
        f = q[i1, j1] - q[i, j]
    if bwd and 0 <= i0 < n0 and 0 <= j0 < n1 and alive[i0, j0]:
        b = q[i, j] - q[i0, j0]
    return limit(f, b, True)


@nb.njit(parallel=True, **_JIT)
def _target_table(ty, tx, depth, gx, gy, gg, mats, dg, brdf, gslope, gheight, z, mx, my, alive):
    """Surface height and mirror slope ``2 s`` at hit samples ``(ty[i], tx[j])``."""
    for i in nb.prange(ty.shape[0]):
        for j in range(tx.shape[0]):
            zz, sx, sy = target_evaluate(tx[j], ty[i], depth, gx, gy, gg, mats, dg, brdf, gslope, gheight)
            z[i, j] = zz
            mx[i, j] = 2.0 * sx
            my[i, j] = 2.0 * sy
            alive[i, j] = gk.contains(gg, tx[j], ty[i])


@nb.njit(parallel=True, **_JIT)
def _back_table(ty, tx, bsx, bsy, bg, mx, my, alive):
    """Mirror slope ``2 s2`` of the back layer at hit samples."""
    for i in nb.prange(ty.shape[0]):
        for j in range(tx.shape[0]):
            mx[i, j] = 2.0 * gk.bilinear(bsx, bg, tx[j], ty[i])
            my[i, j] = 2.0 * gk.bilinear(bsy, bg, tx[j], ty[i])
            alive[i, j] = gk.contains(bg, tx[j], ty[i])


@nb.njit(parallel=True, **_JIT)
def _back_gradients(ty, tx, bsx, bsy, bg, h, alive, d):
    """``d[i, j]``: the exact per-step differences of the bilinear mirror slope ``2 s2`` at each sample.

    The gradient of the bilinear interpolant of the back layer's slopes in
    the square of four cell centres holding the sample, times the table
    step ``h`` (the ``"cells"`` lattice puts no sample on a square's edge).
    """
    ny, nx = bsx.shape
    oy, ox, py, px = bg[gk.OY], bg[gk.OX], bg[gk.PY], bg[gk.PX]
    for i in nb.prange(ty.shape[0]):
        fy = (ty[i] - oy) / py
        i0 = min(max(int(math.floor(fy)), 0), ny - 2)
        wi = min(max(fy - i0, 0.0), 1.0)
        gy = 2.0 * h / py if 0.0 <= fy <= ny - 1 else 0.0  # clamped beyond the border centres
        for j in range(tx.shape[0]):
            if not alive[i, j] or ny < 2 or nx < 2:
                d[i, j, 0] = d[i, j, 1] = d[i, j, 2] = d[i, j, 3] = 0.0
                continue
            fx = (tx[j] - ox) / px
            j0 = min(max(int(math.floor(fx)), 0), nx - 2)
            wj = min(max(fx - j0, 0.0), 1.0)
            gx = 2.0 * h / px if 0.0 <= fx <= nx - 1 else 0.0
            for c in range(2):
                v = bsx if c == 0 else bsy
                d[i, j, c] = gy * ((v[i0 + 1, j0] - v[i0, j0]) * (1.0 - wj) + (v[i0 + 1, j0 + 1] - v[i0, j0 + 1]) * wj)
                d[i, j, 2 + c] = gx * ((v[i0, j0 + 1] - v[i0, j0]) * (1.0 - wi) + (v[i0 + 1, j0 + 1] - v[i0 + 1, j0]) * wi)


@nb.njit(parallel=True, **_JIT)
def _differences(mx, my, alive, d, per_dot, phase0, phase1):
    """``d[i, j] = (dmx/di, dmy/di, dmx/dj, dmy/dj)``: limited differences per table step.

    ``per_dot > 0``: the table is aligned to the dots (``per_dot`` samples
    each, table index ``i`` is sample ``(i + phase0) % per_dot`` of its dot
    along y, likewise ``j`` with ``phase1``) and differences stay inside a
    dot: the first and last samples of a dot use their one neighbour in the
    same dot, the others the minmod of both. A bump's slope is continuous
    inside a dot and jumps at its edges, so this never differences across a
    jump (the plain minmod returns 0 at every dot-edge sample, which
    collapses those cells' footprints). ``per_dot = 0``: minmod of both
    neighbours everywhere.
    """
    for i in nb.prange(mx.shape[0]):
        mi = (i + phase0) % per_dot if per_dot > 0 else 0
        fi = per_dot <= 0 or mi < per_dot - 1
        bi = per_dot <= 0 or mi > 0
        for j in range(mx.shape[1]):
            mj = (j + phase1) % per_dot if per_dot > 0 else 0
            fj = per_dot <= 0 or mj < per_dot - 1
            bj = per_dot <= 0 or mj > 0
            d[i, j, 0] = _limited(mx, alive, i, j, 1, 0, fi, bi)
            d[i, j, 1] = _limited(my, alive, i, j, 1, 0, fi, bi)
            d[i, j, 2] = _limited(mx, alive, i, j, 0, 1, fj, bj)
            d[i, j, 3] = _limited(my, alive, i, j, 0, 1, fj, bj)


# -- public --------------------------------------------------------------------

@dataclass(frozen=True)
class HitTable:
    """Slopes of the surface the camera rays hit, tabulated on a regular grid.

    ``origin`` (y0, x0) and ``spacing`` (m); ``mx, my``: mirror slope ``2 s``;
    ``z``: target height (None for the display's back layer); ``alive``: inside
    the surface's aperture; ``diff``: limited differences per table step.
    ``camera_sums``: the display's per-pixel camera weights kept for the last
    few cameras and pixel grids (see :func:`passive3d.render.hitplane.fast_image`);
    they depend on the surface and the camera only, so a new light reuses them.
    ``segments``: bounds of the mirror slopes and differences over runs of a
    row's live cells (:func:`passive3d.render.hitplane.row_segments`), built
    once per table.
    """

    side: str
    origin: tuple[float, float]
    spacing: float
    mx: np.ndarray
    my: np.ndarray
    z: np.ndarray | None
    alive: np.ndarray
    diff: np.ndarray
    extra: tuple
    seconds: float
    max_tangent: float = 0.0
    camera_sums: OrderedDict = field(default_factory=OrderedDict, init=False, repr=False, compare=False)
    segments: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def nbytes(self) -> int:
        """Memory the table's arrays hold (bytes), its kept camera sums included."""
        return sum(a.nbytes for a in (self.mx, self.my, self.alive, self.diff)) + (
            0 if self.z is None else self.z.nbytes) + sum(a.nbytes for a in self.camera_sums.values()) + sum(
            a.nbytes for a in self.segments.values())


def coarse_front(arr, tol: float = FRONT_COARSE_TOL, engine: str = "numba") -> tuple[np.ndarray, np.ndarray]:
    """The front layer's interleaved slope table, resampled as coarsely as ``tol`` allows.

    Tries grids of every 8th, 4th and 2nd node (same footprint, nodes evenly
    spread over the layer's first to last sample) and keeps the coarsest
    whose bilinear interpolation reproduces every fine node's slopes to
    ``tol``; else the layer's own table.

    Parameters
    ----------
    arr : DisplayArrays
        The design's packed layers.
    tol : float
        Largest slope error allowed (rad).
    engine : {"numba", "numpy"}
        How every fine node is checked: a compiled scan that stops at the
        first miss (default), or the whole layer interpolated with
        :func:`passive3d.grid.bilinear` (the same lookups, to the bit; kept as
        the reference and the benchmarks' old path).

    Returns
    -------
    table : ndarray, shape (ny, nx, 2)
        Interleaved front slopes.
    pack : ndarray, shape (12,)
        Its table pack, with the fine layer's footprint for the aperture test.
    """
    if engine not in ("numba", "numpy"):
        raise ConfigError(f"coarse_front engine must be 'numba' or 'numpy', got {engine!r}")
    front = arr.front
    g = front.grid
    y, x = g.y, g.x
    for k in (8, 4, 2):
        ny, nx = -(-(g.ny - 1) // k) + 1, -(-(g.nx - 1) // k) + 1
        if ny < 2 or nx < 2 or ny >= g.ny or nx >= g.nx:
            continue
        cy = np.linspace(y[0], y[-1], ny)
        cx = np.linspace(x[0], x[-1], nx)
        coarse = Grid((ny, nx), ((y[-1] - y[0]) / (ny - 1), (x[-1] - x[0]) / (nx - 1)), (y[0], x[0]))
        CX, CY = np.meshgrid(cx, cy)
        ok = True
        comps = []
        for comp in (front.sx, front.sy):
            c = bilinear(comp, g, CX, CY)
            if engine == "numpy":
                FX, FY = np.meshgrid(x, y)
                miss = bool(np.abs(bilinear(c, coarse, FX, FY) - comp).max() > tol)
            else:
                miss = _coarse_misses(c, gk.pack_grid(coarse), np.ascontiguousarray(comp, dtype=float), x, y, tol)
            if miss:
                ok = False
                break
            comps.append(c)
        if ok:
            tp = gk.pack_table(coarse)
            tp[gk.LEFT:] = gk.pack_table(g)[gk.LEFT:]
            return np.ascontiguousarray(np.stack(comps, axis=-1)), tp
    return arr.front_slopes, gk.pack_table(g)


@nb.njit(**_JIT)
def _coarse_misses(coarse, cg, fine, x, y, tol):
    """Whether the bilinear interpolation of ``coarse`` (grid pack ``cg``) misses any node of ``fine`` by more than ``tol``.

    ``fine[i, j]`` sits at ``(x[j], y[i])``; the scan stops at the first miss
    (the lookups are :func:`passive3d.gridkernels.bilinear`'s, to the bit of
    :func:`passive3d.grid.bilinear`).
    """
    for i in range(fine.shape[0]):
        for j in range(fine.shape[1]):
            if abs(gk.bilinear(coarse, cg, x[j], y[i]) - fine[i, j]) > tol:
                return True
    return False


def _axis(lo: float, hi: float, h: float, anchor: float) -> tuple[np.ndarray, int]:
    """Samples ``anchor + (k + 1/2) h`` covering [lo, hi], and the ``k`` of the first."""
    k0 = int(math.floor((lo - anchor) / h)) - 1
    k1 = int(math.ceil((hi - anchor) / h)) + 1
    return anchor + (np.arange(k0, k1 + 1) + 0.5) * h, k0


def _lattice(obj: Scene | Design, side: str, grid: Grid, max_tangent: float, sampling: HitSampling,
             pack: bool = True):
    """The table's sample axes: ``(ty, tx, h, aligned, arrays)`` (the packed surface of ``side``).

    ``pack=False``: the display's layers are not packed (``arrays`` is None;
    only the front layer's slopes are taken, for the reach), so the size of a
    table is known without packing a back layer of millions of cells.
    """
    scene, design = resolve(obj, side)
    (gy0, gy1), (gx0, gx1) = (grid.y[0], grid.y[-1]), (grid.x[0], grid.x[-1])
    if side == "target":
        arr = target_arrays(scene)
        per_dot = sampling.for_side(side)
        h = scene.dot_size / per_dot
        zr = arr.zr
        reach = max(abs(zr[0]), abs(zr[1])) * max_tangent + 2 * grid.pitch[0] + 4 * h
        ty, k0y = _axis(gy0 - reach, gy1 + reach, h, scene.dot_origin[0] - scene.dot_size / 2)
        tx, k0x = _axis(gx0 - reach, gx1 + reach, h, scene.dot_origin[1] - scene.dot_size / 2)
        return ty, tx, h, (per_dot, k0y % per_dot, k0x % per_dot), arr
    arr = display_arrays(design) if pack else None
    front = arr.front if pack else sampled_surface(design.front.height, design.front.grid, design.front.cuts)
    D = float(design.geometry.layer_distance)
    c = design.base_depth
    back_dot = scene.dot_size * (D / c if c else 1.0)
    h = back_dot / _per_dot(obj, side, sampling)
    anchor = design.back.grid.origin
    bp = design.back.grid.pitch
    lattice = _display_lattice(obj, side, sampling)
    if lattice != "free" and abs(bp[0] - bp[1]) <= 1e-9 * bp[0]:
        # k table steps per back cell, at least as fine as back_dot / per_dot
        k = max(1, math.ceil(bp[0] / h * (1 - 1e-9)))
        h = bp[0] / k
        # _axis puts samples at anchor + (n + 1/2) h: "nodes" shifts them onto
        # the cell centres, "cells" keeps them between (for odd k; even k has
        # no sample on a centre either, as (n + 1/2) / k is never whole)
        shift = 0.5 * h if lattice == "nodes" else 0.0
        anchor = (anchor[0] - shift, anchor[1] - shift)
    fsx = np.abs(front.sx).max() if front.sx.size else 0.0
    fsy = np.abs(front.sy).max() if front.sy.size else 0.0
    reach = D * (max_tangent + max(fsx, fsy)) + 3 * grid.pitch[0] + 4 * h
    ty, _ = _axis(gy0 - reach, gy1 + reach, h, anchor[0])
    tx, _ = _axis(gx0 - reach, gx1 + reach, h, anchor[1])
    # the back layer's dots are not on the table's lattice: plain minmod (or, on the
    # "cells" lattice, the bilinear field's exact gradient, see hit_table)
    return ty, tx, h, (0, 0, 0), arr


def _cell_aligned(g: Grid, h: float) -> bool:
    """Whether the table step ``h`` divides the square cells of ``g`` (the ``"nodes"`` / ``"cells"`` lattices)."""
    k = g.pitch[0] / h
    return abs(g.pitch[0] - g.pitch[1]) <= 1e-9 * g.pitch[0] and abs(k - round(k)) < 1e-6


# -- run bounds of a display table (built with it) ---------------------------

#: Cells per run of a table row whose slope bounds let :func:`passive3d.render.hitplane._gather_display_lit`
#: skip the whole run under a collimated light (``hitplane._segment_dark``): one
#: dot at :data:`WIDE_LOBE_PER_DOT`.
SEGMENT = 8


@nb.njit(parallel=True, **_JIT)
def _row_segments(mx, my, alive, d, out):
    """:func:`row_segments`' bounds, one pass over the table (rows in parallel)."""
    n0, n1 = mx.shape
    for i in nb.prange(n0):
        for b in range(out.shape[1]):
            lo_x = np.inf
            hi_x = -np.inf
            lo_y = np.inf
            hi_y = -np.inf
            dm = 0.0
            for j in range(b * SEGMENT, min((b + 1) * SEGMENT, n1)):
                if not alive[i, j]:
                    continue
                lo_x = min(lo_x, mx[i, j])
                hi_x = max(hi_x, mx[i, j])
                lo_y = min(lo_y, my[i, j])
                hi_y = max(hi_y, my[i, j])
                dm = max(dm, abs(d[i, j, 0]) + abs(d[i, j, 1]) + abs(d[i, j, 2]) + abs(d[i, j, 3]))
            out[i, b, 0] = lo_x
            out[i, b, 1] = hi_x
            out[i, b, 2] = lo_y
            out[i, b, 3] = hi_y
            out[i, b, 4] = dm


def row_segments(table: HitTable) -> np.ndarray:
    """Bounds over each run of :data:`SEGMENT` cells of a table row, its live cells only.

    Parameters
    ----------
    table : HitTable
        A display table.

    Returns
    -------
    ndarray, shape (n0, ceil(n1 / SEGMENT), 5)
        ``(min mx, max mx, min my, max my, max of |diff|'s four-component sum)``;
        a run without a live cell has its minimum above its maximum (+inf, -inf).
        Built once per table (one compiled pass: numpy's padded reshapes took
        0.32 s on step-edge-logos' table, more than the gather saved) and kept
        in ``table.segments``.
    """
    kept = table.segments.get(SEGMENT)
    if kept is not None:
        return kept
    n0, n1 = table.mx.shape
    seg = np.empty((n0, -(-n1 // SEGMENT), 5))
    _row_segments(table.mx, table.my, table.alive, table.diff, seg)
    table.segments[SEGMENT] = seg
    return seg


@nb.njit(parallel=True, **_JIT)
def _camera_bands(alive, d, hD, h, D, hm, runs):
    """:func:`camera_bands`' run bounds, one pass over the table (rows in parallel)."""
    n1 = d.shape[1]
    c = 1.0 - 2.0 * D * hm
    off = 2.0 * math.sqrt(2.0) * h * hm + hD
    geo = hD - 2.0 * h * hm
    for i in nb.prange(d.shape[0]):
        for b in range(runs.shape[1]):
            runs[i, b, 0] = 0.0
            runs[i, b, 1] = 0.0
            runs[i, b, 2] = 0.0
            for j in range(b * SEGMENT, min((b + 1) * SEGMENT, n1)):
                if not alive[i, j]:
                    runs[i, b, 0] += 1.0
                    continue
                for k in range(2):
                    dk = math.hypot(d[i, j, 2 * k], d[i, j, 2 * k + 1])
                    # |e_k| >= |d_k| |I + D G| - |g_k| and >= |g_k| - |d_k| |I + D G|, g_k the geometric part
                    e = max(dk * c - off, geo - dk * (2.0 - c), 0.0)
                    runs[i, b, 1 + k] = max(runs[i, b, 1 + k], 1.0 / (hD * hD + e * e))


def camera_bands(table: HitTable) -> np.ndarray:
    """Per run of a row's cells, bounds of how far the pixel's box widens a live cell's camera footprint.

    Parameters
    ----------
    table : HitTable
        A display table (``extra = (front slopes, their pack, D)``).

    Returns
    -------
    ndarray, shape (n0, ceil(n1 / SEGMENT), 3)
        Per run of :data:`SEGMENT` cells of a row: its dead cells' count and,
        per edge ``k``, the largest over its live cells of
        ``1 / (h^2/D^2 + e_k^2)``, where ``e_k`` is a lower bound of the edge's
        length in exit tangents (:func:`passive3d.render.hitplane._edges_at`: ``e_k = (I + D G) d_k + g_k``,
        ``G`` the front slopes' derivatives, of norm at most ``2 hm`` with ``hm``
        from :func:`front_slope_rate`, and ``g_k`` the geometric part,
        ``h/D - 2 h hm <= |g_k| <= h/D + 2 sqrt(2) h hm``): the larger of
        ``|d_k| (1 - 2 D hm) - max |g_k|`` and ``min |g_k| - |d_k| (1 + 2 D hm)``,
        or 0. The widening factor :func:`passive3d.render.hitplane._widen` gives that edge of any live
        cell of the run is then at most ``sqrt(1 + |p_k|^2 m_k)`` for a pixel
        box ``p_k``. Built once per table (one compiled pass) and kept in
        ``table.segments`` (3 bytes per cell, counted in ``table.nbytes``). Per
        cell instead (16 bytes per cell): 11 % fewer cells left to the full
        footprint on step-edge-logos, not worth a third more table memory.
    """
    kept = table.segments.get("bands")
    if kept is not None:
        return kept
    fs, fg, D = table.extra
    h = table.spacing
    n0, n1 = table.mx.shape
    runs = np.empty((n0, -(-n1 // SEGMENT), 3))
    _camera_bands(table.alive, table.diff, h / D, h, D, front_slope_rate(fs, fg), runs)
    table.segments["bands"] = runs
    return runs


def front_slope_rate(fs: np.ndarray, fg: np.ndarray) -> float:
    """Largest derivative of any front slope on its interleaved table (1/m): bounds the bilinear gradients.

    Parameters
    ----------
    fs : ndarray, shape (ny, nx, 2)
        Interleaved front slopes.
    fg : ndarray, shape (12,)
        Their table pack.

    Returns
    -------
    float
        ``max(|Δ_x fs| / pitch_x, |Δ_y fs| / pitch_y)`` over both components.
    """
    gx = np.abs(np.diff(fs, axis=1)).max(initial=0.0) * fg[gk.IPX]
    gy = np.abs(np.diff(fs, axis=0)).max(initial=0.0) * fg[gk.IPY]
    return float(max(gx, gy))



def hit_table_nbytes(obj: Scene | Design, side: str, grid: Grid, max_tangent: float,
                     sampling: HitSampling | None = None) -> int:
    """Bytes the arrays of :func:`hit_table` would hold (its ``nbytes``), without building it.

    Parameters
    ----------
    obj, side, grid, max_tangent, sampling
        As :func:`hit_table`.

    Returns
    -------
    int
        Table cells times 49 bytes (mirror slopes, aperture flag, four
        differences), plus 8 per cell for the target's heights, or 64 per
        run of :data:`SEGMENT` cells of a display table's rows for their
        bounds (:func:`row_segments`, :func:`camera_bands`).
    """
    ty, tx, *_ = _lattice(obj, side, grid, max_tangent, sampling or HitSampling(), pack=False)
    n0, n1 = int(ty.size), int(tx.size)
    if side == "target":
        return n0 * n1 * (2 * 8 + 1 + 4 * 8 + 8)
    return n0 * n1 * (2 * 8 + 1 + 4 * 8) + n0 * -(-n1 // SEGMENT) * (5 + 3) * 8


def hit_table(obj: Scene | Design, side: str, grid: Grid, max_tangent: float,
              sampling: HitSampling | None = None) -> HitTable:
    """Tabulate the surface hit by the rays of ``grid``'s pixels with tangents up to ``max_tangent``.

    Parameters
    ----------
    obj : Scene or Design
        A design (either side) or a scene (target only).
    side : {"display", "target"}
    grid : Grid
        The pixels the table must serve (m).
    max_tangent : float
        Largest camera tangent (view direction plus acceptance radius).
    sampling : HitSampling, optional
        Hit samples per dot (default per side).

    Returns
    -------
    HitTable
    """
    sampling = sampling or HitSampling()
    t0 = time.perf_counter()
    ty, tx, h, aligned, arr = _lattice(obj, side, grid, max_tangent, sampling)
    shape = (ty.size, tx.size)
    alive = np.empty(shape, dtype=np.bool_)
    if side == "target":
        z, mx, my = (np.empty(shape) for _ in range(3))
        _target_table(ty, tx, *arr.args()[:-1], z, mx, my, alive)
        extra = (arr.zr,)
    else:
        mx, my = np.empty(shape), np.empty(shape)
        _back_table(ty, tx, np.ascontiguousarray(arr.back.sx), np.ascontiguousarray(arr.back.sy),
                    gk.pack_grid(arr.back.grid), mx, my, alive)
        z = None
        fs, fg = coarse_front(arr)
        extra = (fs, fg, float(arr.layer_distance))
    diff = np.empty(shape + (4,))
    if side == "display" and _display_lattice(obj, side, sampling) == "cells" and _cell_aligned(arr.back.grid, h):
        _back_gradients(ty, tx, np.ascontiguousarray(arr.back.sx), np.ascontiguousarray(arr.back.sy),
                        gk.pack_grid(arr.back.grid), float(h), alive, diff)
    else:
        _differences(mx, my, alive, diff, *aligned)
    table = HitTable(side, (float(ty[0]), float(tx[0])), float(h), mx, my, z, alive, diff, extra,
                     0.0, float(max_tangent))
    if side == "display":  # the run bounds the display's gathers read, built with the table
        row_segments(table)
        camera_bands(table)
    timed = replace(table, seconds=time.perf_counter() - t0)  # (replace starts its own dicts)
    timed.segments.update(table.segments)
    return timed

