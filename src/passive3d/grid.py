"""Regular sampling grids that travel with every sampled array.

Arrays are indexed ``[row, col] = [y, x]``. Sample ``[i, j]`` has its centre at
``(y, x) = (origin[0] + i * pitch[0], origin[1] + j * pitch[1])`` in metres;
the optical axis is ``x = y = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Cut edges of a torn field: ``(cut_x, cut_y)``, boolean masks of shapes
#: (ny, nx-1) and (ny-1, nx), either None (:func:`gradient`).
Cuts = tuple[np.ndarray | None, np.ndarray | None]


@dataclass(frozen=True)
class Grid:
    """A regular 2D sampling grid.

    Parameters
    ----------
    shape : (ny, nx)
        Number of samples along y (rows) and x (columns).
    pitch : (dy, dx)
        Sample spacing in metres.
    origin : (y0, x0)
        Centre of sample ``[0, 0]`` in metres.
    """

    shape: tuple[int, int]
    pitch: tuple[float, float]
    origin: tuple[float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "shape", (int(self.shape[0]), int(self.shape[1])))
        object.__setattr__(self, "pitch", (float(self.pitch[0]), float(self.pitch[1])))
        object.__setattr__(self, "origin", (float(self.origin[0]), float(self.origin[1])))

    @classmethod
    def centered(cls, shape: tuple[int, int], pitch: float | tuple[float, float]) -> "Grid":
        """A grid of ``shape`` samples centred on the optical axis."""
        p = (float(pitch), float(pitch)) if np.isscalar(pitch) else tuple(map(float, pitch))
        ny, nx = int(shape[0]), int(shape[1])
        return cls((ny, nx), p, (-(ny - 1) / 2 * p[0], -(nx - 1) / 2 * p[1]))

    @property
    def ny(self) -> int:
        """Number of rows (samples along y)."""
        return self.shape[0]

    @property
    def nx(self) -> int:
        """Number of columns (samples along x)."""
        return self.shape[1]

    @property
    def x(self) -> np.ndarray:
        """Sample-centre x coordinates (m), shape (nx,)."""
        return self.origin[1] + np.arange(self.nx) * self.pitch[1]

    @property
    def y(self) -> np.ndarray:
        """Sample-centre y coordinates (m), shape (ny,)."""
        return self.origin[0] + np.arange(self.ny) * self.pitch[0]

    def mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """``(X, Y)`` sample-centre coordinates, each of shape ``(ny, nx)``."""
        return np.meshgrid(self.x, self.y)

    @property
    def size(self) -> tuple[float, float]:
        """Physical extent ``(height, width)`` in metres (``n * pitch``)."""
        return (self.ny * self.pitch[0], self.nx * self.pitch[1])

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """Matplotlib ``imshow`` extent ``(left, right, bottom, top)`` in metres."""
        x, y = self.x, self.y
        hx, hy = self.pitch[1] / 2, self.pitch[0] / 2
        return (x[0] - hx, x[-1] + hx, y[-1] + hy, y[0] - hy)

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Whether points lie within the grid's footprint (half a pitch around the samples)."""
        l, r, b, t = self.extent
        return (x >= l) & (x <= r) & (y >= t) & (y <= b)

    def to_json(self) -> dict:
        """The grid as a JSON-ready dict (``shape``, ``pitch_m``, ``origin_m``)."""
        return {"shape": list(self.shape), "pitch_m": list(self.pitch), "origin_m": list(self.origin)}

    @classmethod
    def from_json(cls, d: dict) -> "Grid":
        """The grid of a dict written by :meth:`to_json`."""
        return cls(tuple(d["shape"]), tuple(d["pitch_m"]), tuple(d["origin_m"]))


def fractional_index(grid: Grid, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Continuous (row, col) index of points ``(x, y)`` on ``grid``."""
    return (y - grid.origin[0]) / grid.pitch[0], (x - grid.origin[1]) / grid.pitch[1]


def bilinear(values: np.ndarray, grid: Grid, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear interpolation of ``values`` sampled on ``grid`` at points ``(x, y)``.

    Points outside the grid are clamped to the border samples (edge
    continuation). Callers that must know about such points test
    :meth:`Grid.contains` themselves.
    """
    fi, fj = fractional_index(grid, x, y)
    ny, nx = values.shape
    fi = np.clip(fi, 0.0, ny - 1.0)
    fj = np.clip(fj, 0.0, nx - 1.0)
    i0 = np.minimum(fi.astype(np.intp), max(ny - 2, 0))
    j0 = np.minimum(fj.astype(np.intp), max(nx - 2, 0))
    wi = fi - i0
    wj = fj - j0
    i1 = np.minimum(i0 + 1, ny - 1)
    j1 = np.minimum(j0 + 1, nx - 1)
    v00 = values[i0, j0]
    v01 = values[i0, j1]
    v10 = values[i1, j0]
    v11 = values[i1, j1]
    return (v00 * (1 - wj) + v01 * wj) * (1 - wi) + (v10 * (1 - wj) + v11 * wj) * wi


def gradient(values: np.ndarray, grid: Grid, cuts: Cuts | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Slopes ``(d/dx, d/dy)`` of a sampled height field (second-order, exact for quadratics).

    Without ``cuts`` these are central differences inside and second-order
    one-sided ones at the border. A *cut* edge (a tear in the field: the
    height may jump there) is never differenced across: a node beside it takes
    the second-order one-sided difference from its other side (first order
    where that side has one edge only, 0 where it has none), so each side of
    the tear keeps its own slope.

    Parameters
    ----------
    values : ndarray, shape grid.shape
        Sampled field.
    grid : Grid
        Its grid (pitch in m).
    cuts : (cut_x, cut_y), optional
        Boolean masks of the cut edges: ``cut_x`` shape (ny, nx-1) between
        columns k and k+1, ``cut_y`` shape (ny-1, nx) between rows; either may
        be None (no cut along that axis).

    Returns
    -------
    gx, gy : ndarray, shape grid.shape
        Slopes along x and along y (units of ``values`` per m).
    """
    ny, nx = values.shape
    cut_x, cut_y = (None, None) if cuts is None else cuts
    if cut_y is not None and ny > 1 and np.any(cut_y):
        gy = _one_sided(values.T, grid.pitch[0], np.asarray(cut_y, dtype=bool).T).T
    else:
        order_y = 2 if ny >= 3 else 1
        gy = np.gradient(values, grid.pitch[0], axis=0, edge_order=order_y) if ny > 1 else np.zeros_like(values)
    if cut_x is not None and nx > 1 and np.any(cut_x):
        gx = _one_sided(values, grid.pitch[1], np.asarray(cut_x, dtype=bool))
    else:
        order_x = 2 if nx >= 3 else 1
        gx = np.gradient(values, grid.pitch[1], axis=1, edge_order=order_x) if nx > 1 else np.zeros_like(values)
    return gx, gy


def _one_sided(values: np.ndarray, h: float, cut: np.ndarray) -> np.ndarray:
    """Slope along axis 1 never differenced across a cut edge (``cut``: shape (n, m-1)).

    Central where both edges of a node are whole, else the second-order
    one-sided difference of the whole side (first order with one edge, 0 with none):
    identical to :func:`numpy.gradient` (``edge_order=2``) where nothing is cut.
    """
    n, m = values.shape
    f = np.diff(values, axis=1) / h
    ok = ~cut
    zero_f = np.zeros((n, m))
    zero_b = np.zeros((n, m), dtype=bool)
    fl, fr, fll, frr = zero_f.copy(), zero_f.copy(), zero_f.copy(), zero_f.copy()
    L, R, LL, RR = zero_b.copy(), zero_b.copy(), zero_b.copy(), zero_b.copy()
    fl[:, 1:], L[:, 1:] = f, ok
    fr[:, :-1], R[:, :-1] = f, ok
    if m > 2:
        fll[:, 2:], LL[:, 2:] = f[:, :-1], ok[:, :-1] & ok[:, 1:]
        frr[:, :-2], RR[:, :-2] = f[:, 1:], ok[:, :-1] & ok[:, 1:]
    right = np.where(RR, 1.5 * fr - 0.5 * frr, fr)
    left = np.where(LL, 1.5 * fl - 0.5 * fll, fl)
    return np.where(L & R, 0.5 * (fl + fr), np.where(R, right, np.where(L, left, 0.0)))
