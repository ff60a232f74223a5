"""Fig. 17: geometric vs wave optics of a quadratic surface with a uniform BRDF (App. C.2)."""

import math

import pytest

from passive3d.slm.nyquist import slope_limit
from passive3d.wave.fig17 import Fig17Setup, run
from passive3d.wave.lightfield import lightfield_distance

#: a continuous surface's wave lightfield differs from geometry only by diffraction of the
#: dots' edges and kinks over Δc = λ/Δa ≈ 36 µm of 160 µm dots: under 10 % of the light
CONTINUOUS_MAX_TV = 0.10
#: "indistinguishable": 1 µm pixels (|Δφ| ≤ 0.3π per pixel) move under 2 % of the light
INDISTINGUISHABLE_TV = 0.02
#: "reasonable with weak lobes": 8 µm pixels put most light where geometry does
REASONABLE_MAX_TV = 0.30
#: "loses the lobe's shape": the coarse pitch misplaces at least 40 % and twice the 8 µm share
LOST_MIN_TV = 0.40


@pytest.fixture(scope="module")
def study():
    return run(Fig17Setup(pitches=(1e-6, 8e-6, 24e-6)))


def test_beta_matches_8um_by_eq43():
    s = Fig17Setup()
    assert s.beta == pytest.approx(slope_limit("back", s.wavelength, 8e-6), rel=0.02)
    assert s.delta_a == pytest.approx(math.radians(1.0))


def test_fig17_agreement(study):
    tv = study.distance
    assert tv["continuous"] < CONTINUOUS_MAX_TV
    # 1 µm: indistinguishable from the continuous surface
    assert lightfield_distance(study.wave["1 um"], study.wave["continuous"]) < INDISTINGUISHABLE_TV
    assert abs(tv["1 um"] - tv["continuous"]) < INDISTINGUISHABLE_TV
    # 8 µm: a reasonable approximation; its lobes are weaker than the main lobe
    assert tv["8 um"] < REASONABLE_MAX_TV
    assert study.stray["8 um"] < 0.5
    # 24 µm: the reflectance's shape is lost
    assert tv["24 um"] > LOST_MIN_TV and tv["24 um"] > 2 * tv["8 um"]
    # the ordering of the paper: finer pitch, better agreement
    assert tv["continuous"] <= tv["1 um"] + 1e-3 < tv["8 um"] < tv["24 um"]
