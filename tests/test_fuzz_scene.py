"""Property tests: arbitrary or malformed scene input loads or raises the project's own error.

Never another exception, never a partial output file. ``P3D_FUZZ_SCALE``
multiplies the number of examples (1 by default, for a fast test run).
"""

from __future__ import annotations

import copy
import io
import json
import math
import os
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

from passive3d.cli import main
from passive3d.errors import Passive3DError
from passive3d.scene.config import build_scene, parse_scene_config, read_scene_file
from passive3d.scene.heightmap import read_height_values
from passive3d.scene.labels import read_material_map
from passive3d.scene.mesh import MeshPlacement, mesh_height_field, read_mesh

SCALE = float(os.environ.get("P3D_FUZZ_SCALE", "1"))
#: Memory the guard may plan for in these tests: keeps built scenes tiny.
FUZZ_MEMORY = 256 * 2**20
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _n(k: int) -> int:
    return max(1, int(k * SCALE))


FUZZ = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

KNOWN_KEYS = ["scene", "depth", "brdf", "materials", "display", "design", "name", "dot_size", "size",
              "samples_per_dot", "source", "depth", "depths", "file", "range", "scale", "offset", "beta",
              "beta_x", "beta_y", "lobe", "label", "text", "height", "preset", "slm_pitch", "method"]
UNIT_STRINGS = ["80 um", "34 mm", "0 mm", "-3 mm", "1e9 m", "35", "nan mm", "inf um", "2 deg", "6pi",
                "mm", "", " ", "1 furlong", "0.1 mm", "1e-30 m"]

scalars = st.one_of(
    st.sampled_from(UNIT_STRINGS), st.text(max_size=12), st.integers(-10**12, 10**12),
    st.floats(allow_nan=True, allow_infinity=True), st.booleans(),
    st.sampled_from(["plane", "steps", "image", "array", "mesh", "x", "+z", "uniform", "gaussian",
                     "prototype", "synthetic", "claim1"]))
keys = st.one_of(st.sampled_from(KNOWN_KEYS), st.text(min_size=1, max_size=8))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(keys, inner, max_size=5)),
                      max_leaves=20)

BASE = {
    "scene": {"name": "f", "dot_size": "80 um", "samples_per_dot": 2, "size": ["0.8 mm", "1.2 mm"]},
    "depth": {"source": "plane", "depth": "34 mm"},
    "brdf": [{"name": "glossy", "beta": 0.005}, {"name": "mirror", "beta": 0}],
    "materials": {"default": "glossy", "label": [{"text": "A", "brdf": "mirror", "height": "0.4 mm"}]},
    "display": {"preset": "prototype", "slm_shape": [64, 64]},
}


def _paths(node, prefix=()):
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, prefix + (i,))
    return out


PATHS = _paths(BASE)


@st.composite
def mutated(draw):
    c = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(PATHS))
        node = c
        try:
            for k in path[:-1]:
                node = node[k]
            if draw(st.booleans()) and isinstance(node, dict):
                node.pop(path[-1], None)
            else:
                node[path[-1]] = draw(values)
        except (KeyError, IndexError, TypeError):
            continue
    return c


def _ok_or_ours(fn, *args, **kwargs):
    try:
        return fn(*args, **kwargs)
    except Passive3DError as exc:
        assert str(exc).strip(), "an error must carry a message"
        return None


@settings(max_examples=_n(100), **FUZZ)
@given(st.dictionaries(keys, values, max_size=6))
def test_arbitrary_mappings_parse_or_raise_ours(doc):
    _ok_or_ours(parse_scene_config, doc)


@settings(max_examples=_n(150), **FUZZ)
@given(mutated())
def test_mutated_valid_files_build_or_raise_ours(doc):
    spec = _ok_or_ours(parse_scene_config, doc)
    if spec is not None:
        _ok_or_ours(build_scene, spec, available_bytes=FUZZ_MEMORY)


@settings(max_examples=_n(200), **FUZZ)
@given(st.binary(max_size=300) | st.text(max_size=300).map(str.encode))
def test_arbitrary_bytes_as_a_scene_file(tmp_path_factory, data):
    p = tmp_path_factory.mktemp("f") / "s.toml"
    p.write_bytes(data)
    _ok_or_ours(read_scene_file, p)


def _valid_bytes(kind: str) -> bytes:
    buf = io.BytesIO()
    if kind == ".png":
        Image.fromarray(np.arange(64, dtype=np.uint8).reshape(8, 8)).save(buf, format="PNG")
    elif kind == ".npy":
        np.save(buf, np.ones((4, 5)))
    elif kind in (".tif", ".tiff"):
        import tifffile
        tifffile.imwrite(buf, np.ones((4, 5), np.float32))
    else:
        return (EXAMPLES / "ziggurat.obj").read_bytes()
    return buf.getvalue()


@st.composite
def corrupted(draw):
    kind = draw(st.sampled_from([".png", ".npy", ".tif", ".obj", ".stl", ".ply"]))
    mode = draw(st.sampled_from(["random", "truncate", "flip"]))
    if mode == "random":
        return kind, draw(st.binary(max_size=400))
    data = bytearray(_valid_bytes(kind))
    if mode == "truncate":
        return kind, bytes(data[: draw(st.integers(0, max(len(data) - 1, 0)))])
    for _ in range(draw(st.integers(1, 8))):
        i = draw(st.integers(0, len(data) - 1))
        data[i] = draw(st.integers(0, 255))
    return kind, bytes(data)


@settings(max_examples=_n(200), **FUZZ)
@given(corrupted())
def test_corrupt_files_load_or_raise_ours(tmp_path_factory, case):
    kind, data = case
    p = tmp_path_factory.mktemp("c") / f"f{kind}"
    p.write_bytes(data)
    if kind in (".png", ".npy", ".tif"):
        v = _ok_or_ours(read_height_values, p)
        if v is not None:
            assert v.ndim == 2
        if kind == ".png":
            _ok_or_ours(read_material_map, p)
    else:
        mesh = _ok_or_ours(read_mesh, p)
        if mesh is not None:
            from passive3d.grid import Grid
            grid = Grid.centered((16, 16), 1e-4)
            _ok_or_ours(mesh_height_field, *mesh, grid, MeshPlacement(near=30e-3))


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{json.dumps(str(k))} = {_toml_value(x)}" for k, x in v.items()) + "}"


def to_toml(doc: dict) -> str:
    return "\n".join(f"{json.dumps(str(k))} = {_toml_value(v)}" for k, v in doc.items()) + "\n"


@settings(max_examples=_n(6), **FUZZ)
@given(mutated())
def test_cli_show_writes_a_whole_png_or_nothing(tmp_path_factory, doc):
    d = tmp_path_factory.mktemp("cli")
    scene = d / "s.toml"
    scene.write_text(to_toml(doc))
    out = d / "out" / "p.png"
    rc = main(["scene", "show", str(scene), "-o", str(out), "--no-design"])
    leftovers = [p.name for p in (d / "out").glob(".*")] if (d / "out").exists() else []
    assert not leftovers, f"temporary files left behind: {leftovers}"
    if rc == 0:
        with Image.open(out) as img:
            img.verify()
    else:
        assert rc == 2 and not out.exists()
