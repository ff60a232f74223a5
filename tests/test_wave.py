"""Wave optics of phase patterns against closed forms, identities and LightPipes (Appendix C)."""

import math

import numpy as np
import pytest

from passive3d.slm.encoding import wrap
from passive3d.wave import (
    WaveError,
    box_average,
    coherence_length,
    far_field_1d,
    far_field_2d,
    local_spectra_average,
    modulation,
    partially_coherent_1d,
    partially_coherent_2d,
    polychromatic_1d,
)
from passive3d.wave.lightfield import geometric_lightfield_1d, lightfield_distance, wave_lightfield_1d

LAM = 633e-9
#: identities that hold exactly on the sample grid (Parseval, Eq. 41 = Eq. 42, 2π wraps): round-off only
EXACT = 1e-9


def test_linear_phase_sends_all_light_to_the_mirror_direction():
    # mirror of slope s under α_in: φ = 4π s x / λ -> all light at α_in + 2 s (Eq. 40)
    n, dx = 4096, 0.5e-6
    dalpha = LAM / (n * dx)
    s, a_in = 17 * dalpha / 2, 5 * dalpha  # 2s and α_in on the frequency grid
    x = np.arange(n) * dx
    alpha, R = far_field_1d(modulation(4 * math.pi * s * x / LAM), dx, LAM, alpha_in=a_in)
    k = int(np.argmax(R))
    assert alpha[k] == pytest.approx(a_in + 2 * s, abs=1e-12)
    assert R[k] * dalpha == pytest.approx(1.0, abs=EXACT)


def test_orientation_plus_x_tilt_moves_energy_to_plus_x():
    n, dx = 512, 1e-6
    x = (np.arange(n) - n / 2) * dx
    for g in (+0.02, -0.02):
        alpha, R = far_field_1d(np.exp(2j * math.pi * g * x / LAM), dx, LAM)
        centroid = np.sum(alpha * R) / np.sum(R)
        assert np.sign(centroid) == np.sign(g)
        assert centroid == pytest.approx(g, abs=LAM / (n * dx))
    # 2D: a tilt along +y moves the spot along +alpha_y only
    X, Y = np.meshgrid(x[:128], x[:96])
    ax, ay, R = far_field_2d(np.exp(2j * math.pi * 0.03 * Y / LAM), (dx, dx), LAM)
    iy, ix = np.unravel_index(np.argmax(R), R.shape)
    assert ax[ix] == pytest.approx(0.0, abs=1e-15)
    assert ay[iy] == pytest.approx(0.03, abs=LAM / (96 * dx))


def test_zero_frequency_sits_at_index_n_over_2():
    for n in (7, 8):
        alpha, R = far_field_1d(np.ones(n), 1e-6, LAM)
        assert alpha[n // 2] == 0.0 and int(np.argmax(R)) == n // 2


@pytest.mark.parametrize("depth", [1.0, 0.5])
def test_blazed_grating_orders_at_grating_equation_angles(depth):
    # sawtooth of period Λ and phase depth depth·2π: order m at α = m λ/Λ with
    # efficiency sinc²(m - depth) (scalar theory of a blazed grating)
    period, per = 40e-6, 400
    dx = period / per
    n_periods = 16
    i = np.arange(per * n_periods)
    phase = 2 * math.pi * depth * (i % per) / per  # exactly periodic samples
    alpha, R = far_field_1d(modulation(phase), dx, LAM)
    dalpha = alpha[1] - alpha[0]
    for m in range(-2, 3):
        k = int(np.argmin(np.abs(alpha - m * LAM / period)))
        assert alpha[k] == pytest.approx(m * LAM / period, abs=1e-12)
        # a finely sampled sawtooth: sinc² up to the pixel envelope sinc²(m/per) ~ 1 - 1e-5
        assert R[k] * dalpha == pytest.approx(np.sinc(m - depth) ** 2, abs=2e-4)
    orders = [int(np.argmin(np.abs(alpha - m * LAM / period))) for m in range(-per // 2, per // 2)]
    assert (R[orders] * dalpha).sum() == pytest.approx(1.0, abs=EXACT)


def test_rect_aperture_gives_sinc_squared():
    # |∫_{-w/2}^{w/2} e^{-2πi α x/λ} dx|² = w² sinc²(w α/λ)
    dx, w = 0.1e-6, 200e-6
    n = int(round(w / dx))
    alpha, R = far_field_1d(np.ones(n), dx, LAM, pad=8)
    sel = np.abs(alpha) < 6 * LAM / w
    expected = (w / LAM) * np.sinc(w * alpha[sel] / LAM) ** 2  # normalised to ∫ dα = 1
    # sampled rect = Dirichlet kernel; it differs from sinc by O((π α dx/λ)²) ≈ 1e-6 here
    np.testing.assert_allclose(R[sel], expected, atol=1e-5 * expected.max())


def test_parseval_energy_is_conserved():
    rng = np.random.default_rng(1)
    a = rng.normal(size=300) + 1j * rng.normal(size=300)
    alpha, R = far_field_1d(a, 2e-6, LAM, pad=3)
    assert np.sum(R) * (alpha[1] - alpha[0]) == pytest.approx(1.0, abs=EXACT)
    ax, ay, R2 = far_field_2d(rng.normal(size=(40, 60)) + 0j, (3e-6, 2e-6), LAM)
    assert R2.sum() * (ax[1] - ax[0]) * (ay[1] - ay[0]) == pytest.approx(1.0, abs=EXACT)
    # box averaging (partial coherence) moves energy but keeps it
    al, Ric = partially_coherent_1d(a, 2e-6, LAM, 0.02, pad=3)
    assert np.sum(Ric) * (al[1] - al[0]) == pytest.approx(1.0, abs=EXACT)


def test_wrapping_by_2pi_at_design_wavelength_changes_nothing():
    x = np.linspace(-1e-3, 1e-3, 4000)
    phase = 4 * math.pi * (30 * x ** 2 + 0.004 * x) / LAM  # hundreds of radians
    _, R = far_field_1d(modulation(phase), x[1] - x[0], LAM)
    for period in (2 * math.pi, 6 * math.pi):
        _, Rw = far_field_1d(modulation(wrap(phase, period)), x[1] - x[0], LAM)
        np.testing.assert_allclose(Rw, R, atol=1e-9 * R.max())
    # at another wavelength the wrap jumps are no longer whole periods: a real difference
    _, R5 = far_field_1d(modulation(phase, LAM, 500e-9), x[1] - x[0], 500e-9)
    _, R5w = far_field_1d(modulation(wrap(phase, 2 * math.pi), LAM, 500e-9), x[1] - x[0], 500e-9)
    assert np.abs(R5w - R5).max() > 0.1 * R5.max()


def test_coherence_length_errata_8():
    assert coherence_length(LAM, math.radians(0.5)) == pytest.approx(72.5e-6, rel=1e-3)
    assert coherence_length(LAM, math.radians(1.0)) == pytest.approx(36.3e-6, rel=1e-3)
    with pytest.raises(WaveError):
        coherence_length(LAM, 0.0)


def test_eq41_box_filter_equals_eq42_windowed_spectra():
    rng = np.random.default_rng(3)
    n, dx = 128, 1e-6
    a = np.exp(1j * np.cumsum(rng.normal(0, 0.4, n)))
    da = 11 * LAM / (n * dx)  # an odd number of frequency samples
    _, R41 = partially_coherent_1d(a, dx, LAM, da)
    _, R42 = local_spectra_average(a, dx, LAM, da)
    np.testing.assert_allclose(R42, R41, atol=EXACT * R41.max())


def test_box_average_fractional_width_and_mass():
    v = np.zeros(101)
    v[50] = 1.0
    out = box_average(v, 6.4)
    assert out.sum() == pytest.approx(1.0, abs=1e-14)
    assert np.count_nonzero(out > 1e-15) == 7  # 5 full taps + 2 fractional
    assert out[50] == pytest.approx(1 / 6.4) and out[47] == pytest.approx(0.7 / 6.4)


def test_partially_coherent_mirror_is_a_box_of_width_delta_a():
    # a tilted mirror seen with resolution Δa: density 1/Δa over [2s - Δa/2, 2s + Δa/2]
    n, dx = 8192, 0.5e-6
    dalpha = LAM / (n * dx)
    s, da = 40 * dalpha / 2, 31 * dalpha
    x = np.arange(n) * dx
    alpha, R = partially_coherent_1d(modulation(4 * math.pi * s * x / LAM), dx, LAM, da)
    inside = np.abs(alpha - 2 * s) < da / 2 - dalpha
    outside = np.abs(alpha - 2 * s) > da / 2 + dalpha
    np.testing.assert_allclose(R[inside], 1 / da, rtol=1e-9)
    assert np.abs(R[outside]).max() < 1e-9 / da


def test_2d_partially_coherent_conserves_energy_and_centres_tilt():
    y, x = np.mgrid[0:108, 0:192] * 8e-6
    ax, ay, R = partially_coherent_2d(modulation(4 * math.pi * 0.01 * x / LAM), (8e-6, 8e-6), LAM,
                                      math.radians(1.0))
    assert R.sum() * (ax[1] - ax[0]) * (ay[1] - ay[0]) == pytest.approx(1.0, abs=EXACT)
    cx = (R.sum(axis=0) * ax).sum() / R.sum()
    assert cx == pytest.approx(0.02, abs=ax[1] - ax[0])


def test_polychromatic_continuous_mirror_is_achromatic_but_wrapped_is_not():
    # A continuous tilted mirror sends every wavelength to 2s. Its 2π-wrapped copy is a
    # blazed grating of period Λ = λ0/(2s): at λ its orders fall at m λ/Λ (grating
    # equation), so at 450 nm none lands near 2s, while at λ0 all light does.
    n, dx = 4000, 0.25e-6
    x = np.arange(n) * dx
    s = 0.01
    phase = 4 * math.pi * s * x / LAM
    lam = np.array([450e-9, LAM])
    w = np.ones(2)
    alpha = np.linspace(-0.1, 0.1, 2001)
    da = math.radians(0.2)
    Rc = polychromatic_1d(phase, dx, LAM, lam, w, da, alpha)
    Rw = polychromatic_1d(wrap(phase, 2 * math.pi), dx, LAM, lam, w, da, alpha)
    near = np.abs(alpha - 2 * s) <= da / 2
    d = alpha[1] - alpha[0]
    # aperture diffraction (λ/1 mm) spills a few % beyond the ±Δa/2 box
    assert (Rc[near] * d).sum() > 0.9
    assert (Rw[near] * d).sum() == pytest.approx(0.5 * (Rc[near] * d).sum(), abs=0.03)
    period = LAM / (2 * s)
    m1 = np.abs(alpha - 450e-9 / period) <= da / 2  # first order at 450 nm
    eff = np.sinc(1 - LAM / 450e-9) ** 2
    assert (Rw[m1] * d).sum() == pytest.approx(0.5 * eff, abs=0.03)


def test_wave_lightfield_of_mirror_matches_geometric():
    # tilted mirror: both models put the light at 2s in every x bin
    n, dx = 8000, 0.25e-6
    x = np.arange(n) * dx
    s = 0.015
    alpha = np.linspace(-0.08, 0.08, 161)
    edges = np.linspace(x[0], x[-1], 11)
    da = math.radians(1.0)
    lw = wave_lightfield_1d(modulation(4 * math.pi * s * x / LAM), dx, LAM, da, alpha, edges)
    lg = geometric_lightfield_1d(x, np.full(n, s), da, alpha, edges)
    peak = alpha[np.argmax(lw.values, axis=0)]
    np.testing.assert_allclose(peak, 2 * s, atol=da / 2)
    # the wave model spreads only the aperture's diffraction (edges) beyond the geometric box
    assert lightfield_distance(lw, lg) < 0.1
    assert lg.on_grid == pytest.approx(1.0, abs=0.05)  # integer box counts on the angle grid


def test_bad_wave_input():
    with pytest.raises(WaveError):
        far_field_1d(np.ones(8), 0.0, LAM)
    with pytest.raises(WaveError):
        far_field_1d(np.zeros(8), 1e-6, LAM)
    with pytest.raises(WaveError):
        wave_lightfield_1d(np.ones(8), 1e-6, LAM, 0.01, np.array([0.1, 0.0]), np.array([0, 1e-6]))


def test_far_field_agrees_with_lightpipes_lens_propagation():
    lp = pytest.importorskip("LightPipes")  # the 'wave' extra; installed in CI
    # far field = focal plane of a lens: x_f = f·α. With f = N dx²/λ the focal
    # samples fall exactly on the FFT's angle grid (Δα = dx/f = λ/(N dx)).
    N, dx = 256, 10e-6
    f = N * dx * dx / LAM
    F = lp.Begin(N * dx, LAM, N)
    F = lp.RectAperture(F, 0.64e-3, 0.96e-3)
    xs = (np.arange(N) - N // 2) * dx
    X, Y = np.meshgrid(xs, xs)
    g = (0.002, -0.001)  # our tilt: phase +2π(g·x)/λ, light to +g
    # tilt plus an astigmatic curvature (radii 0.5 m and -1 m)
    phase = 2 * math.pi * (g[0] * X + g[1] * Y + X ** 2 / 1.0 - Y ** 2 / 2.0) / LAM
    F = lp.MultPhase(F, phase)
    field = np.array(F.field)
    F = lp.Forvard(lp.Lens(F, f), f)
    I_lp = np.asarray(lp.Intensity(F, 0))
    ax, ay, R = far_field_2d(field, (dx, dx), LAM)
    I_lp = I_lp / I_lp.sum()
    R = R / R.sum()
    # independent propagation (spectral Fresnel + lens) vs our FFT: round-off level
    assert np.abs(I_lp - R).sum() < 1e-6
    # and LightPipes' focal plane puts the light's centroid at +f·g (the mean phase
    # gradient; the defocus term averages to zero over the centred aperture)
    cx = (I_lp.sum(axis=0) * xs).sum() / f
    cy = (I_lp.sum(axis=1) * xs).sum() / f
    # the sharp aperture's sinc² tails fold over the sampled angle range and bias
    # the centroid by ~1%
    assert cx == pytest.approx(g[0], rel=0.02)
    assert cy == pytest.approx(g[1], rel=0.02)
