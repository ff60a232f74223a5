"""Height maps: 8/16-bit PNG, TIFF and ``.npy`` files to depths z^v (m).

``read_height_values`` reads 8/16-bit PNG (Pillow), TIFF (tifffile) and
``.npy`` (NumPy, no pickles) into a 2D array of raw values;
``depth_from_range`` / ``depth_from_scale`` map the values to depths z^v (m).
With ``encoding="height"`` larger values are *nearer* the viewer (a relief,
white = high); with ``encoding="depth"`` larger values are farther.
``resample`` puts a map (or a material map) onto the scene's grid.
Every reader raises :class:`~passive3d.errors.SceneError` naming the file
and the fix on anything it cannot read.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
from PIL import Image
from scipy import ndimage

from ..errors import SceneError
from .files import MAX_IMAGE_PIXELS, error_text, file_suffix, require_file

#: File suffixes each height-map reader accepts.
IMAGE_SUFFIXES = (".png", ".tif", ".tiff")
ARRAY_SUFFIXES = (".npy",)


def height_file_shape(path: str | Path) -> tuple[int, int]:
    """``(rows, cols)`` of a height-map file, read from its header only.

    Used by the size guard before any pixel is decoded.
    """
    path = require_file(path, "height map")
    suffix = file_suffix(path)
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
        raise SceneError(f"height map {str(path)!r}: cannot read its header ({error_text(exc)})") from None
    raise SceneError(
        f"height map {str(path)!r}: unsupported type {suffix or '(none)'!r}; "
        f"use one of {', '.join(IMAGE_SUFFIXES + ARRAY_SUFFIXES)}"
    )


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
    path = require_file(path, "height map")
    shape = height_file_shape(path)
    _check_pixels(shape, path)
    suffix = file_suffix(path)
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
        raise SceneError(f"height map {str(path)!r}: cannot decode ({error_text(exc)})") from None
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
