"""Scene files: schema, units, ranges, messages, size guard, and the example files."""

from __future__ import annotations

import copy
import time
from pathlib import Path

import numpy as np
import pytest
import tifffile
from PIL import Image

from passive3d.errors import ConfigError, Passive3DError, SceneError
from passive3d.scene.config import build_scene, open_scene_file, parse_scene_config, read_scene_file
from passive3d.scene.guard import check_fits, estimate_memory
from passive3d.scene.heightmap import depth_from_range, read_height_values
from passive3d.scene.labels import read_material_map, text_mask

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

BASE = {
    "scene": {"name": "t", "dot_size": "80 um", "samples_per_dot": 2, "size": ["1.6 mm", "2.4 mm"]},
    "depth": {"source": "plane", "depth": "34 mm"},
    "brdf": [{"name": "glossy", "beta": 0.005}, {"name": "mirror", "beta": 0}],
    "display": {"preset": "prototype"},
}


def cfg(**changes):
    c = copy.deepcopy(BASE)
    for path, value in changes.items():
        keys = path.split("__")
        node = c
        for k in keys[:-1]:
            node = node[k]
        node[keys[-1]] = value
    return c


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.toml")), ids=lambda p: p.name)
def test_examples_build(path):
    if "[motion]" in path.read_text():
        # a scene that moves: its frames come from passive3d animate (docs/animation.md)
        from passive3d.dynamic.motion import load_animated_scene

        scene, _, motion = load_animated_scene(path)
        assert motion is not None and scene.depth.shape == scene.grid.shape
        return
    loaded = open_scene_file(path)
    assert loaded.scene.depth.shape == loaded.scene.grid.shape
    assert loaded.occlusion is not None and loaded.occlusion.count == 0


def test_plane_builds_at_its_depth():
    loaded = build_scene(parse_scene_config(cfg()))
    s = loaded.scene
    assert s.grid.shape == (40, 60) and s.materials.shape == (20, 30)
    assert np.all(s.depth == pytest.approx(34e-3, rel=1e-15))


@pytest.mark.parametrize("change, fragment", [
    ({"scene__dot_sise": "80 um"}, "scene.dot_sise: unknown key; did you mean 'dot_size'"),
    ({"depth__depht": "1 mm"}, "depth.depht: unknown key"),
    ({"scene__dot_size": 80}, "scene.dot_size: missing unit"),
    ({"scene__dot_size": "80 m"}, "scene.dot_size: '80 m' is outside the plausible dot size range"),
    ({"depth__depth": "34"}, "depth.depth: missing unit"),
    ({"depth__source": "plan"}, "did you mean 'plane'"),
    ({"scene__samples_per_dot": 0}, "scene.samples_per_dot: 0 is outside [1, 64]"),
    ({"brdf": []}, "brdf: at least one"),
    ({"brdf": [{"name": "a", "beta": 1.5}]}, "brdf[0].beta"),
    ({"brdf": [{"name": "a", "beta": 0}, {"name": "a", "beta": 0}]}, "brdf[1].name: 'a' is used twice"),
    ({"display__slm_pitch": "8"}, "display.slm_pitch"),
    ({"extra": {}}, "extra: unknown key"),
    ({"materials": {"default": "glosy"}}, "materials.default: 'glosy' is not one of"),
    ({"materials": {"label": [{"text": "A", "brdf": "mirror"}]}}, "materials.label[0].height: missing"),
])
def test_messages_name_the_key_path_and_the_fix(change, fragment):
    with pytest.raises(ConfigError) as err:
        parse_scene_config(cfg(**change), source_file="s.toml")
    assert str(err.value).startswith("s.toml: ")
    assert fragment in str(err.value)


def test_image_source_maps_grey_levels_linearly(tmp_path):
    ramp = np.tile(np.arange(0, 65536, 257, dtype=np.uint16), (8, 1))  # 8 x 256
    Image.fromarray(ramp).save(tmp_path / "h.png")
    values = read_height_values(tmp_path / "h.png")
    assert values.dtype == np.uint16 and np.array_equal(values, ramp)
    depth = depth_from_range(values, 30e-3, 31e-3, "height")
    np.testing.assert_allclose(depth, 31e-3 - ramp / 65535 * 1e-3, rtol=1e-14)
    c = cfg(depth={"source": "image", "file": "h.png", "range": ["30 mm", "31 mm"]})
    c["scene"].pop("size")
    c["depth"]["pixel_pitch"] = "40 um"   # 8 x 256 px -> 0.32 x 10.24 mm
    loaded = build_scene(parse_scene_config(c, tmp_path))
    assert loaded.scene.grid.size == pytest.approx((0.32e-3, 10.24e-3))


def test_tiff_and_npy_sources(tmp_path):
    a = np.linspace(0, 1, 64, dtype=np.float32).reshape(8, 8)
    tifffile.imwrite(tmp_path / "h.tif", a)
    np.save(tmp_path / "h.npy", a.astype(float) * 1e-3 + 30e-3)
    assert np.array_equal(read_height_values(tmp_path / "h.tif"), a)
    c = cfg(depth={"source": "array", "file": "h.npy", "scale": "1 m", "offset": "0 mm"})
    s = build_scene(parse_scene_config(c, tmp_path)).scene
    assert s.depth.min() >= 30e-3 - 1e-12 and s.depth.max() <= 31e-3 + 1e-12


def test_palette_material_map(tmp_path):
    m = np.zeros((20, 30), np.uint8)
    m[:, 15:] = 1
    img = Image.fromarray(m, mode="P")
    img.putpalette([0, 0, 0, 255, 255, 255] + [0] * 762)
    img.save(tmp_path / "m.png")
    assert np.array_equal(read_material_map(tmp_path / "m.png"), m)
    c = cfg(materials={"map": "m.png", "palette": ["mirror", "glossy"]})
    s = build_scene(parse_scene_config(c, tmp_path)).scene
    assert np.all(s.materials[:, :15] == 1) and np.all(s.materials[:, 15:] == 0)  # mirror is brdf 1
    bad = cfg(materials={"map": "m.png", "palette": ["mirror"]})
    with pytest.raises(SceneError, match="palette has 1 entry"):
        build_scene(parse_scene_config(bad, tmp_path))


def test_text_label_height():
    mask = text_mask("H", (60, 60), (29.5, 29.5), 20.0)
    rows = np.flatnonzero(mask.any(axis=1))
    assert abs((rows[-1] - rows[0] + 1) - 20) <= 2   # ink box height within a dot or two


def test_size_guard_refuses_up_front():
    c = cfg()
    c["scene"]["size"] = ["900 mm", "900 mm"]
    c["scene"]["dot_size"] = "10 um"
    c["scene"]["samples_per_dot"] = 8
    spec = parse_scene_config(c, source_file="big.toml")
    t = time.perf_counter()
    with pytest.raises(SceneError, match=r"big.toml is too large .* needs about [\d.]+ (TiB|GiB)"):
        build_scene(spec)
    assert time.perf_counter() - t < 1.0
    est = estimate_memory((1000, 1000), (100, 100), (1080, 1920))
    with pytest.raises(SceneError, match="lower scene.samples_per_dot"):
        check_fits(est, "x", available=est.total)  # only half may be used
    check_fits(est, "x", available=3 * est.total)


def test_toml_syntax_error_is_ours(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[scene\nname = 1")
    with pytest.raises(ConfigError, match="bad.toml: not valid TOML"):
        read_scene_file(p)
    p.write_bytes(b"\xff\xfe[scene]")
    with pytest.raises(ConfigError, match="not UTF-8"):
        read_scene_file(p)


def test_missing_source_file_names_it(tmp_path):
    c = cfg(depth={"source": "image", "file": "nope.png", "range": ["30 mm", "31 mm"]})
    with pytest.raises(Passive3DError, match="depth.file.*nope.png.*no such file"):
        build_scene(parse_scene_config(c, tmp_path, "s.toml"))
