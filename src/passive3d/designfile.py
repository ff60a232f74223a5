"""Design files: one self-contained ``.npz`` per design (see docs/design-file.md).

Arrays (float64, metres unless noted): ``front_height``, ``back_height``,
``target_height`` (target with micro-bumps on the target grid),
``target_depth`` (smooth z^v) and ``materials`` (int16 BRDF index per dot);
plus ``meta``, a JSON string with the schema, grids, geometry, BRDF table,
method parameters and provenance. Files are written atomically and are
byte-deterministic: the same design gives the same bytes (fixed zip
timestamps, sorted JSON, and no run timings: :func:`timings` takes those out
of a design for a report beside the file). Reading checks every size before
decompressing and every field's type and range (:mod:`passive3d.designcheck`).
"""

from __future__ import annotations

import io
import json
import os
import tokenize
import zipfile
import zlib
from pathlib import Path

import numpy as np

from . import __version__
from . import designcheck as chk
from .brdf import Brdf
from .design.core import Design, Layer
from .errors import DesignFileError, Passive3DError
from .geometry import DisplayGeometry
from .io import atomic_write_bytes
from .scene import Scene, target_height

SCHEMA = "passive3d.design"
SCHEMA_VERSION = 1
_ARRAYS = ("front_height", "back_height", "target_height", "target_depth", "materials")


def _meta(design: Design) -> dict:
    s = design.scene
    return {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "layer_distance_m": design.geometry.layer_distance,
        "geometry": design.geometry.to_json(),
        "front_grid": design.front.grid.to_json(),
        "back_grid": design.back.grid.to_json(),
        "target_grid": s.grid.to_json(),
        "dot_grid": s.dot_grid.to_json(),
        "dot_size_m": s.dot_size,
        "brdfs": [b.to_json() for b in s.brdfs],
        "scene": {"name": s.name, "description": s.description},
        "method": design.method,
        "params": design.params,
        "active_front_m": list(design.active_front) if design.active_front else None,
        "active_back_m": list(design.active_back) if design.active_back else None,
        "base_depth_m": design.base_depth,
        "shift": list(design.shift),
        "bump_profile": design.bump_profile,
        "provenance": {"passive3d_version": __version__, **design.provenance},
    }


#: Zip timestamp of every member (the earliest zip allows), so equal designs give equal bytes.
ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def _is_timing(key: str) -> bool:
    return key in ("seconds", "timings_s") or key.endswith("_seconds") or key.endswith("_s")


def _split_timings(obj):
    """``(obj without run timings, the timings)`` of a nested dict.

    A timing is a key named ``seconds``, ``*_seconds``, ``*_s`` or ``timings_s``, at any depth.
    """
    if isinstance(obj, dict):
        kept, times = {}, {}
        for k, v in obj.items():
            if _is_timing(str(k)):
                times[k] = v
                continue
            kv, tv = _split_timings(v)
            kept[k] = kv
            if tv not in ({}, [], None):
                times[k] = tv
        return kept, times
    if isinstance(obj, list):
        pairs = [_split_timings(v) for v in obj]
        times = [t for _, t in pairs]
        return [k for k, _ in pairs], (times if any(t not in ({}, [], None) for t in times) else [])
    return obj, None


def timings(design: Design) -> dict:
    """The run timings of ``design`` (seconds), which design files leave out.

    Parameters
    ----------
    design : Design

    Returns
    -------
    dict
        ``{"params": ..., "provenance": ...}`` holding only the timing keys,
        in the same nesting as in the design.
    """
    return {"params": _split_timings(design.params)[1] or {},
            "provenance": _split_timings(design.provenance)[1] or {}}


def design_bytes(design: Design) -> bytes:
    """The bytes of ``design``'s file: equal designs give equal bytes.

    Parameters
    ----------
    design : Design

    Returns
    -------
    bytes
        A zip (deflate) of the npy arrays and the ``meta`` record, without run
        timings (see :func:`timings`).

    Raises
    ------
    DesignFileError
        If the front layer is torn (``design.front.cuts``): the format has no
        cut masks yet, and a file without them would read its slopes across the tear.
    """
    if design.front.cuts is not None or design.back.cuts is not None:
        raise DesignFileError("a torn layer (refined with tear=True) cannot be saved yet: the design file "
                              "format has no cut masks")
    meta = _meta(design)
    meta["params"] = _split_timings(meta["params"])[0]
    meta["provenance"] = _split_timings(meta["provenance"])[0]
    arrays = {
        "front_height": design.front.height.astype(np.float64),
        "back_height": design.back.height.astype(np.float64),
        "target_height": target_height(design.scene).astype(np.float64),
        "target_depth": design.scene.depth.astype(np.float64),
        "materials": design.scene.materials.astype(np.int16),
        "meta": np.array(json.dumps(meta, sort_keys=True)),
    }
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, a in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            with zf.open(info, "w", force_zip64=a.nbytes > (1 << 31)) as fh:
                np.lib.format.write_array(fh, a, allow_pickle=False)
    return buf.getvalue()


def save_design(design: Design, path: str | os.PathLike) -> Path:
    """Write ``design`` to ``path`` (``.npz``) atomically.

    Parameters
    ----------
    design : Design
    path : str or path-like

    Returns
    -------
    Path
        ``path``; its bytes are :func:`design_bytes`.
    """
    return atomic_write_bytes(Path(path), design_bytes(design))


def _typed_fields(meta: dict) -> dict:
    """``base_depth``, ``shift`` and ``bump_profile`` of a design file's ``meta``.

    Files written before these keys existed carry the same values only in
    ``params``: Claim 1's ``c_m`` and ``t1`` (its back layer copies the
    target's own bumps, ``"parabola"``) and Algorithm 1's
    ``back.bump_profile``; they are derived from there.

    Parameters
    ----------
    meta : dict
        The parsed ``meta`` JSON.

    Returns
    -------
    dict
        Keyword arguments of :class:`~passive3d.design.core.Design`: ``base_depth``
        (m or None), ``shift`` ((t1x, t1y), tangents) and ``bump_profile``
        (``"parabola"``, ``"folded"`` or None).
    """
    params = meta.get("params") if isinstance(meta.get("params"), dict) else {}
    back = params.get("back") if isinstance(params.get("back"), dict) else {}
    c = params.get("c_m")
    legacy_profile = back.get("bump_profile", "parabola" if c is not None else None)
    return {
        "base_depth": meta.get("base_depth_m", c),
        "shift": meta.get("shift", params.get("t1", (0.0, 0.0))),
        "bump_profile": meta.get("bump_profile", legacy_profile),
    }


def _read(path: Path) -> tuple[dict, dict, dict]:
    """The arrays, the parsed ``meta`` and its grids of a design file; every failure one DesignFileError."""
    try:
        with zipfile.ZipFile(path) as zf:
            headers, text = chk.read_members(path, zf, _ARRAYS)
            meta = _parse_meta(path, text)
            grids = _check_shapes(path, meta, headers)
            chk.memory(path, headers)
            arrays = {}
            for n in _ARRAYS:
                with zf.open(f"{n}.npy") as fh:
                    arrays[n] = np.lib.format.read_array(fh, allow_pickle=False)
    except DesignFileError:
        raise
    except (zipfile.BadZipFile, zlib.error, NotImplementedError, EOFError, OSError, ValueError, KeyError,
            SyntaxError, tokenize.TokenError, MemoryError, RecursionError, UnicodeDecodeError, RuntimeError) as exc:
        # every layer of an npz can fail on corrupt bytes: zip structure, deflate, CRC, npy header
        raise DesignFileError(f"{path}: not a readable design file (corrupt or truncated: "
                              f"{type(exc).__name__}: {str(exc)[:120]})") from None
    return arrays, meta, grids


def _parse_meta(path: Path, text: str) -> dict:
    try:
        meta = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise DesignFileError(f"{path}: meta is not valid JSON ({str(exc)[:80]})") from None
    if chk.json_depth(meta) > chk.MAX_META_DEPTH:
        raise DesignFileError(f"{path}: meta nests deeper than {chk.MAX_META_DEPTH} levels")
    if not isinstance(meta, dict) or meta.get("schema") != SCHEMA:
        found = meta.get("schema") if isinstance(meta, dict) else None
        raise DesignFileError(f"{path}: not a passive3d design (schema {repr(found)[:40]}, expected {SCHEMA!r})")
    if meta.get("schema_version") != SCHEMA_VERSION:
        raise DesignFileError(f"{path}: schema version {repr(meta.get('schema_version'))[:20]} is not supported "
                              f"(this passive3d reads version {SCHEMA_VERSION})")
    return meta


def _check_shapes(path: Path, meta: dict, headers: dict) -> dict:
    """Each array's npy header against its grid in ``meta``, before anything is decompressed; the grids."""
    grids = {k: chk.grid(path, meta, k) for k in ("front_grid", "back_grid", "target_grid", "dot_grid")}
    for name, key in _GRID_OF.items():
        if headers[name][0] != grids[key].shape:
            raise DesignFileError(f"{path}: {name} has shape {headers[name][0]}, its grid says {grids[key].shape}")
    return grids


#: Which grid of ``meta`` each array lies on.
_GRID_OF = {"front_height": "front_grid", "back_height": "back_grid", "target_height": "target_grid",
            "target_depth": "target_grid", "materials": "dot_grid"}


def _check_arrays(path: Path, arrays: dict, grids: dict, n_brdfs: int) -> None:
    for name, a in arrays.items():
        if name != "materials" and not np.all(np.isfinite(a)):
            raise DesignFileError(f"{path}: {name} holds {int(np.count_nonzero(~np.isfinite(a)))} non-finite value(s)")
    for name in ("front_height", "back_height"):
        chk.layer_slopes(path, name, arrays[name], grids[_GRID_OF[name]])
    depth = arrays["target_depth"]
    lo, hi = chk.DEPTH_RANGE
    if depth.min() < lo or depth.max() > hi:
        raise DesignFileError(f"{path}: target_depth must lie in [{lo:g}, {hi:g}] m, "
                              f"got [{depth.min():.4g}, {depth.max():.4g}] m")
    mats = arrays["materials"]
    if mats.min() < 0 or mats.max() >= n_brdfs:
        raise DesignFileError(f"{path}: material indices {int(mats.min())}..{int(mats.max())} exceed the BRDF "
                              f"table of {n_brdfs}")


def _scene(path: Path, meta: dict, arrays: dict, grids: dict) -> Scene:
    try:
        brdfs_raw = meta.get("brdfs")
        if not isinstance(brdfs_raw, list) or not brdfs_raw or not all(isinstance(b, dict) for b in brdfs_raw):
            raise DesignFileError(f"{path}: meta.brdfs must be a non-empty list of tables")
        brdfs = tuple(Brdf.from_json(b) for b in brdfs_raw)
    except Passive3DError as exc:
        raise DesignFileError(f"{path}: {exc}") from None
    except (KeyError, TypeError, ValueError) as exc:
        raise DesignFileError(f"{path}: meta.brdfs is malformed ({type(exc).__name__}: {str(exc)[:60]})") from None
    dot = chk.number(path, meta, "dot_size_m", *chk.PITCH_RANGE, unit="m")
    if not np.allclose(grids["dot_grid"].pitch, dot, rtol=1e-9, atol=0):
        raise DesignFileError(f"{path}: dot_size_m {dot:g} disagrees with the dot grid's pitch {grids['dot_grid'].pitch}")
    _check_arrays(path, arrays, grids, len(brdfs))
    sc = chk.table(path, meta, "scene")
    scene = Scene(chk.text(path, sc, "name", "scene"), arrays["target_depth"], grids["target_grid"],
                  arrays["materials"].astype(np.int16), brdfs, dot, grids["dot_grid"].origin,
                  chk.text(path, sc, "description", "", max_len=2000))
    rebuilt = target_height(scene)
    err = float(np.max(np.abs(rebuilt - arrays["target_height"])))
    if err > chk.TARGET_HEIGHT_ATOL:
        raise DesignFileError(f"{path}: target_height disagrees with the target's depth and bumps by up to "
                              f"{err:.3g} m")
    return scene


def load_design(path: str | os.PathLike) -> Design:
    """Read and validate a design file.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    Design

    Raises
    ------
    DesignFileError
        If the file is missing, not a valid ``.npz``, truncated or corrupt,
        of another schema or version, larger than its meta promises, or any
        array or meta field has the wrong type, shape or a value outside its
        physical range (:mod:`passive3d.designcheck`).
    """
    path = Path(path)
    if not path.is_file():
        raise DesignFileError(f"{path}: no such design file")
    arrays, meta, grids = _read(path)
    try:
        geometry = DisplayGeometry.from_json(chk.table(path, meta, "geometry"))
    except Passive3DError as exc:
        raise DesignFileError(f"{path}: {exc}") from None
    except (KeyError, TypeError, ValueError) as exc:
        raise DesignFileError(f"{path}: meta.geometry is incomplete ({type(exc).__name__}: {str(exc)[:60]})") from None
    if chk.number(path, meta, "layer_distance_m", 0.0, float("inf"), "m") != geometry.layer_distance:
        raise DesignFileError(f"{path}: layer_distance_m disagrees with the geometry")
    scene = _scene(path, meta, arrays, grids)
    try:
        return Design(
            front=Layer(arrays["front_height"].astype(np.float64), grids["front_grid"]),
            back=Layer(arrays["back_height"].astype(np.float64), grids["back_grid"]),
            geometry=geometry,
            scene=scene,
            method=chk.text(path, meta, "method", "unknown", max_len=64),
            params=dict(chk.table(path, meta, "params")),
            active_front=chk.window(path, meta, "active_front_m"),
            active_back=chk.window(path, meta, "active_back_m"),
            provenance=dict(chk.table(path, meta, "provenance")),
            **_typed_fields(meta),
        )
    except Passive3DError as exc:
        raise DesignFileError(f"{path}: {exc}") from None
