"""Renderer physics: analytic cases, reciprocity, energy, convergence, target vs display."""

from __future__ import annotations

import math

import numpy as np
import pytest
from render_refs import check_reference

from passive3d.brdf import isotropic, mirror
from passive3d.design.basrelief import claim1
from passive3d.errors import ConfigError
from passive3d.grid import Grid
from passive3d.lightfield import Lightfield
from passive3d.metrics import rel_l1
from passive3d.optics.paraxial import Rays, sampled_surface, trace_display
from passive3d.render import (
    CollimatedLight,
    OrthographicCamera,
    PerspectiveCamera,
    PointLight,
    Sampling,
    image,
    lightfield,
)
from passive3d.render.estimator import coverage
from passive3d.scene import Scene, make_scene, target_height
from passive3d.scene.gallery import load
from passive3d.wave.lightfield import geometric_lightfield_1d

#: Equal-radius mirror/camera discs and discs fully inside: hits are exact
#: (no smoothing on the camera axes), so only round-off remains.
EXACT_TOL = 1e-9
#: A uniform lobe estimated from 4x4 positions per dot with footprint
#: smoothing: the Gaussian footprints tile the lattice to ~2e-3 and the lobe
#: support edges are blurred by <1 cell; 2 % covers both.
LOBE_TOL = 0.02
#: Partial overlap of camera and light discs is point-sampled over the
#: camera disc (n_dir^2 = 16^2 samples): the area error of the boundary
#: cells is ~ perimeter x cell / area ≈ 4/n_dir.
OVERLAP_TOL = 0.05
#: Point source of 5 mm at 50 mm: the tangent-space area of its cone differs
#: from Ω / cos^3 θ by ~(r/d)^2 = 1 %, and its edge is estimated from 16
#: samples per dot axis (~1-2 %).
POINT_TOL = 0.03


def plane(c: float, brdf, n: int = 24, dot: float = 80e-6, spd: int = 4, slope=(0.0, 0.0)) -> Scene:
    g = Grid.centered((n * spd, n * spd), dot / spd)
    X, Y = g.mesh()
    return make_scene("plane", c + slope[0] * X + slope[1] * Y, g, None, (brdf,), dot)


def disc_overlap(d: float, r1: float, r2: float) -> float:
    if d >= r1 + r2:
        return 0.0
    if d <= abs(r1 - r2):
        return math.pi * min(r1, r2) ** 2
    a = r1 * r1 * math.acos((d * d + r1 * r1 - r2 * r2) / (2 * d * r1))
    a += r2 * r2 * math.acos((d * d + r2 * r2 - r1 * r1) / (2 * d * r2))
    return a - 0.5 * math.sqrt((-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2))


@pytest.fixture(scope="module", params=["bunny-front", "bunny-behind"])
def bunny(request):
    scene, geom = load(request.param)
    return claim1(scene, geom)


# -- analytic cases -----------------------------------------------------------

@pytest.mark.parametrize("offset", [0.0, 0.004, 0.008, 0.0125, 0.02])
def test_flat_mirror_lights_camera_by_disc_overlap(offset):
    """A flat mirror under an on-axis light: the camera sees overlap(camera disc, light disc) / camera disc."""
    sc = plane(0.03, mirror(), n=24)
    light = CollimatedLight((0.0, 0.0), math.radians(1.0))
    cam = OrthographicCamera((offset, 0.0), math.radians(0.5))
    im = image(sc, light, cam, side="target", sampling=Sampling(2, 16))
    expect = disc_overlap(offset, cam.radius, light.radius) / (math.pi * cam.radius ** 2)
    centre = im.values[11:13, 11:13]
    tol = EXACT_TOL if expect in (0.0, 1.0) else OVERLAP_TOL
    assert np.all(np.abs(centre - expect) <= tol), (centre, expect)


def test_flat_mirror_direction_is_reciprocal():
    """Light at +x, mirror: the highlight is at v = -l (and nowhere at v = +l)."""
    sc = plane(0.03, mirror(), n=40)
    light = CollimatedLight((0.02, 0.0), math.radians(1.0))
    lit = image(sc, light, OrthographicCamera((-0.02, 0.0), math.radians(0.5)), side="target",
                sampling=Sampling(2, 4)).values[19:21, 19:21]
    dark = image(sc, light, OrthographicCamera((0.02, 0.0), math.radians(0.5)), side="target",
                 sampling=Sampling(2, 4)).values[19:21, 19:21]
    assert np.all(np.abs(lit - 1.0) < EXACT_TOL) and np.all(dark == 0.0)


def test_tilted_plane_highlight_at_twice_its_slope():
    """A plane of slope s under an on-axis light reflects to α_out = 2 s (Eq. 22)."""
    s = 0.01
    sc = plane(0.02, mirror(), n=12, slope=(s, 0.0))
    light = CollimatedLight((0.0, 0.0), math.radians(0.5))
    views = np.linspace(0.0, 0.04, 41)
    vals = [image(sc, light, OrthographicCamera((v, 0.0), math.radians(0.2)), side="target",
                  sampling=Sampling(1, 4)).values[6, 6] for v in views]
    vals = np.array(vals)
    centroid = float((views * vals).sum() / vals.sum())  # the response is symmetric about 2 s
    assert vals.max() > 0.99 and abs(centroid - 2 * s) <= 1e-3 * 0.1


def test_uniform_lobe_flat_inside_dark_outside():
    """A uniform lobe of half-width β: value π r_L^2 / (16 β^2) for |v| < 2β - r, zero beyond 2β + r."""
    beta = 0.05
    sc = plane(0.02, isotropic(beta), n=40, spd=2)
    light = CollimatedLight((0.0, 0.0), math.radians(1.0))
    expect = math.pi * light.radius ** 2 / (16 * beta * beta)
    inside, outside = [], []
    for v in (0.0, 0.03, -0.04):
        im = image(sc, light, OrthographicCamera((v, 0.0), math.radians(0.2)), side="target",
                   sampling=Sampling(16, 2))
        inside.append(im.values[20, 20])
    for v in (0.12, -0.13):
        im = image(sc, light, OrthographicCamera((v, 0.0), math.radians(0.2)), side="target",
                   sampling=Sampling(16, 2))
        outside.append(im.values[20, 20])
    assert np.all(np.abs(np.array(inside) / expect - 1) < LOBE_TOL), np.array(inside) / expect
    assert np.all(np.array(outside) < 1e-6 * expect)


def test_point_source_follows_inverse_square_and_cosine():
    """Point source over a wide uniform lobe plane: value = Ω(d) cos θ / (16 β^2) seen from the hit point."""
    beta, c, zs, r = 0.2, 0.02, -0.03, 5e-3  # source large beside a sample cell: edge regime
    sc = plane(c, isotropic(beta), n=100, spd=1, dot=100e-6)
    light = PointLight((0.0, 0.0, zs), radius=r)
    im = image(sc, light, OrthographicCamera((0.0, 0.0), 0.0), side="target", sampling=Sampling(16, 1),
               grid=Grid((1, 81), (100e-6, 100e-6), (0.0, -4e-3)))
    im = type(im)(im.values[:, ::10], Grid((1, 9), (100e-6, 1e-3), (0.0, -4e-3)), im.lost[:, ::10],
                  im.missed[:, ::10], im.side, im.optics, im.light, im.camera, im.sampling)
    x = im.grid.x
    d = np.sqrt(x ** 2 + (c - zs) ** 2)
    omega = 2 * math.pi * (1 - np.sqrt(1 - (r / d) ** 2))
    expect = omega * (c - zs) / d / (16 * beta ** 2)
    assert np.all(np.abs(im.values[0] / expect - 1) < POINT_TOL), im.values[0] / expect
    # and the fall-off itself is visible: edge / centre follows cos^3 θ / d^2
    assert abs(im.values[0, 0] / im.values[0, 4] - expect[0] / expect[4]) < POINT_TOL


def test_steep_target_region_is_dark():
    """A mirror facet steeper than the angular range reflects outside it: dark for every light/view in range."""
    sc = plane(0.03, mirror(), n=40, slope=(0.05, 0.0))
    omega = 0.04
    worst = 0.0
    for l in (-omega, 0.0, omega):
        for v in (-omega, 0.0, omega):
            im = image(sc, CollimatedLight((l, 0.0)), OrthographicCamera((v, 0.0)), side="target",
                       sampling=Sampling(2, 4))
            worst = max(worst, float(im.values[19:21, 19:21].max()))
    assert worst == 0.0


# -- reciprocity, energy ------------------------------------------------------

def test_display_trace_is_reciprocal(bunny):
    """Forward (x, α_in) -> (x', α_out); backward from (x', -α_out) returns to (x, -α_in)."""
    f = sampled_surface(bunny.front.height, bunny.front.grid)
    b = sampled_surface(bunny.back.height, bunny.back.grid)
    rng = np.random.default_rng(1)
    n = 2000
    rays = Rays.make(rng.uniform(-2e-3, 2e-3, n), rng.uniform(-1.5e-3, 1.5e-3, n),
                     rng.uniform(-0.03, 0.03, n), rng.uniform(-0.03, 0.03, n))
    out = trace_display(f, b, bunny.geometry.layer_distance, rays).out
    back = trace_display(f, b, bunny.geometry.layer_distance, Rays.make(out.x, out.y, -out.ax, -out.ay)).out
    # bilinear slopes are evaluated at slightly different points on the way back only
    # if the path differs; a reciprocal system closes to round-off times D / pitch
    assert np.max(np.abs(back.x - rays.x)) < 1e-9
    assert np.max(np.abs(back.ax + rays.ax)) < 1e-9


def test_energy_accounting_counts_rays_leaving_the_aperture():
    """Pixels beyond the target's edge lose exactly the rays that miss it: hit + missed + lost = 1."""
    sc = plane(0.03, mirror(), n=8)
    light = CollimatedLight((0.0, 0.0), math.radians(1.0))
    cam = OrthographicCamera((0.0, 0.0), 0.0)
    g = Grid((1, 12), (80e-6, 80e-6), (0.0, -(11 / 2) * 80e-6))  # 2 dots beyond each edge
    im = image(sc, light, cam, side="target", grid=g, sampling=Sampling(4, 1))
    inside = sc.grid.contains(g.x, np.zeros(12))
    assert np.all(im.lost[0][~inside] == 1.0) and np.all(im.lost[0][inside] == 0.0)
    np.testing.assert_allclose(im.hit + im.missed + im.lost, 1.0, atol=1e-12)


def test_numba_matches_numpy_reference(bunny):
    """The compiled kernels reproduce the vectorised foundation trace to round-off."""
    light = CollimatedLight((0.01, 0.004))
    cam = OrthographicCamera((-0.006, 0.0))
    g = Grid((6, 8), (80e-6, 80e-6), (-2e-4, -1e-3))
    for side in ("target", "display"):
        a = image(bunny, light, cam, side=side, grid=g, engine="numba", sampling=Sampling(3, 3))
        b = image(bunny, light, cam, side=side, grid=g, engine="numpy", sampling=Sampling(3, 3))
        np.testing.assert_allclose(a.values, b.values, atol=1e-10)
        np.testing.assert_allclose(a.lost, b.lost, atol=1e-12)


def test_perspective_camera_far_away_is_orthographic():
    """A perspective camera at 10 m with a small aperture sees what the orthographic one sees."""
    sc = plane(0.03, isotropic(0.02), n=12)
    light = CollimatedLight((0.01, 0.0))
    ortho = image(sc, light, OrthographicCamera((0.0, 0.0), 2 * math.atan(1e-3 / 10.0)), side="target")
    persp = image(sc, light, PerspectiveCamera((0.0, 0.0, -10.0), aperture_radius=1e-3), side="target")
    assert rel_l1(persp, ortho) < LOBE_TOL


def test_bad_input_raises_project_errors():
    with pytest.raises(ConfigError):
        PointLight((0.0, 0.0, 0.01))
    with pytest.raises(ConfigError):
        Sampling(0, 4)
    sc = plane(0.03, mirror(), n=4)
    with pytest.raises(ConfigError):
        image(sc, CollimatedLight(), OrthographicCamera(), side="display")


#: The coverage of a footprint is an area fraction computed in closed form
#: (polygon/disc intersection); a rasterised overlap on a 1200^2 grid across
#: the footprint has an edge error of ~perimeter x pixel / area ~ 4/1200.
RASTER_TOL = 0.005
#: The integral of a coverage over q is exactly the disc's area; the Riemann
#: sum over an 801^2 grid (spacing r/2) of the smooth convolution is 1e-3 off.
INTEGRAL_TOL = 0.01


def raster_overlap(q, e0, e1, r, n=1200):
    """Fraction of the parallelogram q + a e0 + b e1 (a, b in [-1/2, 1/2]) inside |p| <= r, by counting."""
    t = (np.arange(n) + 0.5) / n - 0.5
    A, B = np.meshgrid(t, t)
    px = q[0] + A * e0[0] + B * e1[0]
    py = q[1] + A * e0[1] + B * e1[1]
    return float(np.mean(px * px + py * py <= r * r))


@pytest.mark.parametrize("q, e0, e1", [
    ((0.0, 0.0), (0.004, 0.0), (0.0, 0.004)),       # square inside the disc: 1
    ((0.0, 0.0), (0.05, 0.0), (0.0, 0.05)),         # disc inside the square: π r² / area
    ((0.008, -0.003), (0.012, 0.004), (-0.002, 0.009)),  # sheared, straddling the rim
    ((-0.011, 0.002), (0.03, -0.01), (0.001, 0.002)),    # long and thin (line rule)
])
def test_coverage_is_the_parallelogram_disc_overlap(q, e0, e1):
    r = 0.01
    got = float(coverage(np.array(q[0]), np.array(q[1]), r, *(np.array(v) for v in (*e0, *e1))))
    assert abs(got - raster_overlap(q, e0, e1, r)) < RASTER_TOL


def test_coverage_integrates_to_disc_area():
    """Each footprint spreads exactly the disc's area over q (consistency of the estimator)."""
    q = np.linspace(-0.2, 0.2, 801)
    QX, QY = np.meshgrid(q, q)
    dq = q[1] - q[0]
    r = 0.01
    for e in ((0.01, 0.0, 0.0, 0.01), (0.02, 0.005, -0.004, 0.012), (0.015, 0.0, 0.0, 1e-9), (0.0, 0.0, 0.03, 0.0)):
        c = coverage(QX, QY, r, *(np.full_like(QX, v) for v in e))
        assert abs(c.sum() * dq * dq / (math.pi * r * r) - 1) < INTEGRAL_TOL


def square_disc_overlap(cx, cy, r, half, n=4000):
    """Area of the disc (centre (cx, cy), radius r) inside the square [-half, half]^2 (chord integral)."""
    x = -half + (np.arange(n) + 0.5) * (2 * half / n)
    h = np.sqrt(np.maximum(r * r - (x - cx) ** 2, 0.0))
    top = np.minimum(cy + h, half)
    bot = np.maximum(cy - h, -half)
    return float(np.sum(np.maximum(top - bot, 0.0)) * (2 * half / n))


def lobe_quadrature(beta, r_light, r_cam, n_rad=24, n_ang=48):
    """Uniform lobe, on-axis light and camera: mean over the camera disc of P(|2 s - α| <= r_L).

    Independent of the renderer: the mirror direction ``2 s`` of the facet
    slopes ``s`` (uniform in [-β, β]^2, the uniform lobe) lands in the light
    disc about the camera direction ``α`` with probability
    area(disc ∩ [-2β, 2β]^2) / (16 β^2); averaged over the camera disc by
    Gauss-Legendre in radius and the midpoint rule in angle.
    """
    xr, wr = np.polynomial.legendre.leggauss(n_rad)
    rad = 0.5 * (xr + 1) * r_cam
    w = 0.5 * wr * r_cam * rad  # ∫ ρ dρ
    phi = (np.arange(n_ang) + 0.5) * 2 * math.pi / n_ang
    acc = 0.0
    for rho, wk in zip(rad, w):
        for p in phi:
            acc += wk * square_disc_overlap(rho * math.cos(p), rho * math.sin(p), r_light, 2 * beta)
    return acc * (2 * math.pi / n_ang) / (math.pi * r_cam ** 2) / (16 * beta ** 2)


#: A uniform glossy lobe about as wide as the 1 deg light and camera discs,
#: against the direct quadrature of its slope distribution. Within a dot the
#: slope map is linear and the parallelogram footprints tile its image
#: exactly; what is left is at the dot edge each pixel straddles: the slope
#: jump falls between two samples and their cells are taken as ending at
#: the midpoint, which turns the pixel's image of [-2β, 2β] by up to half a
#: cell Δq = 4β/n_pos. Moving light of the lobe's edge band out of the
#: support costs ~δ² per axis: second order in Δq (β at the default
#: n_pos = 4; measured 2-3 %), so 4 % at the default, and a quarter of it
#: at twice the position samples (1 %).
GLOSSY_DEFAULT_TOL = 0.04
GLOSSY_DOUBLED_TOL = 0.01


def test_glossy_lobe_as_wide_as_the_light_matches_its_slope_distribution():
    """β = 0.007 under a 1 deg light, 1 deg telecentric camera: one-dot pixels at eight sub-dot offsets."""
    beta, dot = 0.007, 80e-6
    sc = plane(0.033, isotropic(beta), n=40, dot=dot)
    light, cam = CollimatedLight((0.0, 0.0)), OrthographicCamera((0.0, 0.0))
    expect = lobe_quadrature(beta, light.radius, cam.radius)
    d = Sampling()
    for sampling, tol in ((d, GLOSSY_DEFAULT_TOL), (Sampling(2 * d.n_pos, d.n_dir), GLOSSY_DOUBLED_TOL)):
        err = []
        for k in range(8):
            pix = Grid((1, 1), (dot, dot), (0.37 * k / 8 * dot, k / 8 * dot))
            err.append(image(sc, light, cam, side="target", grid=pix, sampling=sampling).values[0, 0] / expect - 1)
        assert np.max(np.abs(err)) < tol, (sampling, np.round(err, 4))


# -- convergence, target vs display -------------------------------------------

#: A crop of the bunny with the rabbit's edge, glossy background and mirror inside.
CROP = Grid((12, 16), (80e-6, 80e-6), (-0.44e-3, -0.6e-3))


#: The lower half of CROP (rabbit edge, glossy background, mirror), to keep the test fast.
HALF_CROP = Grid((6, 16), (80e-6, 80e-6), (-0.44e-3 + 6 * 80e-6, -0.6e-3))
#: The issue's convergence criterion: doubling the samples changes an image
#: by less than this (relative L1) at the default sampling.
CONVERGED_TOL = 0.01


@pytest.mark.parametrize("side", ["target", "display"])
def test_doubling_samples_changes_bunny_by_under_one_percent(bunny, side):
    """Default sampling vs ~2x the samples along the position axes and along the camera-direction axes."""
    light = CollimatedLight((0.01, 0.005))
    cam = OrthographicCamera((-0.005, 0.0))
    d = Sampling()
    a = image(bunny, light, cam, side=side, grid=HALF_CROP)
    more_dir = image(bunny, light, cam, side=side, grid=HALF_CROP, sampling=Sampling(d.n_pos, round(d.n_dir * 1.42)))
    more_pos = image(bunny, light, cam, side=side, grid=HALF_CROP, sampling=Sampling(round(d.n_pos * 1.42), d.n_dir))
    assert rel_l1(a, more_dir) < CONVERGED_TOL
    assert rel_l1(a, more_pos) < CONVERGED_TOL


#: Target vs display on the bas-relief bunny. The display's back layer holds
#: the bumps sampled on the 8 um SLM grid (~10 cells per dot) and its slopes
#: are finite differences, which smear the slope jump at every dot edge over
#: ~2 of 10 cells per axis: ~20 % of a glossy dot reflects with wrong slopes,
#: which changes its brightness by at most its lobe contrast (~25 % at this
#: light/view) -> 5 %. Given the *same* sampling, target and display share
#: their estimator error and differ only by the resampling through f
#: (Eq. 33): 1 %, the estimator's convergence level.
BUNNY_ANALYTIC_TOL = 0.05
BUNNY_SAMPLED_TOL = 0.01


def test_target_and_display_agree_on_bunny(bunny):
    sc = bunny.scene
    sampled = Scene(sc.name, target_height(sc), sc.grid, np.zeros_like(sc.materials), (mirror(),),
                    sc.dot_size, sc.dot_origin)
    light = CollimatedLight((0.01, 0.005))
    cam = OrthographicCamera((-0.005, 0.0))
    disp = image(bunny, light, cam, side="display", grid=CROP)
    tgt_sampled = image(sampled, light, cam, side="target", grid=CROP)
    tgt = image(bunny, light, cam, side="target", grid=CROP)
    assert rel_l1(disp, tgt) < BUNNY_ANALYTIC_TOL
    # the sampled target is the display's own back layer only where it copies Eq. (7)'s parabolas
    copied = claim1(bunny.scene, bunny.geometry, bump_profile="parabola")
    assert rel_l1(image(copied, light, cam, side="display", grid=CROP), tgt_sampled) < BUNNY_SAMPLED_TOL


def test_reference_images(bunny):
    g = Grid((8, 10), (80e-6, 80e-6), (-3e-4, -4e-4))
    light = CollimatedLight((0.01, 0.005))
    cam = OrthographicCamera((-0.005, 0.0))
    for side in ("target", "display"):
        im = image(bunny, light, cam, side=side, grid=g, sampling=Sampling(3, 3))
        check_reference(f"{bunny.scene.name}_{bunny.params['c_m'] * 1e3:.0f}mm_{side}", im.values, rtol=1e-7, atol=1e-9)


def test_lightfield_of_mirror_plane_is_sheared_line():
    """A mirror at depth c under α_in: every ray exits at α_out = α_in, shifted by 2 c α_in."""
    c = 0.01
    sc = plane(c, mirror(), n=40)
    lf = lightfield(sc, 0.05, side="target", a_range=(-0.1, 0.1), bins=(40, 100))
    rows = np.nonzero(lf.values.sum(axis=1))[0]
    centres = 0.5 * (lf.a_edges[1:] + lf.a_edges[:-1])
    assert len(rows) == 1 and abs(centres[rows[0]] - 0.05) <= 0.001
    # rays entering within c·α of the far edge hit beyond the plane (lost); the next
    # c·α of them exit beyond the window (outside): each a fraction c α / W
    expect = c * 0.05 / sc.grid.size[1]
    assert abs(lf.lost - expect) < 0.01 and abs(lf.outside - expect) < 0.01


def test_render_and_wave_lightfields_share_one_type_and_axis_order():
    """A flat mirror under α_in, rendered and by the wave study's geometric model: one row α_out = α_in."""
    sc = plane(0.01, mirror(), n=40)
    rendered = lightfield(sc, 0.05, side="target", a_range=(-0.1, 0.1), bins=(40, 100))
    x = np.linspace(rendered.x_edges[0], rendered.x_edges[-1], 4000, endpoint=False)
    geometric = geometric_lightfield_1d(x, np.zeros_like(x), 0.0025, rendered.alpha, rendered.x_edges,
                                        alpha_in=0.05, deflection=2.0)
    assert type(rendered) is type(geometric) is Lightfield
    assert rendered.values.shape == geometric.values.shape == (100, 40)
    for lf in (rendered, geometric):
        lit = lf.values.sum(axis=0) > 0  # columns (x bins) that receive light
        assert lit.sum() >= 20
        assert np.all(np.abs(lf.alpha[np.argmax(lf.values[:, lit], axis=0)] - 0.05) <= 0.0011)


def test_lightfield_checks_its_grid():
    with pytest.raises(ConfigError, match="edges"):
        Lightfield(np.zeros((3, 4)), np.arange(4.0), np.arange(4.0))
    with pytest.raises(ConfigError, match="increase"):
        Lightfield(np.zeros((3, 4)), np.arange(5.0)[::-1], np.arange(4.0))
    lf = Lightfield(np.ones((3, 4)), np.arange(5.0), np.array([0.0, 0.5, 1.0, 1.5]))
    np.testing.assert_array_equal(lf.alpha, [0.25, 0.75, 1.25])
    assert lf.dalpha == 0.5 and lf.on_grid == 6.0


def test_missing_reference_fails(monkeypatch):
    from render_refs import REGEN_ENV

    monkeypatch.delenv(REGEN_ENV, raising=False)
    with pytest.raises(pytest.fail.Exception):
        check_reference("no-such-reference", np.zeros(2), rtol=0, atol=0)


def test_cli_render_writes_png_and_rejects_bad_specs(tmp_path, capsys):
    from PIL import Image as PILImage

    from passive3d.cli import main

    out = tmp_path / "r.png"
    rc = main(["render", "bunny-behind", "--light", "collimated:0.01,0,1deg", "--camera", "ortho:-0.01,0",
               "--samples", "2", "2", "--raw", "-o", str(out)])
    assert rc == 0 and out.is_file()
    w, h = PILImage.open(out).size
    assert (w, h) == (2 * 80, 60)  # target and display side by side, one pixel per dot
    rc = main(["render", "bunny-behind", "--light", "collimated:0.01,0,1deg", "--camera", "ortho:-0.01,0",
               "--samples", "2", "2", "--raw", "--scale", "3", "--exposure", "0.5", "-o", str(out)])
    grey = np.asarray(PILImage.open(out))
    assert rc == 0 and grey.shape == (3 * 60, 3 * 2 * 80)
    assert (grey[::3, ::3] == grey[1::3, 1::3]).all()  # each dot a 3 x 3 block
    for bad in (["--light", "collimated:0.01"], ["--light", "point:0,0,5mm"], ["--camera", "ortho:a,b"],
                ["--camera", "persp:0mm,0mm,-100mm", "--estimator", "hitplane"],
                ["--optics", "exact", "--estimator", "hitplane"]):
        rc = main(["render", "bunny-behind", *bad, "-o", str(tmp_path / "x.png")])
        assert rc == 2
        assert "error:" in capsys.readouterr().err
    assert not (tmp_path / "x.png").exists()


def test_cli_render_writes_a_labelled_figure_by_default(tmp_path, capsys):
    import json

    from PIL import Image as PILImage

    from passive3d.cli import main

    out = tmp_path / "fig.png"
    capsys.readouterr()
    assert main(["render", "bunny-behind", "--light", "collimated:0.01,0", "--camera", "ortho:-0.01,0",
                 "-o", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    w, h = PILImage.open(out).size
    assert w > 4 * 2 * 80 and h > 3 * 60  # three labelled panels, not one pixel per dot
    assert "exposure" not in summary and summary["estimator"] == "hitplane"
    assert main(["render", "bunny-behind", "--raw", "-o", str(tmp_path / "x.svg")]) == 2
    assert main(["render", "bunny-behind", "-o", str(tmp_path / "x.txt")]) == 2
    assert "error:" in capsys.readouterr().err


def test_cli_render_picks_the_converged_estimator_where_it_applies(tmp_path, capsys):
    """A telecentric paraxial render uses the hit-plane estimator (the same numbers as
    image(estimator="hitplane")); --samples still selects the reference."""
    import json

    from passive3d.cli import main

    args = ["render", "bunny-behind", "--side", "target", "--light", "collimated:0.01,0", "--camera", "ortho:-0.01,0"]
    capsys.readouterr()
    assert main([*args, "-o", str(tmp_path / "a.png")]) == 0
    auto = json.loads(capsys.readouterr().out)
    assert auto["estimator"] == "hitplane"
    scene, geom = load("bunny-behind")
    ref = image(scene, CollimatedLight((0.01, 0.0)), OrthographicCamera((-0.01, 0.0)), side="target",
                estimator="hitplane")
    assert auto["target"]["mean"] == pytest.approx(float(ref.values.mean()), rel=1e-12)
    assert main([*args, "--estimator", "reference", "--samples", "2", "2", "-o", str(tmp_path / "b.png")]) == 0
    assert json.loads(capsys.readouterr().out)["estimator"] == "reference"


# -- what the SLM sampling does to a lobe; trace once, shade many -------------

#: The slope model of a sampled layer is fixed arithmetic (central differences,
#: bilinear interpolation): only round-off separates it from its closed form.
SLOPE_MODEL_TOL = 1e-9


@pytest.mark.parametrize("cells", [10, 20])
def test_sampled_back_layer_narrows_a_uniform_lobe_to_one_minus_three_over_n(cells):
    """n SLM cells per dot: the dot-edge slope jump is smeared, the lobe spans ±(1 - 3/n) β, not ±β.

    Central differences of the parabolic bump at cell centres are exact
    except at the two cells next to each dot edge, which straddle the jump;
    the largest slope left is the exact one at the second cell from the edge,
    ``2 β u / Δd`` with ``u = Δd/2 - 3Δd/(2n)``. Plane at c = D (f = identity),
    cells aligned with dots.
    """
    from passive3d.brdf import isotropic as iso
    from passive3d.geometry import synthetic

    geom = synthetic()
    D, dot, beta = geom.layer_distance, 0.1e-3, 0.05
    sc = make_scene("plane", np.full((3, 80), D), Grid.centered((3, 80), dot / 2), None, (iso(beta),), dot)
    layers = Grid.centered((3, 40 * cells), dot / cells)
    des = claim1(sc, geom, c=D, clip_outside=False, front_grid=layers, back_grid=layers,
                 bump_profile="parabola")
    x = np.linspace(-1.5e-3, 1.5e-3, 30001)
    rays = Rays.make(x, np.zeros_like(x), np.zeros_like(x), np.zeros_like(x))
    f = sampled_surface(des.front.height, des.front.grid)
    b = sampled_surface(des.back.height, des.back.grid)
    out = trace_display(f, b, D, rays).out
    half = np.max(np.abs(out.ax[out.alive])) / 2  # α_out = 2 s at normal incidence
    assert abs(half / beta - (1 - 3 / cells)) < SLOPE_MODEL_TOL * cells


def test_display_matches_the_target_its_back_layer_samples(bunny):
    """Away from the target's border a display of Eq. (7)'s parabolas copied as they are renders the
    SLM-sampled target (lobe narrowing included)."""
    from passive3d.render.surfaces import sampled_target

    bunny = claim1(bunny.scene, bunny.geometry, bump_profile="parabola")
    light = CollimatedLight((0.0, 0.0))
    cam = OrthographicCamera((0.0, 0.0))
    s = Sampling(3, 4)
    disp = image(bunny, light, cam, side="display", grid=CROP, sampling=s)
    st = image(sampled_target(bunny), light, cam, side="target", grid=CROP, sampling=s)
    assert np.all(st.lost == 0)
    assert rel_l1(disp, st) < BUNNY_SAMPLED_TOL


def test_trace_once_shade_many_equals_image(bunny):
    """shade(trace(...), light) is image(...) for every light, on both sides and both engines."""
    from passive3d.render import shade, trace

    cam = OrthographicCamera((-0.006, 0.002))
    g = Grid((5, 7), (80e-6, 80e-6), (-2e-4, -1e-3))
    s = Sampling(2, 3)
    for side in ("target", "display"):
        for engine in ("numba", "numpy"):
            bundle = trace(bunny, cam, side=side, sampling=s, grid=g, engine=engine)
            for light in (CollimatedLight((0.01, 0.004)), PointLight((1e-3, 0.0, -0.05), radius=2e-3)):
                ref = image(bunny, light, cam, side=side, sampling=s, grid=g)
                got = shade(bundle, light)
                np.testing.assert_allclose(got.values, ref.values, atol=1e-12)
                np.testing.assert_allclose(got.lost, ref.lost, atol=1e-12)
    with pytest.raises(ConfigError):
        shade("not a bundle", CollimatedLight())


def test_steep_step_renders_finite_and_engines_agree():
    """A step whose flank is far beyond the angular range: finite, dark flank, both engines equal.

    Footprints on the flank are spread over huge areas; the coverage estimate
    must treat them as diluted (no light), not fail or produce NaN.
    """
    from passive3d.brdf import isotropic
    from passive3d.scene import make_scene

    g = Grid.centered((40, 200), 20e-6)
    X, _ = g.mesh()
    depth = np.where(X < 0, 15e-3, 20e-3)
    scene = make_scene("step", depth, g, None, [isotropic(0.1)], 100e-6)
    cam = OrthographicCamera(direction=(0.0, 0.0))
    pix = Grid.centered((4, 30), 100e-6)
    for light in (CollimatedLight(direction=(-0.2, 0.06)), PointLight(position=(0.0, 0.0, -5e-3))):
        a = image(scene, light, cam, side="target", sampling=Sampling(2, 2), grid=pix, engine="numba")
        b = image(scene, light, cam, side="target", sampling=Sampling(2, 2), grid=pix, engine="numpy")
        assert np.all(np.isfinite(a.values)) and np.all(np.isfinite(b.values))
        np.testing.assert_allclose(a.values, b.values, rtol=1e-9, atol=1e-12)
