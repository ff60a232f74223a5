"""The target scene: a depth field z^v with a BRDF per dot.

A :class:`Scene` holds the *smooth* target depth ``z^v`` (metres, > 0,
measured from the front layer into the display) sampled on a grid, and a
material map at dot resolution choosing one BRDF of a table per dot. The
micro-bumps that realise the BRDFs (Sec. 3.2) are added analytically by
:func:`target_surface` / :func:`target_height`, so the target is exact at
any sampling.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..brdf import Brdf, bump_field
from ..errors import SceneError
from ..grid import Grid, bilinear, gradient
from ..pictures import mm_image, new_figure, png


@dataclass(frozen=True)
class Scene:
    """A target scene.

    Parameters
    ----------
    name : str
        Label used in figures and provenance.
    depth : ndarray, shape grid.shape
        Smooth target depth z^v (m), positive and finite.
    grid : Grid
        Sampling grid of ``depth`` (lateral coordinates at the target, m).
    materials : ndarray of int, shape (ny_dots, nx_dots)
        Index into ``brdfs`` for each dot.
    brdfs : tuple of Brdf
        The BRDF table.
    dot_size : float
        Δd, the dot (viewer pixel) size (m).
    dot_origin : (y0, x0)
        Centre of dot ``[0, 0]`` (m).
    description : str
        One line for listings.
    """

    name: str
    depth: np.ndarray
    grid: Grid
    materials: np.ndarray
    brdfs: tuple[Brdf, ...]
    dot_size: float
    dot_origin: tuple[float, float]
    description: str = ""

    @property
    def dot_grid(self) -> Grid:
        """The grid of dot centres (pitch Δd)."""
        return Grid(self.materials.shape, (self.dot_size, self.dot_size), self.dot_origin)

    @property
    def depth_range(self) -> tuple[float, float]:
        """``(min, max)`` of the smooth depth z^v (m), bumps left out."""
        return float(self.depth.min()), float(self.depth.max())

    @property
    def footprint(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the scene's lateral extent (m)."""
        l, r, b, t = self.grid.extent
        return (l, r, t, b)

    def same_target(self, other: Scene) -> bool:
        """Whether ``other`` is the same target: depth, grid, materials, BRDFs and dots (not the name).

        Parameters
        ----------
        other : Scene
            Another scene.

        Returns
        -------
        bool
            True when every field a design reads is equal (arrays compared exactly).
        """
        return (self is other) or (
            self.grid == other.grid and self.brdfs == other.brdfs and self.dot_size == other.dot_size
            and tuple(self.dot_origin) == tuple(other.dot_origin)
            and np.array_equal(self.depth, other.depth) and np.array_equal(self.materials, other.materials))

    def max_bump_slope(self) -> float:
        """S_BRDF: the largest bump slope of any BRDF in use."""
        used = np.unique(self.materials)
        return max((self.brdfs[k].max_slope for k in used), default=0.0)

    def __repr__(self) -> str:
        """One line: name, size, depth range, dots and materials."""
        ny, nx = self.materials.shape
        lo, hi = self.depth_range
        l, r, b, t = self.grid.extent
        names = ", ".join(self.brdfs[k].name for k in np.unique(self.materials))
        return (f"Scene({self.name!r}, {abs(r - l) * 1e3:.2f} x {abs(t - b) * 1e3:.2f} mm, "
                f"depth {lo * 1e3:.2f}-{hi * 1e3:.2f} mm, {nx}x{ny} dots of "
                f"{self.dot_size * 1e6:.0f} um, materials: {names})")

    def plot(self):
        """A labelled figure: the smooth depth (mm) and the material of each dot.

        Returns
        -------
        matplotlib.figure.Figure
            The figure (pyplot-free; :func:`passive3d.io.save_figure` writes it).
        """
        fig, (a, b) = new_figure(2)
        mm_image(a, self.depth * 1e3, self.grid, "depth z (mm)", f"{self.name}: depth",
                 cmap="viridis")
        used = np.unique(self.materials)
        im = mm_image(b, self.materials.astype(float), self.dot_grid, "material index",
                      "material per dot", cmap="tab10", vmin=-0.5, vmax=max(len(self.brdfs), 10) - 0.5)
        handles = [b.plot([], [], "s", color=im.cmap(im.norm(k)), label=f"{k}: {self.brdfs[k].name}")[0]
                   for k in used]
        b.legend(handles=handles, fontsize=7, loc="lower right", framealpha=0.8)
        return fig

    def _repr_png_(self) -> bytes:
        """The notebook picture: :meth:`plot` as PNG."""
        return png(self.plot())


def make_scene(name: str, depth: np.ndarray, grid: Grid, materials: np.ndarray | None,
               brdfs: tuple[Brdf, ...] | list[Brdf], dot_size: float,
               description: str = "") -> Scene:
    """Validate user arrays and build a :class:`Scene` whose dots tile ``grid``.

    The dot grid is centred on the depth grid's centre.

    Parameters
    ----------
    name : str
        Label used in figures and provenance.
    depth : ndarray, shape grid.shape
        Smooth target depth z^v (m), positive and finite.
    grid : Grid
        Sampling grid of ``depth`` (m).
    materials : ndarray of int, shape (ny_dots, nx_dots), or None
        Index into ``brdfs`` per dot; None assigns BRDF 0 to every dot of
        the ``round(size / dot_size)`` lattice.
    brdfs : sequence of Brdf
        The BRDF table (not empty).
    dot_size : float
        Δd, the dot size (m), positive.
    description : str
        One line for listings.

    Returns
    -------
    Scene
        With ``int16`` materials and the dot lattice centred on the depth grid.

    Raises
    ------
    SceneError
        On non-positive or non-finite depths, shape mismatches, material
        indices outside the table, or a dot size that is not positive.
    """
    depth = np.asarray(depth, dtype=float)
    if depth.ndim != 2 or depth.shape != grid.shape:
        raise SceneError(f"scene {name!r}: depth has shape {depth.shape}, its grid says {grid.shape}")
    if not np.all(np.isfinite(depth)):
        bad = int(np.count_nonzero(~np.isfinite(depth)))
        raise SceneError(f"scene {name!r}: depth has {bad} non-finite value(s)")
    if np.any(depth <= 0):
        i, j = np.unravel_index(int(np.argmin(depth)), depth.shape)
        raise SceneError(
            f"scene {name!r}: depths must be > 0 (behind the front layer); "
            f"found {depth[i, j]:.3g} m at sample [{i}, {j}]"
        )
    if not (math.isfinite(dot_size) and dot_size > 0):
        raise SceneError(f"scene {name!r}: dot size must be positive, got {dot_size!r}")
    brdfs = tuple(brdfs)
    if not brdfs:
        raise SceneError(f"scene {name!r}: the BRDF table is empty")
    height, width = grid.size
    n_dots = (max(1, int(round(height / dot_size))), max(1, int(round(width / dot_size))))
    if materials is None:
        materials = np.zeros(n_dots, dtype=np.int16)
    materials = np.asarray(materials)
    if materials.ndim != 2:
        raise SceneError(f"scene {name!r}: material map must be 2D, got {materials.ndim}D")
    if not np.issubdtype(materials.dtype, np.integer):
        raise SceneError(f"scene {name!r}: material map must hold integer indices, got {materials.dtype}")
    if materials.min() < 0 or materials.max() >= len(brdfs):
        raise SceneError(
            f"scene {name!r}: material indices span [{materials.min()}, {materials.max()}] "
            f"but the BRDF table has {len(brdfs)} entr{'y' if len(brdfs) == 1 else 'ies'}"
        )
    cy = grid.origin[0] + (grid.ny - 1) / 2 * grid.pitch[0]
    cx = grid.origin[1] + (grid.nx - 1) / 2 * grid.pitch[1]
    dot_origin = (cy - (materials.shape[0] - 1) / 2 * dot_size,
                  cx - (materials.shape[1] - 1) / 2 * dot_size)
    return Scene(name, depth, grid, materials.astype(np.int16), brdfs, float(dot_size),
                 dot_origin, description)


@dataclass(frozen=True)
class TargetSurface:
    """A scene prepared for tracing: depth, its slopes, and the bump model.

    Parameters
    ----------
    scene : Scene
        The target.
    gx, gy : ndarray, shape scene.grid.shape
        Slopes ``∂z^v/∂x`` and ``∂z^v/∂y`` of the smooth depth (central differences).
    """

    scene: Scene
    gx: np.ndarray = field(repr=False)
    gy: np.ndarray = field(repr=False)

    def evaluate(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Height z^v (m) and slopes (∂z/∂x, ∂z/∂y) at points, bumps included."""
        s = self.scene
        z = bilinear(s.depth, s.grid, x, y)
        sx = bilinear(self.gx, s.grid, x, y)
        sy = bilinear(self.gy, s.grid, x, y)
        h, bx, by = bump_field(x, y, s.materials, s.brdfs, s.dot_origin, s.dot_size)
        return z + h, sx + bx, sy + by

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Height only (m), bumps included."""
        s = self.scene
        h, _, _ = bump_field(x, y, s.materials, s.brdfs, s.dot_origin, s.dot_size, slopes=False)
        return bilinear(s.depth, s.grid, x, y) + h


def target_surface(scene: Scene) -> TargetSurface:
    """Prepare ``scene`` for tracing (computes the smooth depth's slopes once).

    Parameters
    ----------
    scene : Scene
        The target.

    Returns
    -------
    TargetSurface
        Height and slopes at any point, bumps included.
    """
    gx, gy = gradient(scene.depth, scene.grid)
    return TargetSurface(scene, gx, gy)


def target_height(scene: Scene, grid: Grid | None = None) -> np.ndarray:
    """The target height field with micro-bumps sampled on ``grid``.

    Parameters
    ----------
    scene : Scene
        The target.
    grid : Grid, optional
        Where to sample (m); default the scene's grid.

    Returns
    -------
    ndarray, shape grid.shape
        Depth z^v plus the dots' bump heights (m).
    """
    grid = grid or scene.grid
    X, Y = grid.mesh()
    return target_surface(scene).height(X, Y)
