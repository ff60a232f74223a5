"""Compiled companions of :mod:`passive3d.grid`: packed grids, bilinear lookups, pixel indices.

Compiled kernels cannot take a :class:`~passive3d.grid.Grid`, so a grid
travels into them as a float64 array in one layout, the *grid pack*
(:func:`pack_grid`); lookups into interleaved slope tables read a *table
pack* (:func:`pack_table`), the grid pack followed by what the fast lookup
needs. Index with the named offsets below (numba freezes them as constants).

====== ======= ===========================================================
offset name    grid pack (6 values) / table pack (12 values)
====== ======= ===========================================================
0      NY      samples along y (rows), as a float
1      NX      samples along x (columns), as a float
2      OY      centre y of sample [0, 0] (m)
3      OX      centre x of sample [0, 0] (m)
4      PY      pitch along y (m)
5      PX      pitch along x (m)
6      IPY     table only: 1 / PY (1/m)
7      IPX     table only: 1 / PX (1/m)
8      LEFT    table only: footprint x min, ``OX - PX / 2`` (m)
9      RIGHT   table only: footprint x max, ``OX + (NX - 1) PX + PX / 2`` (m)
10     TOP     table only: footprint y min, ``OY - PY / 2`` (m)
11     BOTTOM  table only: footprint y max, ``OY + (NY - 1) PY + PY / 2`` (m)
====== ======= ===========================================================

The footprint is that of :meth:`Grid.contains` (half a pitch beyond the
outer samples). Lookups take the sample counts from the array they read
(an interleaved table may repeat a single row, see
:func:`passive3d.render.surfaces.interleaved`), the pack's ``NY, NX`` only
for footprints and pixel walks.

Lookups. :func:`bilinear` is :func:`passive3d.grid.bilinear` per point, to
the bit (edge-clamped, dividing by the pitch); :func:`bilinear_index` and
:func:`bilinear_at` are its two halves, to read several arrays on one grid
for one index computation. :func:`bilinear2` and :func:`bilinear2_grad`
read both components of an interleaved ``(ny, nx, 2)`` table (at least
2 x 2) and multiply by the inverse pitch (the display trace's speed; the
difference to dividing is round-off). All blend the four corners with
:func:`lerp`.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .grid import Grid
from .jit import KERNEL_OPTIONS

NY, NX, OY, OX, PY, PX = range(6)
IPY, IPX, LEFT, RIGHT, TOP, BOTTOM = range(6, 12)
#: Length of a grid pack and of a table pack.
GRID_PACK_SIZE = 6
TABLE_PACK_SIZE = 12


def pack_grid(grid: Grid) -> np.ndarray:
    """The grid pack ``(ny, nx, oy, ox, py, px)`` of ``grid`` (module docstring).

    Parameters
    ----------
    grid : Grid

    Returns
    -------
    ndarray, shape (6,), float64
        Counts, origin (m) and pitch (m).
    """
    (ny, nx), (oy, ox), (py, px) = grid.shape, grid.origin, grid.pitch
    return np.array([ny, nx, oy, ox, py, px], dtype=np.float64)


def pack_table(grid: Grid) -> np.ndarray:
    """The table pack of ``grid``: its grid pack, inverse pitches and footprint (module docstring).

    Parameters
    ----------
    grid : Grid

    Returns
    -------
    ndarray, shape (12,), float64
        ``(ny, nx, oy, ox, py, px, 1/py, 1/px, left, right, top, bottom)``.
    """
    (ny, nx), (oy, ox), (py, px) = grid.shape, grid.origin, grid.pitch
    return np.concatenate([pack_grid(grid), [1.0 / py, 1.0 / px, ox - px / 2, ox + (nx - 1) * px + px / 2,
                                             oy - py / 2, oy + (ny - 1) * py + py / 2]])


def unpack_grid(g: np.ndarray) -> Grid:
    """The :class:`Grid` of a grid or table pack (inverse of :func:`pack_grid`).

    Parameters
    ----------
    g : ndarray, shape (6,) or (12,)

    Returns
    -------
    Grid
    """
    return Grid((int(g[NY]), int(g[NX])), (float(g[PY]), float(g[PX])), (float(g[OY]), float(g[OX])))


@nb.njit(inline="always", **KERNEL_OPTIONS)
def pixel(g, p):
    """Row, column and centre of pixel ``p`` of grid pack ``g`` (row-major order).

    Parameters
    ----------
    g : ndarray, shape (6,)
        Grid pack.
    p : int
        Flat pixel index in ``[0, ny * nx)``.

    Returns
    -------
    iy, ix : int
    y, x : float
        Centre of the pixel (m).
    """
    nx = int(g[NX])
    iy = p // nx
    ix = p - iy * nx
    return iy, ix, g[OY] + iy * g[PY], g[OX] + ix * g[PX]


@nb.njit(inline="always", **KERNEL_OPTIONS)
def contains(g, x, y):
    """Whether a point lies in the footprint of a grid (as :meth:`Grid.contains`).

    Parameters
    ----------
    g : ndarray, shape (6,) or (12,)
        Grid or table pack.
    x, y : float
        Point (m).

    Returns
    -------
    bool
    """
    left = g[OX] - g[PX] / 2
    right = g[OX] + (g[NX] - 1) * g[PX] + g[PX] / 2
    top = g[OY] - g[PY] / 2
    bottom = g[OY] + (g[NY] - 1) * g[PY] + g[PY] / 2
    return (x >= left) and (x <= right) and (y >= top) and (y <= bottom)


@nb.njit(inline="always", **KERNEL_OPTIONS)
def inside(t, x, y):
    """Whether a point lies in the footprint stored in a table pack (the test of :func:`contains`).

    Parameters
    ----------
    t : ndarray, shape (12,)
        Table pack.
    x, y : float
        Point (m).

    Returns
    -------
    bool
    """
    return (x >= t[LEFT]) and (x <= t[RIGHT]) and (y >= t[TOP]) and (y <= t[BOTTOM])


@nb.njit(inline="always", **KERNEL_OPTIONS)
def lerp(v00, v01, v10, v11, wi, wj):
    """Bilinear blend of a cell's four corners.

    Parameters
    ----------
    v00, v01, v10, v11 : float
        Corners ``[i, j]``, ``[i, j + 1]``, ``[i + 1, j]``, ``[i + 1, j + 1]``.
    wi, wj : float
        Weights of row ``i + 1`` and column ``j + 1``, in [0, 1].

    Returns
    -------
    float
    """
    return (v00 * (1 - wj) + v01 * wj) * (1 - wi) + (v10 * (1 - wj) + v11 * wj) * wi


@nb.njit(inline="always", **KERNEL_OPTIONS)
def bilinear_index(ny, nx, oy, ox, py, px, x, y):
    """Corner indices and weights of :func:`bilinear` on a grid of ``ny x nx`` samples.

    Parameters
    ----------
    ny, nx : int
        Samples of the array to read.
    oy, ox, py, px : float
        Origin and pitch (m).
    x, y : float
        Point (m); clamped to the border samples.

    Returns
    -------
    i0, i1, j0, j1 : int
        Corner rows and columns.
    wi, wj : float
        Weights of rows ``i1`` and columns ``j1``.
    """
    fi = min(max((y - oy) / py, 0.0), ny - 1.0)
    fj = min(max((x - ox) / px, 0.0), nx - 1.0)
    i0 = min(int(fi), max(ny - 2, 0))
    j0 = min(int(fj), max(nx - 2, 0))
    return i0, min(i0 + 1, ny - 1), j0, min(j0 + 1, nx - 1), fi - i0, fj - j0


@nb.njit(inline="always", **KERNEL_OPTIONS)
def bilinear_at(v, i0, i1, j0, j1, wi, wj):
    """Bilinear sample of a 2D array at the corners and weights of :func:`bilinear_index`.

    Parameters
    ----------
    v : ndarray, shape (ny, nx)
    i0, i1, j0, j1 : int
    wi, wj : float

    Returns
    -------
    float
    """
    return lerp(v[i0, j0], v[i0, j1], v[i1, j0], v[i1, j1], wi, wj)


@nb.njit(inline="always", **KERNEL_OPTIONS)
def bilinear(values, g, x, y):
    """:func:`passive3d.grid.bilinear` at one point, to the bit.

    Parameters
    ----------
    values : ndarray, shape (ny, nx)
    g : ndarray, shape (6,) or (12,)
        Pack of the grid ``values`` is sampled on (origin and pitch are read).
    x, y : float
        Point (m); clamped to the border samples.

    Returns
    -------
    float
    """
    ny, nx = values.shape
    i0, i1, j0, j1, wi, wj = bilinear_index(ny, nx, g[OY], g[OX], g[PY], g[PX], x, y)
    return bilinear_at(values, i0, i1, j0, j1, wi, wj)


@nb.njit(inline="always", **KERNEL_OPTIONS)
def table_index(values, t, x, y):
    """Cell, weights and derivative factors of a lookup into an interleaved table.

    Parameters
    ----------
    values : ndarray, shape (ny, nx, 2), ny, nx >= 2
    t : ndarray, shape (12,)
        The table's pack.
    x, y : float
        Point (m); clamped to the border samples.

    Returns
    -------
    i0, j0 : int
        Corner ``[0, 0]`` of the cell.
    wi, wj : float
        Weights of rows ``i0 + 1`` and columns ``j0 + 1``.
    kx, ky : float
        d(weight)/dx and d(weight)/dy (1/m): the inverse pitch, 0 where the point is clamped.
    """
    ny = values.shape[0]
    nx = values.shape[1]
    fi = (y - t[OY]) * t[IPY]
    fj = (x - t[OX]) * t[IPX]
    ci = min(max(fi, 0.0), ny - 1.0)
    cj = min(max(fj, 0.0), nx - 1.0)
    i0 = min(int(ci), ny - 2)
    j0 = min(int(cj), nx - 2)
    kx = t[IPX] if fj == cj else 0.0
    ky = t[IPY] if fi == ci else 0.0
    return i0, j0, ci - i0, cj - j0, kx, ky


@nb.njit(inline="always", **KERNEL_OPTIONS)
def bilinear2(values, t, x, y):
    """Both components of an interleaved table at one point.

    Parameters
    ----------
    values, t, x, y
        As :func:`table_index`: the ``(ny, nx, 2)`` table, its pack and the point (m).

    Returns
    -------
    a, b : float
        Components 0 and 1.
    """
    i0, j0, wi, wj, _, _ = table_index(values, t, x, y)
    a = lerp(values[i0, j0, 0], values[i0, j0 + 1, 0], values[i0 + 1, j0, 0], values[i0 + 1, j0 + 1, 0], wi, wj)
    b = lerp(values[i0, j0, 1], values[i0, j0 + 1, 1], values[i0 + 1, j0, 1], values[i0 + 1, j0 + 1, 1], wi, wj)
    return a, b


@nb.njit(inline="always", **KERNEL_OPTIONS)
def _component_grad(values, i0, j0, k, wi, wj, kx, ky):
    a = values[i0, j0, k]
    b = values[i0, j0 + 1, k]
    c = values[i0 + 1, j0, k]
    e = values[i0 + 1, j0 + 1, k]
    return (lerp(a, b, c, e, wi, wj), ((b - a) * (1 - wi) + (e - c) * wi) * kx,
            ((c - a) * (1 - wj) + (e - b) * wj) * ky)


@nb.njit(inline="always", **KERNEL_OPTIONS)
def bilinear2_grad(values, t, x, y):
    """:func:`bilinear2` with the x and y derivatives of both components.

    Parameters
    ----------
    values, t, x, y
        As :func:`bilinear2`.

    Returns
    -------
    tuple of 6 floats
        ``(a, da/dx, da/dy, b, db/dx, db/dy)``; derivatives (1/m times the
        component) are 0 along an axis where the point is clamped at the border.
    """
    i0, j0, wi, wj, kx, ky = table_index(values, t, x, y)
    a, ax, ay = _component_grad(values, i0, j0, 0, wi, wj, kx, ky)
    b, bx, by = _component_grad(values, i0, j0, 1, wi, wj, kx, ky)
    return a, ax, ay, b, bx, by
