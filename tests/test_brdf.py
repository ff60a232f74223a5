"""Micro-bump BRDFs: a dot's slope histogram is its lobe (Sec. 3.2, ERRATA 5)."""

import numpy as np
import pytest
from scipy import integrate, stats

from passive3d.brdf import Brdf, anisotropic, bump_field, bump_height_1d, isotropic, mirror
from passive3d.errors import SceneError

DOT = 80e-6
N = 200_000
#: histogram tolerance: 40 bins from 2e5 uniform samples have relative
#: Poisson noise ~ 1/sqrt(5000) ~ 1.4%; allow 5 sigma.
HIST_TOL = 0.07


def dot_samples(rng):
    return rng.uniform(-DOT / 2, DOT / 2, N), rng.uniform(-DOT / 2, DOT / 2, N)


def slopes_of(brdf, rng):
    x, y = dot_samples(rng)
    mats = np.zeros((1, 1), dtype=np.int16)
    _, sx, sy = bump_field(x, y, mats, (brdf,), (0.0, 0.0), DOT)
    return sx, sy


def test_uniform_isotropic_histogram():
    rng = np.random.default_rng(0)
    beta = 0.02
    sx, sy = slopes_of(isotropic(beta), rng)
    for s in (sx, sy):
        assert s.min() >= -beta and s.max() <= beta
        hist, _ = np.histogram(s, bins=40, range=(-beta, beta), density=True)
        np.testing.assert_allclose(hist, 1 / (2 * beta), rtol=HIST_TOL)  # Eq. 6 density


def test_anisotropic_lobe_along_x():
    rng = np.random.default_rng(1)
    sx, sy = slopes_of(anisotropic(0.02, "x"), rng)
    assert np.ptp(sy) == 0.0
    hist, _ = np.histogram(sx, bins=40, range=(-0.02, 0.02), density=True)
    np.testing.assert_allclose(hist, 1 / 0.04, rtol=HIST_TOL)
    sx, sy = slopes_of(anisotropic(0.02, "y"), rng)
    assert np.ptp(sx) == 0.0 and sy.max() == pytest.approx(0.02, abs=1e-4)


def test_cropped_lobe_is_uniform_on_visible_window():
    """Fig. 5b: a lobe wider than Ω_M keeps its uniform shape on [-Ω_M, Ω_M]."""
    rng = np.random.default_rng(2)
    wide = isotropic(0.3)
    crop = wide.cropped(0.2)
    assert crop.beta_x == 0.2 and crop.beta_y == 0.2
    sx, _ = slopes_of(crop, rng)
    hist, _ = np.histogram(sx, bins=40, range=(-0.2, 0.2), density=True)
    np.testing.assert_allclose(hist, 1 / 0.4, rtol=HIST_TOL)


def test_gaussian_lobe_matches_truncated_normal():
    rng = np.random.default_rng(3)
    beta = 0.02
    sx, _ = slopes_of(Brdf("glossy", beta, beta, "gaussian"), rng)
    ref = stats.truncnorm(-2, 2, loc=0, scale=beta / 2)
    assert stats.kstest(sx, ref.cdf).pvalue > 1e-3


def test_eq7_paraboloid_slope_range():
    """Eq. 7: (β/Δd)(x - x0)^2 has slopes spanning [-β, β] over the dot."""
    u = np.linspace(-DOT / 2, DOT / 2, 1001)
    h = bump_height_1d(u, 0.01, DOT, "uniform")
    s = np.gradient(h, u, edge_order=2)
    assert s[0] == pytest.approx(-0.01, rel=1e-3) and s[-1] == pytest.approx(0.01, rel=1e-3)
    # zero mean over the dot (Simpson's rule is exact for the quadratic)
    assert abs(integrate.simpson(h, x=u)) < 1e-9 * integrate.simpson(np.abs(h), x=u)


def test_mirror_has_no_bump():
    rng = np.random.default_rng(4)
    sx, sy = slopes_of(mirror(), rng)
    assert not sx.any() and not sy.any()


@pytest.mark.parametrize("kw", [dict(beta_x=-0.1), dict(beta_y=float("nan")), dict(lobe="cosine")])
def test_bad_brdf(kw):
    with pytest.raises(SceneError):
        Brdf("bad", **kw)
