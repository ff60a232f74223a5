"""The hit-plane estimator against closed forms and against the reference estimator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from passive3d.brdf import isotropic, mirror
from passive3d.design.basrelief import claim1
from passive3d.errors import ConfigError
from passive3d.grid import Grid
from passive3d.metrics import rel_l1
from passive3d.render import CollimatedLight, OrthographicCamera, PerspectiveCamera, PointLight, Sampling, image
from passive3d.render.hitplane import HitSampling, box_coverage, fast_image
from passive3d.scene import make_scene
from passive3d.scene.gallery import load

#: Camera and light discs of a flat mirror both inside each other's: every
#: footprint lies inside both, only round-off remains.
EXACT_TOL = 1e-9
#: Partial overlap of the two discs: each hit cell's chords are exact along
#: one edge and a 4-line midpoint rule along the other; the rims cross ~60
#: cells of ~700 and each is off by < (1/4)^2 of its area: < 1 %.
OVERLAP_TOL = 0.01
#: Uniform glossy lobe (β = 0.007, about the 1 deg light and camera discs):
#: the pixel's box is folded into each hit cell's footprint as one longer
#: box of the same variance, which smears the lobe's slope range by a few
#: per cent of a cell and makes the value depend on the pixel's sub-dot
#: offset: measured at the default 2 samples per dot 4.5 % worst pixel,
#: 0.3 % on the mean over offsets (4 per dot: 2.8 % / 0.2 %).
LOBE_TOL = 0.05
#: The mean over sub-dot pixel offsets (what an image of many dots shows).
LOBE_MEAN_TOL = 0.02
#: Against the reference at high sampling (12 x 12 positions x 12 x 12
#: directions) on a bunny crop (glossy background, the rabbit's mirror and its
#: edge): measured 0.3-1.5 % rel. L1; the reference's own default is 1.6 %
#: from the same high-sampling image.
REFERENCE_TOL = 0.02
#: Quadrupling the hit samples per dot (default 2 -> 8) changes a bunny crop by < 1 %.
CONVERGED_TOL = 0.01


def plane(c: float, brdf, n: int = 24, dot: float = 80e-6, spd: int = 4):
    g = Grid.centered((n * spd, n * spd), dot / spd)
    return make_scene("plane", np.full(g.shape, c), g, None, (brdf,), dot)


def disc_overlap(d: float, r1: float, r2: float) -> float:
    if d >= r1 + r2:
        return 0.0
    if d <= abs(r1 - r2):
        return math.pi * min(r1, r2) ** 2
    a = r1 * r1 * math.acos((d * d + r1 * r1 - r2 * r2) / (2 * d * r1))
    a += r2 * r2 * math.acos((d * d + r2 * r2 - r1 * r1) / (2 * d * r2))
    return a - 0.5 * math.sqrt((-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2))


@pytest.mark.parametrize("acceptance", [0.5, 1.0])
@pytest.mark.parametrize("offset", [0.0, 0.004, 0.008, 0.0125, 0.02])
def test_flat_mirror_is_disc_overlap(acceptance, offset):
    """Flat mirror, on-axis 1 deg light: the camera sees overlap(camera disc, light disc) / camera disc."""
    sc = plane(0.03, mirror())
    light = CollimatedLight((0.0, 0.0), math.radians(1.0))
    cam = OrthographicCamera((offset, 0.0), math.radians(acceptance))
    im = fast_image(sc, light, cam, side="target", grid=Grid.centered((4, 4), 80e-6))
    expect = disc_overlap(offset, cam.radius, light.radius) / (math.pi * cam.radius ** 2)
    tol = EXACT_TOL if expect in (0.0, 1.0) else OVERLAP_TOL
    assert np.all(np.abs(im.values - expect) <= tol), (im.values, expect)
    np.testing.assert_allclose(im.hit + im.missed + im.lost, 1.0, atol=1e-12)


def lobe_closed_form(beta: float, r_light: float, r_cam: float, n: int = 801, na: int = 41) -> float:
    """Mean over the camera disc of P(|2 s - α| <= r_L), s uniform in [-β, β]^2 (on-axis light).

    Independent of the renderer: a direct quadrature of the facet-slope
    distribution of the uniform lobe against the two discs.
    """
    u = np.linspace(-2 * beta, 2 * beta, n)
    du = u[1] - u[0]
    MX, MY = np.meshgrid(u, u)
    acc, cnt = 0.0, 0
    for ax in np.linspace(-r_cam, r_cam, na):
        for ay in np.linspace(-r_cam, r_cam, na):
            if ax * ax + ay * ay > r_cam * r_cam:
                continue
            acc += (((MX - ax) ** 2 + (MY - ay) ** 2) <= r_light ** 2).sum() * du * du / (16 * beta ** 2)
            cnt += 1
    return acc / cnt


def test_glossy_lobe_matches_its_slope_distribution():
    """Uniform lobe of the size of the light and camera discs: the closed form at every sub-dot pixel offset."""
    beta, dot = 0.007, 80e-6
    sc = plane(0.033, isotropic(beta), n=40, dot=dot)
    light, cam = CollimatedLight((0.0, 0.0)), OrthographicCamera((0.0, 0.0))
    expect = lobe_closed_form(beta, light.radius, cam.radius)
    im = fast_image(sc, light, cam, side="target", grid=Grid((2, 8), (dot / 2, dot / 8), (0.0, 0.0)))
    assert np.all(np.abs(im.values / expect - 1) < LOBE_TOL), im.values / expect
    assert abs(im.values.mean() / expect - 1) < LOBE_MEAN_TOL


@pytest.fixture(scope="module", params=["bunny-front", "bunny-behind"])
def bunny(request):
    scene, geom = load(request.param)
    return claim1(scene, geom)


#: Three rows of the bunny crop of tests/test_render.py: glossy background, mirror, the rabbit's edge.
CROP = Grid((3, 8), (80e-6, 80e-6), (-0.44e-3 + 6 * 80e-6, -0.6e-3))


@pytest.mark.parametrize("side", ["target", "display"])
def test_agrees_with_reference_at_high_sampling(bunny, side):
    cam = OrthographicCamera((-0.005, 0.0))
    for light in (CollimatedLight((0.01, 0.005)), PointLight((1e-3, 0.0, -0.05), radius=2e-3)):
        ref = image(bunny, light, cam, side=side, grid=CROP, sampling=Sampling(12, 12))
        got = image(bunny, light, cam, side=side, grid=CROP, estimator="hitplane")
        assert ref.values.mean() > 0.05
        assert rel_l1(got, ref) < REFERENCE_TOL
        np.testing.assert_allclose(got.hit + got.missed + got.lost, 1.0, atol=1e-12)


def test_more_hit_samples_change_bunny_by_under_one_percent(bunny):
    light, cam = CollimatedLight((0.0, 0.0)), OrthographicCamera((0.0, 0.0))
    g = Grid((6, 16), (80e-6, 80e-6), (-0.44e-3 + 6 * 80e-6, -0.6e-3))
    for side in ("target", "display"):
        a = fast_image(bunny, light, cam, side=side, grid=g)
        b = fast_image(bunny, light, cam, side=side, grid=g, sampling=HitSampling(8))
        assert rel_l1(a, b) < CONVERGED_TOL


def test_rays_beyond_the_target_are_lost():
    """Pixels whose whole camera disc lands beyond the target's footprint lose every ray."""
    sc = plane(0.03, mirror(), n=8)
    g = Grid((1, 24), (80e-6, 80e-6), (0.0, -(23 / 2) * 80e-6))
    im = fast_image(sc, CollimatedLight(), OrthographicCamera(), side="target", grid=g)
    far = np.abs(g.x) > sc.grid.size[1] / 2 + 0.03 * OrthographicCamera().radius + 80e-6
    assert far.any() and np.all(im.lost[0][far] == 1.0)
    np.testing.assert_allclose(im.hit + im.missed + im.lost, 1.0, atol=1e-12)


def test_box_coverage_is_the_parallelogram_disc_overlap():
    """A footprint inside the camera disc: its light fraction is the area of parallelogram ∩ disc."""
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-1.5, 1.5, 2)
        e0, e1 = rng.uniform(-1, 1, 2), rng.uniform(-0.3, 0.3, 2)
        a, b = np.meshgrid((np.arange(2000) + 0.5) / 2000 - 0.5, (np.arange(400) + 0.5) / 400 - 0.5)
        px = q[0] + a * e0[0] + b * e1[0]
        py = q[1] + a * e0[1] + b * e1[1]
        expect = float(np.mean(px ** 2 + py ** 2 <= 1.0))
        cam, both = box_coverage(0.0, 0.0, 10.0, 0.1, 0.0, 0.0, 0.1, q[0], q[1], 1.0, *e0, *e1)
        assert cam == 1.0
        # 4 midpoint lines across the short edge: error ~ (short / r)^2 / 16
        assert abs(both - expect) < 0.01


def test_unsupported_cameras_are_refused():
    sc = plane(0.03, mirror(), n=4)
    with pytest.raises(ConfigError):
        image(sc, CollimatedLight(), PerspectiveCamera((0.0, 0.0, -0.5)), side="target", estimator="hitplane")
    with pytest.raises(ConfigError):
        image(sc, CollimatedLight(), OrthographicCamera(), side="target", optics="exact", estimator="hitplane")
    with pytest.raises(ConfigError):
        image(sc, CollimatedLight(), OrthographicCamera(), side="target", estimator="fastest")
    with pytest.raises(ConfigError):
        HitSampling(1)


def test_dot_aligned_differences_integrate_a_uniform_lobe_from_two_samples():
    """Uniform lobe, two hit samples per dot: each sample's cell holds half a dot whose slope is
    linear, so the in-dot differences give the lobe's full slope range. The mean over sub-dot
    offsets matches the closed form as closely as at four times the samples."""
    beta, dot = 0.007, 80e-6
    sc = plane(0.033, isotropic(beta), n=40, dot=dot)
    light, cam = CollimatedLight((0.0, 0.0)), OrthographicCamera((0.0, 0.0))
    expect = lobe_closed_form(beta, light.radius, cam.radius)
    g = Grid((2, 8), (dot / 2, dot / 8), (0.0, 0.0))
    two = fast_image(sc, light, cam, side="target", grid=g, sampling=HitSampling(2))
    eight = fast_image(sc, light, cam, side="target", grid=g, sampling=HitSampling(8))
    assert abs(two.values.mean() / expect - 1) < LOBE_MEAN_TOL
    assert abs(two.values.mean() / eight.values.mean() - 1) < LOBE_MEAN_TOL


def test_display_front_lookups_use_a_coarse_copy_only_within_tolerance(bunny):
    """The display's front-layer lookups may read a resampled copy of the layer's slopes, but
    only one that reproduces the layer's own bilinear slopes to FRONT_COARSE_TOL everywhere
    (checked here at random points against passive3d.grid.bilinear of the fine layer)."""
    from dataclasses import replace

    from passive3d import gridkernels
    from passive3d.design.core import Layer
    from passive3d.grid import bilinear
    from passive3d.render.hitplane import FRONT_COARSE_TOL, coarse_front
    from passive3d.render.surfaces import display_arrays

    arr = display_arrays(bunny)
    table, tp = coarse_front(arr)
    assert table.size * 16 <= arr.front_slopes.size  # Claim 1's lens is linear in its slopes
    rng = np.random.default_rng(5)
    l, r, b, t = arr.front.grid.extent
    x, y = rng.uniform(l, r, 2000), rng.uniform(t, b, 2000)
    got = np.array([gridkernels.bilinear2(table, tp, xi, yi) for xi, yi in zip(x, y)])
    want = np.stack([bilinear(arr.front.sx, arr.front.grid, x, y), bilinear(arr.front.sy, arr.front.grid, x, y)], -1)
    assert np.abs(got - want).max() <= FRONT_COARSE_TOL
    # a front layer with structure at the cell scale keeps its own table
    g = bunny.front.grid
    rough = bunny.front.height + 1e-9 * rng.standard_normal(g.shape)
    arr2 = display_arrays(replace(bunny, front=Layer(rough, g)))
    table2, _ = coarse_front(arr2)
    assert table2.shape == arr2.front_slopes.shape


#: A shallow plane (15 mm) with 100 um dots: a pixel's box spans 0.77 camera radii,
#: so the estimator splits each pixel into 3 x 3 sub-pixels. Against the reference at
#: (8, 24) (itself within 1.5 % of a 12-million-ray Monte Carlo of one pixel):
#: measured 0.4-0.7 % rel. L1 for β <= 0.05; 5.6 % low on the mean for matte dots
#: (β = 0.2: each cell's footprint spans ~50 light radii and the light's own
#: Jacobian is taken at the view direction).
SHALLOW_TOL = 0.02
MATTE_MEAN_TOL = 0.08


@pytest.mark.parametrize("beta", [0.02, 0.05, 0.2])
def test_shallow_glossy_and_matte_planes_agree_with_the_reference(beta):
    dot = 100e-6
    sc = plane(0.015, isotropic(beta), n=40, dot=dot)
    g = Grid((6, 6), (dot * 1.013, dot * 0.987), (-0.3e-3, -0.3e-3))
    cam = OrthographicCamera((0.0, 0.0))
    light = CollimatedLight((0.6 * beta, 0.3 * beta))
    ref = image(sc, light, cam, side="target", grid=g, sampling=Sampling(8, 24))
    got = fast_image(sc, light, cam, side="target", grid=g)
    assert got.meta["subpixels"] >= 3
    assert ref.values.mean() > 0
    if beta <= 0.05:
        assert rel_l1(got, ref) < SHALLOW_TOL
    else:
        assert abs(got.values.mean() / ref.values.mean() - 1) < MATTE_MEAN_TOL
    np.testing.assert_allclose(got.hit + got.missed + got.lost, 1.0, atol=1e-9)


def test_displays_of_wide_lobes_are_left_to_the_reference():
    """The display side is only validated for narrow lobes: a display of matte dots is refused
    with a clear error (its target is rendered), and `supported` says so for callers that pick."""
    from passive3d.errors import ConfigError
    from passive3d.geometry import synthetic
    from passive3d.render.hitplane import DISPLAY_MAX_LOBE_SLOPE, supported

    sc = plane(0.015, isotropic(0.1), n=24, dot=100e-6)
    design = claim1(sc, synthetic(), bump_profile="parabola")
    cam, light = OrthographicCamera((0.0, 0.0)), CollimatedLight((0.05, 0.0))
    assert sc.max_bump_slope() >= DISPLAY_MAX_LOBE_SLOPE
    assert supported(cam, "paraxial", design, "target") and not supported(cam, "paraxial", design, "display")
    with pytest.raises(ConfigError, match="reference"):
        fast_image(design, light, cam, side="display")
    assert fast_image(design, light, cam, side="target").values.max() > 0


#: Folded-bump displays of wide lobes at WIDE_LOBE_PER_DOT against a brute-force
#: Monte Carlo of the same pixels: measured rel. L1 0.075 / 0.084 here on the
#: default "cells" lattice (0.130 / 0.122 on the free lattice; the MC's own
#: noise: ~3-5 % per pixel at 600 000 rays).
WIDE_DISPLAY_TOL = 0.11


def _monte_carlo(design, camera, light_dir, grid, pixels, n=600_000, seed=0):
    """Fraction of a pixel's rays (uniform over its box x the camera disc) that leave the display
    inside a collimated light's disc: the definition of a pixel value, by brute force."""
    from passive3d.render import kernels as rk
    from passive3d.render.surfaces import display_arrays

    args = display_arrays(design).args()
    r_light = CollimatedLight((light_dir, 0.0)).radius
    rng = np.random.default_rng(seed)
    out = []
    for iy, ix in pixels:
        x = grid.x[ix] + grid.pitch[1] * (rng.random(n) - 0.5)
        y = grid.y[iy] + grid.pitch[0] * (rng.random(n) - 0.5)
        r = camera.radius * np.sqrt(rng.random(n))
        ph = 2 * np.pi * rng.random(n)
        ax = camera.direction[0] + r * np.cos(ph)
        ay = camera.direction[1] + r * np.sin(ph)
        _, _, lx, ly, alive = rk.trace_display_many(x, y, -ax, -ay, *args)
        # angular distance of the exit ray (toward the light) from the light's
        # direction, in the light's gnomonic frame (exact for a light in the x-z plane)
        w = np.stack([lx, ly, -np.ones_like(lx)]) / np.sqrt(lx * lx + ly * ly + 1)
        L = np.array([light_dir, 0.0, -1.0]) / math.hypot(light_dir, 1.0)
        t1 = np.array([L[2], 0.0, -L[0]]) / math.hypot(L[0], L[2])
        t2 = np.cross(L, t1)
        c = L @ w
        qx, qy = (t1 @ w) / c, (t2 @ w) / c
        out.append(np.mean(alive & (qx * qx + qy * qy <= r_light ** 2)))
    return np.array(out)


@pytest.fixture(scope="module")
def folded_checker():
    """An Algorithm-1 display (folded bumps) of a matte / glossy checker of single dots."""
    from passive3d.design.algorithm1 import algorithm1
    from passive3d.geometry import DisplayGeometry

    geo = DisplayGeometry(layer_distance=20e-3, slm_shape=(900, 900), slm_pitch=10e-6,
                          angular_range=0.2, slope_bound_override=0.25)
    grid = Grid.centered((60, 60), 0.05e-3)
    dots = np.indices((30, 30)).sum(axis=0) % 2  # matte / glossy checker of single dots
    sc = make_scene("checker", np.full(grid.shape, 15e-3), grid, dots,
                    (isotropic(0.2), isotropic(0.05)), 0.1e-3)
    return sc, algorithm1(sc, geo, front_shape=(45, 45))


def test_folded_display_of_wide_lobes_matches_a_monte_carlo(folded_checker):
    from passive3d.render.hitplane import WIDE_LOBE_PER_DOT, supported

    sc, design = folded_checker
    assert design.params["back"]["bump_profile"] == "folded"
    cam = OrthographicCamera((0.06, 0.0))
    assert supported(cam, "paraxial", design, "display")
    with pytest.raises(ConfigError, match=str(WIDE_LOBE_PER_DOT)):
        fast_image(design, CollimatedLight((0.0, 0.0)), cam, sampling=HitSampling(4))
    pixels = [(14, j) for j in range(12, 18)]
    for light in (-0.02, 0.06):
        got = fast_image(design, CollimatedLight((light, 0.0)), cam, grid=sc.dot_grid).values
        mc = _monte_carlo(design, cam, light, sc.dot_grid, pixels)
        est = np.array([got[p] for p in pixels])
        assert mc.min() > 0
        assert np.abs(est - mc).sum() / mc.sum() < WIDE_DISPLAY_TOL, (est, mc)


def test_cells_lattice_converges_where_the_free_lattice_beats(folded_checker):
    """The back layer's slopes are bilinear between its cell centres (kinks on the lines through
    them). A table whose cells lie between those centres, differenced by the field's exact gradient,
    integrates it without beating against the cells: its image at one table step per cell is within
    a few percent of three steps per cell (convergence), while the free lattice at the same 8 per
    dot is several times further from it. Measured: 0.038 / 0.031 against 0.106 / 0.140."""
    sc, design = folded_checker
    cam = OrthographicCamera((0.06, 0.0))
    p = design.back.grid.pitch[0]
    for light in (-0.02, 0.06):
        lit = CollimatedLight((light, 0.0))
        ref = fast_image(design, lit, cam, grid=sc.dot_grid, sampling=HitSampling(24)).values
        cells = fast_image(design, lit, cam, grid=sc.dot_grid).values
        free = fast_image(design, lit, cam, grid=sc.dot_grid, sampling=HitSampling(lattice="free")).values
        e_cells = np.abs(cells - ref).sum() / ref.sum()
        e_free = np.abs(free - ref).sum() / ref.sum()
        assert e_cells < 0.05 and e_free > 2 * e_cells, (e_cells, e_free)
    tab = hit_table_for(design, sc.dot_grid, HitSampling(24))
    k = p / tab.spacing
    assert abs(k - round(k)) < 1e-9 and round(k) == 3
    # samples between the centres: a whole number of steps plus a half from a cell centre
    off = (tab.origin[1] - design.back.grid.origin[1]) / tab.spacing
    assert abs(off - math.floor(off) - 0.5) < 1e-6


def hit_table_for(design, grid, sampling):
    from passive3d.render.hitplane import hit_table

    return hit_table(design, "display", grid, 0.2, sampling)


def test_kept_camera_weights_give_the_image_of_a_full_integration(folded_checker):
    """A display table keeps each camera's per-pixel weights; a new light under it integrates only
    the cells that can reach that light. The image must be the full integration's: values and lost
    fractions to the bit, missed fractions to round-off, hit + missed + lost = 1 (the camera weight's
    conservation), for collimated and point lights, and a second camera gets weights of its own."""
    from passive3d.render.hitplane import hit_table

    sc, design = folded_checker
    grid = sc.dot_grid
    cams = (OrthographicCamera((0.06, 0.0)), OrthographicCamera((-0.03, 0.04)))
    table = hit_table(design, "display", grid, 0.2, None)
    for cam in cams:
        (vx, vy), z = cam.direction, 80e-3  # lights about the mirror direction -v, so the images are lit
        lights = (CollimatedLight((-vx + 0.03, -vy)), CollimatedLight((-vx - 0.01, -vy)),
                  CollimatedLight((-vx + 0.02, -vy + 0.01)), PointLight((-vx * z, -vy * z, -z), radius=2e-3))
        first = fast_image(design, lights[0], cam, grid=grid, table=table)
        assert not first.meta["camera_kept"]
        for light in lights[1:]:
            kept = fast_image(design, light, cam, grid=grid, table=table)
            fresh = fast_image(design, light, cam, grid=grid, table=hit_table(design, "display", grid, 0.2, None))
            assert kept.meta["camera_kept"] and not fresh.meta["camera_kept"]
            assert (kept.values > 0).mean() > 0.3  # lit over most of the image
            assert np.array_equal(kept.values, fresh.values)
            assert np.array_equal(kept.lost, fresh.lost)
            assert np.abs(kept.missed - fresh.missed).max() < 1e-12
            if isinstance(light, CollimatedLight):  # unit weight: the value is the hit fraction
                assert np.abs(kept.values + kept.lost + kept.missed - 1.0).max() < 1e-12
    assert len(table.camera_sums) == len(cams)


def _every_cell(design, light, camera, grid, table):
    """A display image summed over every cell of each pixel's window with :func:`_pair` (no bound,
    no skipped run): the plain form of the gather, in Python over the compiled helpers."""
    from passive3d.gridkernels import bilinear2_grad, inside, pack_grid
    from passive3d.render import hitplane as hp
    from passive3d.render.cameras import camera_params
    from passive3d.render.lights import light_frame, light_params

    pg, cam = pack_grid(grid), camera_params(camera)
    lt = tuple(float(v) for v in light_params(light))
    fr = tuple(float(v) for v in light_frame(light_params(light)))
    fs, fg, D = table.extra
    h, t0, dd = table.spacing, table.origin, grid.pitch[0]
    vx, vy, rc = cam[1], cam[2], cam[3]
    n0, n1 = table.mx.shape
    out = np.zeros((3,) + grid.shape)
    for p in range(grid.ny * grid.nx):
        iy, ix, Py, Px, front_ok, cx, cy, R, pa0x, pa0y, pa1x, pa1y, J = hp._display_pixel(pg, p, cam, lt, fs, fg,
                                                                                          D, h)
        i0, i1 = hp._window_rows(np.array(t0), h, cy, R, n0)
        W = val = lost = miss = 0.0
        for i in range(i0, i1 + 1):
            yb, j0, j1 = hp._window_row(np.array(t0), h, i, cx, cy, R, n1)
            for j in range(j0, j1 + 1):
                xb = t0[1] + j * h
                ax, ay = (cx - xb) / D + vx, (cy - yb) / D + vy
                wx, wy = table.mx[i, j], table.my[i, j]
                ox, oy = 2 * xb - Px + D * wx, 2 * yb - Py + D * wy
                if not (front_ok and table.alive[i, j] and inside(fg, ox, oy)):
                    c = hp._camera_only(ax - vx, ay - vy, rc, 0.0, -h / D, -h / D, 0.0)
                    W, lost = W + c, lost + c
                    continue
                dk = table.diff[i, j]
                lx, ly, e0x, e0y, e1x, e1y, u0y, u1x = hp._edges_at(*bilinear2_grad(fs, fg, ox, oy), D, h, dd, *dk,
                                                                     xb, yb, Px, Py, wx, wy, pa0x, pa0y, pa1x, pa1y)
                c_cam, c, lw = hp._pair(lt, fr, J, ox, oy, lx, ly, ax - vx, ay - vy, rc, 0.0, u0y, u1x, 0.0,
                                        e0x, e0y, e1x, e1y, pa0x, pa0y, pa1x, pa1y)
                if c_cam > 0:
                    W, val, miss = W + c_cam, val + c * lw, miss + c_cam - c
        out[:, iy, ix] = (val / W, lost / W, miss / W) if W > 0 else (0.0, 1.0, 0.0)
    return out


def test_display_gather_is_the_sum_over_every_cell(folded_checker):
    """The display gather skips cells by rigorous bounds (wholly inside or outside the camera disc,
    beyond the light's reach, whole dark runs): its image must be the plain sum over every cell."""
    from passive3d.render.hitplane import hit_table

    sc, design = folded_checker
    g = sc.dot_grid
    # half-dot pixels: one sample each (no sub-pixels), so the gather's own grid is the crop
    crop = Grid((4, 4), (g.pitch[0] / 2, g.pitch[1] / 2), (g.origin[0] + 13 * g.pitch[0], g.origin[1] + 12 * g.pitch[1]))
    for cam, light in ((OrthographicCamera((0.06, 0.0)), CollimatedLight((-0.03, 0.0))),
                       (OrthographicCamera((-0.03, 0.04)), CollimatedLight((0.04, -0.03))),
                       (OrthographicCamera((0.0, 0.0)), PointLight((0.0, 0.0, -80e-3), radius=2e-3))):
        table = hit_table(design, "display", crop, 0.2, None)
        got = fast_image(design, light, cam, grid=crop, table=table)
        assert not got.meta["camera_kept"] and got.meta["subpixels"] == 1
        want = _every_cell(design, light, cam, crop, table)
        assert (want[0] > 0).all()  # every pixel lit
        for k, a in enumerate((got.values, got.lost, got.missed)):
            np.testing.assert_allclose(a, want[k], rtol=1e-12, atol=1e-14)
