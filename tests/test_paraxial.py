"""Paraxial tracing: the target intersection, including steep flanks (fallback)."""

import numpy as np
import pytest

from passive3d.brdf import mirror
from passive3d.grid import Grid
from passive3d.optics.paraxial import Rays, trace_target
from passive3d.scene import make_scene, target_surface


def step_scene():
    # samples at x = ±10 um straddle the step: bilinear gives the flank z = 33 mm + 300 x
    g = Grid.centered((4, 60), 20e-6)
    depth = np.where(g.x[None, :] < 0, 30e-3, 36e-3) * np.ones((4, 1))
    return make_scene("step", depth, g, None, [mirror()], 20e-6)


def test_steep_flank_uses_fallback_and_finds_first_hit():
    surf = target_surface(step_scene())
    # ray towards -x over the upper level: fixed point has |z' α| = 3 > 1 and oscillates
    rays = Rays.make(np.array([0.3e-3]), np.array([0.0]), np.array([-0.01]), np.array([0.0]))
    tr = trace_target(surf, rays)
    assert tr.used_fallback[0]
    # closed form: t = 33 mm + 300 (0.3 mm - 0.01 t)  ->  t = 30.75 mm
    assert tr.hit_z[0] == pytest.approx(30.75e-3, abs=1e-12)
    assert tr.hit_x[0] == pytest.approx(0.3e-3 - 0.01 * 30.75e-3, abs=1e-12)
    # the flank's slope (300) sends the ray far outside any angular range: the region is dark
    assert abs(tr.out.ax[0]) > 100


def test_gentle_rays_converge_without_fallback():
    surf = target_surface(step_scene())
    # a ray that crosses the step above the flank lands on the far level (first hit at 36 mm)
    rays = Rays.make(np.array([-0.3e-3]), np.array([0.0]), np.array([0.01]), np.array([0.0]))
    tr = trace_target(surf, rays)
    assert not tr.used_fallback[0]
    assert tr.hit_z[0] == pytest.approx(36e-3, abs=1e-15)
    # flat mirror there: α unchanged, x_out = x_hit + t α
    assert tr.out.ax[0] == pytest.approx(0.01, abs=1e-15)
    assert tr.out.x[0] == pytest.approx(-0.3e-3 + 2 * 36e-3 * 0.01, abs=1e-15)


def test_tilted_plane_reflection():
    """A plane of slope s reflects α to α + 2 s (Eq. 36)."""
    g = Grid.centered((80, 80), 20e-6)
    s = 0.01
    X, Y = g.mesh()
    scene = make_scene("tilt", 30e-3 + s * X, g, None, [mirror()], 20e-6)
    rng = np.random.default_rng(0)
    rays = Rays.make(rng.uniform(-2e-4, 2e-4, 500), rng.uniform(-2e-4, 2e-4, 500),
                     rng.uniform(-0.01, 0.01, 500), rng.uniform(-0.01, 0.01, 500))
    tr = trace_target(target_surface(scene), rays)
    np.testing.assert_allclose(tr.out.ax, rays.ax + 2 * s, atol=1e-13)
    np.testing.assert_allclose(tr.out.ay, rays.ay, atol=1e-13)
    # exact hit of the ray x0 + t αx on z = 30 mm + s x:  t = (30 mm + s x0) / (1 - s αx)
    t = (30e-3 + s * rays.x) / (1 - s * rays.ax)
    np.testing.assert_allclose(tr.hit_z, t, rtol=1e-12)
