"""Triangle meshes (OBJ, STL, PLY) to height fields along the optical axis.

``rasterize_mesh`` turns a triangle mesh (read by trimesh) into a height
field: each sample keeps the **first surface hit** of the axial ray coming
from the viewer (the smallest display depth z). What the height field cannot
hold is reported, not hidden:

* **holes** (samples whose ray misses the mesh, outside its silhouette or
  through a gap in it) are filled with a backdrop depth (default: the
  farthest depth the mesh reaches) and counted, interior holes separately;
* **overhangs** (samples whose axial ray enters the surface more than once,
  so content lies hidden behind the first hit) are counted; the hidden
  content is dropped;
* **back faces** seen first (an open mesh viewed from behind) are counted.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage

from ..errors import SceneError
from ..grid import Grid
from .files import error_text, file_suffix, require_file

#: File suffixes the mesh reader accepts.
MESH_SUFFIXES = (".obj", ".stl", ".ply")

#: Relative depth difference below which two hits on one axial ray are the
#: same surface (a ray through a shared edge or vertex hits both triangles).
SAME_HIT_RELATIVE = 1e-9

#: Barycentric slack so that a sample exactly on a shared edge is never
#: missed by both triangles (round-off in the edge functions).
EDGE_SLACK = 1e-12

#: Candidate (triangle, sample) pairs evaluated per chunk while rasterising;
#: bounds the rasteriser's temporary memory (~100 bytes per pair).
RASTER_CHUNK_PAIRS = 2_000_000

#: Proper rotations taking mesh coordinates to display coordinates (x right,
#: y down, z into the display) for each mesh axis that points at the viewer.
_TOWARD_VIEWER = {
    "+z": np.array([[1, 0, 0], [0, -1, 0], [0, 0, -1]], dtype=float),
    "-z": np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float),
    "+y": np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], dtype=float),
    "-y": np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=float),
    "+x": np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], dtype=float),
    "-x": np.array([[0, 0, -1], [0, 1, 0], [1, 0, 0]], dtype=float),
}
VIEW_AXES = tuple(_TOWARD_VIEWER)


def read_mesh(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices ``(n, 3)`` (mesh units) and triangles ``(m, 3)`` of an OBJ/STL/PLY file.

    Multi-part files are merged into one mesh.
    """
    path = require_file(path, "mesh")
    suffix = file_suffix(path)
    if suffix not in MESH_SUFFIXES:
        raise SceneError(f"mesh {str(path)!r}: unsupported type {suffix or '(none)'!r}; "
                         f"use one of {', '.join(MESH_SUFFIXES)}")
    try:
        import trimesh  # an optional extra: loaded only for meshes
    except ImportError:
        raise SceneError(f"mesh {str(path)!r}: reading meshes needs trimesh; install it with "
                         "pip install 'passive3d[scenes]'") from None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            mesh = trimesh.load(path, force="mesh", process=False)
        vertices = np.asarray(mesh.vertices, dtype=float)
        faces = np.asarray(mesh.faces, dtype=np.int64)
    except ImportError:  # a text decoder trimesh tries on bytes that are no mesh
        raise SceneError(f"mesh {str(path)!r}: not a valid {suffix} file") from None
    except Exception as exc:
        raise SceneError(f"mesh {str(path)!r}: cannot read ({error_text(exc)})") from None
    return check_mesh(vertices, faces, str(path))


def check_mesh(vertices: np.ndarray, faces: np.ndarray, label: str = "mesh") -> tuple[np.ndarray, np.ndarray]:
    """Validate mesh arrays: finite vertices, triangles indexing them, at least one face."""
    vertices = np.asarray(vertices, dtype=float)
    faces = np.asarray(faces)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3:
        raise SceneError(f"{label}: expected vertices (n, 3) and triangles (m, 3), got "
                         f"{vertices.shape} and {faces.shape}")
    if faces.shape[0] == 0:
        raise SceneError(f"{label}: the mesh has no triangles")
    if not np.issubdtype(faces.dtype, np.integer):
        raise SceneError(f"{label}: triangle indices must be integers")
    if faces.min() < 0 or faces.max() >= vertices.shape[0]:
        raise SceneError(f"{label}: triangle indices exceed the {vertices.shape[0]} vertices")
    if not np.all(np.isfinite(vertices)):
        raise SceneError(f"{label}: vertices hold NaN or infinite coordinates")
    return vertices, faces.astype(np.int64)


def orient_mesh(vertices: np.ndarray, toward_viewer: str = "+z") -> np.ndarray:
    """Rotate mesh vertices into display axes, given the mesh axis facing the viewer."""
    if toward_viewer not in _TOWARD_VIEWER:
        raise SceneError(f"toward_viewer must be one of {', '.join(VIEW_AXES)}, got {toward_viewer!r}")
    return vertices @ _TOWARD_VIEWER[toward_viewer].T


@dataclass(frozen=True)
class MeshRaster:
    """A mesh rasterised along the optical axis.

    Attributes
    ----------
    depth : ndarray, shape grid.shape
        Display depth (m) of the first hit; NaN where the ray misses (a hole).
    layers : ndarray of int, shape grid.shape
        Number of distinct front-facing surfaces the axial ray enters.
    backface : ndarray of bool
        The first hit is a back face (the inside of an open mesh).
    grid : Grid
    """

    depth: np.ndarray
    layers: np.ndarray
    backface: np.ndarray
    grid: Grid

    @property
    def holes(self) -> np.ndarray:
        """Samples whose axial ray misses the mesh (NaN depth)."""
        return ~np.isfinite(self.depth)

    @property
    def overhangs(self) -> np.ndarray:
        """Samples with content hidden behind their first hit."""
        return self.layers > 1

    def interior_holes(self) -> np.ndarray:
        """Holes not connected to the grid border (gaps inside the silhouette)."""
        holes = self.holes
        labels, n = ndimage.label(holes)
        if n == 0:
            return holes
        border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
        return holes & ~np.isin(labels, border[border > 0])


@dataclass(frozen=True)
class _Footprints:
    """The triangles that may cover a sample centre, in sample-index coordinates.

    ``idx`` are the triangles kept (non-degenerate, bounding box on the grid),
    ``counts[k]`` the samples in the bounding box of triangle ``idx[k]``;
    per triangle: the box's first row ``i0``, first column ``j0`` and width
    ``w``, the corners ``(ax, ay, bx, by, cx, cy)`` as (column, row) indices
    and the signed ``area`` they span (orientation as seen by the viewer).
    """

    idx: np.ndarray
    counts: np.ndarray
    i0: np.ndarray
    j0: np.ndarray
    w: np.ndarray
    corners: tuple[np.ndarray, ...]
    area: np.ndarray


def _footprints(tri: np.ndarray, grid: Grid) -> _Footprints:
    """Bounding boxes of the triangles ``tri`` (m, 3, 3) on ``grid`` and their signed areas."""
    ny, nx = grid.shape
    # sample index coordinates of the vertices
    fi = (tri[..., 1] - grid.origin[0]) / grid.pitch[0]
    fj = (tri[..., 0] - grid.origin[1]) / grid.pitch[1]
    i0 = np.clip(np.ceil(fi.min(axis=1)), 0, ny).astype(np.int64)
    i1 = np.clip(np.floor(fi.max(axis=1)), -1, ny - 1).astype(np.int64)
    j0 = np.clip(np.ceil(fj.min(axis=1)), 0, nx).astype(np.int64)
    j1 = np.clip(np.floor(fj.max(axis=1)), -1, nx - 1).astype(np.int64)
    h = np.maximum(i1 - i0 + 1, 0)
    w = np.maximum(j1 - j0 + 1, 0)
    # signed area in index space (cols, rows): orientation as seen by the viewer
    ax, ay = fj[:, 0], fi[:, 0]
    bx, by = fj[:, 1], fi[:, 1]
    cx, cy = fj[:, 2], fi[:, 2]
    area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    keep = (h > 0) & (w > 0) & (np.abs(area) > 0)
    idx = np.flatnonzero(keep)
    return _Footprints(idx, (h * w)[idx], i0, j0, w, (ax, ay, bx, by, cx, cy), area)


def _covered(tri: np.ndarray, fp: _Footprints, nx: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every (sample, triangle) hit: flat sample index, depth (m) and whether the triangle faces the viewer.

    Candidate pairs (each triangle with each sample of its bounding box) are
    tested in chunks of :data:`RASTER_CHUNK_PAIRS` by their barycentric
    weights; the depth interpolates the vertex depths.
    """
    idx, counts, w, i0, j0, area = fp.idx, fp.counts, fp.w, fp.i0, fp.j0, fp.area
    ax, ay, bx, by, cx, cy = fp.corners
    hit_pix: list[np.ndarray] = []
    hit_z: list[np.ndarray] = []
    hit_front: list[np.ndarray] = []
    # front-facing: the outward normal (b - a) x (c - a) points at the viewer,
    # i.e. its z component (display axes, z into the display) is negative
    e1 = tri[:, 1] - tri[:, 0]
    e2 = tri[:, 2] - tri[:, 0]
    nz = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    starts = np.concatenate([[0], np.cumsum(counts)])
    k = 0
    while k < idx.size:
        # take triangles until the chunk holds RASTER_CHUNK_PAIRS pairs
        stop = int(np.searchsorted(starts, starts[k] + RASTER_CHUNK_PAIRS, side="right"))
        stop = max(stop - 1, k + 1)
        stop = min(stop, idx.size)
        t = idx[k:stop]
        c = counts[k:stop]
        rep = np.repeat(np.arange(t.size), c)
        local = np.arange(int(c.sum())) - np.repeat(starts[k:stop] - starts[k], c)
        tt = t[rep]
        ww = w[tt]
        ii = i0[tt] + local // ww
        jj = j0[tt] + local % ww
        px = jj.astype(float)
        py = ii.astype(float)
        A = area[tt]
        # barycentric weights of vertices a, b, c
        wa = ((bx[tt] - px) * (cy[tt] - py) - (by[tt] - py) * (cx[tt] - px)) / A
        wb = ((cx[tt] - px) * (ay[tt] - py) - (cy[tt] - py) * (ax[tt] - px)) / A
        wc = 1.0 - wa - wb
        inside = (wa >= -EDGE_SLACK) & (wb >= -EDGE_SLACK) & (wc >= -EDGE_SLACK)
        tt, ii, jj = tt[inside], ii[inside], jj[inside]
        z = wa[inside] * tri[tt, 0, 2] + wb[inside] * tri[tt, 1, 2] + wc[inside] * tri[tt, 2, 2]
        hit_pix.append(ii * nx + jj)
        hit_z.append(z)
        hit_front.append(nz[tt] < 0)
        k = stop
    if not hit_pix:
        return np.zeros(0, np.int64), np.zeros(0), np.zeros(0, bool)
    return np.concatenate(hit_pix), np.concatenate(hit_z), np.concatenate(hit_front)


def _first_hits(pix: np.ndarray, z: np.ndarray, front: np.ndarray, n_pix: int
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per sample of ``n_pix``: first-hit depth (inf on a miss), whether it is a back face, and the layer count.

    Hits within :data:`SAME_HIT_RELATIVE` of the first depth are the same
    surface (front wins); layers count the distinct front-facing surfaces
    along the ray.
    """
    first = np.full(n_pix, np.inf)
    first_back = np.zeros(n_pix, dtype=bool)
    layers = np.zeros(n_pix, dtype=np.int64)
    if not pix.size:
        return first, first_back, layers
    order = np.lexsort((z, pix))
    pix, z, front = pix[order], z[order], front[order]
    new_pix = np.concatenate([[True], pix[1:] != pix[:-1]])
    first_idx = np.flatnonzero(new_pix)
    first[pix[first_idx]] = z[first_idx]
    # the first hit's facing: among hits at the first depth, front wins
    scale = max(float(np.max(np.abs(z))), 1e-300)
    tol = SAME_HIT_RELATIVE * scale
    zf = np.repeat(z[first_idx], np.diff(np.concatenate([first_idx, [pix.size]])))
    at_first = np.abs(z - zf) <= tol
    any_front_first = np.zeros(n_pix, dtype=bool)
    np.logical_or.at(any_front_first, pix[at_first & front], True)
    has_hit = np.zeros(n_pix, dtype=bool)
    has_hit[pix] = True
    first_back = has_hit & ~any_front_first
    # distinct front-facing surfaces along each ray
    fp, fz = pix[front], z[front]
    if fp.size:
        distinct = np.concatenate([[True], (fp[1:] != fp[:-1]) | (np.diff(fz) > tol)])
        np.add.at(layers, fp[distinct], 1)
    return first, first_back, layers


# Kept over trimesh's ray caster (trimesh reads the files): one axial ray per sample with every
# hit kept (first hit, layer count and back faces need them all) gives the same holes and
# overhangs, and depths within 3e-14 of these, but took 41-58 times the CPU time in
# benchmarks/bench_handwritten.py (256 x 256 samples: an icosphere of 5120 faces, 38 ms here
# against 1.53 s; a torus of 4096 faces tilted 70 degrees, with overhangs, 22 ms against 1.26 s),
# and it needs rtree or embreex besides, which the scenes extra does not install.
def rasterize_mesh(vertices: np.ndarray, faces: np.ndarray, grid: Grid) -> MeshRaster:
    """First axial hit of every grid sample on a mesh in display coordinates.

    Parameters
    ----------
    vertices : ndarray, shape (n, 3)
        Vertex positions ``(x, y, z)`` in display axes (m): x right, y down,
        z into the display. The viewer looks along +z, so the first hit of a
        sample is the smallest z over the triangles covering it.
    faces : ndarray of int, shape (m, 3)
    grid : Grid
        Lateral sampling; a sample ``(x, y)`` is its centre.

    Returns
    -------
    MeshRaster
        Exact for planar facets: the depth is the triangle's plane at the
        sample centre (linear interpolation of the vertex depths).
    """
    vertices, faces = check_mesh(vertices, faces)
    ny, nx = grid.shape
    tri = vertices[faces]  # (m, 3, 3)
    pix, z, front = _covered(tri, _footprints(tri, grid), nx)
    first, first_back, layers = _first_hits(pix, z, front, ny * nx)
    depth = np.where(np.isfinite(first), first, np.nan).reshape(ny, nx)
    return MeshRaster(depth, layers.reshape(ny, nx), first_back.reshape(ny, nx), grid)


@dataclass(frozen=True)
class MeshPlacement:
    """How a mesh in its own units is put into the display.

    ``scale`` is metres per mesh unit laterally (``None``: fit the mesh's
    silhouette into the grid, aspect kept). Depth: either ``near`` (the
    nearest point's depth, true proportions) or ``depth_range = (near, far)``
    (the mesh's depth extent compressed linearly to it, a bas-relief).
    """

    toward_viewer: str = "+z"
    scale: float | None = None
    near: float | None = None
    depth_range: tuple[float, float] | None = None


def place_mesh(vertices: np.ndarray, grid: Grid, placement: MeshPlacement) -> np.ndarray:
    """Vertices in display coordinates (m), centred on the grid, at the requested depths."""
    v = orient_mesh(np.asarray(vertices, dtype=float), placement.toward_viewer)
    lo = v.min(axis=0)
    hi = v.max(axis=0)
    span = hi - lo
    if placement.scale is None:
        height, width = grid.size
        fits = [s for s in (width / span[0] if span[0] > 0 else math.inf,
                            height / span[1] if span[1] > 0 else math.inf) if math.isfinite(s)]
        if not fits:
            raise SceneError("mesh has no lateral extent (all vertices on one axial line)")
        scale = min(fits)
    else:
        scale = placement.scale
    if not (math.isfinite(scale) and scale > 0):
        raise SceneError(f"mesh scale must be positive, got {scale!r}")
    cx = grid.origin[1] + (grid.nx - 1) / 2 * grid.pitch[1]
    cy = grid.origin[0] + (grid.ny - 1) / 2 * grid.pitch[0]
    mid = 0.5 * (lo + hi)
    out = np.empty_like(v)
    out[:, 0] = cx + (v[:, 0] - mid[0]) * scale
    out[:, 1] = cy + (v[:, 1] - mid[1]) * scale
    z = v[:, 2] - lo[2]  # 0 at the nearest point
    if placement.depth_range is not None:
        near, far = placement.depth_range
        if not (0 < near <= far):
            raise SceneError(f"mesh depth range must satisfy 0 < near <= far, got {near!r}, {far!r}")
        out[:, 2] = near + (z / span[2] * (far - near) if span[2] > 0 else 0.0)
    elif placement.near is not None:
        if not placement.near > 0:
            raise SceneError(f"mesh near depth must be > 0, got {placement.near!r}")
        out[:, 2] = placement.near + z * scale
    else:
        raise SceneError("mesh placement needs a near depth or a depth range")
    return out


@dataclass(frozen=True)
class MeshReport:
    """What rasterising a mesh could not represent (sample counts)."""

    samples: int
    holes: int
    interior_holes: int
    overhangs: int
    backfaces: int
    background_depth: float

    def lines(self) -> list[str]:
        """Human-readable summary lines."""
        n = max(self.samples, 1)
        out = [f"mesh: {self.holes} of {self.samples} samples miss the mesh "
               f"({100 * self.holes / n:.1f} %), filled at {self.background_depth * 1e3:.4g} mm"]
        if self.interior_holes:
            out.append(f"mesh: {self.interior_holes} of them are enclosed by the silhouette "
                       "(a through-hole, or a gap in an open mesh)")
        if self.overhangs:
            out.append(f"mesh: {self.overhangs} samples have overhangs ({100 * self.overhangs / n:.1f} %): "
                       "content behind the first surface is hidden and dropped")
        if self.backfaces:
            out.append(f"mesh: {self.backfaces} samples see a back face first (check toward_viewer)")
        return out


def mesh_height_field(vertices: np.ndarray, faces: np.ndarray, grid: Grid, placement: MeshPlacement,
                      background: float | None = None, holes: str = "background"
                      ) -> tuple[np.ndarray, MeshReport]:
    """Rasterise a mesh to a depth field z^v (m) on ``grid`` and report what was lost.

    Parameters
    ----------
    background : float, optional
        Depth (m) given to holes with ``holes="background"``; default the
        farthest depth the mesh reaches.
    holes : {"background", "nearest"}
        ``"background"``: holes lie on a backdrop plane at ``background``;
        ``"nearest"``: each hole takes the depth of the nearest hit sample.
    """
    placed = place_mesh(vertices, grid, placement)
    raster = rasterize_mesh(placed, faces, grid)
    miss = raster.holes
    if np.all(miss):
        raise SceneError("mesh does not cover any sample of the scene grid; check its size and position")
    if background is None:
        background = float(np.nanmax(raster.depth))
    if not (math.isfinite(background) and background > 0):
        raise SceneError(f"background depth must be > 0, got {background!r}")
    depth = raster.depth.copy()
    if holes == "background":
        depth[miss] = background
    elif holes == "nearest":
        _, (ri, ci) = ndimage.distance_transform_edt(miss, return_indices=True)
        depth = depth[ri, ci]
    else:
        raise SceneError(f"holes must be 'background' or 'nearest', got {holes!r}")
    report = MeshReport(int(depth.size), int(miss.sum()), int(raster.interior_holes().sum()),
                        int(raster.overhangs.sum()), int(raster.backface.sum()), background)
    return depth, report
