"""The wave simulator of the whole display against energy conservation, closed forms and the ray renderer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from passive3d.brdf import isotropic, mirror
from passive3d.design.basrelief import claim1
from passive3d.geometry import DisplayGeometry
from passive3d.grid import Grid
from passive3d.metrics import rel_l1
from passive3d.render import CollimatedLight, OrthographicCamera, PerspectiveCamera, PointLight, image
from passive3d.render import lights as render_lights
from passive3d.scene import gallery, make_scene
from passive3d.slm import Lut, Orientation, SlmSettings, encode_design
from passive3d.wave import (
    LayerPhases,
    SlmRealism,
    WaveError,
    WaveSettings,
    display_image,
    display_images,
    display_lightfield,
    outgoing_field,
    phases_from_design,
    phases_from_frames,
    phases_from_grey,
    sources,
)
from passive3d.wave.plan import make_plan

LAM = 633e-9
PITCH = 8e-6
DOT = 80e-6
D = 10e-3
C = 9e-3
#: energy balance of a lossless (or accounted) phase-only system before the pupil, in single
#: precision with float64 sums: the round-off of five complex64 FFTs, ~1e-7
PARSEVAL_TOL = 1e-6
#: quantities a periodic window holds exactly (plane waves on frequency bins): single-precision round-off
BIN_TOL = 1e-5
#: a highlight or a feature located by its centroid: a quarter dot
CENTROID_TOL = 0.25 * DOT
#: the plan's least padding against 1600 samples more (measured 0.52 % rel. L1)
PAD_TOL = 0.01
#: 32 directions against 128 (measured 0.41 % rel. L1)
DIRECTIONS_TOL = 0.008


def plane_design(shape=(160, 160), c=C, brdfs=(mirror(),), materials=None, pitch=PITCH, relief=None,
                 layer_pitch=None, dot=DOT, dark_outside=True):
    """A Claim 1 plane at depth c (scene 100 x 100 cells), displayed on a small SLM at D = 10 mm."""
    geom = DisplayGeometry(layer_distance=D, slm_shape=shape, slm_pitch=pitch, angular_range=0.04)
    n = int(round(shape[0] * 0.625)) * pitch
    g = Grid.centered((int(round(n / pitch)),) * 2, pitch)
    depth = np.full(g.shape, c) if relief is None else c + relief(*g.mesh())
    scene = make_scene("plane", depth, g, materials, brdfs, dot)
    lg = None if layer_pitch is None else Grid.centered((int(round(shape[0] * pitch / layer_pitch)),) * 2,
                                                        layer_pitch)
    return claim1(scene, geom, front_grid=lg, back_grid=lg, dark_outside=dark_outside)


def flat_phases(design, back=None):
    f = design.geometry.slm_grid()
    return LayerPhases(np.zeros(f.shape), np.zeros(f.shape) if back is None else back, f, LAM, "design")


def inner(grid, design, margin):
    X, Y = grid.mesh()
    x0, x1, y0, y1 = design.scene.footprint
    return (X > x0 + margin) & (X < x1 - margin) & (Y > y0 + margin) & (Y < y1 - margin)


def dark_centroid(im, design, margin=1.5 * DOT):
    """x centroid (m) of the pixels darker than half the image's median, away from the border."""
    X, _ = im.grid.mesh()
    m = inner(im.grid, design, margin)
    dark = np.where(m, np.clip(0.5 * np.median(im.values[m]) - im.values, 0, None), 0.0)
    return (dark * X).sum() / dark.sum()


# --- light and camera packing ----------------------------------------------------------------


def test_kinds_match_the_renderers_packing():
    assert sources.KIND_COLLIMATED == render_lights.LIGHT_COLLIMATED
    assert sources.KIND_POINT == render_lights.LIGHT_POINT
    s = sources.source_of(CollimatedLight((0.01, -0.002), math.radians(1.0)))
    assert s.centre == (-0.01, 0.002) and s.radius == pytest.approx(math.tan(math.radians(0.5)))
    p = sources.source_of(PointLight((1e-3, 0.0, -0.05), radius=2e-3))
    assert p.position == (1e-3, 0.0, -0.05) and p.radius == 2e-3
    cam = sources.pupil_of(OrthographicCamera((0.003, 0.0), math.radians(1.0), focus_depth=5e-3))
    assert cam.direction == (0.003, 0.0) and cam.focus_depth == 5e-3


def test_disc_samples_fill_the_disc_evenly():
    pts = sources.disc_samples(400, 0.01)
    assert np.all(np.hypot(*pts.T) < 0.01)
    # equal area: the fraction inside half the radius is a quarter
    assert np.mean(np.hypot(*pts.T) < 0.005) == pytest.approx(0.25, abs=0.01)
    assert np.abs(pts.mean(axis=0)).max() < 2e-4


# --- energy ----------------------------------------------------------------------------------


@pytest.mark.parametrize("precision", ["single", "double"])
def test_energy_is_conserved_before_the_pupil(precision):
    """Apertures, gaps and band limit account for every watt: incident = outgoing + lost."""
    d = plane_design(brdfs=(isotropic(0.01),))
    st = WaveSettings(n_directions=4, precision=precision,
                      realism=SlmRealism(fill_factor=0.9, gap_amplitude=0.3), max_angle=0.06)
    im = display_image(d, CollimatedLight((0.01, 0.0)), OrthographicCamera((-0.01, 0.0)), settings=st)
    e = im.energy
    assert e.residual < PARSEVAL_TOL
    assert e.outgoing + sum(e.lost.values()) == pytest.approx(1.0, abs=PARSEVAL_TOL)
    assert e.lost["back"] > 0.01 and e.lost["front_gaps"] > 0.01  # the accounting is not vacuous
    assert 0 < e.pupil[0] < e.outgoing


def test_image_holds_the_power_through_the_pupil():
    """The pixels' values integrate to the power the pupil passes (no light lost or gained after the pupil).

    ``value = Σ_j w_j <|u_j|²>_pixel / (π r_c²)`` with ``Σ_j w_j = π r_l²`` and unit
    plane waves over the SLM's area A, so ``Σ value · A_pixel = pupil · A r_l² / r_c²``,
    ``pupil`` the fraction of the incident power through it. Pixels covering the SLM and
    its surroundings (the light leaving the display lies there but for diffraction tails):
    the two agree within 1 %, at the mirror pair and in the lobe's flank (a glossy plane).
    """
    d = plane_design(brdfs=(isotropic(0.01),))
    light = CollimatedLight((0.01, 0.0))
    cams = [OrthographicCamera((-0.01, 0.0)), OrthographicCamera((0.0, 0.0))]
    grid = Grid.centered((22, 22), DOT)
    ims = display_images(d, light, cams, grid=grid, settings=WaveSettings(n_directions=8))
    f = d.geometry.slm_grid()
    area = f.shape[0] * f.pitch[0] * f.shape[1] * f.pitch[1]
    for im, cam in zip(ims, cams):
        held = im.values.sum() * grid.pitch[0] * grid.pitch[1]
        passed = im.energy.pupil[cams.index(cam)] * area * (light.radius / cam.radius) ** 2
        assert passed > 0.01 * area
        assert held == pytest.approx(passed, rel=0.01)


def test_lossless_periodic_display_keeps_all_its_power():
    """Phase-only layers that tile the plane (no aperture, no gaps): outgoing = incident."""
    d = plane_design(shape=(64, 64))
    rng = np.random.default_rng(3)
    f = d.geometry.slm_grid()
    ph = LayerPhases(rng.uniform(0, 2 * math.pi, f.shape), rng.uniform(0, 6 * math.pi, f.shape), f, LAM, "design")
    st = WaveSettings(n_directions=3, boundary="periodic", oversample=3)
    im = display_image(d, CollimatedLight(), OrthographicCamera(), settings=st, phases=ph,
                       grid=Grid.centered((4, 4), DOT))
    assert im.energy.outgoing == pytest.approx(1.0, abs=PARSEVAL_TOL)
    assert all(abs(v) < PARSEVAL_TOL for v in im.energy.lost.values())


# --- flat layers -------------------------------------------------------------------------------


def test_flat_front_and_flat_mirror_reflect_specularly():
    """Flat phases: all light leaves at the input direction (periodic window: one frequency bin)."""
    d = plane_design(shape=(64, 64))
    light = CollimatedLight((-0.012, 0.004))
    out = outgoing_field(d, light, settings=WaveSettings(boundary="periodic"), phases=flat_phases(d))
    P = out.power()
    iy, ix = np.unravel_index(np.argmax(P), P.shape)
    fy, fx = out.window.frequencies()
    ax, ay = sources.central_tangent(sources.source_of(light))
    L = out.window.size
    assert fx[ix] * LAM == pytest.approx(ax / math.hypot(1, math.hypot(ax, ay)), abs=LAM / L[1] / 2)
    assert fy[iy] * LAM == pytest.approx(ay / math.hypot(1, math.hypot(ax, ay)), abs=LAM / L[0] / 2)
    assert P[iy, ix] / out.incident == pytest.approx(1.0, abs=BIN_TOL)


def test_flat_mirror_value_is_the_disc_ratio_and_matches_the_renderer():
    """Light disc (0.5 deg) inside the camera's (1 deg): the value is r_l^2 / r_c^2 = 0.25.

    Periodic window: exact; absorbing SLM apertures: the interior agrees with the ray
    renderer (hit-plane estimator, whose flat-mirror value is exact) to the aperture's
    diffraction ringing (the renderer's display value here is within 0.6 % of the closed form).
    The back layer continues the mirror beyond the footprint (``dark_outside=False``), so the
    SLMs are the only apertures: Claim 1's dark border makes the footprint's edge a hard one,
    whose Fresnel ringing (scale sqrt(λ 2c) = 107 um) reaches 3.2 % two dots inside.
    """
    d = plane_design(dark_outside=False)
    light, cam = CollimatedLight((0.005, 0.0), math.radians(0.5)), OrthographicCamera((-0.005, 0.0))
    expect = (light.radius / cam.radius) ** 2
    per = display_image(d, light, cam, phases=flat_phases(d), grid=Grid.centered((6, 6), DOT),
                        settings=WaveSettings(n_directions=32, boundary="periodic"))
    np.testing.assert_allclose(per.values, expect, atol=BIN_TOL)
    # beyond both discs: dark
    far = display_image(d, light, OrthographicCamera((-0.005 + 2.5 * cam.radius, 0.0)), phases=flat_phases(d),
                        grid=Grid.centered((6, 6), DOT), settings=WaveSettings(n_directions=8, boundary="periodic"))
    assert np.abs(far.values).max() < BIN_TOL
    geo = image(d, light, cam, estimator="hitplane")
    wav = display_image(d, light, cam, settings=WaveSettings(n_directions=32))
    m = inner(geo.grid, d, 2 * DOT)
    assert np.abs(geo.values[m] / expect - 1).max() < 0.02
    # measured: 0.993-1.002 of r_l^2/r_c^2 over the interior, 0.9988 on the mean
    assert np.abs(wav.values[m] / expect - 1).max() < 0.015
    assert abs(wav.values[m].mean() / expect - 1) < 0.005


def test_a_spectrum_sums_its_wavelengths():
    """Under a 20 nm LED (11 wavelengths) a flat mirror still gives r_l²/r_c² at every wavelength,
    and the energy balances; the sampling is checked at the shortest wavelength."""
    from passive3d.wave.spectra import led
    d = plane_design(shape=(64, 64))
    lam, w = led(LAM, 20e-9)
    light, cam = CollimatedLight((0.005, 0.0), math.radians(0.5)), OrthographicCamera((-0.005, 0.0))
    st = WaveSettings(n_directions=8, boundary="periodic", wavelengths=tuple(lam), weights=tuple(w))
    im = display_image(d, light, cam, phases=flat_phases(d), grid=Grid.centered((4, 4), DOT), settings=st)
    np.testing.assert_allclose(im.values, (light.radius / cam.radius) ** 2, atol=BIN_TOL)
    assert len(im.plan.windows) == 11 and im.energy.residual < PARSEVAL_TOL
    assert im.plan.angles["nyquist"] == pytest.approx(lam.min() / (2 * PITCH))


# --- gratings ---------------------------------------------------------------------------------


def dirichlet(m, n, q):
    """|(1/q) Σ_s exp(-2πi m s/(n q))|: a piecewise-constant cell sampled q times (-> sinc(m/n))."""
    th = 2 * math.pi * m / (n * q)
    return 1.0 if m % (n * q) == 0 else abs(math.sin(q * th / 2) / (q * math.sin(th / 2)))


def grating_orders(q, lam=LAM, realism=SlmRealism(), n_cells=4, use_grey=True):
    """Back layer: a staircase blazed grating of n_cells cells per 2π (grey levels of a 2π LUT)."""
    d = plane_design(shape=(8, 64))
    settings = SlmSettings(LAM, PITCH, 2 * math.pi, shape=(8, 64), lut=Lut.for_range(2 * math.pi))
    grey = np.tile((np.arange(64) % n_cells) * (256 // n_cells), (8, 1)).astype(np.uint8)
    ph = phases_from_grey(np.zeros_like(grey), grey, settings) if use_grey else None
    st = WaveSettings(boundary="periodic", oversample=q, realism=realism, front_realism=SlmRealism(),
                      wavelengths=(lam,), weights=(1.0,))
    out = outgoing_field(d, sources.Collimated((0.0, 0.0), 0.0), settings=st, phases=ph)
    P = out.power()[0] / out.incident
    periods = 64 // n_cells
    _, fx = out.window.frequencies()
    return {m: float(P[(m * periods) % P.size]) for m in range(-q * n_cells // 2, q * n_cells // 2)}, fx, periods


@pytest.mark.parametrize("q", [4, 8, 16])
def test_blazed_grating_orders_have_piecewise_constant_cell_efficiencies(q):
    """Orders at sin α = mλ/Λ; a staircase of 4 cells sends order m ≡ 1 (mod 4) the power
    |D_q(m/4)|² (exactly, the cells sampled q times), which tends to sinc²(m/4)."""
    eta, fx, periods = grating_orders(q)
    period = 4 * PITCH
    assert fx[periods] * LAM == pytest.approx(LAM / period, rel=1e-12)  # sin α of order 1
    for m, e in eta.items():
        expect = dirichlet(m, 4, q) ** 2 if m % 4 == 1 else 0.0
        assert e == pytest.approx(expect, abs=BIN_TOL), m
    assert sum(eta.values()) == pytest.approx(1.0, abs=PARSEVAL_TOL)
    if q == 16:
        for m in (1, -3, 5):
            assert eta[m] == pytest.approx(np.sinc(m / 4) ** 2, abs=3e-3)


def test_grating_at_another_wavelength_scales_its_phase():
    """Shown at λ, the λ0 staircase has depth 2π λ0/λ: order m gets
    |sin(π(a-m)) / (4 sin(π(a-m)/4))|² |D_q(m/4)|² with a = λ0/λ (orders at mλ/Λ)."""
    lam, q = 560e-9, 8
    eta, fx, periods = grating_orders(q, lam=lam)
    a = LAM / lam
    for m in (-3, -1, 0, 1, 2, 5):
        th = math.pi * (a - m)
        stair = abs(math.sin(th) / (4 * math.sin(th / 4)))
        assert eta[m] == pytest.approx((stair * dirichlet(m, 4, q)) ** 2, abs=BIN_TOL), m
    assert fx[periods] * lam == pytest.approx(lam / (4 * PITCH), rel=1e-12)


def test_fill_factor_moves_light_into_the_zero_order():
    """Gaps of amplitude a_g frame the modulating F x F square of each cell (F = 0.75: 12 of
    16 samples per axis). The active parts' phases 0, π/2, π, 3π/2 cancel in the zero order,
    which keeps the gaps' mean field a_g (1 - F²); order 1 gets F² |(1/q) Σ_active
    exp(-2πi s/(4q))|² (-> F⁴ sinc²(F/4)). The front SLM is ideal here."""
    q, F, ag = 16, 0.75, 0.5
    eta, _, _ = grating_orders(q, realism=SlmRealism(fill_factor=F, gap_amplitude=ag))
    s = np.arange(2, 14)
    first = abs(np.exp(-2j * math.pi * s / (4 * q)).sum() / q) ** 2
    assert eta[0] == pytest.approx((ag * (1 - F * F)) ** 2, abs=BIN_TOL)
    assert eta[1] == pytest.approx(F * F * first, abs=BIN_TOL)
    assert eta[1] == pytest.approx((F * F * np.sinc(F / 4)) ** 2, abs=2e-3)


def test_fringing_blurs_the_staircase_out_of_the_first_order():
    eff = [grating_orders(16, realism=SlmRealism(fringing=w))[0][1] for w in (0.0, 2e-6, 4e-6)]
    assert eff[0] > eff[1] > eff[2]
    assert eff[0] - eff[2] > 0.05


def test_a_tilt_of_the_back_layer_deflects_by_twice_its_slope():
    """Orientation: a mirror of slope +s along x sends the light to α_in + 2s (+x), none to -x."""
    d = plane_design(shape=(32, 64))
    f = d.geometry.slm_grid()
    X, _ = f.mesh()
    s = 0.008
    ph = flat_phases(d, back=4 * math.pi * s * X / LAM)
    out = outgoing_field(d, sources.Collimated((0.0, 0.0), 0.0), settings=WaveSettings(oversample=2), phases=ph)
    P = out.power()
    fy, fx = out.window.frequencies()
    ax = (P.sum(axis=0) * fx * LAM).sum() / P.sum()
    assert ax == pytest.approx(2 * s, abs=5e-4)


# --- what the SLMs show -----------------------------------------------------------------------


def test_frames_read_back_in_the_designs_orientation():
    d = plane_design(brdfs=(isotropic(0.01),))
    plain = SlmSettings.from_design(d)
    flipped = SlmSettings.from_design(d, orientation={"front": Orientation(True, False),
                                                      "back": Orientation(True, True)})
    a = phases_from_frames(encode_design(d, plain), plain)
    b = phases_from_frames(encode_design(d, flipped), flipped)
    np.testing.assert_array_equal(a.front, b.front)
    np.testing.assert_array_equal(a.back, b.back)
    # the grey frames as exported (mirrored) give the same phases
    fr = {f.layer: f for f in encode_design(d, flipped)}
    c = phases_from_grey(fr["front"].grey, fr["back"].grey, flipped)
    np.testing.assert_array_equal(a.back, c.back)
    # the displayed phase is the design's up to one LUT step, modulo the wrap period
    des = phases_from_design(d, "wrapped")
    err = np.angle(np.exp(1j * (a.back - des.back)))
    assert np.abs(err).max() <= plain.lut.step + 1e-12


def test_frames_and_float_phases_give_nearly_the_same_image():
    d = plane_design(brdfs=(isotropic(0.006),))
    light, cam = CollimatedLight((0.004, 0.0)), OrthographicCamera((-0.004, 0.0))
    # one plan for both: the planner's least q reads the phase steps, which the 8-bit frames of
    # the folded bumps put just over its q = 1 threshold (q = 1 vs 2 alone moves this image by 5 %)
    st = WaveSettings(n_directions=8, oversample=2)
    a = display_image(d, light, cam, settings=st)
    b = display_image(d, light, cam, settings=WaveSettings(n_directions=8, phases="design", oversample=2))
    assert a.values.mean() > 0.1
    assert rel_l1(a.values, b.values) < 0.02


@pytest.mark.parametrize("boundary", ["absorbing", "periodic"])
def test_aperture_rows_pipeline_is_the_plain_angular_spectrum(boundary):
    """The simulator carries only the SLMs' rows and transforms along rows (a transposed free
    space, a shifted front spectrum when directions snap); numpy's fft2 in double precision on
    the whole window, the same four steps, gives the same outgoing spectrum to round-off."""
    d = plane_design()
    f = d.geometry.slm_grid()
    X, Y = f.mesh()
    back = 3.0 * np.sin(2 * np.pi * X / 0.3e-3) * np.cos(2 * np.pi * Y / 0.2e-3) + 40.0 * X / 1e-3
    front = 1.5 * np.cos(2 * np.pi * (X + Y) / 0.25e-3)
    ph = LayerPhases(front, back, f, LAM, "design")
    light = CollimatedLight((0.004, -0.002))
    offset = (0.0012, -0.0007)
    out = outgoing_field(d, light, offset=offset, settings=WaveSettings(precision="double", boundary=boundary),
                         phases=ph)
    win = out.window
    q = win.oversample
    rows, cols = win.aperture_slices
    T1, R2 = np.zeros(win.shape, complex), np.zeros(win.shape, complex)
    T1[rows, cols] = np.repeat(np.repeat(np.exp(1j * front), q, 0), q, 1)
    R2[rows, cols] = np.repeat(np.repeat(np.exp(1j * back), q, 0), q, 1)
    fy, fx = win.frequencies()
    s2 = LAM ** 2 * (fx[None, :] ** 2 + fy[:, None] ** 2)
    H = np.exp(1j * D * 2 * np.pi / LAM * (np.sqrt(1 - s2) - 1))
    if boundary == "periodic":  # the direction snapped to the window's bins
        (Ly, Lx), a = win.size, (-light.direction[0] + offset[0], -light.direction[1] + offset[1])
        n = LAM * math.hypot(1, math.hypot(*a))
        k = (round((a[0] / n - win.carrier[0]) * Lx) / Lx, round((a[1] / n - win.carrier[1]) * Ly) / Ly)
    else:
        a = (-light.direction[0] + offset[0], -light.direction[1] + offset[1])
        n = LAM * math.hypot(1, math.hypot(*a))
        k = (a[0] / n - win.carrier[0], a[1] / n - win.carrier[1])
    gx, gy = win.grid.mesh()
    if boundary == "periodic":  # a shifted spectrum is the plane wave of phase 0 at the first sample
        gx, gy = gx - gx[0, 0], gy - gy[0, 0]
    u = T1 * np.exp(2j * np.pi * (k[0] * gx + k[1] * gy))
    u = np.fft.ifft2(np.fft.fft2(u) * H) * R2
    U = np.fft.fft2(np.fft.ifft2(np.fft.fft2(u) * H) * T1)
    assert np.abs(out.spectrum - U).max() < 1e-9 * np.abs(U).max()


def test_single_precision_is_accurate_enough():
    d = plane_design(brdfs=(isotropic(0.006),))
    light, cam = CollimatedLight((0.004, 0.0)), OrthographicCamera((-0.004, 0.0))
    a = display_image(d, light, cam, settings=WaveSettings(n_directions=4))
    b = display_image(d, light, cam, settings=WaveSettings(n_directions=4, precision="double"))
    assert rel_l1(a.values, b.values) < 1e-5


# --- geometry of the images -------------------------------------------------------------------


def test_point_light_highlight_at_its_mirror_image():
    """A Claim 1 mirror plane at c, point light at (x_L, 0, -H), camera tangent v: the
    highlight is the light's mirror image seen along v, centred on x_L + (2c + H) v
    (the ray renderer: 0.2120 mm; the wave image, measured: 0.2039 mm)."""
    d = plane_design(shape=(240, 240))
    H, xl, v = 10e-3, 0.1e-3, 0.004
    light = PointLight((xl, 0.0, -H), radius=0.1e-3)
    im = display_image(d, light, OrthographicCamera((v, 0.0), math.radians(0.5)),
                       settings=WaveSettings(n_directions=24))
    X, _ = im.grid.mesh()
    w = np.clip(im.values, 0, None)
    got = (w * X).sum() / w.sum()
    assert abs(got - (xl + (2 * C + H) * v)) < CENTROID_TOL
    assert im.values.max() > 0.5


def patch_design():
    """A mirror plane at c with a dim (β = 0.02) 3 x 3-dot patch in its middle."""
    mats = np.zeros((15, 15), dtype=np.int16)
    mats[6:9, 6:9] = 1
    return plane_design(shape=(240, 240), brdfs=(mirror(), isotropic(0.02)), materials=mats)


def test_bas_relief_parallax_is_2c_omega():
    """The patch seen along v = ±Ω with the light mirrored moves by 2cΩ (x = X + c v for a
    telecentric camera focused at z = 0); 2.25 dots here (ray renderer: 0.17986 mm of 0.18)."""
    d = patch_design()
    om = 0.01
    xs = [dark_centroid(display_image(d, CollimatedLight((-v, 0.0)), OrthographicCamera((v, 0.0)),
                                      settings=WaveSettings(n_directions=16)), d) for v in (-om, om)]
    assert abs((xs[1] - xs[0]) - 2 * C * om) < CENTROID_TOL


def test_views_share_one_propagation():
    d = plane_design(brdfs=(isotropic(0.006),))
    light = CollimatedLight((0.004, 0.0))
    cams = [OrthographicCamera((-0.004, 0.0)), OrthographicCamera((0.0, 0.002))]
    st = WaveSettings(n_directions=4)
    both = display_images(d, light, cams, settings=st)
    one = display_image(d, light, cams[1], settings=st)
    # same samples, the second view's pupil alone: identical up to the plan's camera reach
    assert rel_l1(both[1].values, one.values) < 1e-5


def test_focus_moves_the_image_of_a_tilted_beam():
    """Focused at depth z_f, a ray leaving x toward α lands at x - z_f α (the renderer's rule):
    the patch's image moves by -z_f v."""
    d = patch_design()
    v, zf = 0.008, 9e-3
    cx = [dark_centroid(display_image(d, CollimatedLight((-v, 0.0)), OrthographicCamera((v, 0.0), focus_depth=z),
                                      settings=WaveSettings(n_directions=8)), d) for z in (0.0, zf)]
    assert abs((cx[1] - cx[0]) + zf * v) < CENTROID_TOL


# --- lightfield --------------------------------------------------------------------------------


def test_mirror_lightfield_is_a_unit_band_at_the_input_direction():
    """Flat layers: per x bin, Σ_α L Δα = 1 (the renderer's normalisation), centred on α_in.

    Periodic window: exactly. SLM apertures (1.28 mm tall, 20 mm round trip): the strip at
    the frame's centre sits on the Fresnel pattern of the frame's y edges (Fresnel number
    ~65, ripple ~±10 %): measured 1.047 on the row's mean, up to 11 % per 0.1 mm bin.
    """
    d = plane_design(shape=(160, 240))
    a_in = 0.006
    kw = dict(angular_size=math.radians(0.5), phases=flat_phases(d), x_range=(-0.5e-3, 0.5e-3),
              a_range=(-0.024, 0.024), bins=(10, 12))
    for boundary, tol in (("periodic", BIN_TOL), ("absorbing", 0.06)):
        lf = display_lightfield(d, a_in, settings=WaveSettings(n_directions=8, boundary=boundary), **kw)
        da = np.diff(lf.a_edges)[0]
        mass = lf.values.sum(axis=0) * da
        if boundary == "periodic":
            np.testing.assert_allclose(mass, 1.0, atol=tol)
        assert mass.mean() == pytest.approx(1.0, abs=tol)
        ac = 0.5 * (lf.a_edges[1:] + lf.a_edges[:-1])
        centroid = (lf.values * ac[:, None]).sum() / lf.values.sum()
        assert centroid == pytest.approx(a_in, abs=da / 4)


# --- bad input ----------------------------------------------------------------------------------


def test_bad_input_gives_one_line_errors():
    d = plane_design()
    light, cam = CollimatedLight(), OrthographicCamera()
    s = SlmSettings.from_design(d)
    with pytest.raises(WaveError, match=r"front frame is 100x160 cells but the SLM has 160x160"):
        phases_from_grey(np.zeros((100, 160), np.uint8), np.zeros((160, 160), np.uint8), s)
    with pytest.raises(WaveError, match=r"use oversample >= 2"):  # the camera 0.06 off the light's mirror
        display_image(d, CollimatedLight((0.03, 0.0)), OrthographicCamera((0.03, 0.0)),
                      settings=WaveSettings(oversample=1))
    with pytest.raises(WaveError, match=r"padding of 10 samples .* use padding >= "):
        display_image(d, light, cam, settings=WaveSettings(padding=10))
    with pytest.raises(WaveError, match=r"GiB .* max_memory"):
        display_image(d, light, cam, settings=WaveSettings(max_memory=1e6))
    with pytest.raises(WaveError, match="telecentric"):
        display_image(d, light, PerspectiveCamera((0, 0, -0.1)))
    with pytest.raises(WaveError, match="side"):
        display_image(d, light, cam, side="target")
    with pytest.raises(WaveError, match="beyond the simulated window"):
        display_image(d, light, cam, grid=Grid.centered((4, 4), 1e-3))


def test_plan_reports_padding_and_memory_before_allocating():
    d = plane_design()
    ph = phases_from_design(d)
    plan = make_plan(ph, D, sources.source_of(CollimatedLight((0.01, 0.0))),
                     (sources.pupil_of(OrthographicCamera((-0.01, 0.0))),), WaveSettings())
    js = plan.to_json()
    # padding covers D tan(angle) for the band around the carrier (-0.01)
    s = 0.01 + js["band_sine"][0]
    assert js["padding_m"][1] >= D * s / math.sqrt(1 - s * s)
    assert js["memory_bytes"] == 7 * js["window_shape"][0] * js["window_shape"][1] * 8


# --- convergence -------------------------------------------------------------------------------


def glossy():
    """A glossy plane (β = 0.007, the bunny's background), lit 0.006 off axis, seen at the mirror direction."""
    return (plane_design(brdfs=(isotropic(0.007),)), CollimatedLight((0.006, 0.0)),
            OrthographicCamera((-0.006, 0.0)))


@pytest.mark.slow
def test_converges_in_padding():
    """More padding than the plan's least (the walk over D, the camera's kernel) moves the image
    by little: measured 0.52 %, 0.08 %, 0.07 %, 0.19 % rel. L1 at +0, +200, +400, +800 samples
    from +1600 (8 um samples, a 2 mm window): what is left is the pupil's sampling on the
    window's frequency grid (28 bins per radius here, 260 on the prototype), not wrap-around."""
    d, light, cam = glossy()
    # the plain spiral: the same directions at every padding (grouped reads shift spectra by whole
    # bins of the window, and whether they apply depends on the bins' size)
    base = display_image(d, light, cam, settings=WaveSettings(n_directions=8, sub_directions=1))
    p = max(base.plan.padding)
    ims = [base.values] + [display_image(d, light, cam, settings=WaveSettings(n_directions=8, sub_directions=1,
                                                                              padding=p + e)).values
                           for e in (200, 400, 1600)]
    steps = [rel_l1(v, ims[-1]) for v in ims[:-1]]
    assert steps[0] < PAD_TOL and max(steps[1:]) < PAD_TOL / 3, steps
    with pytest.raises(WaveError, match="padding"):
        display_image(d, light, cam, settings=WaveSettings(n_directions=8, padding=p // 4))


@pytest.mark.slow
def test_converges_in_the_number_of_directions():
    """The light's disc sampled by 8, 32, 128 directions on the plain spiral: measured 1.06 % and 0.41 %
    rel. L1 from 128."""
    d, light, cam = glossy()
    ims = {n: display_image(d, light, cam, settings=WaveSettings(n_directions=n, sub_directions=1)).values
           for n in (8, 32, 128)}
    d8, d32 = rel_l1(ims[8], ims[128]), rel_l1(ims[32], ims[128])
    assert d32 < 0.6 * d8 and d32 < DIRECTIONS_TOL


@pytest.mark.slow
def test_grouped_spiral_converges_faster_than_the_plain_spiral():
    """bunny-front's frames cut to their central 300 x 300 cells (2.4 mm; frequency bins of 1.8 % of the
    light's radius, fine enough for the reads), a 1 deg light and view
    at the mirror pair, 16 x 16 dots, against 256 directions on the plain spiral (each read at
    its own direction): the default rule (the pupil read at the 4 directions of each member's
    group) is closer at 16 and at 32 members than the plain spiral with as many, and closer at 32
    than at 16. Measured: 3.6 % and 1.9 % grouped, 4.9 % and 3.2 % plain."""
    scene, geom = gallery.load("bunny-front")
    d = claim1(scene, geom)
    full = phases_from_design(d)
    ny, nx = full.frame.shape
    cut = (slice((ny - 300) // 2, (ny - 300) // 2 + 300), slice((nx - 300) // 2, (nx - 300) // 2 + 300))
    ph = LayerPhases(full.front[cut], full.back[cut], Grid.centered((300, 300), full.pitch), full.wavelength,
                     full.source)
    light = CollimatedLight((0.01, 0.005), math.radians(1.0))
    cam = OrthographicCamera((-0.01, -0.005), math.radians(1.0))
    grid = Grid.centered((16, 16), scene.dot_size)

    def img(n, sub):
        st = WaveSettings(n_directions=n, sub_directions=sub)
        return display_image(d, light, cam, grid=grid, settings=st, phases=ph).values

    ref = img(256, 1)
    grouped = {n: rel_l1(img(n, 2), ref) for n in (16, 32)}
    plain = {n: rel_l1(img(n, 1), ref) for n in (16, 32)}
    assert grouped[32] < grouped[16] and all(grouped[n] < plain[n] for n in grouped), (grouped, plain)


@pytest.mark.slow
def test_converges_in_samples_per_cell():
    """2, 4, 8 samples per cell (the same band, 0.079): the cells' envelope converges to sinc.
    Measured: 1.19 % (2) and 0.13 % (4) rel. L1 from 8."""
    d, light, cam = glossy()
    ims = {q: display_image(d, light, cam, settings=WaveSettings(n_directions=8, oversample=q, max_angle=0.079))
           for q in (2, 4, 8)}
    d2, d4 = rel_l1(ims[2].values, ims[8].values), rel_l1(ims[4].values, ims[8].values)
    assert d4 < 0.25 * d2 and d4 < 0.003


@pytest.mark.slow
def test_finer_cells_converge_to_the_ray_renderer():
    """The same design (a 1.5 um dome on a mirror plane at 8 mm, on a 1 um grid) shown on SLMs
    of 8, 4, 2, 1 um (simulated at 1 um samples, band 0.08): the wave image approaches the
    ray renderer's (hit-plane) image. Measured rel. L1: 0.182, 0.068, 0.048, 0.045; what is
    left at 1 um is diffraction (the dome's flanks, the 1.28 mm SLMs' edges)."""
    c = 8e-3

    def dome(X, Y):
        return 1.5e-6 * np.exp(-(X ** 2 + Y ** 2) / (2 * 0.12e-3 ** 2))

    d = plane_design(c=c, relief=dome, layer_pitch=1e-6)
    light, cam = CollimatedLight((0.0, 0.0)), OrthographicCamera((0.0, 0.0))
    geo = image(d, light, cam, estimator="hitplane")
    m = inner(geo.grid, d, 1.5 * DOT)
    err = []
    for p in (8e-6, 4e-6, 2e-6, 1e-6):
        n = int(round(160 * PITCH / p))
        ph = phases_from_design(d, "frames", SlmSettings(LAM, p, 6 * math.pi, shape=(n, n)))
        im = display_image(d, light, cam, phases=ph,
                           settings=WaveSettings(n_directions=16, oversample=int(round(p / 1e-6)), max_angle=0.08))
        err.append(rel_l1(im.values[m], geo.values[m]))
    assert all(b < a for a, b in zip(err, err[1:])), err
    assert err[0] > 0.12 and err[-1] < 0.06
