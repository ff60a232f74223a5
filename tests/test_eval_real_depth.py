"""Tests of the real-depth measures (passive3d.experiments.realdepth) against closed forms and symmetry."""

import numpy as np
import pytest

from passive3d.brdf import isotropic
from passive3d.design.basrelief import claim1
from passive3d.design.refine import view_disparity
from passive3d.errors import ConfigError
from passive3d.experiments.realdepth import (
    depth_gains,
    direction_grid,
    grid_errors,
    interior_cv,
    lobe_offsets,
    uniform_plane,
)
from passive3d.geometry import DisplayGeometry
from passive3d.grid import Grid
from passive3d.scene import make_scene

D = 20e-3
OMEGA = 0.1
DOT = 0.2e-3
#: Round-off between a scene and its rotated copy (grid coordinates computed
#: from mirrored origins): the gains agree to far better than this.
ROTATION_RTOL = 1e-9
#: Claim 1 shows a plane's depth exactly (Eq. 11's lens: the two views of every
#: point separate by 2 c v); Newton reaches round-off.
CLAIM1_RTOL = 1e-9
#: A Claim-1 plane's lobes: the display is ray-exact up to its layers' cells (50 um,
#: a quarter dot) resampling the bumps: centroids agree to 0.001 dot (measured).
CLAIM1_LOBE_DOTS = 0.01


def geometry():
    return DisplayGeometry(layer_distance=D, slm_shape=(160, 200), slm_pitch=50e-6,
                           angular_range=OMEGA, slope_bound_override=0.3)


def step_scene(depth: np.ndarray, grid: Grid, name="step"):
    ny, nx = grid.shape[0] // 2, grid.shape[1] // 2
    return make_scene(name, depth, grid, np.zeros((ny, nx), dtype=np.int16), (isotropic(0.05),), DOT)


def test_rotated_scene_gives_y_gain_equal_x_gain():
    """A scene and front layer rotated by 90 degrees: the y measure of the copy is the x measure of the original."""
    grid = Grid.centered((20, 30), DOT / 2)  # 2 mm x 3 mm
    X, Y = grid.mesh()
    depth = 15e-3 + 3e-3 / (1 + np.exp(-(X - 0.3e-3) / 0.2e-3)) + 1e-3 * Y / 1e-3 * 0.3
    fgrid = Grid.centered((200, 230), 50e-6)  # 10 mm x 11.5 mm: room for the views
    FX, FY = fgrid.mesh()
    p = (16.5e-3 - D) / (D * 16.5e-3)
    front = -0.5 * p * (FX ** 2 + FY ** 2) + 2e-7 * np.sin(FX / 0.7e-3 + 0.3) * np.cos(FY / 1.1e-3) + 3e-3 * FX * FY
    scene = step_scene(depth, grid)
    # np.rot90 turns the [y, x] arrays a quarter turn; centred grids turn with them
    rscene = step_scene(np.rot90(depth), Grid.centered(grid.shape[::-1], DOT / 2), "rotated")
    rgrid = Grid.centered(fgrid.shape[::-1], 50e-6)
    for margin in (0.0, None):
        gx = view_disparity(front, fgrid, scene, D, OMEGA, margin=margin)
        gy = view_disparity(front, fgrid, scene, D, OMEGA, margin=margin, axis="y")
        rx = view_disparity(np.rot90(front), rgrid, rscene, D, OMEGA, margin=margin)
        ry = view_disparity(np.rot90(front), rgrid, rscene, D, OMEGA, margin=margin, axis="y")
        assert gx.target.size > 50 and gy.target.size > 50
        assert ry.gain == pytest.approx(gx.gain, rel=ROTATION_RTOL)
        assert rx.gain == pytest.approx(gy.gain, rel=ROTATION_RTOL)
        assert ry.ratio == pytest.approx(gx.ratio, rel=ROTATION_RTOL)
        assert abs(gx.gain - gy.gain) > 1e-3  # the layer is not symmetric: the test tells the axes apart


def test_view_disparity_refuses_unknown_axis():
    grid = Grid.centered((4, 4), DOT / 2)
    with pytest.raises(ConfigError, match="axis"):
        view_disparity(np.zeros((10, 10)), Grid.centered((10, 10), 50e-6), step_scene(np.full((4, 4), 15e-3), grid),
                       D, OMEGA, axis="z")


@pytest.fixture(scope="module")
def plane_design():
    grid = Grid.centered((16, 20), DOT / 2)
    scene = step_scene(np.full(grid.shape, 16e-3), grid, "plane")
    return claim1(scene, geometry(), clip_outside=False)


def test_claim1_plane_shows_its_depth_in_both_axes(plane_design):
    for g in depth_gains(plane_design):
        d = g.disparity
        assert g.points > 20
        np.testing.assert_allclose(d.display, d.target, rtol=CLAIM1_RTOL)  # 2 c v, point by point
        assert g.ratio == pytest.approx(1.0, rel=CLAIM1_RTOL)
        assert g.gain == 1.0  # one depth: no contrast to lose (Disparity.gain's convention)
    assert {(g.axis, g.margin == 0) for g in depth_gains(plane_design)} == {("x", True), ("x", False), ("y", True),
                                                                         ("y", False)}


def test_lobe_offsets_of_target_against_itself_vanish(plane_design):
    for axis in ("x", "y"):
        lo = lobe_offsets(plane_design, axis, n_angles=5, n_rows=3, rays_per_dot=8, against="target")
        assert lo.offset.size > 50 and lo.dark == 0
        assert np.all(lo.offset == 0.0)


def test_claim1_plane_lobes_sit_where_the_target_puts_them(plane_design):
    for axis in ("x", "y"):
        lo = lobe_offsets(plane_design, axis, n_angles=5, n_rows=3, rays_per_dot=8)
        assert lo.offset.size > 0.8 * lo.lobes > 40
        assert lo.p90 < CLAIM1_LOBE_DOTS


def test_interior_cv_closed_forms():
    assert interior_cv(np.full((30, 40), 0.375)) == 0.0
    assert interior_cv(np.full((30, 40), 0.37)) < 1e-15  # the mean's round-off
    # a ±a checkerboard on a mean m has std a: CV a / m exactly (the border, any values, is left out)
    img = 2.0 + 0.1 * (2 * (np.indices((30, 40)).sum(axis=0) % 2) - 1)
    img[0, :] = 100.0
    assert interior_cv(img) == pytest.approx(0.05, rel=1e-12)
    with pytest.raises(ConfigError):
        interior_cv(np.ones(5))


def test_grid_errors_and_directions():
    rng = np.random.default_rng(0)
    t = [rng.random((6, 6)) * s for s in (1.0, 0.5, 0.01)]
    e = grid_errors(t, [v.copy() for v in t])
    assert (e.lit, e.l1_median, e.l1_worst, e.ratio_total) == (2, 0.0, 0.0, 1.0)  # 0.01 < 5 % of the brightest
    e = grid_errors(t, [1.1 * v for v in t])
    assert e.l1_worst == pytest.approx(0.1) and e.ratio_total == pytest.approx(1.1)
    lights, views = direction_grid(0.2, 5, 3)
    assert len(lights) == 25 and len(views) == 9
    assert max(abs(c) for l in lights for c in l) == pytest.approx(0.1)
    assert (0.0, 0.0) in views


def test_uniform_plane_keeps_the_grids(plane_design):
    sc = plane_design.scene
    p = uniform_plane(sc)
    assert p.dot_origin == sc.dot_origin and p.grid == sc.grid and np.ptp(p.depth) == 0
    assert np.unique(p.materials).size == 1


def _eval_script():
    """benchmarks/eval_real_depth.py, imported by its path."""
    import importlib.util
    import sys
    from pathlib import Path

    name = "eval_real_depth"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, Path(__file__).resolve().parent.parent / "benchmarks"
                                                  / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.filterwarnings("ignore:Mean of empty slice:RuntimeWarning",
                            "ignore:invalid value encountered:RuntimeWarning")
def test_eval_table_keeps_a_margin_without_points():
    """A plane at 16 mm, Ω_M = 0.2, on a 10 x 8 mm front layer: its views reach 3.2 mm beyond each point,
    so every point is measured at margin 0 (x: 1 + 3.2 mm within the 5 mm half-width) and none at the
    default margin (one radius, 3.2 mm, leaves 1.8 mm). Both were reported at margin 0 and the table
    raised KeyError; it now reads each margin's own entry, prints the empty one as '-', and the curves
    keep margin 0's points."""
    ev = _eval_script()
    grid = Grid.centered((16, 20), 0.1e-3)
    scene = step_scene(np.full(grid.shape, 16e-3), grid, "plane")
    design = claim1(scene, DisplayGeometry(layer_distance=D, slm_shape=(160, 200), slm_pitch=50e-6,
                                           angular_range=0.2, slope_bound_override=0.3), clip_outside=False)
    points = {(g.axis, g.margin == 0): g.points for g in depth_gains(design, margins=(0.0,))}
    assert points == {("x", True): 1280, ("y", True): 1280}  # every point, at margin 0
    res = {"scene": "plane", "method": "claim1", "kind": "real depth"}
    curves = ev.traced(design, res, type("Args", (), {"lobe_rows": 3})())
    assert [e["points"] for e in res["gain"]] == [1280, 0, 1280, 0]
    assert curves["x0"][0].size == 1280 and curves["xd"][0].size == 0
    empty = {"lit": 0, "pairs": 0, "l1_median": None, "l1_worst": None, "ratio_total": None}
    res |= {"images": {"geometric": empty}, "uniformity": {"material": "m", "depth_mm": 16.0, "target": 0.0}}
    row = next(line for line in ev.table([res]).splitlines() if line.startswith("| plane | claim1 | 0.00"))
    # a plane: gain 1 by Disparity.gain's convention and ratio 1, at margin 0; no points at the default margin
    assert "| 1.000 / - | 1.000 / - | 1.000 / 1.000 |" in row
