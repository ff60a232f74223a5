"""Checks of a design file's content before anything is built from it (docs/design-file.md).

A design file is untrusted input: :mod:`passive3d.designfile` reads its zip
members through :func:`read_members`, which bounds every size before
decompressing, and validates the ``meta`` record with the functions here, so
that nothing that passes the loader can fail later in ``inspect``, ``render``
or ``slm``. Every problem is one :class:`~passive3d.errors.DesignFileError`
line naming the field, the value and the accepted range.
"""

from __future__ import annotations

import math
import os
import zipfile

import numpy as np

from .errors import DesignFileError
from .grid import Grid

#: Largest grid per axis (a 16384 x 16384 float64 array is 2 GiB).
MAX_CELLS_PER_AXIS = 16384
#: Largest total of the decompressed arrays a design file may hold (bytes).
MAX_ARRAY_BYTES = 3 << 30
#: Largest decompressed ``meta`` record (bytes).
MAX_META_BYTES = 16 << 20
#: Largest nesting of the ``meta`` JSON (JSON parsers recurse).
MAX_META_DEPTH = 32
#: Grid pitches a design may use (m): from below any SLM cell to a 1 cm dot.
PITCH_RANGE = (1e-8, 1e-2)
#: Largest distance of a grid origin or an active-window edge from the optical axis (m).
MAX_OFFSET = 1.0
#: Largest layer slope a design file may hold: 45 deg, beyond any SLM and the paraxial model.
MAX_LAYER_SLOPE = 1.0
#: Target depths a design file may hold (m).
DEPTH_RANGE = (1e-5, 1.0)
#: Agreement of the stored target height with the one rebuilt from its depth and bumps (m).
TARGET_HEIGHT_ATOL = 1e-12
#: dtype kind each array must have: float heights, integer materials.
ARRAY_KINDS = {"front_height": "f", "back_height": "f", "target_height": "f", "target_depth": "f",
               "materials": "iu"}
#: Peak memory of loading and checking a design, in multiples of its arrays' bytes
#: (the arrays, the target's rebuilt height, the slope differences).
LOAD_PEAK_FACTOR = 4
#: npy header bytes allowed beyond an array's data.
_HEADER_SLACK = 4096


def _fail(path, message: str) -> DesignFileError:
    return DesignFileError(f"{path}: {message}")


def _header(zf: zipfile.ZipFile, info: zipfile.ZipInfo) -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype from a member's npy header (reads the first bytes only)."""
    with zf.open(info) as fh:
        version = np.lib.format.read_magic(fh)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(fh, max_header_size=_HEADER_SLACK)
        else:
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(fh, max_header_size=_HEADER_SLACK)
    return tuple(int(n) for n in shape), np.dtype(dtype)


def read_members(path, zf: zipfile.ZipFile, names: tuple[str, ...], meta_name: str = "meta"
                 ) -> tuple[dict[str, tuple[tuple[int, ...], np.dtype]], str]:
    """Headers of the arrays and the text of ``meta``, every size bounded before decompressing.

    Parameters
    ----------
    path : path-like
        For messages.
    zf : zipfile.ZipFile
        The open design file.
    names : tuple of str
        Array members expected besides ``meta`` (``NAME.npy``).
    meta_name : str
        The member holding the JSON record.

    Returns
    -------
    headers : dict
        ``name -> (shape, dtype)`` from each array's npy header.
    meta : str
        The JSON text.
    """
    infos = {i.filename: i for i in zf.infolist()}
    missing = [n for n in (*names, meta_name) if f"{n}.npy" not in infos]
    if missing:
        raise _fail(path, f"missing array(s) {', '.join(missing)}")
    meta_info = infos[f"{meta_name}.npy"]
    if meta_info.file_size > MAX_META_BYTES:
        raise _fail(path, f"meta declares {meta_info.file_size} bytes, more than {MAX_META_BYTES}")
    shape, dtype = _header(zf, meta_info)
    if dtype.kind != "U" or shape != ():
        raise _fail(path, f"meta must be a 0-d unicode array, got {dtype} of shape {shape}")
    with zf.open(meta_info) as fh:
        meta = str(np.lib.format.read_array(fh, allow_pickle=False))
    headers = {}
    for n in names:
        info = infos[f"{n}.npy"]
        shape, dtype = _header(zf, info)
        if len(shape) != 2 or dtype.kind not in ARRAY_KINDS[n] or dtype.fields is not None:
            raise _fail(path, f"{n} must be a 2-d array of {_kind_name(ARRAY_KINDS[n])}, got {dtype} "
                              f"of shape {shape}")
        if max(shape) > MAX_CELLS_PER_AXIS or min(shape) < 1:
            raise _fail(path, f"{n} has shape {shape}; 1 to {MAX_CELLS_PER_AXIS} samples per axis allowed")
        need = math.prod(shape) * dtype.itemsize
        if info.file_size > need + _HEADER_SLACK:
            raise _fail(path, f"{n} declares {info.file_size} bytes for {need} bytes of data")
        headers[n] = (shape, dtype)
    total = sum(math.prod(s) * d.itemsize for s, d in headers.values())
    if total > MAX_ARRAY_BYTES:
        raise _fail(path, f"its arrays need {total / 2**30:.1f} GiB, more than {MAX_ARRAY_BYTES / 2**30:g} GiB")
    return headers, meta


def _kind_name(kinds: str) -> str:
    return "floats" if kinds == "f" else "integers"


def json_depth(obj, limit: int = MAX_META_DEPTH) -> int:
    """Nesting depth of parsed JSON (iterative: no recursion on hostile input).

    Parameters
    ----------
    obj : object
        Parsed JSON.
    limit : int
        Stop counting past this depth.

    Returns
    -------
    int
    """
    depth, level = 0, [obj]
    while level and depth <= limit:
        depth += 1
        nxt = []
        for o in level:
            if isinstance(o, dict):
                nxt.extend(o.values())
            elif isinstance(o, list):
                nxt.extend(o)
        level = nxt
    return depth


def number(path, meta: dict, key: str, lo: float, hi: float, unit: str = "") -> float:
    """A finite real ``meta[key]`` in ``[lo, hi]``.

    Parameters
    ----------
    path : path-like
        For messages.
    meta : dict
    key : str
    lo, hi : float
        Accepted range (SI).
    unit : str
        For messages.

    Returns
    -------
    float
    """
    v = meta.get(key)
    if not _real(v) or not lo <= v <= hi:
        raise _fail(path, f"meta.{key} must be a number in [{lo:g}, {hi:g}]{' ' + unit if unit else ''}, "
                          f"got {str(v)[:40]!r}")
    return float(v)


def grid(path, meta: dict, key: str) -> Grid:
    """``meta[key]`` as a :class:`Grid` of integer shape, plausible pitch and origin.

    Parameters
    ----------
    path : path-like
    meta : dict
    key : str

    Returns
    -------
    Grid
    """
    g = meta.get(key)
    form = "{shape: [ny, nx], pitch_m: [dy, dx], origin_m: [y0, x0]}"
    if not isinstance(g, dict):
        raise _fail(path, f"meta.{key} is missing or not a table; expected {form}")
    shape, pitch, origin = g.get("shape"), g.get("pitch_m"), g.get("origin_m")
    if not (_pair(shape, int) and all(1 <= n <= MAX_CELLS_PER_AXIS for n in shape)):
        raise _fail(path, f"meta.{key}.shape must be two integers in [1, {MAX_CELLS_PER_AXIS}], "
                          f"got {str(shape)[:60]}")
    lo, hi = PITCH_RANGE
    if not (_pair(pitch, float) and all(lo <= p <= hi for p in pitch)):
        raise _fail(path, f"meta.{key}.pitch_m must be two numbers in [{lo:g}, {hi:g}] m, got {str(pitch)[:60]}")
    if not (_pair(origin, float) and all(abs(o) <= MAX_OFFSET for o in origin)):
        raise _fail(path, f"meta.{key}.origin_m must be two numbers within {MAX_OFFSET:g} m of the axis, "
                          f"got {str(origin)[:60]}")
    return Grid((shape[0], shape[1]), (float(pitch[0]), float(pitch[1])), (float(origin[0]), float(origin[1])))


def _pair(v, kind) -> bool:
    if not (isinstance(v, list) and len(v) == 2):
        return False
    if kind is int:
        return all(isinstance(x, int) and not isinstance(x, bool) for x in v)
    return all(_real(x) for x in v)


def _real(v) -> bool:
    """Whether ``v`` is a finite int or float (a bool is not a number here)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def window(path, meta: dict, key: str) -> tuple[float, float, float, float] | None:
    """``meta[key]`` as ``(x_min, x_max, y_min, y_max)`` (m) or None.

    Parameters
    ----------
    path : path-like
    meta : dict
    key : str

    Returns
    -------
    tuple of 4 float, or None
    """
    w = meta.get(key)
    if w is None:
        return None
    ok = (isinstance(w, list) and len(w) == 4
          and all(_real(v) and abs(v) <= MAX_OFFSET for v in w)
          and w[0] < w[1] and w[2] < w[3])
    if not ok:
        raise _fail(path, f"meta.{key} must be null or [x_min, x_max, y_min, y_max] in metres with "
                          f"min < max, within {MAX_OFFSET:g} m, got {str(w)[:80]}")
    return (float(w[0]), float(w[1]), float(w[2]), float(w[3]))


def table(path, meta: dict, key: str) -> dict:
    """``meta[key]`` as a dict (absent or null: empty).

    Parameters
    ----------
    path : path-like
    meta : dict
    key : str

    Returns
    -------
    dict
    """
    v = meta.get(key)
    if v is None:
        return {}
    if not isinstance(v, dict):
        raise _fail(path, f"meta.{key} must be a table, got {type(v).__name__}")
    return v


def text(path, meta: dict, key: str, default: str, max_len: int = 200) -> str:
    """``meta[key]`` as a printable string of at most ``max_len`` characters.

    Parameters
    ----------
    path : path-like
    meta : dict
    key : str
    default : str
        When absent.
    max_len : int

    Returns
    -------
    str
    """
    v = meta.get(key, default)
    if not isinstance(v, str) or len(v) > max_len or not v.isprintable():
        raise _fail(path, f"meta.{key} must be printable text of at most {max_len} characters, "
                          f"got {str(v)[:40]!r}")
    return v


def layer_slopes(path, name: str, height: np.ndarray, g: Grid) -> None:
    """Refuse a layer whose finite-difference slopes exceed :data:`MAX_LAYER_SLOPE`.

    Parameters
    ----------
    path : path-like
    name : str
    height : ndarray, shape g.shape
        Heights (m).
    g : Grid
    """
    worst = 0.0
    for axis, pitch in ((0, g.pitch[0]), (1, g.pitch[1])):
        if height.shape[axis] > 1:
            worst = max(worst, float(np.max(np.abs(np.diff(height, axis=axis)))) / pitch)
    if worst > MAX_LAYER_SLOPE:
        raise _fail(path, f"{name} has slopes up to {worst:.3g}, beyond {MAX_LAYER_SLOPE:g} (45 deg): "
                          "not a display layer")


def available_memory() -> int:
    """Bytes of memory the system can give now (``MemAvailable``; physical pages elsewhere).

    Returns
    -------
    int
    """
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def memory(path, headers: dict) -> None:
    """Refuse, before decompressing, a design whose loading would not fit in memory.

    Parameters
    ----------
    path : path-like
    headers : dict
        ``name -> (shape, dtype)`` of the arrays.
    """
    need = LOAD_PEAK_FACTOR * sum(math.prod(s) * d.itemsize for s, d in headers.values())
    have = available_memory()
    if need > have:
        raise _fail(path, f"loading it needs about {need / 2**30:.1f} GiB of memory, {have / 2**30:.1f} GiB "
                          "are free")
