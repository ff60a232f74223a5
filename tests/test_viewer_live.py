"""The viewer's live renderer: the renderer's numbers, and the physics of simple mirrors."""

from __future__ import annotations

import numpy as np
import pytest

from passive3d.brdf import isotropic, mirror
from passive3d.design.basrelief import claim1
from passive3d.geometry import prototype
from passive3d.grid import Grid
from passive3d.render.cameras import OrthographicCamera
from passive3d.render.image import image
from passive3d.render.lights import CollimatedLight, PointLight
from passive3d.scene import make_scene
from passive3d.viewer.live import QUALITY, LiveRenderer, RayCache

#: The live path runs the renderer's own compiled functions on the same rays,
#: so it must agree with render.image to round-off.
SAME_AS_RENDERER = 1e-12
#: A centred camera ray of a flat mirror lands in the middle of the light's
#: disc; the footprint smoothing can only shave a sliver off its coverage.
MIRROR_VALUE_TOL = 0.02
#: The highlight centroid is located to well under a dot by its symmetry;
#: a quarter dot leaves room for the sampling of the lobe's edges.
CENTROID_TOL_DOTS = 0.25

DEPTH = 33e-3
DOT = 80e-6


def plane_design(brdf):
    """A flat plane at 33 mm (4.8 x 6.4 mm) with one BRDF, designed by Claim 1 on the prototype."""
    grid = Grid.centered((600, 800), 8e-6)
    scene = make_scene("plane", np.full(grid.shape, DEPTH), grid, None, (brdf,), DOT)
    return claim1(scene, prototype())


@pytest.fixture(scope="module")
def mirror_design():
    return plane_design(mirror())


@pytest.fixture(scope="module")
def glossy_design():
    return plane_design(isotropic(0.008))


@pytest.mark.parametrize("side", ["target", "display"])
@pytest.mark.parametrize("light", [CollimatedLight((0.012, -0.004)),
                                   PointLight((1e-3, -0.5e-3, -60e-3), radius=0.5e-3)])
def test_live_equals_renderer(glossy_design, side, light):
    live = LiveRenderer(glossy_design)
    cam = OrthographicCamera((-0.004, 0.002))
    got = live.render(side, light, cam, quality="draft")
    ref = image(glossy_design, light, cam, side=side, sampling=QUALITY["draft"], grid=live.grid)
    assert np.max(np.abs(got.values - ref.values)) < SAME_AS_RENDERER
    assert np.max(np.abs(got.lost - ref.lost)) < SAME_AS_RENDERER
    assert np.max(np.abs(got.missed - ref.missed)) < SAME_AS_RENDERER
    assert got.values.max() > 0.05  # the comparison is not between two black images


@pytest.mark.parametrize("side", ["target", "display"])
def test_fine_is_the_converged_estimator_with_one_table_per_side(glossy_design, side):
    """After release the viewer shows the hit-plane image (render.image(estimator="hitplane")),
    whose table is built once per side and reused for new lights and new viewpoints."""
    live = LiveRenderer(glossy_design)
    light, cam = CollimatedLight((0.012, -0.004)), OrthographicCamera((-0.004, 0.002))
    first = live.render(side, light, cam, quality="fine")
    ref = image(glossy_design, light, cam, side=side, grid=live.grid, estimator="hitplane")
    assert np.max(np.abs(first.values - ref.values)) < SAME_AS_RENDERER
    assert first.values.max() > 0.05 and not first.cached
    for light2, cam2 in ((CollimatedLight((0.0, 0.01)), cam), (light, OrthographicCamera((0.01, 0.0)))):
        again = live.render(side, light2, cam2, quality="fine")
        assert again.cached and again.trace_seconds == 0.0
        ref = image(glossy_design, light2, cam2, side=side, grid=live.grid, estimator="hitplane")
        assert np.max(np.abs(again.values - ref.values)) < SAME_AS_RENDERER
    # a view beyond the table's reach rebuilds it rather than reading outside it
    far = live.render(side, light, OrthographicCamera((0.2, 0.0)), quality="fine")
    assert not far.cached


def test_light_moves_reuse_the_trace_camera_moves_do_not(glossy_design):
    live = LiveRenderer(glossy_design, cache=RayCache(2))
    cam = OrthographicCamera((0.0, 0.0))
    a = live.render("display", CollimatedLight((0.0, 0.0)), cam)
    b = live.render("display", CollimatedLight((0.01, 0.0)), cam)
    c = live.render("display", CollimatedLight((0.01, 0.0)), OrthographicCamera((0.003, 0.0)))
    assert (a.cached, b.cached, c.cached) == (False, True, False)
    ref = image(glossy_design, CollimatedLight((0.01, 0.0)), cam, side="display",
                sampling=QUALITY["draft"], grid=live.grid)
    assert np.max(np.abs(b.values - ref.values)) < SAME_AS_RENDERER
    live.render("target", CollimatedLight((0.0, 0.0)), cam)
    assert len(live.cache) == 2  # bounded


def _inside(live, design, margin_dots=7):
    X, Y = live.grid.mesh()
    x0, x1, y0, y1 = design.scene.footprint
    m = margin_dots * DOT
    return (X > x0 + m) & (X < x1 - m) & (Y > y0 + m) & (Y < y1 - m)


@pytest.mark.parametrize("side", ["target", "display"])
def test_flat_mirror_is_bright_only_at_the_mirrored_direction(mirror_design, side):
    """A flat mirror maps α_in to α_out = α_in: the camera at v = -l sees the whole light disc."""
    live = LiveRenderer(mirror_design)
    inside = _inside(live, mirror_design)
    light = CollimatedLight((0.012, -0.006))
    on = live.render(side, light, OrthographicCamera((-0.012, 0.006)))
    assert np.all(np.abs(on.values[inside] - 1.0) < MIRROR_VALUE_TOL)
    # (the 7-dot margin keeps the 0.4 mm lateral walk c·|v| of the rays inside the plane)
    # camera three light-radii away from the mirrored direction: no light at all
    off = 3 * light.radius + OrthographicCamera().radius
    dark = live.render(side, light, OrthographicCamera((-0.012 + off, 0.006)))
    assert np.all(dark.values[inside] == 0.0)


def _centroid_x(values, grid, inside):
    w = np.where(inside, values, 0.0)
    X, _ = grid.mesh()
    return float((w * X).sum() / w.sum())


@pytest.mark.parametrize("side", ["target", "display"])
def test_point_light_highlight_sits_at_the_lights_mirror_image(mirror_design, side):
    """Mirror plane at depth c, point light at (x_L, 0, -H), camera tangent v: the highlight is
    the light's mirror image seen along v, a disc centred on x_L + (2c + H) v."""
    live = LiveRenderer(mirror_design)
    inside = _inside(live, mirror_design, margin_dots=0)
    H = 0.06
    for x_light, v in ((0.0, 0.0), (0.4e-3, 0.0), (0.0, -0.004)):
        img = live.render(side, PointLight((x_light, 0.0, -H), radius=0.5e-3),
                          OrthographicCamera((v, 0.0)), quality="fine")
        expected = x_light + (2 * DEPTH + H) * v
        got = _centroid_x(img.values, live.grid, inside)
        assert abs(got - expected) < CENTROID_TOL_DOTS * DOT, (x_light, v, got, expected)
