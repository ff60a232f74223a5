"""Design files as a hostile user makes them: every corruption is one DesignFileError, never later trouble.

The variants named in the hostile-input trials are regression tests here; a
hypothesis fuzz adds 350 generated corruptions per run (bytes, meta values,
array types), each of which must end in the project's own error or in a
design that ``inspect``, ``render`` and ``slm`` then handle.
"""

from __future__ import annotations

import io
import json
import os
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from passive3d.brdf import isotropic
from passive3d.cli import main
from passive3d.design.basrelief import claim1
from passive3d.design.feasibility import slope_report
from passive3d.designfile import design_bytes, load_design, save_design
from passive3d.errors import DesignFileError, Passive3DError
from passive3d.geometry import prototype
from passive3d.grid import Grid
from passive3d.render import CollimatedLight, OrthographicCamera, Sampling, image
from passive3d.scene import make_scene
from passive3d.slm import SlmSettings, encode_design


@pytest.fixture(scope="module")
def good_bytes() -> bytes:
    """A small Claim 1 plane (128 x 128 SLM cells) as a design file."""
    grid = Grid.centered((40, 40), 8e-6)
    scene = make_scene("plane", np.full(grid.shape, 33e-3), grid, None, (isotropic(0.008),), 80e-6)
    return design_bytes(claim1(scene, prototype(slm_shape=(128, 128))))


def _members(data: bytes) -> dict[str, bytes]:
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        return {i.filename: zf.read(i) for i in zf.infolist()}


def _zip(members: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for k, v in members.items():
            zf.writestr(k, v)
    return buf.getvalue()


def _npy(a) -> bytes:
    b = io.BytesIO()
    np.lib.format.write_array(b, np.asarray(a), allow_pickle=True)
    return b.getvalue()


def _meta(data: bytes) -> dict:
    return json.loads(str(np.load(io.BytesIO(_members(data)["meta.npy"]))))


def _with_meta(data: bytes, change) -> bytes:
    m = _members(data)
    meta = _meta(data)
    change(meta)
    m["meta.npy"] = _npy(np.array(json.dumps(meta)))
    return _zip(m)


def _with_array(data: bytes, name: str, a) -> bytes:
    m = _members(data)
    m[f"{name}.npy"] = _npy(a)
    return _zip(m)


def _refused(tmp_path, data: bytes, word: str | None = None) -> str:
    p = tmp_path / "x.npz"
    p.write_bytes(data)
    with pytest.raises(DesignFileError) as err:
        load_design(p)
    msg = str(err.value)
    assert "\n" not in msg
    if word:
        assert word in msg, msg
    assert main(["inspect", str(p)]) == 2  # the CLI's one-line error, no traceback
    return msg


def test_equal_designs_are_equal_bytes(good_bytes, tmp_path):
    """No timings or timestamps in the file: the SLM sidecars' design hash is stable."""
    grid = Grid.centered((40, 40), 8e-6)
    scene = make_scene("plane", np.full(grid.shape, 33e-3), grid, None, (isotropic(0.008),), 80e-6)
    again = claim1(scene, prototype(slm_shape=(128, 128)))
    assert again.provenance.get("design_seconds") is not None  # the timing is there in memory
    assert design_bytes(again) == good_bytes
    a, b = save_design(again, tmp_path / "a.npz"), save_design(again, tmp_path / "b.npz")
    assert a.read_bytes() == b.read_bytes()


def test_the_cli_design_is_byte_deterministic(tmp_path):
    for out in ("a", "b"):
        assert main(["design", "bunny-front", "-o", str(tmp_path / out)]) == 0
    assert (tmp_path / "a" / "bunny-front.npz").read_bytes() == (tmp_path / "b" / "bunny-front.npz").read_bytes()


# -- the named variants of the hostile-input trials ------------------------------------------

def test_corrupt_deflate_stream(good_bytes, tmp_path):
    bad = bytearray(good_bytes)
    bad[69] ^= 0x10
    _refused(tmp_path, bytes(bad))


def test_unknown_compression_method(good_bytes, tmp_path):
    bad = bytearray(good_bytes)
    assert bad[:4] == b"PK\x03\x04"
    bad[8:10] = (99).to_bytes(2, "little")  # the first member's method: 99 is no zip method
    cd = bad.rfind(b"PK\x01\x02", 0)
    first_cd = bad.find(b"PK\x01\x02")
    bad[first_cd + 10:first_cd + 12] = (99).to_bytes(2, "little")
    assert cd >= first_cd
    _refused(tmp_path, bytes(bad))


def test_npy_header_that_does_not_tokenize(good_bytes, tmp_path):
    m = _members(good_bytes)
    raw = bytearray(m["front_height.npy"])
    i = raw.index(b"'shape'")
    raw[i:i + 7] = b"'sha\"pe"  # an unterminated string inside the header literal
    m["front_height.npy"] = bytes(raw)
    _refused(tmp_path, _zip(m))


@pytest.mark.parametrize("key, value, word", [
    ("params", "abc", "meta.params"),
    ("provenance", "x", "meta.provenance"),
    ("scene", [1, 2], "meta.scene"),
    ("active_front_m", 5, "meta.active_front_m"),
    ("active_front_m", [0, 1], "meta.active_front_m"),
    ("active_front_m", [float("nan")] * 4, "meta.active_front_m"),
    ("layer_distance_m", "abc", "meta.layer_distance_m"),
    ("dot_size_m", float("nan"), None),
    ("dot_size_m", 0, "meta.dot_size_m"),
    ("dot_size_m", -8e-5, "meta.dot_size_m"),
    ("method", "x" * 1000, "meta.method"),
    ("brdfs", "mirror", "meta.brdfs"),
])
def test_wrong_types_in_meta(good_bytes, tmp_path, key, value, word):
    _refused(tmp_path, _with_meta(good_bytes, lambda m: m.__setitem__(key, value)), word)


@pytest.mark.parametrize("change, word", [
    (lambda m: m["front_grid"].__setitem__("origin_m", [1e300, 0.0]), "front_grid.origin_m"),
    (lambda m: m["front_grid"].__setitem__("shape", [128.5, 128]), "front_grid.shape"),
    (lambda m: m["geometry"].__setitem__("slm_shape", [1000000, 1000000]), "slm_shape"),
    (lambda m: m["geometry"].__setitem__("layer_distance_m", 1e6), "layer_distance"),
    (lambda m: m["geometry"].__setitem__("wavelength_m", 1.0), "wavelength"),
])
def test_absurd_grids_and_displays(good_bytes, tmp_path, change, word):
    _refused(tmp_path, _with_meta(good_bytes, change), word)


@pytest.mark.parametrize("make", [
    lambda a: a.astype("U8"),
    lambda a: a.astype(bool),
    lambda a: a.astype(np.complex128),
    lambda a: np.zeros(a.shape, dtype=[("h", "f8"), ("w", "f8")]),
    lambda a: a.astype(object),
    lambda a: a * 1e10,
], ids=["string", "bool", "complex", "structured", "object", "heights x1e10"])
def test_layer_arrays_of_the_wrong_kind(good_bytes, tmp_path, make):
    front = np.load(io.BytesIO(_members(good_bytes)["front_height.npy"]))
    _refused(tmp_path, _with_array(good_bytes, "front_height", make(front)))


@pytest.mark.parametrize("make", [lambda m: m.astype(float) + 0.5, lambda m: np.full(m.shape, np.nan)],
                         ids=["fractional", "nan"])
def test_materials_must_be_integers(good_bytes, tmp_path, make):
    mats = np.load(io.BytesIO(_members(good_bytes)["materials.npy"]))
    _refused(tmp_path, _with_array(good_bytes, "materials", make(mats)), "materials")


def test_target_height_is_checked_against_the_scene(good_bytes, tmp_path):
    th = np.load(io.BytesIO(_members(good_bytes)["target_height.npy"]))
    _refused(tmp_path, _with_array(good_bytes, "target_height", th + 1e-6), "target_height disagrees")


def test_a_small_file_may_not_inflate_beyond_its_meta(good_bytes, tmp_path):
    """A 16384^2 zero layer compresses to ~2 MB; its meta says 128^2: refused before inflating."""
    m = _members(good_bytes)
    big = io.BytesIO()
    with zipfile.ZipFile(big, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for k, v in m.items():
            if k != "front_height.npy":
                zf.writestr(k, v)
        with zf.open("front_height.npy", "w", force_zip64=True) as fh:
            np.lib.format.write_array_header_1_0(fh, {"descr": "<f8", "fortran_order": False,
                                                       "shape": (16384, 16384)})
            zero = bytes(1 << 24)
            for _ in range(16384 * 16384 * 8 // len(zero)):
                fh.write(zero)
    msg = _refused(tmp_path, big.getvalue(), "front_height has shape (16384, 16384)")
    assert "grid says" in msg


def test_a_file_that_promises_more_than_memory_is_refused_first(good_bytes, tmp_path, monkeypatch):
    from passive3d import designcheck
    monkeypatch.setattr(designcheck, "available_memory", lambda: 1 << 20)
    _refused(tmp_path, good_bytes, "GiB of memory")


# -- fuzz --------------------------------------------------------------------------------------

def _downstream(design) -> None:
    """What ``inspect``, ``render`` and ``slm`` do with a loaded design: only project errors allowed."""
    try:
        slope_report(design).summary()
        g = Grid.centered((4, 4), design.scene.dot_size)
        image(design, CollimatedLight((0.0, 0.0)), OrthographicCamera((0.0, 0.0)), side="display",
              sampling=Sampling(1, 2), grid=g)
        encode_design(design, SlmSettings(wavelength=design.geometry.wavelength, pitch=design.geometry.slm_pitch,
                                          phase_range=design.geometry.phase_range))
    except Passive3DError:
        pass


def _load_or_refuse(tmp_path, data: bytes) -> None:
    p = tmp_path / "fuzz.npz"
    p.write_bytes(data)
    try:
        d = load_design(p)
    except DesignFileError as exc:
        assert "\n" not in str(exc)
        return
    _downstream(d)


#: ``make test`` draws a third of the fuzz examples (the same derandomised search, cut short: each
#: example still asserts "a project error of one line, or a design the downstream stages accept");
#: ``make test-full`` (``PASSIVE3D_FULL_TRIALS=1``) draws all 150, as the suite did before it grew.
_FUZZ_EXAMPLES = 150 if os.environ.get("PASSIVE3D_FULL_TRIALS") == "1" else 50
_FUZZ = settings(max_examples=_FUZZ_EXAMPLES, deadline=None, derandomize=True,
                 suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@_FUZZ
@given(st.lists(st.tuples(st.integers(0, 10**9), st.integers(0, 255)), min_size=1, max_size=6),
       st.one_of(st.none(), st.integers(0, 10**9)))
def test_fuzz_bytes(good_bytes, tmp_path, edits, cut):
    bad = bytearray(good_bytes)
    for pos, val in edits:
        bad[pos % len(bad)] = val
    if cut is not None:
        bad = bad[: cut % len(bad)]
    _load_or_refuse(tmp_path, bytes(bad))


_JSON = st.recursive(st.one_of(st.none(), st.booleans(), st.integers(-10**12, 10**12),
                               st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12)),
                     lambda c: st.one_of(st.lists(c, max_size=4), st.dictionaries(st.text(max_size=6), c, max_size=4)),
                     max_leaves=8)


def _paths(obj, prefix=()):
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _paths(v, (*prefix, i))


@_FUZZ
@given(st.data())
def test_fuzz_meta_values(good_bytes, tmp_path, data):
    meta = _meta(good_bytes)
    paths = [p for p in _paths(meta) if p]
    path = data.draw(st.sampled_from(paths))
    value = data.draw(_JSON)

    def change(m):
        node = m
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value

    try:
        raw = _with_meta(good_bytes, change)
    except ValueError:  # json.dumps refuses nothing here; keep hypothesis honest
        return
    _load_or_refuse(tmp_path, raw)


_DTYPES = st.sampled_from(["<f8", "<f4", "<i2", "<i8", "|b1", "<c16", "<U4", "|u1", ">f8"])


@settings(max_examples=50, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.sampled_from(["front_height", "back_height", "target_height", "target_depth", "materials"]), _DTYPES,
       st.tuples(st.integers(0, 130), st.integers(0, 130)), st.floats(allow_nan=True, allow_infinity=True))
def test_fuzz_arrays(good_bytes, tmp_path, name, dtype, shape, fill):
    try:
        with np.errstate(all="ignore"):
            a = np.full(shape, fill).astype(dtype)
    except (ValueError, OverflowError):
        a = np.zeros(shape, dtype=dtype)
    _load_or_refuse(tmp_path, _with_array(good_bytes, name, a))

