"""Regular sampling grids that travel with every sampled array.

Arrays are indexed ``[row, col] = [y, x]``. Sample ``[i, j]`` has its centre at
``(y, x) = (origin[0] + i * pitch[0], origin[1] + j * pitch[1])`` in metres;
the optical axis is ``x = y = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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


def gradient(values: np.ndarray, grid: Grid) -> tuple[np.ndarray, np.ndarray]:
    """Slopes ``(d/dx, d/dy)`` of a sampled height field (second-order, exact for quadratics)."""
    ny, nx = values.shape
    order_y = 2 if ny >= 3 else 1
    order_x = 2 if nx >= 3 else 1
    gy = np.gradient(values, grid.pitch[0], axis=0, edge_order=order_y) if ny > 1 else np.zeros_like(values)
    gx = np.gradient(values, grid.pitch[1], axis=1, edge_order=order_x) if nx > 1 else np.zeros_like(values)
    return gx, gy
