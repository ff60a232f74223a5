"""Claim 2 and the slope report against the paper's numbers (Secs. 3.3, 5, 6.2; ERRATA 3-4)."""

import math

import numpy as np
import pytest

from passive3d import prototype
from passive3d.brdf import isotropic, mirror
from passive3d.design.basrelief import claim1
from passive3d.design.feasibility import depth_interval, slope_report
from passive3d.geometry import DisplayGeometry, nyquist_slope_bound
from passive3d.grid import Grid
from passive3d.scene import make_scene


def test_prototype_slope_bound():
    # Eq. 19: 633 nm / (4 * 8 um) = 0.01978 = 1.133 deg (ERRATA 9)
    assert prototype().slope_bound == pytest.approx(0.0198, abs=5e-5)
    assert math.degrees(math.atan(nyquist_slope_bound(633e-9, 8e-6))) == pytest.approx(1.133, abs=1e-3)


def test_prototype_depth_range_mirror():
    """Sec. 6.2: D = 35 mm, S_M = 0.02, W = 15.4/2 mm, mirror: about [30, 42] mm."""
    D, W, S = 35e-3, 15.4e-3 / 2, 0.02
    iv = depth_interval(D, W, S, 0.0)
    # independent closed form of |D - c| W / (2 D c) <= S (both layers agree for a mirror)
    k = 2 * D * S / W
    assert iv.lo == pytest.approx(D / (1 + k), rel=1e-9)
    assert iv.hi == pytest.approx(D / (1 - k), rel=1e-9)
    assert abs(iv.lo * 1e3 - 30) < 0.6 and abs(iv.hi * 1e3 - 42) < 1.0


def test_prototype_depth_range_brdf():
    """Sec. 6.2: with BRDF slopes of ±0.01 the range narrows to about [32, 38] mm."""
    D, W, S = 35e-3, 15.4e-3 / 2, 0.02
    iv = depth_interval(D, W, S, 0.01)
    assert abs(iv.lo * 1e3 - 32) < 0.5 and abs(iv.hi * 1e3 - 38) < 0.5
    # at the ends the back-layer budget of Eq. 8 (image width (D/c) W) is exactly used up
    for c in (iv.lo, iv.hi):
        need = abs(D - c) * (D / c) * W / (2 * D * D) + (c / D) * 0.01
        assert need == pytest.approx(S, rel=1e-9)


@pytest.mark.parametrize("c,S_M,S_brdf,feasible", [
    (0.010, 0.4, 0.2, True),    # Fig. 6(b) top
    (0.015, 0.4, 0.2, True),    # Fig. 6(b) bottom
    (0.010, 0.3, 0.2, False),   # Fig. 6(c) top
    (0.015, 0.3, 0.2, True),    # Fig. 6(c) bottom
    (0.010, 0.3, 0.04, True),   # Fig. 6(d)
])
def test_fig6_statements(c, S_M, S_brdf, feasible):
    """ERRATA 4: D = 2 cm, W = 1 cm; the five Fig. 6 statements."""
    iv = depth_interval(0.02, 0.01, S_M, S_brdf)
    assert (iv.lo <= c <= iv.hi) == feasible


def test_no_depth_when_brdf_alone_exceeds_bound():
    iv = depth_interval(0.035, 0.005, 0.02, 0.03)
    assert iv.empty


def _plane_design(c, width, beta, S=0.02, D=35e-3):
    pitch = 20e-6
    n = int(round(width / pitch))
    g = Grid.centered((n, n), pitch)
    brdf = isotropic(beta) if beta else mirror()
    scene = make_scene("plane", np.full(g.shape, c), g, None, [brdf], 100e-6)
    geom = DisplayGeometry(layer_distance=D, slm_shape=(700, 700), slm_pitch=pitch,
                           angular_range=0.04, slope_bound_override=S)
    return claim1(scene, geom, c=c)


@pytest.mark.parametrize("beta,margin", [(0.0, 0.3e-3), (0.01, 2.0e-3)])
def test_slope_report_agrees_with_claim2(beta, margin):
    """A designed plane is feasible just inside Claim 2's interval and not just outside.

    With bumps the margin is wider: the layer samples each (magnified) dot at
    ~6 points, so the bumps' largest sampled slope falls short of β and
    rarely coincides with the window edge; the sampled design has slack of
    up to ~(c/D) β that Claim 2's worst-case bound does not know about.
    """
    width, S = 6e-3, 0.02
    iv = depth_interval(35e-3, width, S, beta)
    inside = slope_report(_plane_design(iv.lo + margin, width, beta, S))
    outside = slope_report(_plane_design(iv.lo - margin, width, beta, S))
    assert inside.feasible
    assert not outside.feasible
    assert outside.back.x.fraction_over > 0
    assert outside.back.over_map.any()
    assert "closer to D" in "\n".join(outside.advice)
    # the worst slope sits at the edge of the active window, where the parabola is steepest
    wx, wy = outside.back.x.worst_xy
    assert abs(abs(wx) - (35e-3 / (iv.lo - margin)) * width / 2) < 250e-6


def test_infeasible_message_names_layer_and_fix():
    rep = slope_report(_plane_design(28e-3, 6e-3, 0.01))
    text = rep.summary()
    assert "INFEASIBLE" in text and "back" in text and "OVER" in text
    assert any("narrower BRDF" in a or "smaller area" in a for a in rep.advice)


def test_front_limited_interval_agrees_with_the_slope_report():
    """With the front SLM's bound 2 S_M over the width rays cross (W + 2cΩ_M), Claim 2's near end
    is the front layer's at Ω_M = 0.2, and a designed mirror plane flips there."""
    D, width, S, om = 35e-3, 2.4e-3, 0.02, 0.2
    iv = depth_interval(D, width, S, 0.0, front_slope_bound=2 * S, angular_range=om)
    assert iv.lo_limited_by == "front"
    # closed form of |D - c| (W + 2 c Ω) / (2 D c) = 2 S at the near end
    assert abs(D - iv.lo) * (width + 2 * iv.lo * om) / (2 * D * iv.lo) == pytest.approx(2 * S, rel=1e-9)
    pitch = 20e-6
    g = Grid.centered((120, 120), pitch)
    geom = DisplayGeometry(layer_distance=D, slm_shape=(900, 900), slm_pitch=pitch,
                           angular_range=om, slope_bound_override=S)
    for c, ok in ((iv.lo + 0.3e-3, True), (iv.lo - 0.3e-3, False)):
        scene = make_scene("plane", np.full(g.shape, c), g, None, [mirror()], 100e-6)
        rep = slope_report(claim1(scene, geom, c=c))
        assert rep.front.ok == ok and rep.back.ok, rep.summary()
