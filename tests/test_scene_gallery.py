"""Every gallery scene loads, designs and passes its own feasibility check for its display."""

from __future__ import annotations

import pytest

from passive3d.design.basrelief import claim1
from passive3d.design.feasibility import depth_interval, slope_report
from passive3d.design.methods import METHODS
from passive3d.errors import SceneError
from passive3d.geometry import synthetic
from passive3d.scene import gallery
from passive3d.scene.gallery import GALLERY, load, textured_plane
from passive3d.scene.occlusion import occlusion_report


@pytest.mark.parametrize("name", list(GALLERY))
def test_gallery_scene_designs_feasibly(name):
    entry = GALLERY[name]
    scene, geometry = load(name)
    assert scene.depth.shape == scene.grid.shape
    # the method assumes no self-occlusion within the angular range (Sec. 2 (iii))
    assert occlusion_report(scene.depth, scene.grid, geometry.angular_range).count == 0
    if entry.method not in METHODS:
        pytest.skip(f"design method {entry.method!r} is not registered in passive3d.design.methods yet")
    design = METHODS[entry.method](scene, geometry)
    report = slope_report(design)
    assert report.feasible, report.summary()


def test_gallery_lists_the_paper_scenes():
    figures = " ".join(e.figure for e in GALLERY.values())
    for fig in ("Fig. 3", "Fig. 12", "Fig. 13", "Fig. 14", "Fig. 15", "Fig. 6", "Sec. 6.1"):
        assert fig in figures
    assert {"bunny-front", "bunny-behind"} <= set(GALLERY)


def test_unknown_name_suggests_the_nearest():
    with pytest.raises(SceneError, match="did you mean 'bunny-front'"):
        load("bunny-frnt")


def test_fig6_tight_bound_makes_the_near_plane_infeasible():
    """Sec. 3.3 / Fig. 6c: at S_M = 0.3 the Lambertian 1 cm plane at 1 cm is not displayable,
    and with S_BRDF = 0.04 it is again (ERRATA 4)."""
    geometry = synthetic(slm_shape=(200, 1000), slm_pitch=20e-6, slope_bound_override=0.3)
    lambertian = textured_plane(10e-3, beta=0.2)
    assert not slope_report(claim1(lambertian, geometry)).feasible
    iv = depth_interval(geometry.layer_distance, 10e-3, 0.3, 0.2)
    assert iv.lo > 10e-3
    glossy = textured_plane(10e-3, beta=0.04)
    assert slope_report(claim1(glossy, geometry)).feasible


def test_step_edge_mirror_is_the_fig13_geometry_with_mirrors():
    scene = gallery.step_edge_mirror(32e-3, 38e-3)
    assert all(b.is_mirror for b in scene.brdfs) and scene.max_bump_slope() == 0.0
    lo, hi = scene.depth_range
    assert lo == pytest.approx(32e-3, rel=1e-12) and hi == pytest.approx(38e-3, rel=1e-12)
