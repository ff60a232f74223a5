"""Exact 3D tracing: laws of reflection and refraction, and Appendix B's paraxial limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from passive3d.brdf import mirror
from passive3d.experiments.lightfields import plane_design, ray_divergence
from passive3d.geometry import synthetic
from passive3d.grid import Grid
from passive3d.optics.exact import reflect, refract, trace_target_exact, unit
from passive3d.optics.paraxial import Rays
from passive3d.scene import make_scene, target_surface

#: Round-off of a few chained float64 operations on ~cm coordinates.
ROUNDOFF = 1e-12


def test_snell_law_and_total_internal_reflection():
    th = np.radians(np.array([0.0, 10.0, 30.0, 60.0]))
    d = (np.sin(th), np.zeros_like(th), np.cos(th))
    n = (np.zeros_like(th), np.zeros_like(th), np.ones_like(th))
    t, tir = refract(d, n, 1.0, 1.5)
    assert not tir.any()
    np.testing.assert_allclose(1.5 * t[0], np.sin(th), atol=ROUNDOFF)  # n1 sin θ1 = n2 sin θ2
    np.testing.assert_allclose(t[0] ** 2 + t[1] ** 2 + t[2] ** 2, 1.0, atol=ROUNDOFF)
    th2 = np.radians(50.0)  # beyond the critical angle asin(1/1.5) = 41.8 deg
    _, tir2 = refract((np.array([np.sin(th2)]), np.array([0.0]), np.array([np.cos(th2)])),
                      (np.array([0.0]), np.array([0.0]), np.array([1.0])), 1.5, 1.0)
    assert tir2.all()


def test_reflection_on_tilted_mirror_turns_by_twice_the_tilt_angle():
    """Exact: the reflected ray turns by 2·atan(s) in angle (paraxially: tangent + 2 s)."""
    s = 0.2
    c = 0.02
    g = Grid.centered((40, 40), 1e-4)
    X, _ = g.mesh()
    sc = make_scene("tilt", c + s * X, g, None, (mirror(),), 1e-3)
    rays = Rays.make(np.array([0.0]), np.array([0.0]), np.array([0.0]), np.array([0.0]))
    out = trace_target_exact(target_surface(sc), rays).out
    # an on-axis ray reflects off a plane tilted by atan(s): it comes back at angle 2 atan(s)
    assert abs(math.atan(out.ax[0]) - 2 * math.atan(s)) < ROUNDOFF
    d = unit(np.array([0.3]), np.array([0.1]), np.array([1.0]))
    r = reflect(d, unit(np.array([0.0]), np.array([0.0]), np.array([1.0])))
    np.testing.assert_allclose([r[0][0], r[1][0], -r[2][0]], [d[0][0], d[1][0], d[2][0]], atol=ROUNDOFF)


def test_exact_and_paraxial_flat_mirror_agree_exactly():
    """A flat mirror keeps the tangent in both models: exact = paraxial for every angle."""
    g = Grid.centered((40, 40), 1e-4)
    sc = make_scene("flat", np.full(g.shape, 0.01), g, None, (mirror(),), 1e-3)
    rays = Rays.make(np.zeros(3), np.zeros(3), np.array([0.0, 0.1, -0.05]), np.array([0.0, 0.0, 0.08]))
    out = trace_target_exact(target_surface(sc), rays).out
    np.testing.assert_allclose(out.ax, rays.ax, atol=ROUNDOFF)
    np.testing.assert_allclose(out.x, rays.x + 0.02 * rays.ax, atol=ROUNDOFF)


#: Claim 1 is exact in the paraxial model: display and target rays coincide to round-off.
PARAXIAL_CLAIM1_TOL = 1e-10
#: "Agree" for the exact model: angular error far below the 1 deg light and camera (1.7e-2 rad)
#: and position error far below a 0.1 mm dot.
AGREE_ANGLE = 1e-4
AGREE_POSITION_UM = 5.0


@pytest.fixture(scope="module")
def geom():
    return synthetic()


def test_paraxial_display_reproduces_plane_targets(geom):
    for c in (0.019, 0.01):
        r = ray_divergence(plane_design(c, geom, beta=0.0), -math.tan(math.radians(20)))
        assert r["paraxial_rms_dalpha"] < PARAXIAL_CLAIM1_TOL


def test_exact_agrees_near_D_and_small_angles_and_diverges_beyond(geom):
    """Appendix B / Fig. 16: agreement for c near D at small angles; divergence at large depth offset and ~20 deg."""
    D = geom.layer_distance
    near = ray_divergence(plane_design(0.95 * D, geom, beta=0.0), 0.0)
    assert near["exact_rms_dalpha"] < AGREE_ANGLE and near["exact_rms_dx_um"] < AGREE_POSITION_UM
    far = ray_divergence(plane_design(0.5 * D, geom, beta=0.0), 0.0)
    steep = ray_divergence(plane_design(0.95 * D, geom, beta=0.0), -math.tan(math.radians(20)))
    for r in (far, steep):
        assert r["exact_rms_dalpha"] > 10 * AGREE_ANGLE  # a measurable divergence, not round-off
    # the error grows monotonically with the angle of illumination
    errs = [ray_divergence(plane_design(0.95 * D, geom, beta=0.0), -math.tan(math.radians(a)))["exact_rms_dalpha"]
            for a in (0, 10, 20, 30)]
    assert all(b > a for a, b in zip(errs, errs[1:]))
