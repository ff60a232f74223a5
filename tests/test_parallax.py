"""The parallax matrix of a front layer against its closed form ``M = D (I + D H)^-1``."""

import numpy as np

from passive3d.brdf import mirror
from passive3d.design.basrelief import powers
from passive3d.design.parallax import parallax_matrices
from passive3d.grid import Grid
from passive3d.scene import make_scene

D = 20e-3
OMEGA = 0.1


def plane(c):
    grid = Grid.centered((80, 80), 0.1e-3)
    return make_scene("plane", np.full(grid.shape, c), grid, None, (mirror(),), 0.2e-3)


def test_claim1_lens_shows_the_target_parallax_in_both_axes_without_shear():
    # z1 = -p (x^2 + y^2) / 2 with p of Eq. (11): the target's M = c I, exactly
    c = 15e-3
    p = powers(c, D)[0]
    grid = Grid.centered((80, 80), 0.2e-3)
    X, Y = grid.mesh()
    par = parallax_matrices(-0.5 * p * (X ** 2 + Y ** 2), grid, plane(c), D, OMEGA)
    assert par.xx.size > 1000
    np.testing.assert_allclose(par.xx, c, rtol=1e-9)
    np.testing.assert_allclose(par.yy, c, rtol=1e-9)
    assert np.abs(par.xy).max() < 1e-12 and np.abs(par.yx).max() < 1e-12
    s = par.summary()
    assert abs(s["gain_x"] - 1) < 1e-6 or np.ptp(par.depth) == 0
    assert s["error_rms"] < 1e-9 and s["shear"] < 1e-9


def test_an_astigmatic_sheared_layer_gives_d_times_the_inverse_of_i_plus_dh():
    # any constant Hessian H: s1 = H x, so x + D H x = b + D v and M = D (I + D H)^-1
    H = np.array([[-12.0, 4.0], [4.0, -6.0]])  # 1/m
    grid = Grid.centered((80, 80), 0.2e-3)
    X, Y = grid.mesh()
    z1 = 0.5 * (H[0, 0] * X ** 2 + 2 * H[0, 1] * X * Y + H[1, 1] * Y ** 2)
    # views of +-0.02 keep every shifted point on the grid (|M| v < 1 mm)
    par = parallax_matrices(z1, grid, plane(15e-3), D, 0.02)
    M = D * np.linalg.inv(np.eye(2) + D * H)
    np.testing.assert_allclose(par.xx, M[0, 0], rtol=1e-9)
    np.testing.assert_allclose(par.xy, M[0, 1], rtol=1e-9)
    np.testing.assert_allclose(par.yx, M[1, 0], rtol=1e-9)
    np.testing.assert_allclose(par.yy, M[1, 1], rtol=1e-9)
    # the Frobenius error is the closed form's distance from z I
    z = 15e-3
    np.testing.assert_allclose(par.errors(), np.linalg.norm(M / z - np.eye(2)), rtol=1e-9)
