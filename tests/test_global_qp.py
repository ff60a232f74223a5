"""Physics tests of the Algorithm 1 front-layer QP (Sec. 4.1, Eqs. 11-13, 18)."""

import numpy as np
import pytest

from passive3d.brdf import isotropic, mirror
from passive3d.design import qp as q
from passive3d.design.algorithm1 import algorithm1
from passive3d.design.basrelief import claim1, powers
from passive3d.errors import FeasibilityError
from passive3d.geometry import DisplayGeometry
from passive3d.grid import Grid
from passive3d.optics.paraxial import Rays, sampled_surface, trace_display, trace_target
from passive3d.scene import make_scene, target_surface

#: ADMM stops at relative residual 1e-5; measured objective agreement with the
#: interior-point reference is ~3e-5; the issue's requirement is 1e-4.
OBJECTIVE_RTOL = 1e-4
#: Powers recovered from second differences, relative (solver tolerance).
POWER_RTOL = 1e-3
#: Slope-constraint excess accepted from a first-order solver (slope units).
SLOPE_SLACK = q.FEASIBLE_SLACK


def small_geometry(**kw):
    base = dict(layer_distance=20e-3, slm_shape=(160, 160), slm_pitch=50e-6,
                angular_range=0.1, slope_bound_override=0.3)
    base.update(kw)
    return DisplayGeometry(**base)


def plane_scene(c, size=8e-3, dot=0.2e-3, brdf=None):
    grid = Grid.centered((int(size / dot) * 2,) * 2, dot / 2)
    return make_scene("plane", np.full(grid.shape, c), grid, None, (brdf or mirror(),), dot)


def step_scene(near, far, size=6e-3, dot=0.2e-3, ramp=1e-3, beta=0.05):
    grid = Grid.centered((int(size / dot) * 2,) * 2, dot / 2)
    X, _ = grid.mesh()
    t = np.clip((X + ramp / 2) / ramp, 0, 1)
    depth = near + (far - near) * t * t * (3 - 2 * t)
    return make_scene("step", depth, grid, None, (isotropic(beta),), dot)


def test_single_target_neighbourhood_is_its_ray_footprint():
    # one target point at depth z covers exactly the nodes within z*Ω_M per axis
    grid = Grid.centered((41, 41), 0.1e-3)
    mask = np.zeros(grid.shape, bool)
    mask[20, 20] = True
    z = 15e-3
    depth = np.full(grid.shape, z)
    count, psum = q.neighbourhood_weights(grid, mask, depth, 20e-3, 0.1)
    half = int(np.floor(z * 0.1 / 0.1e-3 + 1e-9))  # 15 nodes each way
    assert count.sum() == (2 * half + 1) ** 2
    assert count[20, 20 + half] == 1 and count[20, 20 + half + 1] == 0
    np.testing.assert_allclose(psum[count > 0], (z - 20e-3) / (20e-3 * z))  # Eq. (11)


def test_plane_covering_layer_gives_the_exact_claim1_power():
    geo = small_geometry()
    c = 16e-3
    scene = plane_scene(c, size=geo.layer_size[0] + 1e-3)
    prob = q.build_problem(scene, geo, q.front_grid_for(geo, scene, (40, 40)))
    sol = q.solve_admm(prob, tol=1e-7, max_iter=20000)
    dy, dx = prob.grid.pitch
    z = sol.height
    zxx = (z[:, 2:] - 2 * z[:, 1:-1] + z[:, :-2]) / dx ** 2
    zyy = (z[2:, :] - 2 * z[1:-1, :] + z[:-2, :]) / dy ** 2
    zxy = (z[1:, 1:] - z[1:, :-1] - z[:-1, 1:] + z[:-1, :-1]) / (dx * dy)
    p1 = powers(c, geo.layer_distance)[0]
    np.testing.assert_allclose(zxx, -p1, rtol=POWER_RTOL)
    np.testing.assert_allclose(zyy, -p1, rtol=POWER_RTOL)
    assert np.max(np.abs(zxy)) < POWER_RTOL * abs(p1)


def test_one_power_per_axis_gives_the_astigmatic_lens_it_asks_for():
    # P^x != P^y, both constant: z = -(P^x x^2 + P^y y^2)/2 meets the target
    # exactly (zero cost, no mixed term), so every solver must return it
    import dataclasses

    geo = small_geometry()
    c = 16e-3
    scene = plane_scene(c, size=geo.layer_size[0] + 1e-3)
    iso = q.build_problem(scene, geo, q.front_grid_for(geo, scene, (40, 40)))
    px, py = powers(c, geo.layer_distance)[0], powers(13e-3, geo.layer_distance)[0]
    prob = dataclasses.replace(iso, power=np.full(iso.shape, px), power_y=np.full(iso.shape, py))
    dy, dx = prob.grid.pitch
    sols = [q.solve_admm(prob, tol=1e-7, max_iter=20000)]
    try:
        import piqp  # noqa: F401
        sols.append(q.solve_piqp(prob))
    except ImportError:
        pass
    for sol in sols:
        z = sol.height
        zxx = (z[:, 2:] - 2 * z[:, 1:-1] + z[:, :-2]) / dx ** 2
        zyy = (z[2:, :] - 2 * z[1:-1, :] + z[:-2, :]) / dy ** 2
        zxy = (z[1:, 1:] - z[1:, :-1] - z[:-1, 1:] + z[:-1, :-1]) / (dx * dy)
        np.testing.assert_allclose(zxx, -px, rtol=POWER_RTOL)
        np.testing.assert_allclose(zyy, -py, rtol=POWER_RTOL)
        assert np.max(np.abs(zxy)) < POWER_RTOL * abs(px)
        # and the objective knows the per-axis targets: zero at that lens
        assert q.objective(prob, z) < 1e-6 * q.objective(iso, z)


def test_admm_matches_piqp_on_a_step_with_binding_constraints():
    pytest.importorskip("piqp")
    # a glossy plane at 14 mm: its lens needs slopes ~0.086 at the layer edge, but
    # Eq. (18) with bumps ±0.05 leaves |s1| <= 0.07 - 0.7*0.05 = 0.035: binding, feasible
    geo = small_geometry(slope_bound_override=0.07)
    scene = plane_scene(14e-3, size=7e-3, brdf=isotropic(0.05))
    prob = q.build_problem(scene, geo, q.front_grid_for(geo, scene, (36, 36)))
    ref = q.solve_piqp(prob, soft=False)
    fast = q.solve_admm(prob, soft=False)
    assert ref.converged and fast.converged
    assert abs(fast.objective - ref.objective) <= OBJECTIVE_RTOL * ref.objective
    # the constraints do bind: the unconstrained optimum is strictly better
    free = q.build_problem(scene, small_geometry(slope_bound_override=1.0),  # the largest physical bound
                           q.front_grid_for(geo, scene, (36, 36)))
    assert q.solve_piqp(free).objective < 0.99 * ref.objective
    for sol in (ref, fast):
        assert sol.front_violation <= SLOPE_SLACK
        assert sol.back_violation <= SLOPE_SLACK


def test_warm_start_converges_faster():
    geo = small_geometry()
    scene = step_scene(15e-3, 20e-3)
    prob = q.build_problem(scene, geo, q.front_grid_for(geo, scene, (36, 36)))
    cold = q.solve_admm(prob)
    warm = q.solve_admm(prob, warm=cold)
    assert warm.iterations < cold.iterations
    assert abs(warm.objective - cold.objective) <= OBJECTIVE_RTOL * cold.objective


def test_infeasible_bounds_fall_back_to_softened_eq18_and_say_where():
    # S_M below the bump slopes z*beta/D: Eq. (13) and Eq. (18) cannot both hold
    geo = small_geometry(slope_bound_override=0.01)
    scene = step_scene(15e-3, 19e-3, beta=0.1)
    prob = q.build_problem(scene, geo, q.front_grid_for(geo, scene, (30, 30)))
    ex, ey = prob.empty_edges()
    assert ex.any() and ey.any()
    with pytest.raises(FeasibilityError):
        q.solve_admm(prob, soft=False)
    sol = q.solve(prob)
    assert sol.soft
    rep = sol.report()
    assert rep["fallback_softened_eq18"] and rep["edges_violating_eq18"] > 0
    assert rep["worst_eq18_edge"] is not None
    assert sol.front_violation <= SLOPE_SLACK  # Eq. (13) stays hard
    # every empty edge is necessarily violated
    assert np.all(sol.back_violation_x[ex] > 0)


def test_soft_admm_matches_soft_piqp():
    pytest.importorskip("piqp")
    geo = small_geometry(slope_bound_override=0.01)
    scene = step_scene(15e-3, 19e-3, beta=0.1)
    prob = q.build_problem(scene, geo, q.front_grid_for(geo, scene, (24, 24)))
    a = q.solve_admm(prob, soft=True, tol=1e-6, max_iter=20000)
    b = q.solve_piqp(prob, soft=True)
    assert abs(a.objective - b.objective) <= 10 * OBJECTIVE_RTOL * b.objective


def _trace_grid(window, n=9, alpha=0.05):
    x0, x1, y0, y1 = window
    xs = np.linspace(x0, x1, n + 2)[1:-1]
    ys = np.linspace(y0, y1, n + 2)[1:-1]
    al = np.linspace(-alpha, alpha, 3)
    X, Y, AX, AY = np.meshgrid(xs, ys, al, al, indexing="ij")
    return Rays.make(X.ravel(), Y.ravel(), AX.ravel(), AY.ravel())


def test_bas_relief_algorithm1_reduces_to_claim1():
    # a thin relief around c: Algorithm 1's display has Claim 1's ray transfer
    geo = small_geometry(slope_bound_override=1.0)
    c = 17e-3
    grid = Grid.centered((60, 60), 0.1e-3)
    X, Y = grid.mesh()
    relief = 2e-6 * np.cos(2 * np.pi * X / 3e-3) * np.cos(2 * np.pi * Y / 3e-3)
    scene = make_scene("relief", c + relief, grid, None, (mirror(),), 0.2e-3)
    d1 = algorithm1(scene, geo, front_shape=(40, 40))
    d0 = claim1(scene, geo, c=c)
    p1 = powers(c, geo.layer_distance)[0]
    z = d1.front.height
    dx = d1.front.grid.pitch[1]
    zxx = (z[20, 2:] - 2 * z[20, 1:-1] + z[20, :-2]) / dx ** 2
    # the relief's depth excursion changes p1 by ~2e-6/c relative
    np.testing.assert_allclose(zxx[10:-10], -p1, rtol=1e-3)
    rays = _trace_grid((-1.5e-3, 1.5e-3, -1.5e-3, 1.5e-3), alpha=0.03)
    out = []
    for d in (d0, d1):
        tr = trace_display(sampled_surface(d.front.height, d.front.grid),
                           sampled_surface(d.back.height, d.back.grid), geo.layer_distance, rays)
        out.append(tr.out)
    tgt = trace_target(target_surface(scene), rays).out
    # both displays reproduce the target to sub-cell accuracy (slopes are
    # interpolated bilinearly on the 50 um SLM grid), and agree with each other
    pos_tol = 0.2 * geo.slm_pitch
    ang_tol = 2e-3
    for o in out:
        assert np.max(np.abs(o.ax - tgt.ax)) < ang_tol
        assert np.max(np.abs(o.x - tgt.x)) < pos_tol
    assert np.max(np.abs(out[0].ax - out[1].ax)) < ang_tol
    assert np.max(np.abs(out[0].x - out[1].x)) < pos_tol


def test_invisible_facets_do_not_constrain_eq18():
    # a tilted plane whose slope g with bumps ±β lies partly beyond Ω_M: only
    # its visible facets [g-β, Ω_M] enter Eq. (18); beyond Ω_M + β nothing does
    geo = small_geometry(angular_range=0.1, slope_bound_override=0.3)
    D, S = geo.layer_distance, geo.slope_bound
    grid = Grid.centered((60, 60), 0.1e-3)
    X, _ = grid.mesh()
    for g, beta in ((0.08, 0.05), (0.2, 0.05)):
        depth = 17e-3 + g * X
        scene = make_scene("tilt", depth, grid, None, (isotropic(beta),), 0.2e-3)
        prob = q.build_problem(scene, geo, q.front_grid_for(geo, scene, (40, 40)))
        Xf, Yf = prob.grid.mesh()
        xe = 0.5 * (Xf[:, 1:] + Xf[:, :-1])
        interior = (np.abs(xe) < 2.0e-3) & (np.abs(0.5 * (Yf[:, 1:] + Yf[:, :-1])) < 2.0e-3)
        lo, hi = prob.back_lo_x[interior], prob.back_hi_x[interior]
        z = 17e-3 + g * xe[interior]
        if g + beta <= geo.angular_range or g - beta < geo.angular_range:
            # visible facets span [g - β, min(g + β, Ω_M)] (Fig. 5b), over a cell of depths
            zmax = z + g * 0.05e-3 + 1e-9
            np.testing.assert_allclose(lo, np.minimum(g + beta, 0.1) * z / D - S,
                                       atol=0.1 * 0.1e-3 / D + (zmax - z).max() * 0.1 / D)
        if g - beta > geo.angular_range:
            assert np.all(np.isinf(lo)) and np.all(np.isinf(hi))


def test_coarse_to_fine_start_reaches_the_same_optimum():
    geo = small_geometry()
    scene = step_scene(14e-3, 18e-3)
    plain = algorithm1(scene, geo, front_shape=(40, 40), coarse_to_fine=False)
    c2f = algorithm1(scene, geo, front_shape=(40, 40), coarse_to_fine=True, coarsest=10)
    # 10x10 -> 20x20 -> 40x40, the last one the problem itself
    assert [lv["shape"] for lv in c2f.params["front_levels"]] == [[10, 10], [20, 20], [40, 40]]
    assert "front_levels" not in plain.params
    prob = q.build_problem(scene, geo, q.front_grid_for(geo, scene, (40, 40)))
    # a given warm start (the previous frame) replaces the ladder
    cold, _ = q.solve_coarse_to_fine(scene, geo, prob, coarsest=10)
    again, levels = q.solve_coarse_to_fine(scene, geo, prob, coarsest=10, warm=cold)
    assert len(levels) == 1 and again.iterations < cold.iterations
    ref = q.solve_piqp(prob)
    for d in (plain, c2f):
        rep = d.params["front"]
        assert abs(rep["objective"] - ref.objective) <= OBJECTIVE_RTOL * abs(ref.objective)
        assert rep["front_slope_excess_eq13"] <= SLOPE_SLACK


def test_shared_scene_facets_build_the_same_problem():
    # the coarse-to-fine ladder builds every level from one scene_facets():
    # each level's QP must be the one built from the scene alone, exactly
    geo = small_geometry()
    scene = step_scene(14e-3, 18e-3)
    facets = q.scene_facets(scene, geo.angular_range)
    for shape in ((10, 10), (40, 40)):
        grid = q.front_grid_for(geo, scene, shape)
        a = q.build_problem(scene, geo, grid, facets=facets)
        b = q.build_problem(scene, geo, grid)
        for name in ("weight", "power", "back_lo_x", "back_hi_x", "back_lo_y", "back_hi_y"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_cg_polish_is_kept_only_where_no_constraint_binds():
    pytest.importorskip("piqp")
    # binding Eq. (18) (the glossy plane of the PIQP test): the unconstrained
    # step leaves the feasible set, so the ADMM solution must stand
    geo = small_geometry(slope_bound_override=0.07)
    scene = plane_scene(14e-3, size=7e-3, brdf=isotropic(0.05))
    prob = q.build_problem(scene, geo, q.front_grid_for(geo, scene, (36, 36)))
    raw = q.solve_admm(prob, soft=False, polish=False)
    assert q.polish_unconstrained(prob, raw.height) is None
    assert q.solve_admm(prob, soft=False).solver == "admm-dct"
    # nothing binds (wide slope budget): the polish lands on the exact optimum
    geo = small_geometry()
    scene = step_scene(15e-3, 20e-3)
    prob = q.build_problem(scene, geo, q.front_grid_for(geo, scene, (36, 36)))
    ref = q.solve_piqp(prob)
    raw = q.solve_admm(prob, polish=False)
    pol = q.solve_admm(prob)
    assert pol.solver == "admm-dct+cg"
    assert pol.objective <= raw.objective
    assert abs(pol.objective - ref.objective) <= 0.1 * OBJECTIVE_RTOL * abs(ref.objective)
    assert pol.front_violation <= SLOPE_SLACK and pol.back_violation <= SLOPE_SLACK


def test_algorithm1_front_window_holds_every_crossing_of_rays_that_reach_the_target():
    """Rays within ±Ω_M that meet the target cross z = 0 up to z_max Ω_M beside its footprint.

    Algorithm 1's front layer is designed there (the neighbourhoods of Eq. 12
    reach that far), so its slope report must measure it there: every entry
    and exit crossing of the rays that reach the footprint and leave within
    the range lies in ``active_front``, some of them beyond the footprint
    (the window is not the footprint), and the report's front statistics cover it.
    """
    from passive3d.design.feasibility import reach_window, slope_report

    geo = small_geometry()
    scene = step_scene(15e-3, 19e-3)
    d = algorithm1(scene, geo, front_shape=(40, 40))
    om = geo.angular_range
    np.testing.assert_allclose(d.active_front, np.clip(reach_window(scene.footprint, scene.depth_range[1], om),
                                                       -geo.layer_size[1] / 2, geo.layer_size[1] / 2))
    rng = np.random.default_rng(7)
    h, w = geo.layer_size
    n = 40000
    rays = Rays.make(rng.uniform(-w / 2, w / 2, n), rng.uniform(-h / 2, h / 2, n),
                     rng.uniform(-om, om, n), rng.uniform(-om, om, n))
    tgt = trace_target(target_surface(scene), rays)
    # (a ray leaving beyond the front layer's edge has no cell to cross)
    seen = (tgt.out.alive & (np.abs(tgt.out.ax) <= om) & (np.abs(tgt.out.ay) <= om)
            & (np.abs(tgt.out.x) <= w / 2) & (np.abs(tgt.out.y) <= h / 2))
    assert seen.sum() > 1000
    x0, x1, y0, y1 = d.active_front
    fx0, fx1, fy0, fy1 = scene.footprint
    beyond = np.zeros(n, bool)
    for px, py in ((rays.x, rays.y), (tgt.out.x, tgt.out.y)):
        assert np.all((px[seen] >= x0 - 1e-12) & (px[seen] <= x1 + 1e-12)
                      & (py[seen] >= y0 - 1e-12) & (py[seen] <= y1 + 1e-12))
        beyond |= seen & ((px < fx0) | (px > fx1) | (py < fy0) | (py > fy1))
    assert beyond.sum() > 0.05 * seen.sum()
    rep = slope_report(d)
    assert rep.front.x.bound == geo.front_slope_bound and rep.front.ok
