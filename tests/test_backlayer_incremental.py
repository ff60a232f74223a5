"""Incremental back layers of a sequence (BackLayerCache, PoissonPlan, refine_height).

An incremental frame is checked against the from-scratch design of the same pose: heights
within the float32 round-off of the frame's change, every slope within the bound that the
from-scratch design meets; a frame with the previous frame's inputs is the previous frame.
"""

import numpy as np
import pytest

from passive3d.brdf import Brdf, isotropic
from passive3d.design import backlayer as bl
from passive3d.design.algorithm1 import algorithm1
from passive3d.design.poisson import enforce_slope_bound, least_squares_height, poisson_plan, refine_height
from passive3d.dynamic import Motion, Pose, design_sequence, scene_sequence
from passive3d.errors import ConfigError
from passive3d.geometry import DisplayGeometry
from passive3d.grid import Grid
from passive3d.scene import make_scene

#: float32 machine epsilon: the round-off of refine_height's solve, relative to the change it solves.
EPS32 = float(np.finfo(np.float32).eps)
#: Heights of a refined frame against the from-scratch frame, in units of the frame's largest
#: height change: 840 float32 epsilons (a 2D DCT pair of 1e4-1e6 points accumulates a few tens;
#: the clipping of the slope-bound passes that follow can turn a round-off into one edge's
#: pull). Measured: 7e-6 - 8e-6 on the 1920 x 1080 drift of the benchmark.
REFINED_RTOL = 1e3 * EPS32
#: The slope bound the back layer enforces (S_M times 1 + the report's tolerance).
BOUND_RTOL = bl.SLOPE_REPORT_TOLERANCE


def _geometry():
    return DisplayGeometry(layer_distance=20e-3, slm_shape=(200, 200), slm_pitch=40e-6,
                           angular_range=0.1, slope_bound_override=0.06)


def _step(brdfs=None):
    # a steep smoothstep (invisible flank: saturated, the slope bound is enforced) with bumps
    grid = Grid.centered((100, 100), 0.05e-3)
    X, _ = grid.mesh()
    ramp = 1e-3
    t = np.clip((X + ramp / 2) / ramp, 0, 1)
    depth = 18e-3 + 2e-3 * t * t * (3 - 2 * t)
    return make_scene("steep-step", depth, grid, None, brdfs or (isotropic(0.02),), 0.2e-3)


def _slopes_within(h, grid, bound):
    dy, dx = grid.pitch
    return (np.abs(np.diff(h, axis=1)).max() / dx <= bound
            and np.abs(np.diff(h, axis=0)).max() / dy <= bound)


def test_a_poisson_plan_gives_the_same_bits():
    g = Grid.centered((48, 64), 1e-4)
    rng = np.random.default_rng(1)
    sx, sy = rng.normal(0.0, 0.05, (2, *g.shape))
    plan = poisson_plan(g)
    h = least_squares_height(sx, sy, g)
    assert np.array_equal(least_squares_height(sx, sy, g, plan=plan), h)
    S = 0.05
    assert np.array_equal(enforce_slope_bound(h, g, S, S)[0], enforce_slope_bound(h, g, S, S, plan=plan)[0])


def test_refinement_converges_to_the_least_squares_height():
    # iterative refinement: one step leaves the float32 round-off of the change it solves;
    # the next step contracts that error by the float32 round-off times the condition
    # number of the Neumann Laplacian (lambda_max / lambda_min of its DCT eigenvalues), so
    # a sequence of refinements does not accumulate round-off
    g = Grid.centered((96, 128), 1e-4)
    X, Y = g.mesh()
    rng = np.random.default_rng(2)
    sx = 0.02 * np.sin(X / 7e-4) + rng.normal(0, 0.01, g.shape)
    sy = 0.02 * np.cos(Y / 5e-4) + rng.normal(0, 0.01, g.shape)
    h0 = least_squares_height(sx, sy, g)
    tx = sx + 0.01 * np.cos(X / 3e-4 + Y / 9e-4)  # a new frame's slopes
    ty = sy + 0.01 * np.sin(Y / 4e-4)
    exact = least_squares_height(tx, ty, g)
    plan = poisson_plan(g)
    change = np.abs(exact - h0).max()
    one = refine_height(h0, tx, ty, plan)
    err1 = np.abs(one - exact).max()
    assert 0 < err1 <= 1e2 * EPS32 * change
    lam = 1.0 / plan.inv64[plan.inv64 > 0]
    kappa = lam.max() / lam.min()
    err2 = np.abs(refine_height(one, tx, ty, plan) - exact).max()
    assert err2 <= 1e2 * EPS32 * kappa * err1 < err1


def test_incremental_frames_equal_from_scratch_within_round_off_and_keep_the_bound():
    geo = _geometry()
    base = _step()
    m = Motion(((0.0, Pose()), (1.0, Pose(shift=(0.3e-3, 0.1e-3)))))
    scenes = list(scene_sequence(base, m, 3))
    cache = bl.BackLayerCache()
    bound = geo.slope_bound * (1 + BOUND_RTOL)
    prev = None
    for k, s in enumerate(scenes):
        d = algorithm1(s, geo, front_shape=(40, 40))
        scratch = bl.design_back_layer(s, geo, d.front.height, d.front.grid)
        inc = bl.design_back_layer(s, geo, d.front.height, d.front.grid, cache=cache)
        assert _slopes_within(scratch.height, scratch.grid, bound)
        if k == 0:
            assert cache.last["path"] == "scratch"
            assert np.array_equal(inc.height, scratch.height)
        else:
            assert cache.last["path"] == "refined" and cache.last["changed_tiles"] > 0
            change = np.abs(scratch.height - prev).max()
            assert change > 0
            assert np.abs(inc.height - scratch.height).max() <= REFINED_RTOL * change
            assert _slopes_within(inc.height, inc.grid, bound)
            assert inc.residual_rms == pytest.approx(scratch.residual_rms, rel=REFINED_RTOL)
            np.testing.assert_array_equal(inc.kind, scratch.kind)
            np.testing.assert_array_equal(inc.map_x, scratch.map_x)
        prev = scratch.height


def test_the_same_inputs_give_the_previous_back_layer_and_equal_slopes_keep_its_heights():
    geo = _geometry()
    s = _step((isotropic(0.02), Brdf("unused", 0.01, 0.01)))
    d = algorithm1(s, geo, front_shape=(40, 40))
    cache = bl.BackLayerCache()
    first = bl.design_back_layer(s, geo, d.front.height, d.front.grid, cache=cache)
    again = bl.design_back_layer(s, geo, d.front.height.copy(), d.front.grid, cache=cache)
    assert again is first and cache.last["path"] == "same"
    # another BRDF for a material no dot uses: another target, the very same slopes
    other = make_scene("steep-step", s.depth, s.grid, None, (isotropic(0.02), Brdf("unused", 0.03, 0.03)), 0.2e-3)
    assert not other.same_target(s)
    kept = bl.design_back_layer(other, geo, d.front.height, d.front.grid, cache=cache)
    assert cache.last == {"path": "unchanged", "changed_tiles": 0.0}
    assert np.array_equal(kept.height, first.height) and kept.residual_rms == first.residual_rms
    # other options: designed from scratch
    flat = bl.design_back_layer(other, geo, d.front.height, d.front.grid, bumps=False, cache=cache)
    assert cache.last["path"] == "scratch"
    assert np.array_equal(flat.height, bl.design_back_layer(other, geo, d.front.height, d.front.grid,
                                                            bumps=False).height)


def test_a_static_scene_repeats_its_frame_and_a_moving_one_matches_the_from_scratch_back_layers():
    geo = _geometry()
    s = _step()
    frames = list(design_sequence([s, s, s], geo, "algorithm1", front_shape=(40, 40)))
    for fd in frames[1:]:
        assert np.array_equal(fd.design.front.height, frames[0].design.front.height)
        assert np.array_equal(fd.design.back.height, frames[0].design.back.height)
    m = Motion(((0.0, Pose()), (1.0, Pose(shift=(0.2e-3, 0.0)))))
    scenes = list(scene_sequence(s, m, 3))
    inc = list(design_sequence(scenes, geo, "algorithm1", front_shape=(40, 40)))
    ref = list(design_sequence(scenes, geo, "algorithm1", front_shape=(40, 40), incremental=False))
    assert [fd.design.params["back"]["incremental"]["path"] for fd in inc] == ["scratch", "refined", "refined"]
    assert "incremental" not in ref[1].design.params["back"]
    for k in (1, 2):
        a, b = inc[k].design, ref[k].design
        assert np.array_equal(a.front.height, b.front.height)  # the same warm front layers
        change = np.abs(b.back.height - ref[k - 1].design.back.height).max()
        assert np.abs(a.back.height - b.back.height).max() <= REFINED_RTOL * change


def test_a_tile_must_be_positive():
    with pytest.raises(ConfigError, match="tile"):
        bl.BackLayerCache(tile=0)
