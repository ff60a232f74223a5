"""render.image's estimator policy (estimator="auto"), its hit-table cache and the emulated focus."""

from __future__ import annotations

import math

import numpy as np
import pytest

from passive3d.brdf import isotropic, mirror
from passive3d.design.basrelief import claim1
from passive3d.geometry import prototype, synthetic
from passive3d.grid import Grid
from passive3d.render import (
    CollimatedLight,
    HitCache,
    OrthographicCamera,
    PerspectiveCamera,
    Sampling,
    choose_estimator,
    fast_image,
    image,
)
from passive3d.render.core import shift_grid
from passive3d.render.hitimage import focus_pad, table_tangent
from passive3d.render.policy import WIDE_LOBE_SLOPE
from passive3d.scene import make_scene

#: The lit band of a flat mirror (24 dots, wholly inside the image) is located by
#: its centroid: the band and its blur are symmetric and every pixel of both
#: edges is sampled, so the centroid is exact but for round-off. Measured
#: < 1e-12 m for both estimators at both focus depths, against a shift of
#: 600 um; the bound (1 nm, 1e-5 dots) leaves a thousandfold margin.
CENTROID_TOL = 1e-9
#: The reference's sampling in the bit-for-bit comparisons (small: they test equality, not accuracy).
SAMPLING = Sampling(2, 2)


def plane(c: float, brdf, n: int = 24, dot: float = 80e-6, spd: int = 4):
    """A flat plane at depth ``c`` of ``n x n`` dots with one BRDF."""
    g = Grid.centered((n * spd, n * spd), dot / spd)
    return make_scene("plane", np.full(g.shape, c), g, None, (brdf,), dot)


@pytest.fixture(scope="module")
def narrow():
    """A glossy plane (β = 0.008, narrow) designed by Claim 1 on a small prototype-like display."""
    return claim1(plane(0.03, isotropic(0.008)), prototype(slm_shape=(300, 300)))


@pytest.fixture(scope="module")
def wide():
    """A plane of wide lobes (β = 0.1) designed by Claim 1 (parabolic bumps) on the synthetic display."""
    return claim1(plane(0.015, isotropic(0.1), dot=100e-6), synthetic(slm_shape=(300, 300)),
                  bump_profile="parabola")


LIGHT = CollimatedLight((0.012, -0.004))
ORTHO = OrthographicCamera((-0.012, 0.004))


# one case per branch of the rule: (design fixture, side, camera, optics, estimator, reason)
CASES = {
    "perspective": ("narrow", "display", PerspectiveCamera((0.0, 0.0, -0.5), 2e-3), "paraxial",
                    "reference", "PerspectiveCamera"),
    "zero-acceptance": ("narrow", "target", OrthographicCamera((-0.012, 0.004), 0.0), "paraxial",
                        "reference", "zero acceptance"),
    "exact-optics": ("narrow", "display", ORTHO, "exact", "reference", "exact optics"),
    "wide-target": ("wide", "target", ORTHO, "paraxial", "reference", "wide lobes"),
    "wide-parabola-display": ("wide", "display", ORTHO, "paraxial", "reference", "wide lobes"),
    "telecentric-target": ("narrow", "target", ORTHO, "paraxial", "hitplane", "telecentric, paraxial"),
    "telecentric-display": ("narrow", "display", ORTHO, "paraxial", "hitplane", "telecentric, paraxial"),
    "focused-telecentric": ("narrow", "display", OrthographicCamera((-0.012, 0.004), focus_depth=0.01),
                            "paraxial", "hitplane", "focus emulated"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_auto_picks_each_estimator_and_equals_it_bit_for_bit(case, request):
    name, side, cam, optics, want, reason = CASES[case]
    design = request.getfixturevalue(name)
    assert choose_estimator(design, cam, optics, side) == (want, reason)
    grid = Grid.centered((6, 8), design.scene.dot_size) if optics == "exact" else None
    kw = dict(side=side, optics=optics, sampling=SAMPLING, grid=grid)
    auto = image(design, LIGHT, cam, estimator="auto", **kw)
    explicit = image(design, LIGHT, cam, estimator=want, **kw)
    assert (auto.meta["estimator"], auto.meta["estimator_reason"]) == (want, reason)
    assert explicit.meta["estimator"] == want and explicit.meta["estimator_reason"] == "requested"
    for a, b in ((auto.values, explicit.values), (auto.lost, explicit.lost), (auto.missed, explicit.missed)):
        np.testing.assert_array_equal(a, b)
    if want == "hitplane":
        assert auto.meta["focus_emulated"] == cam.focus_depth
    assert auto.values.max() > 0 or case in ("zero-acceptance", "wide-parabola-display")


def test_wide_lobes_threshold_is_the_displays_and_a_bare_scene_is_a_target():
    sc = plane(0.015, isotropic(WIDE_LOBE_SLOPE), dot=100e-6)
    assert choose_estimator(sc, ORTHO, "paraxial", "target") == ("reference", "wide lobes")
    assert choose_estimator(plane(0.015, isotropic(0.04)), ORTHO, "paraxial", "target")[0] == "hitplane"


def test_focus_emulation_is_the_hitplane_image_on_the_shifted_grid(narrow):
    f = 0.01
    cam = OrthographicCamera((-0.012, 0.004), focus_depth=f)
    cache = HitCache()
    grid = narrow.scene.dot_grid
    got = image(narrow, LIGHT, cam, side="display", estimator="auto", cache=cache)
    assert got.grid == grid and got.camera == cam and cache.built == 1
    tangent = table_tangent(narrow, cam)
    table, built = cache.table(narrow, "display", grid, focus_pad(f, tangent, grid), tangent)
    assert built == 0.0 and cache.built == 1  # the image's own table
    shifted = shift_grid(grid, f * cam.direction[0], f * cam.direction[1])
    cam0 = OrthographicCamera(cam.direction)
    want = fast_image(narrow, LIGHT, cam0, side="display", grid=shifted, table=table)
    np.testing.assert_array_equal(got.values, want.values)
    np.testing.assert_array_equal(got.lost, want.lost)
    # a table of the shifted grid alone lands on the same lattice: the same image to round-off
    alone = image(narrow, LIGHT, cam0, side="display", grid=shifted, estimator="hitplane")
    np.testing.assert_allclose(got.values, alone.values, rtol=0, atol=1e-12)


def test_cache_keeps_one_table_per_design_and_side(narrow):
    cache = HitCache()
    first = image(narrow, LIGHT, ORTHO, side="target", estimator="auto", cache=cache)
    assert first.meta["table_built_seconds"] > 0 and cache.built == 1 and cache.seconds > 0
    tangent = table_tangent(narrow, ORTHO)
    tab, built = cache.table(narrow, "target", narrow.scene.dot_grid, 0, tangent)
    again, built2 = cache.table(narrow, "target", narrow.scene.dot_grid, 0, tangent)
    assert again is tab and built == built2 == 0.0 and cache.built == 1
    # another light, another view within reach: no table built
    other = image(narrow, CollimatedLight((0.0, 0.01)), OrthographicCamera((0.01, 0.0)), side="target",
                  estimator="auto", cache=cache)
    assert other.meta["table_built_seconds"] == 0.0 and cache.built == 1
    # the other side, an equal but distinct design object and a wider view each build one
    image(narrow, LIGHT, ORTHO, side="display", estimator="auto", cache=cache)
    twin = claim1(narrow.scene, narrow.geometry)
    image(twin, LIGHT, ORTHO, side="target", estimator="auto", cache=cache)
    far = image(narrow, LIGHT, OrthographicCamera((0.2, 0.0)), side="target", estimator="auto", cache=cache)
    assert far.meta["table_built_seconds"] > 0 and cache.built == 4 and len(cache) == 3


def test_range_cover_builds_one_table_for_every_view_of_the_range(narrow):
    cache = HitCache(cover="range")
    om = narrow.geometry.angular_range
    for v in (-om, 0.0, om):
        image(narrow, LIGHT, OrthographicCamera((v, v)), side="target", estimator="auto", cache=cache)
    assert cache.built == 1
    assert table_tangent(narrow, ORTHO, "range") == math.hypot(om, om) + ORTHO.radius


def _band_centroid(im) -> float:
    """x centroid (m) of the lit band of an image, over its rows."""
    w = im.values.sum(axis=0)
    return float((w * im.grid.x).sum() / w.sum())


def test_focus_at_the_plane_moves_the_image_by_depth_times_view():
    """A point at depth c seen along v by a camera focused at f appears at x + (c - f) v: the
    lit band of a flat mirror at c, focused at c versus 0, moves by c v. The reference
    (which traces the focused camera's rays) is the judge of the emulated focus."""
    c, v = 0.03, 0.02
    sc = plane(c, mirror())
    light = CollimatedLight((-v, 0.0))
    dot = sc.dot_size
    grid = Grid.centered((8, 48), dot)  # wide enough for the band (24 dots) and its shift (7.5 dots)
    pos = {}
    for est, sampling in (("reference", Sampling(4, 4)), ("auto", None)):
        for f in (0.0, c):
            im = image(sc, light, OrthographicCamera((v, 0.0), focus_depth=f), side="target", grid=grid,
                       sampling=sampling, estimator=est)
            assert im.meta["estimator"] == ("reference" if est == "reference" else "hitplane")
            pos[est, f] = _band_centroid(im)
    centre = 0.5 * (sc.footprint[0] + sc.footprint[1])
    assert abs(pos["reference", c] - centre) < CENTROID_TOL  # focused on the plane: in place
    for est in ("reference", "auto"):
        assert abs(pos[est, 0.0] - pos[est, c] - c * v) < CENTROID_TOL
        assert abs(pos[est, c] - pos["reference", c]) < CENTROID_TOL
