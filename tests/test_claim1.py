"""Claim 1 against the target's own ray transfer (paper Sec. 3, Appendix A)."""

import numpy as np
import pytest

from passive3d.brdf import mirror
from passive3d.design.basrelief import claim1, mapping_g, powers, shift2
from passive3d.geometry import DisplayGeometry
from passive3d.grid import Grid
from passive3d.optics import matrices as M
from passive3d.optics.paraxial import Rays, sampled_surface, trace_display, trace_target
from passive3d.scene import make_scene, target_surface

D = 35e-3
#: ray-transfer agreement for planes: the sampled layers are quadratics, whose
#: second-order gradients and bilinear slope interpolation are exact, so only
#: round-off remains (positions ~1e-3 m, angles ~1e-2).
PLANE_TOL_X = 1e-12
PLANE_TOL_A = 1e-12


def small_geometry(n=(120, 160), pitch=20e-6):
    return DisplayGeometry(layer_distance=D, slm_shape=n, slm_pitch=pitch, angular_range=0.04)


def plane_scene(c, shape=(100, 120), pitch=20e-6, relief=None):
    g = Grid.centered(shape, pitch)
    depth = np.full(shape, c) if relief is None else c + relief(g)
    return make_scene("plane", depth, g, None, [mirror()], 100e-6)


def plane_display(scene, c, t1):
    """Claim-1 layers for a plane at ``c``, unclipped, ready for tracing."""
    d = claim1(scene, small_geometry(), c=c, t1=t1, clip_outside=False)
    return sampled_surface(d.front.height, d.front.grid), sampled_surface(d.back.height, d.back.grid)


def rays_in_window(n, half, amax, rng):
    x = rng.uniform(-half, half, n)
    y = rng.uniform(-half, half, n)
    ax = rng.uniform(-amax, amax, n)
    ay = rng.uniform(-amax, amax, n)
    return Rays.make(x, y, ax, ay)


@pytest.mark.parametrize("c", [30e-3, 41e-3])
@pytest.mark.parametrize("t1", [(0.0, 0.0), (0.003, -0.002)])
def test_plane_display_transfer_equals_target(c, t1):
    scene = plane_scene(c)
    front, back = plane_display(scene, c, t1)
    rng = np.random.default_rng(1)
    rays = rays_in_window(2000, 0.3e-3, 0.01, rng)
    disp = trace_display(front, back, D, rays)
    tgt = trace_target(target_surface(scene), rays)
    assert disp.out.alive.all() and tgt.out.alive.all()
    # a flat mirror at c: x_out = x + 2 c α, α_out = α (independent closed form)
    assert np.max(np.abs(tgt.out.x - (rays.x + 2 * c * rays.ax))) < PLANE_TOL_X
    assert np.max(np.abs(disp.out.x - tgt.out.x)) < PLANE_TOL_X
    assert np.max(np.abs(disp.out.y - tgt.out.y)) < PLANE_TOL_X
    assert np.max(np.abs(disp.out.ax - tgt.out.ax)) < PLANE_TOL_A
    assert np.max(np.abs(disp.out.ay - tgt.out.ay)) < PLANE_TOL_A


def test_eq35_sign_would_miss_target():
    """ERRATA 1: with t2 = +(c/D) t1 (Eq. 35) the display misses by ~1e-2 rad."""
    c, t1 = 30e-3, 0.01
    p1, p2 = powers(c, D)
    good = M.display(p1, t1, p2, shift2(c, D, t1), D)
    bad = M.display(p1, t1, p2, +(c / D) * t1, D)
    tgt = M.target_plane(c)
    assert np.max(np.abs(good - tgt)) < 1e-15
    assert abs((bad - tgt)[1, 2]) > 1e-2


def test_mapping_matrix_eq32():
    c, t1 = 31e-3, 0.004
    p1, _ = powers(c, D)
    Am = M.mapping(c, p1, t1, D)
    expected = np.array([[c / D, 0, c * t1], [(c - D) / (D * c), D / c, t1], [0, 0, 1]])
    np.testing.assert_allclose(Am, expected, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("c,t1", [(30e-3, (0.0, 0.0)), (40e-3, (0.002, 0.001))])
def test_rays_meeting_at_target_point_meet_on_back_layer(c, t1):
    scene = plane_scene(c)
    front, back = plane_display(scene, c, t1)
    X, Y = 0.12e-3, -0.07e-3
    a = np.linspace(-0.01, 0.01, 21)
    AX, AY = np.meshgrid(a, a)
    # rays that would meet at (X, Y, c) in the target cross z = 0 at X - c α
    rays = Rays.make(X - c * AX.ravel(), Y - c * AY.ravel(), AX.ravel(), AY.ravel())
    tr = trace_display(front, back, D, rays)
    gx, gy = mapping_g(c, D, np.asarray(t1), np.array(X), np.array(Y))  # Eq. 33 inverted
    assert np.max(np.abs(tr.back_x - gx)) < 1e-12
    assert np.max(np.abs(tr.back_y - gy)) < 1e-12


def test_basrelief_residual_order_in_epsilon():
    """The display-target residual of a bas-relief shrinks linearly with its amplitude ε.

    The relief moves outgoing rays by 2·c·ζ' (~1e-4 m here); the display
    reproduces that to within RELIEF_TOL of the effect, and what is left
    scales as ε (first order: the target is hit at c + ζ instead of c, and
    the relief is resampled on the layer grid).
    """
    RELIEF_TOL = 0.02
    c, pitch = 33e-3, 5e-6
    n = int(2.0e-3 / pitch)
    geom = small_geometry(n=(n, n), pitch=pitch)
    rng = np.random.default_rng(7)
    rays = rays_in_window(3000, 0.2e-3, 0.01, rng)

    def relief(eps):
        def f(g):
            X, Y = g.mesh()
            return eps * np.exp(-(X ** 2 + Y ** 2) / (0.3e-3) ** 2)
        return f

    eps_list = np.array([2e-6, 1e-6, 0.5e-6])
    res, effect = [], []
    for eps in eps_list:
        scene = plane_scene(c, shape=(int(1.8e-3 / pitch),) * 2, pitch=pitch, relief=relief(eps))
        d = claim1(scene, geom, c=c, clip_outside=False)
        disp = trace_display(sampled_surface(d.front.height, d.front.grid),
                             sampled_surface(d.back.height, d.back.grid), D, rays)
        tgt = trace_target(target_surface(scene), rays)
        ok = disp.out.alive & tgt.out.alive
        assert ok.mean() > 0.9
        res.append(np.sqrt(np.mean((disp.out.x - tgt.out.x)[ok] ** 2 + (disp.out.y - tgt.out.y)[ok] ** 2)))
        flat_x = rays.x + 2 * c * rays.ax
        flat_y = rays.y + 2 * c * rays.ay
        effect.append(np.sqrt(np.mean((tgt.out.x - flat_x)[ok] ** 2 + (tgt.out.y - flat_y)[ok] ** 2)))
    order = np.polyfit(np.log(eps_list), np.log(res), 1)[0]
    assert 0.9 < order < 1.1, (res, order)
    assert max(r / e for r, e in zip(res, effect)) < RELIEF_TOL, (res, effect)


def test_claim1_powers_signs():
    """Eq. 5: behind the back layer (c > D) the front layer is a positive lens."""
    p1, p2 = powers(40e-3, D)
    assert p1 > 0 and p2 < 0
    p1, p2 = powers(30e-3, D)
    assert p1 < 0 and p2 > 0


def test_fast_back_layer_equals_target_model():
    """The separable numba assembly equals the target model evaluated point by point."""
    from passive3d.brdf import anisotropic, isotropic
    from passive3d.design.basrelief import mapping_f, relief_on_back

    g = Grid.centered((50, 70), 8e-6)
    X, Y = g.mesh()
    depth = 33e-3 + 2e-6 * np.sin(X / 40e-6) * np.cos(Y / 50e-6)
    mats = (np.arange(35).reshape(5, 7) % 3).astype(np.int16)
    scene = make_scene("mix", depth, g, mats, [mirror(), isotropic(0.01), anisotropic(0.02, "y")], 80e-6)
    bg = Grid.centered((64, 90), 8e-6)
    c, t1 = 33e-3, np.array([0.001, -0.002])
    fx, fy = mapping_f(c, D, t1, bg.x, bg.y)
    FX, FY = np.meshgrid(fx, fy)
    ref = target_surface(scene).height(FX, FY) - c
    # equal up to the round-off of z^v - c, a few ulp of the depth
    np.testing.assert_allclose(relief_on_back(scene, fx, fy, c), ref, rtol=0, atol=8 * np.spacing(c))


def test_clipped_continuation_outside_active_window():
    """Outside its window the front lens keeps |slope| <= S_M and stays continuous."""
    from passive3d.design.basrelief import _clipped_parabola_1d

    p, t, S = 40.0, 0.002, 0.02
    u = np.linspace(-3e-3, 3e-3, 6001)
    h = _clipped_parabola_1d(u, p, t, -0.4e-3, 0.3e-3, S)
    s = np.gradient(h, u, edge_order=2)
    du = u[1] - u[0]
    inside = (u >= -0.4e-3) & (u <= 0.3e-3)
    # central differences straddle the kinks (window edges, onset of clipping): skip those samples
    kinks = (-0.4e-3, 0.3e-3, -(S + t) / p, (S - t) / p)
    away = np.all([np.abs(u - k) > 2 * du for k in kinks], axis=0)
    np.testing.assert_allclose(s[inside & away], (-p * u - t)[inside & away], atol=1e-9)
    out = ~inside & away
    np.testing.assert_allclose(s[out], np.clip(-p * u - t, -S, S)[out], atol=1e-9)
    # continuity at the window edges: no step larger than the slope bound times the sampling
    assert np.max(np.abs(np.diff(h))) <= max(S, p * 3e-3 + t) * (u[1] - u[0]) * 1.001


# -- the front window: every cell a ray within the angular range crosses -----------------------

#: a prototype-like display with room around a 2.4 mm plane: S_M = 0.02 (front 2 S_M = 0.04)
WINDOW_S = 0.02


def window_geometry(omega=0.04, n=(240, 320)):
    return DisplayGeometry(layer_distance=D, slm_shape=n, slm_pitch=20e-6, angular_range=omega,
                           slope_bound_override=WINDOW_S)


def in_range_rays(geom, n, rng):
    """Rays over the whole front layer with tangents uniform in ±Ω_M per axis."""
    h, w = geom.layer_size
    om = geom.angular_range
    return Rays.make(rng.uniform(-w / 2, w / 2, n), rng.uniform(-h / 2, h / 2, n),
                     rng.uniform(-om, om, n), rng.uniform(-om, om, n))


def test_rays_through_the_display_leave_as_from_the_target_up_to_the_reach_window():
    """A mirror plane whose lens would pass S_M within c·Ω_M of its footprint.

    Rays that reach the target and leave it within ±Ω_M cross the front
    layer up to c·Ω_M beside the footprint; there the lens must still be
    the lens (the design clips only beyond, at the front SLM's own 2 S_M).
    Traced through the display's two sampled layers they leave as from the
    flat mirror itself (closed form, PLANE_TOL_A); the former window (the
    footprint, clipped at S_M) sends a share of them off by mrad.
    """
    from passive3d.design.basrelief import _clipped_parabola_1d, _outer_sum

    c, t1 = 25e-3, (0.004, -0.002)
    geom = window_geometry()
    scene = plane_scene(c)
    p1, _ = powers(c, D)
    x0, x1, y0, y1 = scene.footprint
    om = geom.angular_range
    # not vacuous: the lens needs more than S_M within the reach, less than S_M on the footprint
    assert abs(p1) * x1 + abs(t1[0]) <= WINDOW_S < abs(p1) * (x1 + c * om) + abs(t1[0]) < 2 * WINDOW_S
    d = claim1(scene, geom, c=c, t1=t1)
    np.testing.assert_allclose(d.active_front, (x0 - c * om, x1 + c * om, y0 - c * om, y1 + c * om))
    rays = in_range_rays(geom, 20000, np.random.default_rng(3))
    tgt = trace_target(target_surface(scene), rays)
    seen = tgt.out.alive & (np.abs(tgt.out.ax) <= om) & (np.abs(tgt.out.ay) <= om)
    assert seen.sum() > 1000
    back = sampled_surface(d.back.height, d.back.grid)
    disp = trace_display(sampled_surface(d.front.height, d.front.grid), back, D, rays)
    # the back layer turns dark beyond the footprint's image: a slope jump, which the
    # sampled layer reads over its two-cell stencil (central differences, then bilinear),
    # so rays meeting the target within two back cells (c/D 2Δ in target coordinates) of
    # its edge are left out (the dark border's own test is below)
    edge = 2 * (c / D) * float(d.back.grid.pitch[1])
    inner = ((tgt.hit_x > x0 + edge) & (tgt.hit_x < x1 - edge)
             & (tgt.hit_y > y0 + edge) & (tgt.hit_y < y1 - edge))
    assert (seen & ~inner).sum() < 0.1 * seen.sum()
    seen_in = seen & inner
    assert disp.out.alive[seen_in].all()
    err = np.hypot(disp.out.ax - tgt.out.ax, disp.out.ay - tgt.out.ay)[seen_in]
    assert err.max() < PLANE_TOL_A
    # every crossing of those rays lies in the front window the slope report measures
    xw0, xw1, yw0, yw1 = d.active_front
    for px, py in ((rays.x, rays.y), (tgt.out.x, tgt.out.y)):
        assert np.all((px[seen] >= xw0 - 1e-12) & (px[seen] <= xw1 + 1e-12)
                      & (py[seen] >= yw0 - 1e-12) & (py[seen] <= yw1 + 1e-12))
    # the former front layer: the footprint as window, slopes clipped to S_M outside it
    g = d.front.grid
    former = _outer_sum(_clipped_parabola_1d(g.y, p1, t1[1], y0, y1, WINDOW_S),
                        _clipped_parabola_1d(g.x, p1, t1[0], x0, x1, WINDOW_S))
    old = trace_display(sampled_surface(former, g), back, D, rays)
    err_old = np.hypot(old.out.ax - tgt.out.ax, old.out.ay - tgt.out.ay)[seen]
    assert (err_old > 1e-3).mean() > 0.01 and err_old.max() > 3e-3


@pytest.mark.parametrize("c, t1", [(25e-3, (0.004, -0.002)), (40e-3, (0.0, 0.0))])
def test_display_is_dark_where_the_target_has_nothing(c, t1):
    """Beyond its footprint the target sends no light; the display must not either.

    Light in ±Ω_M/2 per axis over the whole front layer, a view cone of
    ±Ω_M/2: brute force through the analytic mirror plane and through the
    display's two sampled layers. The rays the display sends into the view
    cone are the target's (they hit its footprint) within 2 %, while the
    display whose back layer continues the border (``dark_outside=False``)
    sends 3-5x as many (rays that miss the target, reflected by the
    continued mirror). Depths below and beyond D = 35 mm, so the mirror
    parabola's edge slope takes both signs.

    Why it works, and where it stops: beyond the window the back slope
    differs by Δ from the continued mirror's, which turns a ray by 2Δ; its
    exit crosses the lens 2ΔD away, whose slope gives back 2Δ p1 D, so the
    ray leaves turned by 2Δ D/c. It leaves the view cone when that exceeds
    the cone's width Ω_M; Δ = 0.9 S_M + |edge slope|, so at the weakest edge
    2Δ D/c = 0.077 (25 mm) and 0.038 (40 mm) against Ω_M = 0.04. At 60 mm it
    is 0.033 and 1 % of the missing rays stay lit (a limit of two bounded
    layers, not of the rule).
    """
    geom = window_geometry()
    scene = plane_scene(c)
    half = geom.angular_range / 2
    h, w = geom.layer_size
    rng = np.random.default_rng(5)
    n = 100_000
    rays = Rays.make(rng.uniform(-w / 2, w / 2, n), rng.uniform(-h / 2, h / 2, n),
                     rng.uniform(-half, half, n), rng.uniform(-half, half, n))

    def in_cone(out):
        return out.alive & (np.abs(out.ax) <= half) & (np.abs(out.ay) <= half)

    tgt = in_cone(trace_target(target_surface(scene), rays).out)
    assert tgt.sum() > 5000
    counts = {}
    for dark in (True, False):
        d = claim1(scene, geom, c=c, t1=t1, dark_outside=dark)
        out = trace_display(sampled_surface(d.front.height, d.front.grid),
                            sampled_surface(d.back.height, d.back.grid), D, rays).out
        counts[dark] = in_cone(out).sum()
    assert abs(counts[True] / tgt.sum() - 1.0) < 0.02
    assert counts[False] > 3 * tgt.sum()


def test_slope_report_measures_the_lens_where_rays_cross_it():
    """A lens within S_M on the footprint but beyond 2 S_M within c·Ω_M of it is infeasible.

    Ω_M = 0.2 (c·Ω_M = 5 mm beside a 2.4 mm plane): the back layer needs
    |p1| W/2 + (c/D)|t1| <= S_M and passes; the front needs
    |p1| (W/2 + c Ω_M) + |t1| > 2 S_M there (closed form of Eq. 3's slope).
    """
    from passive3d.design.feasibility import slope_report

    c, t1 = 25e-3, (0.004, 0.0)
    geom = window_geometry(omega=0.2, n=(700, 700))
    scene = plane_scene(c)
    p1, _ = powers(c, D)
    x1 = scene.footprint[1]
    need = abs(p1) * (x1 + c * 0.2) + t1[0]
    assert abs(p1) * x1 + (c / D) * t1[0] <= WINDOW_S and need > 2 * WINDOW_S
    rep = slope_report(claim1(scene, geom, c=c, t1=t1))
    assert rep.back.ok and not rep.front.ok and not rep.feasible
    assert rep.front.x.bound == 2 * WINDOW_S
    # the worst slope is the lens's near the edge of the reach window: beyond it the slope is
    # clipped to 2 S_M, so the edge cells' central differences straddle that kink; the first
    # cell whose stencil lies inside is within two cells of the edge
    assert need - abs(p1) * 2 * 20e-6 <= rep.front.x.max_abs <= need


# -- the back layer's micro-bumps on the SLM cells ---------------------------------------------

#: Brightness of the display's glossy plane against its target by brute-force Monte Carlo
#: (400 000 rays, binomial noise ~0.3 %): the folded layout with its kinks restored at the
#: default gain measures 0.992 at 10.6 cells per dot (gain 0: 1.127, gain 1: 0.875),
#: Eq. (7)'s parabola 1.43.
LOBE_MC_TOL = 0.03


def _mc_mirror_value(design, n, seed):
    """Mean image value at the mirror pair (light (0, 0.008), 1 deg disc and pupil): target and display.

    Rays aimed at points uniform over the inner footprint, incident directions
    uniform over the light's disc; the share whose exit tangent lies in the
    camera's pupil (independent of the renderer's estimators).
    """
    scene = design.scene
    rng = np.random.default_rng(seed)
    r = np.tan(np.radians(0.5))
    x0, x1, y0, y1 = scene.footprint
    hx = rng.uniform(0.6 * x0, 0.6 * x1, n)
    hy = rng.uniform(0.6 * y0, 0.6 * y1, n)
    rho, th = r * np.sqrt(rng.uniform(0, 1, n)), rng.uniform(0, 2 * np.pi, n)
    l = np.array([0.0, 0.008])
    ax, ay = -(l[0] + rho * np.cos(th)), -(l[1] + rho * np.sin(th))
    c = design.base_depth
    rays = Rays.make(hx - c * ax, hy - c * ay, ax, ay)
    tgt = trace_target(target_surface(scene), rays).out
    disp = trace_display(sampled_surface(design.front.height, design.front.grid),
                         sampled_surface(design.back.height, design.back.grid), D, rays).out
    return [float(np.mean(o.alive & (np.hypot(o.ax + l[0], o.ay + l[1]) < r))) for o in (tgt, disp)]


def test_folded_bumps_on_cells_keep_the_lobe_brightness():
    """A glossy plane (β = 0.007, 80 um dots) on 8 um cells: rays through the display's sampled
    layers reach the camera as often as from the target's analytic bumps (Monte Carlo); the
    target's value is the closed form π r²/(16 β²) of a uniform lobe; Eq. (7)'s parabola on the
    same cells is 40 % too bright (its slope jumps at the dot edges are smeared by the cells)."""
    from passive3d.brdf import isotropic
    from passive3d.geometry import prototype

    beta, dot, c = 0.007, 80e-6, 33e-3
    g = Grid.centered((240, 240), 10e-6)
    scene = make_scene("glossy", np.full(g.shape, c), g, None, [isotropic(beta)], dot)
    geom = prototype(slm_shape=(400, 400))
    folded = claim1(scene, geom)
    parabola = claim1(scene, geom, bump_profile="parabola")
    assert folded.bump_profile == "folded" and parabola.bump_profile == "parabola"
    r = np.tan(np.radians(0.5))
    tf, vf = _mc_mirror_value(folded, 400_000, 5)
    tp, vp = _mc_mirror_value(parabola, 400_000, 5)
    # the light and pupil discs (radius r) reach past the reflected lobe's rim (±2β): 2.5 % lost there
    assert tf == pytest.approx(np.pi * r * r / (16 * beta ** 2), rel=0.04)
    assert abs(vf / tf - 1) < LOBE_MC_TOL, vf / tf
    assert vp / tp > 1.25, vp / tp
