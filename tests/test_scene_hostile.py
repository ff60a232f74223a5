"""Scene files as a hostile user writes them: each ends in one line of the project's own error, quickly.

The variants found by the hostile-input trials are regression tests; a
hypothesis fuzz writes 1,000 mutated scene *files* per run and builds each
(memory capped), which must load or raise ``Passive3DError`` within a time
bound.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from PIL import Image
from test_fuzz_scene import FUZZ_MEMORY, mutated, to_toml

from passive3d.design.methods import METHODS
from passive3d.errors import Passive3DError
from passive3d.scene.config import DESIGN_METHODS, build_scene, open_scene_file, read_scene_file

#: Longest a refused or loaded hostile scene may take (s); the hangs found took 21 s to forever.
TIME_BOUND = 5.0
#: Memory the guard may plan for in the named cases (the prototype's two layers fit).
NAMED_MEMORY = 2 << 30

BASE = """
[scene]
name = "hostile"
dot_size = "80 um"
size = ["2 mm", "3 mm"]

[depth]
source = "plane"
depth = "34 mm"

[[brdf]]
name = "glossy"
beta = 0.005

[[brdf]]
name = "mirror"
beta = 0
"""


def _refused(tmp_path: Path, text: str, word: str | None = None) -> str:
    p = tmp_path / "s.toml"
    p.write_text(text)
    t0 = time.perf_counter()
    with pytest.raises(Passive3DError) as err:
        open_scene_file(p, available_bytes=NAMED_MEMORY)
    assert time.perf_counter() - t0 < TIME_BOUND
    msg = str(err.value)
    assert "\n" not in msg and msg.isprintable()
    if word:
        assert word in msg, msg
    return msg


def test_the_base_scene_loads(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(BASE)
    assert open_scene_file(p, available_bytes=NAMED_MEMORY).scene.name == "hostile"


@pytest.mark.parametrize("label, word", [
    ('text = "A"\nheight = "1 m"', "label height"),                            # was OSError: invalid pixel size
    ('text = "ABCDEFGHIJ"\nheight = "100 mm"', "label height"),                # was DecompressionBombError
    ('text = "A"\nheight = "1 mm"\ncenter = ["1e300 m", "0 mm"]', "label position"),  # was SystemError
])
def test_text_labels_are_bounded(tmp_path, label, word):
    _refused(tmp_path, BASE + f'\n[[materials.label]]\nbrdf = "mirror"\n{label}\n', word)


def test_a_long_label_in_a_large_scene_is_measured_before_drawing(tmp_path):
    big = BASE.replace('size = ["2 mm", "3 mm"]', 'size = ["100 mm", "100 mm"]').replace('"80 um"', '"1 mm"')
    _refused(tmp_path, big + '\n[[materials.label]]\nbrdf = "mirror"\ntext = "' + "W" * 150 + '"\nheight = "90 mm"\n',
             "wider than the scene")


@pytest.mark.parametrize("width, word", [("10 m", "logo width"), ("7.4 m", "logo width"), ("20 mm", "twice the scene")])
def test_logos_are_bounded(tmp_path, width, word):
    Image.fromarray(np.zeros((40, 80), np.uint8)).save(tmp_path / "logo.png")  # was MemoryError / a hang
    _refused(tmp_path, BASE + f'\n[[materials.label]]\nbrdf = "mirror"\nimage = "logo.png"\nwidth = "{width}"\n', word)


@pytest.mark.parametrize("text", ["x = " + "[" * 10000 + "]" * 10000,
                                  "x = " + "{a = " * 5000 + "1" + "}" * 5000])
def test_deep_nesting_is_refused_before_parsing(tmp_path, text):
    _refused(tmp_path, BASE + text + "\n", "nest")                              # was RecursionError, 3,001 lines


def test_a_huge_file_is_refused_before_reading(tmp_path):
    _refused(tmp_path, BASE + "# " + "x" * (2 << 20) + "\n", "not a scene file")


@pytest.mark.parametrize("smooth, word", [('"1 m"', "depth.smooth"), ('"1000 m"', "depth.smooth"),
                                          ('"50 mm"', "wider than the scene")])
def test_smoothing_is_bounded(tmp_path, smooth, word):
    _refused(tmp_path, BASE.replace('depth = "34 mm"', f'depth = "34 mm"\nsmooth = {smooth}'), word)  # was 21 s / forever


@pytest.mark.parametrize("beta", ['"200 deg"', '"-170 deg"', '"90 deg"'])
def test_angles_are_angles(tmp_path, beta):
    _refused(tmp_path, BASE.replace("beta = 0.005", f"beta = {beta}"), "between -90 and 90 deg")  # was tan(angle)


@pytest.mark.parametrize("display, word", [
    ('wavelength = "1 m"', "wavelength"), ("refractive_index = 1e308", "refractive_index"),
    ('angular_range = "89 deg"', "angular_range"), ('layer_distance = "1000000 m"', "layer_distance"),
])
def test_display_parameters_are_physical(tmp_path, display, word):
    _refused(tmp_path, BASE + f"\n[display]\n{display}\n", word)


def test_image_scale_and_offset_give_plausible_depths(tmp_path):
    Image.fromarray(np.full((20, 30), 128, np.uint8)).save(tmp_path / "h.png")
    scene = BASE.replace('source = "plane"\ndepth = "34 mm"', 'source = "image"\nfile = "h.png"\nscale = "1 um"\noffset = "1000 m"')
    _refused(tmp_path, scene, "depth.offset")                                   # was depths of 1000 m
    scene = BASE.replace('source = "plane"\ndepth = "34 mm"', 'source = "image"\nfile = "h.png"\nscale = "1 mm"\noffset = "0.99 m"\nencoding = "depth"')
    _refused(tmp_path, scene, "every depth must lie in")


def test_pixel_pitch_and_mesh_scale_have_ranges(tmp_path):
    Image.fromarray(np.full((20, 30), 128, np.uint8)).save(tmp_path / "h.png")
    img = BASE.replace('size = ["2 mm", "3 mm"]\n', "").replace(
        'source = "plane"\ndepth = "34 mm"', 'source = "image"\nfile = "h.png"\nrange = ["33 mm", "35 mm"]\npixel_pitch = "1 nm"')
    _refused(tmp_path, img, "pixel pitch")
    (tmp_path / "m.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    mesh = BASE.replace('source = "plane"\ndepth = "34 mm"', 'source = "mesh"\nfile = "m.obj"\nscale = "1000 m"\nnear = "33 mm"')
    _refused(tmp_path, mesh, "mesh scale")


def test_an_unknown_design_method_is_an_error_not_a_note(tmp_path):
    _refused(tmp_path, BASE + '\n[design]\nmethod = "bogus"\n', "design.method")
    assert set(DESIGN_METHODS) == set(METHODS) | {"auto"}


def test_a_garbage_mesh_says_so(tmp_path):
    (tmp_path / "g.stl").write_bytes(bytes(range(256)) * 8)
    msg = _refused(tmp_path, BASE.replace('source = "plane"\ndepth = "34 mm"',
                                          'source = "mesh"\nfile = "g.stl"\nnear = "33 mm"'), "g.stl")
    assert "charset_normalizer" not in msg


def test_brdf_names_cannot_carry_terminal_escapes(tmp_path):
    _refused(tmp_path, BASE.replace('name = "glossy"', 'name = "gl\\u001b[31mossy"'), "control characters")


@settings(max_examples=1000, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(mutated())
def test_fuzz_scene_files(tmp_path_factory, doc):
    """1,000 mutated scene files per run: each loads or raises the project's error within the time bound."""
    p = tmp_path_factory.mktemp("f") / "s.toml"
    p.write_text(to_toml(doc))
    t0 = time.perf_counter()
    try:
        build_scene(read_scene_file(p), available_bytes=FUZZ_MEMORY)
    except Passive3DError as exc:
        assert str(exc).strip() and "\n" not in str(exc)
    assert time.perf_counter() - t0 < TIME_BOUND
