"""Physics tests of the Algorithm 1 back layer (Sec. 4.2, Eqs. 14-17)."""

import numpy as np

from passive3d.brdf import mirror
from passive3d.design.algorithm1 import algorithm1
from passive3d.design.backlayer import forward_map, integrate_slopes, inverse_map
from passive3d.design.basrelief import powers
from passive3d.geometry import DisplayGeometry
from passive3d.grid import Grid
from passive3d.optics.paraxial import Rays, sampled_surface, trace_display, trace_target
from passive3d.scene import make_scene, target_surface

#: Mapping from Newton's method on an exact quadratic lens: round-off level (m).
MAP_ATOL = 1e-12
#: Integrable fields: the DCT Poisson solve is exact up to round-off (slope units).
RESIDUAL_ATOL = 1e-9


def test_inverse_map_of_a_claim1_lens_is_eq33():
    D, c, t1 = 20e-3, 16e-3, (0.01, -0.004)
    p1, _ = powers(c, D)
    g = Grid.centered((41, 41), 0.25e-3)
    X, Y = g.mesh()
    z1 = -0.5 * p1 * (X ** 2 + Y ** 2) - t1[0] * X - t1[1] * Y  # Eq. (3)
    xb = np.linspace(-3e-3, 3e-3, 7)
    yb = np.linspace(-2e-3, 2e-3, 7)
    fx, fy = inverse_map(z1, g, D, xb, yb)
    np.testing.assert_allclose(fx, (c / D) * xb + c * t1[0], atol=MAP_ATOL)  # Eq. (33)
    np.testing.assert_allclose(fy, (c / D) * yb + c * t1[1], atol=MAP_ATOL)
    gx, gy = forward_map(z1, g, D, fx, fy)
    np.testing.assert_allclose(gx, xb, atol=MAP_ATOL)
    np.testing.assert_allclose(gy, yb, atol=MAP_ATOL)


def test_integrable_slopes_have_no_residual():
    g = Grid.centered((64, 80), 1e-4)
    X, Y = g.mesh()
    # a linear slope field: node slopes averaged onto edges are exact differences
    h_true = 3.0 * X ** 2 - 2.0 * X * Y + 0.5 * Y ** 2
    sx = 6.0 * X - 2.0 * Y
    sy = -2.0 * X + 1.0 * Y
    h, rx, ry = integrate_slopes(sx, sy, g)
    assert np.max(np.abs(rx)) < RESIDUAL_ATOL and np.max(np.abs(ry)) < RESIDUAL_ATOL
    np.testing.assert_allclose(h - h.mean(), h_true - h_true.mean(), atol=1e-12)


def test_nonintegrable_residual_is_orthogonal_to_every_gradient():
    # s = (-y, x) is rotational: no height has it as gradient, so a residual
    # remains; least squares makes it orthogonal to the gradient of any field
    g = Grid.centered((48, 40), 1e-4)
    X, Y = g.mesh()
    h, rx, ry = integrate_slopes(-Y, X, g)
    assert np.sqrt(np.mean(rx ** 2)) > 0.1 * np.sqrt(np.mean(X ** 2))
    rng = np.random.default_rng(4)
    dy, dx = g.pitch
    for _ in range(3):
        phi = rng.standard_normal(g.shape)
        inner = np.sum(rx * (phi[:, 1:] - phi[:, :-1]) / dx) + np.sum(ry * (phi[1:] - phi[:-1]) / dy)
        scale = np.sqrt(np.sum(rx ** 2) + np.sum(ry ** 2)) * np.sqrt(
            np.sum(((phi[:, 1:] - phi[:, :-1]) / dx) ** 2) + np.sum(((phi[1:] - phi[:-1]) / dy) ** 2))
        assert abs(inner) < 1e-10 * scale


def test_tilted_plane_display_reproduces_the_target_transfer():
    geo = DisplayGeometry(layer_distance=20e-3, slm_shape=(160, 160), slm_pitch=50e-6,
                          angular_range=0.1, slope_bound_override=1.0)
    grid = Grid.centered((120, 120), 0.1e-3)
    X, Y = grid.mesh()
    c, slope = 17e-3, 0.02
    scene = make_scene("tilt", c + slope * X, grid, None, (mirror(),), 0.2e-3)
    d = algorithm1(scene, geo, front_shape=(40, 40))
    assert d.params["back"]["nonintegrable_residual_rms"] < 1e-3
    xs = np.linspace(-1.5e-3, 1.5e-3, 7)
    al = np.linspace(-0.04, 0.04, 3)
    RX, RY, AX, AY = np.meshgrid(xs, xs, al, al, indexing="ij")
    rays = Rays.make(RX.ravel(), RY.ravel(), AX.ravel(), AY.ravel())
    tr = trace_display(sampled_surface(d.front.height, d.front.grid),
                       sampled_surface(d.back.height, d.back.grid), geo.layer_distance, rays).out
    tg = trace_target(target_surface(scene), rays).out
    # the tilted plane is not a Claim-1 plane: the lens averages p over depths
    # in each neighbourhood, so rays agree to a fraction of the dot, not exactly
    assert np.max(np.abs(tr.ax - tg.ax)) < 5e-3
    assert np.max(np.abs(tr.x - tg.x)) < 0.5 * scene.dot_size


# --- invisible facets and the slope bound ---------------------------------

from passive3d.brdf import bump_slope_1d, isotropic  # noqa: E402
from passive3d.design import backlayer as bl  # noqa: E402
from passive3d.design.feasibility import slope_report  # noqa: E402
from passive3d.grid import gradient  # noqa: E402

#: Relative slope tolerance of the project's slope report (feasibility.SLOPE_TOLERANCE).
REPORT_RTOL = 1e-3
#: Saturated slopes are S_M (1 - 1e-3); the least-squares integration and the
#: central differences at the border of the saturated strip leave them within 3 %.
SATURATED_RTOL = 0.03


def _steep_step_design(beta=0.0):
    # flank slope (far-near)/ramp * 1.5 = 3 >> Ω_M: invisible in the target
    geo = DisplayGeometry(layer_distance=20e-3, slm_shape=(200, 200), slm_pitch=40e-6,
                          angular_range=0.1, slope_bound_override=0.06)
    grid = Grid.centered((100, 100), 0.05e-3)
    X, _ = grid.mesh()
    ramp = 1e-3
    t = np.clip((X + ramp / 2) / ramp, 0, 1)
    depth = 18e-3 + 2e-3 * t * t * (3 - 2 * t)
    brdf = isotropic(beta) if beta else mirror()
    scene = make_scene("steep-step", depth, grid, None, (brdf,), 0.2e-3)
    return geo, scene, algorithm1(scene, geo, front_shape=(40, 40))


def test_invisible_flank_is_saturated_and_the_design_is_showable():
    geo, scene, d = _steep_step_design()
    back = bl.design_back_layer(scene, geo, d.front.height, d.front.grid)
    # classification against the analytic flank slope of the smoothstep at f(x)
    ramp = 1e-3

    def slope(x):
        u = np.clip((x + ramp / 2) / ramp, 0, 1)
        return 2e-3 * 6 * u * (1 - u) / ramp

    # the scene's sampled slopes are interpolated: stay one sample away from a threshold
    h = scene.grid.pitch[1]
    lo = np.minimum(slope(back.map_x - h), slope(back.map_x + h))
    hi = np.maximum(slope(back.map_x - h), slope(back.map_x + h))
    inside = scene.grid.contains(back.map_x, back.map_y)
    clear_out = inside & (lo > 1.2 * geo.angular_range)
    clear_in = inside & (hi < 0.8 * geo.angular_range)
    assert clear_out.any() and clear_in.any()
    assert np.all(back.kind[clear_out] == bl.INVISIBLE)
    assert np.all(back.kind[clear_in] != bl.INVISIBLE)
    # saturated toward the facet: the back layer's x-slope there is +S_M
    sx, _ = gradient(back.height, back.grid)
    core = clear_out & (lo > 2 * geo.angular_range)
    # (central differences next to the region's border mix in a neighbour: a few %)
    np.testing.assert_allclose(sx[core], geo.slope_bound, rtol=SATURATED_RTOL)
    # and both layers stay within the display's slope bound (the project's report)
    rep = slope_report(d)
    assert rep.feasible, rep.summary()


def test_enforced_bound_holds_on_an_overshooting_height_and_leaves_a_feasible_one_alone():
    g = Grid.centered((96, 96), 1e-4)
    X, Y = g.mesh()
    S = 0.1
    # a local overshoot (a Gaussian dimple whose flanks reach 1.3 S) on a ramp inside the bound
    w = 0.8e-3
    h = 0.5 * S * X + 1.3 * S * w * np.sqrt(np.e / 2) * np.exp(-(X ** 2 + Y ** 2) / w ** 2)
    assert np.abs(np.diff(h, axis=1)).max() / g.pitch[1] > 1.2 * S
    bound = S * (1 + REPORT_RTOL)
    h2, passes, worst = bl.enforce_slope_bound(h, g, bound, S * (1 - REPORT_RTOL), max_passes=50)
    assert passes > 0 and worst <= bound
    assert np.abs(np.diff(h2, axis=1)).max() / g.pitch[1] <= bound
    assert np.abs(np.diff(h2, axis=0)).max() / g.pitch[0] <= bound
    h_ok = 0.5 * S * X
    h3, passes, _ = bl.enforce_slope_bound(h_ok, g, bound, S)
    assert passes == 0 and np.array_equal(h3, h_ok)


def test_gaussian_bump_table_matches_the_lobe_quantile():
    table = bl._gauss_table()
    q = np.linspace(0.013, 0.987, 37)
    n = table.size
    f = q * (n - 1)
    i = np.minimum(f.astype(int), n - 2)
    w = f - i
    approx = table[i] * (1 - w) + table[i + 1] * w
    # linear interpolation of a smooth quantile on 4097 samples: error << 1e-4 β
    np.testing.assert_allclose(approx, bump_slope_1d(q - 0.5, 1.0, 1.0, "gaussian"), atol=1e-4)
