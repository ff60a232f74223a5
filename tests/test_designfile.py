"""Design files: round trip, validation of bad files, atomic writes, CLI errors."""

import dataclasses
import json

import numpy as np
import pytest

from passive3d import designfile
from passive3d.brdf import isotropic, mirror
from passive3d.cli import main
from passive3d.design.basrelief import claim1
from passive3d.designfile import SCHEMA, load_design, save_design
from passive3d.errors import ConfigError, DesignFileError, SceneError, UnitError
from passive3d.geometry import DisplayGeometry, geometry_from_config
from passive3d.grid import Grid
from passive3d.scene import make_scene, target_height
from passive3d.units import parse_angle, parse_length, parse_phase


@pytest.fixture(scope="module")
def design():
    g = Grid.centered((40, 60), 10e-6)
    relief = 1e-6 * np.sin(np.arange(60) / 7.0)[None, :] * np.ones((40, 1))
    scene = make_scene("tiny", 33e-3 + relief, g, np.array([[0, 1, 0, 1, 0, 1]] * 4, dtype=np.int16),
                       [isotropic(0.01), mirror()], 100e-6)
    geom = DisplayGeometry(layer_distance=35e-3, slm_shape=(64, 96), slm_pitch=10e-6)
    return claim1(scene, geom, t1=(0.001, 0.0))


def test_round_trip(design, tmp_path):
    p = save_design(design, tmp_path / "d.npz")
    d2 = load_design(p)
    np.testing.assert_array_equal(d2.front.height, design.front.height)
    np.testing.assert_array_equal(d2.back.height, design.back.height)
    assert d2.front.grid == design.front.grid and d2.scene.grid == design.scene.grid
    assert d2.scene.brdfs == design.scene.brdfs and d2.geometry == design.geometry
    # the stored target with bumps is what the scene model gives
    with np.load(p) as z:
        np.testing.assert_allclose(z["target_height"], target_height(design.scene))
        meta = json.loads(str(z["meta"]))
    assert meta["schema"] == SCHEMA and meta["layer_distance_m"] == 35e-3
    assert meta["front_grid"]["pitch_m"] == [10e-6, 10e-6]


def test_typed_fields_round_trip(design, tmp_path):
    assert design.base_depth == design.params["c_m"] and design.shift == (0.001, 0.0)
    assert design.bump_profile == "folded"
    d2 = load_design(save_design(design, tmp_path / "d.npz"))
    assert (d2.base_depth, d2.shift, d2.bump_profile) == (design.base_depth, design.shift, design.bump_profile)


def _with_meta(path, out, edit):
    with np.load(path) as z:
        meta = json.loads(str(z["meta"]))
    edit(meta)
    _rewrite(path, out, replace={"meta": np.array(json.dumps(meta))})
    return out


def _drop_typed(meta):
    for key in ("base_depth_m", "shift", "bump_profile"):
        del meta[key]


def test_file_without_typed_fields_loads_them_from_params(design, tmp_path):
    """Files written before the typed fields existed: Claim 1's c_m and t1, Algorithm 1's back report."""
    p = save_design(design, tmp_path / "d.npz")
    old = load_design(_with_meta(p, tmp_path / "old.npz", _drop_typed))
    assert (old.base_depth, old.shift, old.bump_profile) == (design.base_depth, design.shift, "parabola")

    def algorithm1_meta(meta):
        _drop_typed(meta)
        meta["method"] = "algorithm1"
        meta["params"] = {"front_shape": [4, 6], "back": {"bump_profile": "folded", "dark_outside": True}}

    alg = load_design(_with_meta(p, tmp_path / "alg.npz", algorithm1_meta))
    assert (alg.base_depth, alg.shift, alg.bump_profile) == (None, (0.0, 0.0), "folded")

    def bare(meta):
        _drop_typed(meta)
        meta["params"] = {}

    plain = load_design(_with_meta(p, tmp_path / "bare.npz", bare))
    assert (plain.base_depth, plain.shift, plain.bump_profile) == (None, (0.0, 0.0), None)


@pytest.mark.parametrize("key, value", [("base_depth_m", -0.03), ("base_depth_m", "33 mm"),
                                        ("shift", [0.1]), ("shift", 3), ("bump_profile", "zigzag")])
def test_bad_typed_field_in_file(design, tmp_path, key, value):
    p = save_design(design, tmp_path / "d.npz")
    bad = _with_meta(p, tmp_path / "bad.npz", lambda meta: meta.__setitem__(key, value))
    with pytest.raises(DesignFileError, match="design (base_depth|shift|bump_profile)"):
        load_design(bad)


@pytest.mark.parametrize("change", [{"base_depth": 0.0}, {"base_depth": float("nan")}, {"shift": (0.0, np.inf)},
                                    {"shift": (1.0, 2.0, 3.0)}, {"bump_profile": "Folded"}])
def test_design_rejects_bad_typed_fields(design, change):
    with pytest.raises(ConfigError):
        dataclasses.replace(design, **change)


def _rewrite(path, out, drop=None, replace=None):
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files if k != drop}
    if replace:
        arrays.update(replace)
    np.savez(out, **arrays)


def test_truncated_file(design, tmp_path):
    p = save_design(design, tmp_path / "d.npz")
    data = p.read_bytes()
    bad = tmp_path / "trunc.npz"
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises(DesignFileError, match="corrupt or truncated"):
        load_design(bad)


def test_garbage_file(tmp_path):
    bad = tmp_path / "x.npz"
    bad.write_bytes(b"not a zip at all")
    with pytest.raises(DesignFileError):
        load_design(bad)


def test_missing_array(design, tmp_path):
    p = save_design(design, tmp_path / "d.npz")
    _rewrite(p, tmp_path / "m.npz", drop="back_height")
    with pytest.raises(DesignFileError, match="back_height"):
        load_design(tmp_path / "m.npz")


def test_shape_mismatch(design, tmp_path):
    p = save_design(design, tmp_path / "d.npz")
    _rewrite(p, tmp_path / "s.npz", replace={"front_height": np.zeros((3, 3))})
    with pytest.raises(DesignFileError, match="front_height has shape"):
        load_design(tmp_path / "s.npz")


def test_non_finite(design, tmp_path):
    p = save_design(design, tmp_path / "d.npz")
    fh = design.front.height.copy()
    fh[2, 3] = np.nan
    _rewrite(p, tmp_path / "n.npz", replace={"front_height": fh})
    with pytest.raises(DesignFileError, match="non-finite"):
        load_design(tmp_path / "n.npz")


def test_wrong_schema(design, tmp_path):
    p = save_design(design, tmp_path / "d.npz")
    with np.load(p) as z:
        meta = json.loads(str(z["meta"]))
    meta["schema_version"] = 99
    _rewrite(p, tmp_path / "v.npz", replace={"meta": np.array(json.dumps(meta))})
    with pytest.raises(DesignFileError, match="version 99"):
        load_design(tmp_path / "v.npz")


def test_atomic_write_leaves_no_partial_file(design, tmp_path, monkeypatch):
    target = tmp_path / "d.npz"
    save_design(design, target)
    before = target.read_bytes()

    import os
    real_fdopen = os.fdopen

    def fake_fdopen(fd, mode):
        fh = real_fdopen(fd, mode)
        orig = fh.write

        def write(data):
            orig(data[:100])
            raise OSError("disk full")

        fh.write = write
        return fh

    monkeypatch.setattr(designfile.os, "fdopen", fake_fdopen)
    with pytest.raises(OSError):
        save_design(design, target)
    assert target.read_bytes() == before  # old file intact
    assert [p.name for p in tmp_path.iterdir()] == ["d.npz"]  # no temp file left


def test_units():
    assert parse_length("35 mm") == pytest.approx(0.035)
    assert parse_length("8um") == pytest.approx(8e-6)
    assert parse_length("633 nm") == pytest.approx(633e-9)
    assert parse_angle("2.25 deg") == pytest.approx(np.radians(2.25))
    assert parse_phase("6pi") == pytest.approx(6 * np.pi)
    for bad in ["35", 35, "35 furlongs", "mm", "", None, "1e999 m"]:
        with pytest.raises(UnitError):
            parse_length(bad)


def test_geometry_config_rejects_unknown_and_unitless():
    g = geometry_from_config({"layer_distance": "35 mm", "slm_pitch": "8 um"})
    assert g.layer_distance == pytest.approx(0.035)
    with pytest.raises(ConfigError, match="display.layer_distanse"):
        geometry_from_config({"layer_distanse": "35 mm"})
    with pytest.raises(ConfigError, match="missing unit"):
        geometry_from_config({"layer_distance": 35})
    with pytest.raises(ConfigError, match=r"^display.layer_distance = -35 mm is outside the physical range"):
        geometry_from_config({"layer_distance": "-35 mm"})


@pytest.mark.parametrize("key, value, word", [
    ("wavelength", "1 m", "wavelength = 1e\\+09 nm"),          # was judged feasible with S_M = 31,250
    ("refractive_index", 1e308, "refractive_index"),
    ("angular_range", "89 deg", "angular_range = 57.29"),      # tan(89 deg), the paraxial model is void
    ("layer_distance", "1000000 m", "layer_distance"),
    ("slm_pitch", "1 nm", "slm_pitch = 0.001 um"),
    ("phase_range", "1000pi", "phase_range"),
    ("slope_bound", "2", "slope_bound"),
])
def test_display_parameters_have_physical_ranges(key, value, word):
    """Each absurd display value found by the hostile-input trials is one line naming it and the range."""
    with pytest.raises(ConfigError, match=word) as err:
        geometry_from_config({key: value})
    assert "physical range" in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("depth,match", [
    (np.full((10, 10), -1e-3), "must be > 0"),
    (np.full((10, 10), np.inf), "non-finite"),
    (np.full((10, 12), 1e-2), "shape"),
])
def test_bad_scene(depth, match):
    with pytest.raises(SceneError, match=match):
        make_scene("bad", depth, Grid.centered((10, 10), 1e-5), None, [mirror()], 1e-4)


def test_bad_material_index():
    with pytest.raises(SceneError, match="BRDF table has 1 entry"):
        make_scene("bad", np.full((10, 10), 1e-2), Grid.centered((10, 10), 1e-5),
                   np.full((1, 1), 3, dtype=np.int16), [mirror()], 1e-4)


def test_cli_inspect_and_errors(design, tmp_path, capsys):
    p = save_design(design, tmp_path / "d.npz")
    assert main(["inspect", str(p)]) == 0
    out = capsys.readouterr().out
    assert "tiny" in out and "claim1" in out and "slope report" in out
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"\x00" * 10)
    assert main(["inspect", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "Traceback" not in err
    assert main(["feasibility", "--width", "7.7 mm", "--slope-bound", "0.02"]) == 0
    out = capsys.readouterr().out
    assert "29.6" in out and "42.7" in out  # Sec. 6.2: about [30, 42] mm
    assert main(["feasibility", "--width", "7.7"]) == 2
    assert "missing unit" in capsys.readouterr().err


def test_cli_design_refuses_infeasible(tmp_path, capsys):
    out_dir = tmp_path / "o"
    # the rabbit far from D violates the back layer's bound: nothing may be written
    assert main(["design", "bunny-front", "-o", str(out_dir), "--depth", "20 mm"]) == 2
    captured = capsys.readouterr()
    assert "INFEASIBLE" in captured.out and "nothing written" in captured.err
    assert not out_dir.exists() or not any(out_dir.iterdir())


def test_written_file_has_default_permissions(design, tmp_path):
    import os
    import stat

    p = save_design(design, tmp_path / "perm.npz")
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~mask


def test_cli_design_writes_named_feasible_design(tmp_path, capsys):
    out_dir = tmp_path / "o"
    assert main(["design", "bunny-front", "-o", str(out_dir)]) == 0
    d = load_design(out_dir / "bunny-front.npz")
    rep = json.loads((out_dir / "bunny-front.slopes.json").read_text())
    assert rep["feasible"] and d.method == "claim1"
    # the stored lens power is Eq. 5's for the stored base plane (c < D: a negative lens)
    c = d.params["c_m"]
    assert d.params["p1_per_m"] == pytest.approx((c - 35e-3) / (35e-3 * c), rel=1e-12) and c < 35e-3
