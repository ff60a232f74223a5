"""Physics tests of the Algorithm 1 back layer (Sec. 4.2, Eqs. 14-17)."""

import numpy as np
import pytest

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
    # away from the footprint's top and bottom edges, where the darkened band
    # beyond it (dark_outside) meets the flank and its curl spreads a few cells
    rows = np.abs(back.map_y) < scene.footprint[3] - 0.5e-3
    core = clear_out & (lo > 2 * geo.angular_range) & rows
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


# --- the display's folded bump profile ------------------------------------

from dataclasses import replace  # noqa: E402

from scipy.stats import truncnorm  # noqa: E402

from passive3d.brdf import display_bump_height_1d, display_bump_slope_1d  # noqa: E402
from passive3d.design.core import Layer  # noqa: E402
from passive3d.render import kernels as rk  # noqa: E402
from passive3d.render.surfaces import display_arrays, target_arrays  # noqa: E402

#: Samples across one dot for the slope distribution of a 1D profile.
PROFILE_SAMPLES = 200_000


def test_folded_bump_has_the_lobe_of_eq7_and_a_continuous_slope():
    dot = 0.1e-3
    u = (np.arange(PROFILE_SAMPLES) + 0.5) / PROFILE_SAMPLES * dot - dot / 2
    q = np.linspace(0.01, 0.99, 99)
    for beta in (0.2, 0.05):
        s = display_bump_slope_1d(u, beta, dot, "uniform")
        # uniform lobe of half-width β (Eq. 6/7): quantiles 2q - 1, to one sample
        np.testing.assert_allclose(np.quantile(s, q), beta * (2 * q - 1), atol=4 * beta / PROFILE_SAMPLES)
        # continuous: neighbouring samples differ by |ds/du| du = 4 β / N at most
        assert np.max(np.abs(np.diff(s))) <= 4 * beta / PROFILE_SAMPLES * (1 + 1e-9)
        # 0 at the dot edges: dots join without a slope jump, whatever their lobe
        edge = display_bump_slope_1d(np.array([-dot / 2, dot / 2]), beta, dot, "uniform")
        np.testing.assert_allclose(edge, 0.0, atol=1e-15)
    # the Gaussian lobe (σ = β/2 truncated at ±β) against scipy's truncated normal
    beta = 0.08
    s = display_bump_slope_1d(u, beta, dot, "gaussian")
    np.testing.assert_allclose(np.quantile(s, q), truncnorm.ppf(q, -2, 2, scale=beta / 2), atol=2e-4 * beta)


def test_folded_bump_height_integrates_its_slope_and_is_zero_at_the_dot_edges():
    dot = 0.1e-3
    u = np.linspace(-dot / 2, dot / 2, 4001)
    for lobe, beta in (("uniform", 0.2), ("gaussian", 0.1)):
        h = display_bump_height_1d(u, beta, dot, lobe)
        s = display_bump_slope_1d(u, beta, dot, lobe)
        assert abs(h[0]) < 1e-6 * beta * dot and abs(h[-1]) < 1e-6 * beta * dot
        # the central difference of a piecewise quadratic is its slope at the midpoint
        mid = 0.5 * (s[1:] + s[:-1])
        np.testing.assert_allclose(np.diff(h) / np.diff(u), mid, atol=2e-3 * beta)
    # the uniform profile's peak height: ∫ of a triangle wave of amplitude β over half a dot
    np.testing.assert_allclose(display_bump_height_1d(np.array([0.0]), 0.2, dot, "uniform"), 0.2 * dot / 4)


def _synthetic_10um(omega=0.2):
    """An 8 mm synthetic-like layer (D = 2 cm, S_M = 0.25) on 10 um cells."""
    return DisplayGeometry(layer_distance=20e-3, slm_shape=(800, 800), slm_pitch=10e-6,
                           angular_range=omega, slope_bound_override=0.25)


def _with_back(d, **options):
    """Design ``d`` with its back layer rebuilt by :func:`design_back_layer` with ``options``."""
    back = bl.design_back_layer(d.scene, d.geometry, d.front.height, d.front.grid, **options)
    return replace(d, back=Layer(back.height, back.grid))


def _in_range_exit_density(d, edges, omega, n=400_000, seed=0):
    """Fraction of vertical rays over the central 1 x 1 mm leaving the display with their y tangent
    within ±``omega``, binned by their x tangent."""
    rng = np.random.default_rng(seed)
    x = (rng.random(n) - 0.5) * 1e-3
    y = (rng.random(n) - 0.5) * 1e-3
    z0 = np.zeros(n)
    _, _, ax, ay, alive = rk.trace_display_many(x, y, z0, z0, *display_arrays(d).args())
    return np.histogram(ax[alive & (np.abs(ay) <= omega)], edges)[0] / n


def test_folded_bumps_keep_a_matte_lobe_uniform_on_the_slm_cells():
    # a matte plane at 15 mm (β = Ω_M = 0.2, the Sec. 6.1 'Lambertian' lobe) on
    # 10 um cells: a dot's image on the back layer spans 13 cells. The layer
    # is wide enough for every in-range ray (exits within 0.5 + 15 x 0.2 mm).
    Om = 0.2
    geo = _synthetic_10um(Om)
    grid = Grid.centered((120, 120), 0.05e-3)
    scene = make_scene("matte-plane", np.full(grid.shape, 15e-3), grid, None, (isotropic(0.2),), 0.1e-3)
    edges = np.linspace(-Om, Om, 9)
    # the target's lobe (Eq. 6/7): exit tangents 2ζ' uniform over ±2β = ±0.4 on
    # each axis, so half the rays have |α_y| <= Ω_M and each x bin holds (0.05/0.8) of those
    exact = 0.5 * np.diff(edges) / 0.8
    d = algorithm1(scene, geo, front_shape=(40, 40))
    folded = _in_range_exit_density(d, edges, Om) / exact
    parabola = _in_range_exit_density(_with_back(d, fold_bumps=False), edges, Om) / exact
    # folded: the in-range lobe within 20 % of the target's in every bin (measured
    # 4-17 %: the restored lobe edges draw a little light from the middle, see
    # the next test); Eq. (7)'s parabola copied as is: its smeared dot edges
    # narrow the lobe and concentrate it, 1.4-1.6x too bright across the range
    np.testing.assert_allclose(folded, 1.0, atol=0.2)
    assert parabola.min() > 1.3


@pytest.mark.parametrize("lobe", ["uniform", "gaussian"])
def test_restored_kinks_keep_the_lobe_edges_on_the_slm_cells(lobe):
    # a glossy plane at 15 mm (β = 0.05: the whole lobe, exit tangents within
    # ±0.1, is in range) on 10 um cells, 13 per dot's image. The renderer reads
    # central differences of the heights, which smooth the folded profile's
    # kinks (the lobe's extremes) by half a cell's slope change. The target's
    # own lobe, traced through its Eq. (7) bumps, is the reference.
    geo = _synthetic_10um(0.2)
    grid = Grid.centered((120, 120), 0.05e-3)
    scene = make_scene("glossy-plane", np.full(grid.shape, 15e-3), grid, None,
                       (isotropic(0.05, lobe=lobe),), 0.1e-3)
    d = algorithm1(scene, geo, front_shape=(40, 40))
    rng = np.random.default_rng(0)
    n = 400_000
    x = (rng.random(n) - 0.5) * 1e-3
    y = (rng.random(n) - 0.5) * 1e-3
    z0 = np.zeros(n)
    *_, tax, _, hit = rk.trace_target_many(x, y, z0, z0, *target_arrays(scene).args())
    assert hit.all()
    probs = [0.9, 0.99]
    target = np.quantile(np.abs(tax), probs)

    def quantiles(design):
        *_, ax, _, alive = rk.trace_display_many(x, y, z0, z0, *display_arrays(design).args())
        assert alive.all()
        return np.quantile(np.abs(ax), probs) / target

    restored = quantiles(_with_back(d, restore_peaks=1.0))
    plain = quantiles(_with_back(d, restore_peaks=0.0))
    default = quantiles(d)
    # restored in full: the lobe reaches its edge (measured: uniform 0.96-0.99 of the
    # target's 90th/99th percentiles, Gaussian 1.06/0.93); smoothed as is the
    # lobe loses its outer part (uniform 0.86/0.83, Gaussian 0.81/0.69)
    np.testing.assert_allclose(restored, 1.0, atol=0.1)
    assert plain[1] < 0.88
    # the default gain 1/2 (Claim 1's; a full restoration widens the lobe in wave optics,
    # docs/wave-display.md) restores half of it: its lobe edge lies between the two
    # (uniform 0.92/0.90)
    assert plain[1] < default[1] < restored[1]


def test_display_is_dark_where_the_target_has_nothing():
    # a 3 mm matte plane at 15 mm on an 8 mm layer: camera rays within the
    # range whose target ray misses the footprint see nothing in the target
    Om = 0.2
    geo = _synthetic_10um(Om)
    grid = Grid.centered((60, 60), 0.05e-3)
    scene = make_scene("small-plane", np.full(grid.shape, 15e-3), grid, None, (isotropic(0.2),), 0.1e-3)
    d = algorithm1(scene, geo, front_shape=(40, 40))
    assert d.params["back"]["dark_outside"]
    continued = _with_back(d, dark_outside=False)
    rng = np.random.default_rng(0)
    n = 200_000
    x, y = (rng.random(n) - 0.5) * 6e-3, (rng.random(n) - 0.5) * 1e-3
    ax, ay = (rng.random(n) - 0.5) * 2 * Om, (rng.random(n) - 0.5) * 2 * Om
    *_, tlx, tly, hit = rk.trace_target_many(x, y, -ax, -ay, *target_arrays(scene).args())
    assert 0.5 < np.mean(~hit) < 0.9

    def in_range(design):
        *_, lx, ly, alive = rk.trace_display_many(x, y, -ax, -ay, *display_arrays(design).args())
        return alive & (np.abs(lx) <= Om) & (np.abs(ly) <= Om)

    dark, cont = in_range(d), in_range(continued)
    # darkened: no ray that misses the target leaves in range (S_M = 0.25 > Ω_M);
    # continued: the border's matte lobe shows there (measured 14 %)
    assert dark[~hit].mean() < 0.005
    assert cont[~hit].mean() > 0.08
    # where the target is hit both show it alike: the in-range fraction of the
    # target's own rays (0.247) to within the lobe's sampling (measured 0.269)
    target = (np.abs(tlx) <= Om) & (np.abs(tly) <= Om)
    assert abs(dark[hit].mean() - cont[hit].mean()) < 0.01
    assert abs(dark[hit].mean() - target[hit].mean()) < 0.035
