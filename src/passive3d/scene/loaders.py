"""Loaders for the scenes people bring: height maps, meshes, material maps, labels.

Every loader turns a file into plain arrays (depth in metres, material
indices) and raises :class:`~passive3d.errors.SceneError` with a message that
names the file and the fix on anything it cannot read. None of them writes
files.

Height maps
-----------
``read_height_values`` reads 8/16-bit PNG (Pillow), TIFF (tifffile) and
``.npy`` (NumPy, no pickles) into a 2D array of raw values;
``depth_from_range`` / ``depth_from_scale`` map the values to depths z^v (m).
With ``encoding="height"`` larger values are *nearer* the viewer (a relief,
white = high); with ``encoding="depth"`` larger values are farther.

Meshes
------
``rasterize_mesh`` turns a triangle mesh (OBJ, STL, PLY, read by trimesh)
into a height field along the optical axis: each sample keeps the **first
surface hit** of the axial ray coming from the viewer (the smallest display
depth z). What the height field cannot hold is reported, not hidden:

* **holes** (samples whose ray misses the mesh, outside its silhouette or
  through a gap in it) are filled with a backdrop depth (default: the
  farthest depth the mesh reaches) and counted, interior holes separately;
* **overhangs** (samples whose axial ray enters the surface more than once,
  so content lies hidden behind the first hit) are counted; the hidden
  content is dropped;
* **back faces** seen first (an open mesh viewed from behind) are counted.

Self-occlusion
--------------
The method assumes that no ray within ``[-Ω_M, Ω_M]`` meets the surface
twice (paper Sec. 2, assumption (iii)). :func:`occlusion_report` finds the
samples of a height field that are hidden from some direction inside that
cone; any scene source can be checked with it.

Material maps and labels
------------------------
``read_material_map`` reads an indexed (palette) or grayscale PNG as BRDF
indices; ``text_mask`` and ``image_mask`` render text (Pillow's FreeType
font) and logos to dot-resolution masks that select a BRDF.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont
from scipy import ndimage

from ..errors import SceneError
from ..grid import Grid, gradient

#: File suffixes each height-map reader accepts.
IMAGE_SUFFIXES = (".png", ".tif", ".tiff")
ARRAY_SUFFIXES = (".npy",)
MESH_SUFFIXES = (".obj", ".stl", ".ply")

#: Largest image (pixels) a loader decodes; beyond it the file is refused as
#: a likely decompression bomb before any pixel is decoded.
MAX_IMAGE_PIXELS = 100_000_000

#: Relative depth difference below which two hits on one axial ray are the
#: same surface (a ray through a shared edge or vertex hits both triangles).
SAME_HIT_RELATIVE = 1e-9

#: Barycentric slack so that a sample exactly on a shared edge is never
#: missed by both triangles (round-off in the edge functions).
EDGE_SLACK = 1e-12

#: Candidate (triangle, sample) pairs evaluated per chunk while rasterising;
#: bounds the rasteriser's temporary memory (~100 bytes per pair).
RASTER_CHUNK_PAIRS = 2_000_000


def _suffix(path: Path) -> str:
    return path.suffix.lower()


def _require_file(path: str | Path, what: str) -> Path:
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"{what} {str(path)!r}: no such file")
    return path


# -- height maps --------------------------------------------------------------

def height_file_shape(path: str | Path) -> tuple[int, int]:
    """``(rows, cols)`` of a height-map file, read from its header only.

    Used by the size guard before any pixel is decoded.
    """
    path = _require_file(path, "height map")
    suffix = _suffix(path)
    try:
        if suffix == ".png":
            with Image.open(path) as img:
                return img.size[1], img.size[0]
        if suffix in (".tif", ".tiff"):
            import tifffile

            with tifffile.TiffFile(path) as tif:
                shape = tif.series[0].shape
            return _plane_shape(shape, path)
        if suffix == ".npy":
            arr = np.load(path, mmap_mode="r", allow_pickle=False)
            return _plane_shape(arr.shape, path)
    except SceneError:
        raise
    except Exception as exc:  # corrupt headers surface as many types
        raise SceneError(f"height map {str(path)!r}: cannot read its header ({_why(exc)})") from None
    raise SceneError(
        f"height map {str(path)!r}: unsupported type {suffix or '(none)'!r}; "
        f"use one of {', '.join(IMAGE_SUFFIXES + ARRAY_SUFFIXES)}"
    )


def _why(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _plane_shape(shape: tuple[int, ...], path: Path) -> tuple[int, int]:
    """A 2D shape from an array shape that may carry singleton axes."""
    core = tuple(int(s) for s in shape if int(s) != 1)
    if len(shape) >= 2 and len(core) <= 2:
        full = [int(s) for s in shape]
        while len(full) > 2 and 1 in full:
            full.remove(1)
        if len(full) == 2:
            return full[0], full[1]
    raise SceneError(
        f"height map {str(path)!r}: expected a single 2D plane, got an array of shape {tuple(shape)}; "
        "save one grayscale channel"
    )


def _check_pixels(shape: tuple[int, int], path: Path) -> None:
    if shape[0] < 2 or shape[1] < 2:
        raise SceneError(f"height map {str(path)!r}: needs at least 2x2 samples, got {shape[0]}x{shape[1]}")
    if shape[0] * shape[1] > MAX_IMAGE_PIXELS:
        raise SceneError(
            f"height map {str(path)!r}: {shape[0]}x{shape[1]} pixels exceeds the "
            f"{MAX_IMAGE_PIXELS:,} pixel limit; downsample it first"
        )


def _grayscale(arr: np.ndarray, path: Path) -> np.ndarray:
    """Collapse a colour image whose channels agree to one channel."""
    if arr.ndim == 3 and arr.shape[2] in (3, 4):
        rgb = arr[..., :3]
        if np.all(rgb == rgb[..., :1]):
            return rgb[..., 0]
        raise SceneError(
            f"height map {str(path)!r}: a colour image is not a height map; "
            "save it as grayscale (8- or 16-bit)"
        )
    if arr.ndim == 3 and arr.shape[2] == 2:  # grey + alpha
        return arr[..., 0]
    return arr


def read_height_values(path: str | Path) -> np.ndarray:
    """Raw 2D values of a height-map file (PNG 8/16-bit, TIFF, ``.npy``).

    Integer images keep their integer dtype (so the full range of the bit
    depth is known); ``.npy`` and float TIFFs keep their values.

    Raises
    ------
    SceneError
        If the file is missing, unreadable, not 2D, colour, non-numeric,
        or larger than :data:`MAX_IMAGE_PIXELS`.
    """
    path = _require_file(path, "height map")
    shape = height_file_shape(path)
    _check_pixels(shape, path)
    suffix = _suffix(path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            if suffix == ".png":
                with Image.open(path) as img:
                    img.load()
                    if img.mode == "P":
                        raise SceneError(
                            f"height map {str(path)!r}: a palette (indexed) PNG holds material "
                            "indices, not heights; save the height map as grayscale"
                        )
                    if img.mode in ("I;16", "I;16B", "I;16L"):
                        arr = np.asarray(img, dtype=np.uint16)
                    else:
                        arr = np.asarray(img)
            elif suffix in (".tif", ".tiff"):
                import tifffile

                arr = tifffile.imread(path)
            else:
                arr = np.load(path, allow_pickle=False)
    except SceneError:
        raise
    except Exception as exc:
        raise SceneError(f"height map {str(path)!r}: cannot decode ({_why(exc)})") from None
    arr = np.asarray(arr)
    if arr.dtype == bool:
        arr = arr.astype(np.uint8)
    if not (np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)):
        raise SceneError(f"height map {str(path)!r}: values of type {arr.dtype} are not numbers")
    arr = _grayscale(arr, path)
    if arr.ndim != 2:
        arr = arr.reshape(_plane_shape(arr.shape, path))
    if np.issubdtype(arr.dtype, np.floating) and not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise SceneError(f"height map {str(path)!r}: {bad} value(s) are NaN or infinite; fill them first")
    return arr


def full_scale(values: np.ndarray) -> tuple[float, float]:
    """The value range a height map spans by convention.

    Integer images span their bit depth (``[0, 255]`` for 8-bit, ``[0, 65535]``
    for 16-bit), so the same grey means the same depth in every file; float
    data span their own minimum and maximum.
    """
    if np.issubdtype(values.dtype, np.integer):
        if values.dtype == np.uint8:
            return 0.0, 255.0
        if values.dtype == np.uint16:
            return 0.0, 65535.0
        return float(values.min()), float(values.max())
    return float(values.min()), float(values.max())


def depth_from_range(values: np.ndarray, near: float, far: float, encoding: str = "height",
                     value_range: tuple[float, float] | None = None) -> np.ndarray:
    """Map raw values linearly onto depths ``[near, far]`` (m).

    Parameters
    ----------
    values : ndarray
        Raw height-map values.
    near, far : float
        Depth (m) of the nearest and farthest value; ``0 < near <= far``.
    encoding : {"height", "depth"}
        ``"height"``: the largest value is ``near``; ``"depth"``: it is ``far``.
    value_range : (lo, hi), optional
        Values that map to the two ends; default :func:`full_scale`. A
        constant float map (``lo == hi``) lies at ``far`` for heights and
        ``near`` for depths.
    """
    if not (math.isfinite(near) and math.isfinite(far) and 0 < near <= far):
        raise SceneError(f"depth range must satisfy 0 < near <= far, got near={near!r}, far={far!r}")
    lo, hi = value_range if value_range is not None else full_scale(values)
    v = values.astype(float)
    span = hi - lo
    if not (math.isfinite(lo) and math.isfinite(hi)) or span < 0:
        raise SceneError(f"value range must be finite with lo <= hi, got ({lo!r}, {hi!r})")
    if v.size and (v.min() < lo or v.max() > hi):
        raise SceneError(
            f"height-map values span [{v.min():g}, {v.max():g}], outside the declared value range "
            f"[{lo:g}, {hi:g}]; widen it or leave it out"
        )
    t = (v - lo) / span if span > 0 else np.zeros_like(v)
    if encoding == "height":
        return far - t * (far - near)
    if encoding == "depth":
        return near + t * (far - near)
    raise SceneError(f"encoding must be 'height' or 'depth', got {encoding!r}")


def depth_from_scale(values: np.ndarray, scale: float, offset: float,
                     encoding: str = "depth") -> np.ndarray:
    """Depth ``offset ± scale·value`` (m): ``+`` for ``"depth"``, ``-`` for ``"height"``."""
    if not (math.isfinite(scale) and math.isfinite(offset)):
        raise SceneError(f"scale and offset must be finite, got {scale!r}, {offset!r}")
    v = values.astype(float)
    if encoding == "depth":
        return offset + scale * v
    if encoding == "height":
        return offset - scale * v
    raise SceneError(f"encoding must be 'height' or 'depth', got {encoding!r}")


def resample(values: np.ndarray, shape: tuple[int, int], order: int = 1) -> np.ndarray:
    """Resample a 2D array onto ``shape`` so both cover the same footprint.

    Sample centres are aligned as pixel centres (``(i + 0.5) / n`` of the
    footprint); ``order=1`` is bilinear, ``order=0`` nearest (for indices).
    """
    ny, nx = values.shape
    if (ny, nx) == tuple(shape):
        return values.copy()
    ri = (np.arange(shape[0]) + 0.5) * ny / shape[0] - 0.5
    ci = (np.arange(shape[1]) + 0.5) * nx / shape[1] - 0.5
    if order == 0:
        ii = np.clip(np.floor(ri + 0.5).astype(np.intp), 0, ny - 1)
        jj = np.clip(np.floor(ci + 0.5).astype(np.intp), 0, nx - 1)
        return values[np.ix_(ii, jj)]
    R, C = np.meshgrid(np.clip(ri, 0, ny - 1), np.clip(ci, 0, nx - 1), indexing="ij")
    return ndimage.map_coordinates(values.astype(float), [R, C], order=1, mode="nearest")


# -- meshes ---------------------------------------------------------------------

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
    path = _require_file(path, "mesh")
    suffix = _suffix(path)
    if suffix not in MESH_SUFFIXES:
        raise SceneError(f"mesh {str(path)!r}: unsupported type {suffix or '(none)'!r}; "
                         f"use one of {', '.join(MESH_SUFFIXES)}")
    try:
        import trimesh

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            mesh = trimesh.load(path, force="mesh", process=False)
        vertices = np.asarray(mesh.vertices, dtype=float)
        faces = np.asarray(mesh.faces, dtype=np.int64)
    except Exception as exc:
        raise SceneError(f"mesh {str(path)!r}: cannot read ({_why(exc)})") from None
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
    counts = (h * w)[idx]

    n_pix = ny * nx
    first = np.full(n_pix, np.inf)
    first_back = np.zeros(n_pix, dtype=bool)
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
        pix = ii * nx + jj
        front = nz[tt] < 0
        hit_pix.append(pix)
        hit_z.append(z)
        hit_front.append(front)
        k = stop
    if hit_pix:
        pix = np.concatenate(hit_pix)
        z = np.concatenate(hit_z)
        front = np.concatenate(hit_front)
    else:
        pix = np.zeros(0, np.int64)
        z = np.zeros(0)
        front = np.zeros(0, bool)
    layers = np.zeros(n_pix, dtype=np.int64)
    if pix.size:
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


# -- self-occlusion (Sec. 2 (iii)) ----------------------------------------------

@dataclass(frozen=True)
class OcclusionReport:
    """Samples of a height field hidden from some direction within ``±Ω_M``.

    ``hidden`` marks the samples; ``max_slope`` is the steepest |∇z| found
    (occlusion needs a slope above ``1/Ω_M`` along some line).
    """

    hidden: np.ndarray
    max_slope: float
    angular_range: float

    @property
    def count(self) -> int:
        return int(self.hidden.sum())

    @property
    def fraction(self) -> float:
        return self.count / max(self.hidden.size, 1)

    def line(self) -> str:
        if self.count == 0:
            return (f"self-occlusion: none within ±{self.angular_range:g} "
                    f"(steepest slope {self.max_slope:.3g}, limit {1 / self.angular_range:.3g})")
        return (f"self-occlusion: {self.count} samples ({100 * self.fraction:.2f} %) are hidden from "
                f"some direction within ±{self.angular_range:g}; the method assumes none (Sec. 2 (iii)), "
                "so they will show the wrong surface")


#: Directions (rows, cols) probed for occlusion: the axes and the diagonals
#: of the square cone |αx|, |αy| <= Ω_M.
_DIRECTIONS = ((0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1))


def occlusion_report(depth: np.ndarray, grid: Grid, angular_range: float) -> OcclusionReport:
    """Find samples that some ray with direction tangents in ``[-Ω_M, Ω_M]²`` cannot reach.

    A ray reaching sample ``p`` with tangents ``α`` passes, at depth
    ``z < z_p``, over the lateral point ``p - α (z_p - z)``. It is blocked if
    the surface there is nearer than the ray. Along each probed direction
    (the cone's axes and corners, tangent ``Ω_M`` per axis) a neighbour ``k``
    samples away blocks ``p`` when ``z[p - k] < z_p - k Δ / Ω_M``.
    """
    if not (math.isfinite(angular_range) and angular_range > 0):
        raise SceneError(f"angular range must be positive, got {angular_range!r}")
    depth = np.asarray(depth, dtype=float)
    gx, gy = gradient(depth, grid)
    max_slope = float(np.max(np.hypot(gx, gy))) if depth.size else 0.0
    hidden = np.zeros(depth.shape, dtype=bool)
    zrange = float(depth.max() - depth.min()) if depth.size else 0.0
    dy, dx = grid.pitch
    # a blocker must lie within Ω_M·zrange laterally along each axis
    kmax_y = int(math.floor(angular_range * zrange / dy)) if zrange > 0 else 0
    kmax_x = int(math.floor(angular_range * zrange / dx)) if zrange > 0 else 0
    ny, nx = depth.shape
    for di, dj in _DIRECTIONS:
        kmax = min(kmax_y if di else 10**9, kmax_x if dj else 10**9)
        for k in range(1, kmax + 1):
            si, sj = k * di, k * dj
            if abs(si) >= ny or abs(sj) >= nx:
                break
            # ray climbs k samples toward -direction; rise per axis step is Δ/Ω_M
            rise = k * (dx if dj else dy) / angular_range
            tgt = depth[max(si, 0):ny + min(si, 0), max(sj, 0):nx + min(sj, 0)]
            blk = depth[max(-si, 0):ny + min(-si, 0), max(-sj, 0):nx + min(-sj, 0)]
            hidden[max(si, 0):ny + min(si, 0), max(sj, 0):nx + min(sj, 0)] |= blk < tgt - rise
    return OcclusionReport(hidden, max_slope, float(angular_range))


# -- material maps and labels -----------------------------------------------------

def read_material_map(path: str | Path) -> np.ndarray:
    """BRDF indices from an indexed (palette) PNG or a grayscale PNG of small integers.

    A palette PNG gives each pixel its palette index; a grayscale ("L" or
    16-bit) PNG gives its value. Colour images are refused (which colour
    would be which BRDF is ambiguous).
    """
    path = _require_file(path, "material map")
    if _suffix(path) != ".png":
        raise SceneError(f"material map {str(path)!r}: must be a PNG (indexed or grayscale)")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(path) as img:
                if img.size[0] * img.size[1] > MAX_IMAGE_PIXELS:
                    raise SceneError(f"material map {str(path)!r}: {img.size[1]}x{img.size[0]} pixels "
                                     f"exceeds the {MAX_IMAGE_PIXELS:,} pixel limit")
                img.load()
                mode = img.mode
                if mode in ("P", "L", "1"):
                    arr = np.asarray(img).astype(np.int64)
                elif mode in ("I;16", "I;16B", "I;16L", "I"):
                    arr = np.asarray(img).astype(np.int64)
                else:
                    raise SceneError(
                        f"material map {str(path)!r}: mode {mode} is not an index image; save it as an "
                        "indexed (palette) PNG or a grayscale PNG whose values 0..N-1 pick the BRDFs"
                    )
    except SceneError:
        raise
    except Exception as exc:
        raise SceneError(f"material map {str(path)!r}: cannot decode ({_why(exc)})") from None
    if arr.ndim != 2 or min(arr.shape) < 1:
        raise SceneError(f"material map {str(path)!r}: expected a 2D image, got shape {arr.shape}")
    return arr


def text_mask(text: str, shape: tuple[int, int], center: tuple[float, float], height: float,
              oversample: int = 8) -> np.ndarray:
    """Render ``text`` into a boolean mask of ``shape`` dots.

    Parameters
    ----------
    text : str
        The label (one line).
    shape : (ny, nx)
        Mask size in dots.
    center : (row, col)
        Centre of the text in dot units (fractional allowed).
    height : float
        Height of the text's ink box in dots.
    oversample : int
        Supersampling factor; a dot is inside when over half its area is ink.
    """
    if not text or not text.strip():
        raise SceneError("label text is empty")
    if not (math.isfinite(height) and height > 0):
        raise SceneError(f"label height must be positive, got {height!r}")
    ny, nx = shape
    size_px = max(4, int(round(height * oversample)))
    font = ImageFont.load_default(size=size_px)
    # measure, then scale the font so the ink box has the requested height
    box = font.getbbox(text)
    ink_h = max(box[3] - box[1], 1)
    font = ImageFont.load_default(size=max(4, int(round(size_px * size_px / ink_h))))
    box = font.getbbox(text)
    img = Image.new("L", (nx * oversample, ny * oversample), 0)
    draw = ImageDraw.Draw(img)
    tw, th = box[2] - box[0], box[3] - box[1]
    x = center[1] * oversample + oversample / 2 - tw / 2 - box[0]
    y = center[0] * oversample + oversample / 2 - th / 2 - box[1]
    draw.text((x, y), text, fill=255, font=font)
    small = img.resize((nx, ny), Image.Resampling.BOX)
    return np.asarray(small, dtype=float) / 255.0 > 0.5


def image_mask(path: str | Path, shape: tuple[int, int], center: tuple[float, float], width: float,
               invert: bool = False) -> np.ndarray:
    """A logo image as a boolean mask of ``shape`` dots (dark pixels are the logo).

    The logo is scaled to ``width`` dots (aspect kept), centred at ``center``
    (row, col) in dots; transparent pixels are background. ``invert`` makes
    light pixels the logo.
    """
    path = _require_file(path, "logo")
    if not (math.isfinite(width) and width > 0):
        raise SceneError(f"logo width must be positive, got {width!r}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(path) as img:
                img.load()
                rgba = img.convert("RGBA")
    except Exception as exc:
        raise SceneError(f"logo {str(path)!r}: cannot decode ({_why(exc)})") from None
    a = np.asarray(rgba, dtype=float) / 255.0
    lum = a[..., :3] @ np.array([0.299, 0.587, 0.114])
    ink = (lum > 0.5) if invert else (lum < 0.5)
    ink &= a[..., 3] > 0.5
    ih, iw = ink.shape
    out_w = max(1, int(round(width)))
    out_h = max(1, int(round(width * ih / iw)))
    logo = Image.fromarray((ink * 255).astype(np.uint8)).resize((out_w, out_h), Image.Resampling.BOX)
    logo = np.asarray(logo, dtype=float) / 255.0 > 0.5
    mask = np.zeros(shape, dtype=bool)
    r0 = int(round(center[0] - (out_h - 1) / 2))
    c0 = int(round(center[1] - (out_w - 1) / 2))
    rs, cs = max(r0, 0), max(c0, 0)
    re, ce = min(r0 + out_h, shape[0]), min(c0 + out_w, shape[1])
    if rs >= re or cs >= ce:
        raise SceneError(f"logo {str(path)!r}: placed entirely outside the scene")
    mask[rs:re, cs:ce] = logo[rs - r0:re - r0, cs - c0:ce - c0]
    return mask
