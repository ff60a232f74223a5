"""Tests of the traced-focus refinement of Algorithm 1 and of the traced disparity."""

import functools
import warnings

import numpy as np
import pytest

from passive3d.brdf import isotropic, mirror
from passive3d.design import qp
from passive3d.design.algorithm1 import algorithm1
from passive3d.design.basrelief import powers
from passive3d.design.methods import METHODS
from passive3d.design.refine import refined, target_bundles, traced_power, view_disparity
from passive3d.errors import ConfigError
from passive3d.geometry import DisplayGeometry
from passive3d.grid import Grid
from passive3d.scene import make_scene

#: A plane's front layer is a lens of power p1 to the solver tolerance
#: (ADMM relative residual ~1e-5) and the bilinear slope interpolation,
#: exact for the quadratic lens: disparity ratios within this of 1.
PLANE_RATIO_TOL = 2e-3
#: Claim 1's power p1 from the second differences of the interior nodes
#: (ADMM tolerance; the lens is exactly quadratic, so no truncation error).
PLANE_POWER_RTOL = 1e-3
#: Two-depth step (12 | 18 mm, D = 20 mm, Ω = 0.1): Algorithm 1's plateau
#: disparities are off by several percent (measured 7.9 % and 4.1 %); the
#: refinement must at least halve each error (measured 2.7 % and 2.0 %).
PLATEAU_ERROR_A1 = 0.03
MAX_ERROR_SHARE = 0.5

#: Eq. (13) excess accepted from the first-order solver (slope units).
SLOPE_SLACK = qp.FEASIBLE_SLACK

D = 20e-3
OMEGA = 0.1


def geometry():
    return DisplayGeometry(layer_distance=D, slm_shape=(160, 160), slm_pitch=50e-6,
                           angular_range=OMEGA, slope_bound_override=0.3)


def plane(c):
    grid = Grid.centered((80, 80), 0.1e-3)
    return make_scene("plane", np.full(grid.shape, c), grid, None, (mirror(),), 0.2e-3)


def step(near, far, ramp=0.6e-3):
    grid = Grid.centered((80, 80), 0.1e-3)
    X, _ = grid.mesh()
    t = np.clip((X + ramp / 2) / ramp, 0, 1)
    depth = near + (far - near) * t * t * (3 - 2 * t)
    return make_scene("step", depth, grid, None, (isotropic(0.05),), 0.2e-3)


def test_refined_is_registered():
    assert METHODS["refined"] is refined


def test_traced_power_of_an_exact_lens_is_its_power():
    # z1 = -p x^2/2 - p y^2/2 is an exact lens: every bundle sees p (Eq. 11 inverted)
    scene = plane(15e-3)
    grid = Grid.centered((60, 60), 0.2e-3)
    p = powers(15e-3, D)[0]
    X, Y = grid.mesh()
    z1 = -0.5 * p * (X ** 2 + Y ** 2)
    b = target_bundles(scene, grid, D)
    inner = (np.abs(b.x) < 3e-3) & (np.abs(b.y) < 3e-3)
    qx, qy = traced_power(z1, grid, b, D, OMEGA)
    np.testing.assert_allclose(qx[inner], p, rtol=1e-9)
    np.testing.assert_allclose(qy[inner], p, rtol=1e-9)
    # and its traced disparity is the target's, 2 z Ω
    r = view_disparity(z1, grid, scene, D, OMEGA)
    np.testing.assert_allclose(r.display, 2 * 15e-3 * OMEGA, rtol=1e-9)


def test_refined_reduces_to_algorithm1_and_claim1_on_a_plane():
    geo = geometry()
    c = 15e-3
    scene = plane(c)
    d1 = algorithm1(scene, geo, front_shape=(40, 40))
    d2 = refined(scene, geo, front_shape=(40, 40))
    p1 = powers(c, D)[0]
    g = d1.front.grid
    X, Y = g.mesh()
    # interior nodes: every bundle crossing them lies inside the layer
    inner = (np.abs(X) < 4e-3 - 2 * c * OMEGA) & (np.abs(Y) < 4e-3 - 2 * c * OMEGA)
    for d in (d1, d2):
        z = d.front.height
        zxx = (z[:, 2:] - 2 * z[:, 1:-1] + z[:, :-2]) / g.pitch[1] ** 2
        zyy = (z[2:, :] - 2 * z[1:-1, :] + z[:-2, :]) / g.pitch[0] ** 2
        np.testing.assert_allclose(zxx[inner[:, 1:-1]], -p1, rtol=PLANE_POWER_RTOL)
        np.testing.assert_allclose(zyy[inner[1:-1, :]], -p1, rtol=PLANE_POWER_RTOL)
    # both are Claim 1's lens: the traced disparity equals 2 c Ω (from geometry)
    for d in (d1, d2):
        r = view_disparity(d.front.height, d.front.grid, scene, D, OMEGA)
        assert abs(r.ratio - 1) < PLANE_RATIO_TOL


def test_refinement_restores_the_disparity_of_both_depths_of_a_step():
    # a 12 mm layer around the 8 mm scene, so both plateaus' extreme views stay on it
    geo = DisplayGeometry(layer_distance=D, slm_shape=(240, 240), slm_pitch=50e-6,
                          angular_range=OMEGA, slope_bound_override=0.3)
    near, far = 12e-3, 18e-3
    scene = step(near, far)
    err, gain = {}, {}
    for name, fn in (("algorithm1", algorithm1), ("refined", refined)):
        d = fn(scene, geo, front_shape=(60, 60))
        r = view_disparity(d.front.height, d.front.grid, scene, D, OMEGA)
        # the target's disparity comes from geometry alone: 2 z Ω per depth
        np.testing.assert_allclose(r.target, 2 * r.depth * OMEGA)
        err[name] = []
        for z in (near, far):
            on = np.isclose(r.depth, z)
            assert on.sum() > 100
            err[name].append(abs(np.mean(r.display[on]) / (2 * z * OMEGA) - 1))
        gain[name] = r.gain
    # Algorithm 1 shows weaker depth contrast than the target (paper Fig. 9) ...
    assert gain["algorithm1"] < 0.9
    assert max(err["algorithm1"]) > PLATEAU_ERROR_A1
    # ... and the refinement brings each plateau's disparity closer to 2 z Ω
    for e1, e2 in zip(err["algorithm1"], err["refined"]):
        assert e2 < MAX_ERROR_SHARE * e1
    assert gain["algorithm1"] < gain["refined"] <= 1 + (1 - gain["algorithm1"])


def test_one_power_per_axis_focuses_a_step_across_its_edge():
    # the step of the test above turned by 90 degrees: its depth varies along
    # y, so its horizontal disparity needs d2z1/dx2 = -P(y), the axis a single
    # isotropic power cannot follow (d2z1/dxdy = 0 conflicts with it)
    geo = DisplayGeometry(layer_distance=D, slm_shape=(240, 240), slm_pitch=50e-6,
                          angular_range=OMEGA, slope_bound_override=0.3)
    near, far = 12e-3, 18e-3
    along_x = step(near, far)
    along_y = make_scene("step-y", along_x.depth.T.copy(), along_x.grid, None,
                         (isotropic(0.05),), 0.2e-3)
    err = {}
    both = functools.partial(refined, axes="both")
    for name, fn in (("algorithm1", algorithm1), ("refined", both)):
        d = fn(along_y, geo, front_shape=(60, 60))
        r = view_disparity(d.front.height, d.front.grid, along_y, D, OMEGA)
        err[name] = []
        for z in (near, far):
            on = np.isclose(r.depth, z)
            assert on.sum() > 100
            # the target's disparity comes from geometry alone: 2 z Ω
            err[name].append(abs(np.mean(r.display[on]) / (2 * z * OMEGA) - 1))
    # Algorithm 1's lens shows the turned step's depths worse than the upright one's ...
    assert max(err["algorithm1"]) > 2 * PLATEAU_ERROR_A1
    # ... and the refinement with one power per axis at least halves each error
    for e1, e2 in zip(err["algorithm1"], err["refined"]):
        assert e2 < MAX_ERROR_SHARE * e1
    # the design commutes with turning the scene (the same problem, transposed),
    # to the solver's tolerance
    za = both(along_x, geo, front_shape=(60, 60)).front.height
    diff = d.front.height - za.T
    assert np.abs(diff - diff.mean()).max() < qp.ADMM_TOLERANCE * np.abs(za).max()


def test_refined_rejects_bad_options():
    with pytest.raises(ConfigError):
        refined(plane(15e-3), geometry(), front_shape=(20, 20), axis_weight=2.0)
    with pytest.raises(ConfigError, match="axes"):
        refined(plane(15e-3), geometry(), front_shape=(20, 20), axes="diagonal")
    with pytest.raises(ConfigError, match="step"):
        refined(plane(15e-3), geometry(), front_shape=(20, 20), step=2.5)


def test_refinement_keeps_the_infeasibility_fallback_and_eq13():
    # S_M below the bump slopes z*beta/D: Eq. (18) must be softened; the
    # refinement keeps that mode, keeps Eq. (13) hard and reports it
    geo = DisplayGeometry(layer_distance=D, slm_shape=(160, 160), slm_pitch=50e-6,
                          angular_range=OMEGA, slope_bound_override=0.01)
    grid = Grid.centered((80, 80), 0.1e-3)
    X, _ = grid.mesh()
    depth = np.where(X < 0, 15e-3, 19e-3)
    scene = make_scene("step", depth, grid, None, (isotropic(0.1),), 0.2e-3)
    d = refined(scene, geo, front_shape=(30, 30))
    rep = d.params["front"]
    assert rep["fallback_softened_eq18"] and rep["edges_violating_eq18"] > 0
    assert rep["front_slope_excess_eq13"] <= SLOPE_SLACK


def test_a_disparity_without_points_has_nan_gain_and_ratio_and_no_warning():
    from passive3d.design.refine import Disparity

    empty = np.zeros(0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # was "Mean of empty slice" (every view of a tiny plane left the grid)
        d = Disparity(empty, empty, empty, empty, empty)
        assert np.isnan(d.gain) and np.isnan(d.ratio)
    # two points at 10 and 20 mm seen from ±0.01: target disparities 2 z v; a display showing half of each
    z = np.array([10e-3, 20e-3])
    half = Disparity(np.zeros(2), np.zeros(2), z, 2 * z * 0.01, z * 0.01)
    assert half.gain == pytest.approx(0.5, rel=1e-12) and half.ratio == pytest.approx(0.5, rel=1e-12)
