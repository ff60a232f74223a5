"""Design files: one self-contained ``.npz`` per design (see docs/design-file.md).

Arrays (float64, metres unless noted): ``front_height``, ``back_height``,
``target_height`` (target with micro-bumps on the target grid),
``target_depth`` (smooth z^v) and ``materials`` (int16 BRDF index per dot);
plus ``meta``, a JSON string with the schema, grids, geometry, BRDF table,
method parameters and provenance. Files are written atomically.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np

from . import __version__
from .brdf import Brdf
from .design.core import Design, Layer
from .errors import DesignFileError, Passive3DError
from .geometry import DisplayGeometry
from .grid import Grid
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


def save_design(design: Design, path: str | os.PathLike) -> Path:
    """Write ``design`` to ``path`` (``.npz``) atomically; returns the path."""
    path = Path(path)
    buf = io.BytesIO()
    np.savez_compressed(
        buf,
        front_height=design.front.height.astype(np.float64),
        back_height=design.back.height.astype(np.float64),
        target_height=target_height(design.scene).astype(np.float64),
        target_depth=design.scene.depth.astype(np.float64),
        materials=design.scene.materials.astype(np.int16),
        meta=np.array(json.dumps(_meta(design))),
    )
    atomic_write_bytes(path, buf.getvalue())
    return path


def _grid(meta: dict, key: str) -> Grid:
    try:
        g = meta[key]
        grid = Grid.from_json(g)
    except (KeyError, TypeError, ValueError) as exc:
        raise DesignFileError(f"meta.{key} is missing or malformed ({exc!s}); expected "
                              "{shape: [ny, nx], pitch_m: [dy, dx], origin_m: [y0, x0]}") from None
    if min(grid.shape) < 1 or min(grid.pitch) <= 0 or not np.all(np.isfinite(grid.pitch + grid.origin)):
        raise DesignFileError(f"meta.{key} is not a valid grid: {g}")
    return grid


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


def load_design(path: str | os.PathLike) -> Design:
    """Read and validate a design file.

    Raises
    ------
    DesignFileError
        If the file is missing, not a valid ``.npz``, truncated, of another
        schema or version, or its arrays have wrong shapes or non-finite values.
    """
    path = Path(path)
    if not path.is_file():
        raise DesignFileError(f"{path}: no such design file")
    try:
        with np.load(path, allow_pickle=False) as npz:
            names = set(npz.files)
            missing = [n for n in (*_ARRAYS, "meta") if n not in names]
            if missing:
                raise DesignFileError(f"{path}: missing array(s) {', '.join(missing)}")
            arrays = {n: npz[n] for n in _ARRAYS}
            meta_raw = npz["meta"]
    except DesignFileError:
        raise
    except (zipfile.BadZipFile, OSError, ValueError, EOFError, KeyError) as exc:
        raise DesignFileError(f"{path}: not a readable design file (corrupt or truncated: {exc!s})") from None
    try:
        meta = json.loads(str(meta_raw))
    except (json.JSONDecodeError, TypeError) as exc:
        raise DesignFileError(f"{path}: meta is not valid JSON ({exc!s})") from None
    if not isinstance(meta, dict) or meta.get("schema") != SCHEMA:
        raise DesignFileError(f"{path}: not a passive3d design (schema {meta.get('schema') if isinstance(meta, dict) else None!r}, expected {SCHEMA!r})")
    if meta.get("schema_version") != SCHEMA_VERSION:
        raise DesignFileError(f"{path}: schema version {meta.get('schema_version')!r} is not supported "
                              f"(this passive3d reads version {SCHEMA_VERSION})")
    grids = {k: _grid(meta, k) for k in ("front_grid", "back_grid", "target_grid", "dot_grid")}
    expect = {"front_height": grids["front_grid"].shape, "back_height": grids["back_grid"].shape,
              "target_height": grids["target_grid"].shape, "target_depth": grids["target_grid"].shape,
              "materials": grids["dot_grid"].shape}
    for name, shape in expect.items():
        a = arrays[name]
        if a.shape != tuple(shape):
            raise DesignFileError(f"{path}: {name} has shape {a.shape}, its grid says {tuple(shape)}")
        if name != "materials" and not np.all(np.isfinite(a)):
            raise DesignFileError(f"{path}: {name} holds {int(np.count_nonzero(~np.isfinite(a)))} non-finite value(s)")
    try:
        geometry = DisplayGeometry.from_json(meta["geometry"])
        brdfs = tuple(Brdf.from_json(b) for b in meta["brdfs"])
        dot = float(meta["dot_size_m"])
    except Passive3DError as exc:
        raise DesignFileError(f"{path}: {exc}") from None
    except (KeyError, TypeError, ValueError) as exc:
        raise DesignFileError(f"{path}: meta is incomplete ({exc!r})") from None
    if float(meta.get("layer_distance_m", -1)) != geometry.layer_distance:
        raise DesignFileError(f"{path}: layer_distance_m disagrees with the geometry")
    mats = arrays["materials"]
    if mats.size and (mats.min() < 0 or mats.max() >= len(brdfs)):
        raise DesignFileError(f"{path}: material indices exceed the BRDF table of {len(brdfs)}")
    if np.any(arrays["target_depth"] <= 0):
        raise DesignFileError(f"{path}: target_depth must be > 0 everywhere")
    sc = meta.get("scene", {})
    scene = Scene(str(sc.get("name", "scene")), arrays["target_depth"], grids["target_grid"],
                  mats.astype(np.int16), brdfs, dot, grids["dot_grid"].origin, str(sc.get("description", "")))
    af, ab = meta.get("active_front_m"), meta.get("active_back_m")
    try:
        fields = _typed_fields(meta)
        return Design(
            front=Layer(arrays["front_height"], grids["front_grid"]),
            back=Layer(arrays["back_height"], grids["back_grid"]),
            geometry=geometry,
            scene=scene,
            method=str(meta.get("method", "unknown")),
            params=dict(meta.get("params") or {}),
            active_front=tuple(af) if af else None,
            active_back=tuple(ab) if ab else None,
            provenance=dict(meta.get("provenance") or {}),
            **fields,
        )
    except Passive3DError as exc:
        raise DesignFileError(f"{path}: {exc}") from None
