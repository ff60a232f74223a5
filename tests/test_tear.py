"""A torn front layer: each side of a depth step its own lens, read one-sided at the tear.

The reference is the closed form of a lens: a front layer ``z1 = -p (x^2 + y^2) / 2``
with ``p`` of Eq. (11) shows a plane at depth ``z`` exactly (disparity ``2 z v``,
parallax matrix ``z I``). Two plateaus, each under its own such lens, joined by a
height jump along the tear, must show each plateau exactly wherever a point's views
stay on its own side, and every slope reader must see each side's own slope.
"""

import numpy as np
import pytest

from passive3d.brdf import mirror
from passive3d.design.backlayer import forward_map
from passive3d.design.core import Layer
from passive3d.design.parallax import parallax_matrices
from passive3d.design.qp import (
    FrontProblem,
    data_weights,
    solve,
    solve_piqp,
    target_powers,
    tear_edges,
    tear_sides,
    torn_pieces,
    torn_problem,
)
from passive3d.design.refine import view_disparity
from passive3d.errors import ConfigError
from passive3d.grid import Grid, gradient
from passive3d.scene import make_scene

D = 20e-3
OMEGA = 0.1
NEAR, FAR = 15e-3, 18e-3


def two_plateaus():
    """Left half at NEAR, right half at FAR (a sharp step at x = 0), 8 mm square."""
    grid = Grid.centered((80, 80), 0.1e-3)
    X, _ = grid.mesh()
    return make_scene("two-plateaus", np.where(X < 0, NEAR, FAR), grid, None, (mirror(),), 0.2e-3)


def torn_lens(scene, grid):
    """Each side's exact lens (Eq. 11 power of its plateau), both centred on the axis."""
    side = tear_sides(scene, grid)
    p = np.where(side, target_powers(FAR, D), target_powers(NEAR, D))
    X, Y = grid.mesh()
    return -0.5 * p * (X ** 2 + Y ** 2), p, tear_edges(scene, grid)


FRONT = Grid.centered((60, 60), 0.2e-3)


def test_the_tear_runs_along_the_step_across_the_whole_layer():
    cut_x, cut_y = tear_edges(two_plateaus(), FRONT)
    assert cut_x.shape == (60, 59) and cut_y.shape == (59, 60)
    assert not cut_y.any()
    # one cut edge per row, every row (the depth is continued past the footprint)
    assert (cut_x.sum(axis=1) == 1).all()
    X, _ = FRONT.mesh()
    k = np.argmax(cut_x[0])
    assert X[0, k] < 0 < X[0, k + 1]


def test_one_sided_slopes_are_each_sides_lens_slopes():
    scene = two_plateaus()
    h, p, cuts = torn_lens(scene, FRONT)
    X, Y = FRONT.mesh()
    sx, sy = gradient(h, FRONT, cuts)
    # second-order one-sided differences are exact for a quadratic: every node
    np.testing.assert_allclose(sx, -p * X, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sy, -p * Y, rtol=0, atol=1e-12)
    # the Layer reads the same, in one place
    lx, ly = Layer(h, FRONT, cuts).slopes()
    np.testing.assert_array_equal(lx, sx)
    np.testing.assert_array_equal(ly, sy)
    # central differences across the tear see the jump ∝ y^2 as a slope
    cx, _ = gradient(h, FRONT)
    assert np.abs(cx + p * X).max() > 1e-2


def test_each_plateau_shows_its_exact_disparity_through_its_own_lens():
    scene = two_plateaus()
    h, _, cuts = torn_lens(scene, FRONT)
    v = OMEGA
    dx = FRONT.pitch[1]
    # along x: exact for every point whose two views stay on its side of the tear
    d = view_disparity(h, FRONT, scene, D, v, margin=0.0, axis="x", cuts=cuts)
    own = np.abs(d.x) > d.depth * v + 2 * dx
    assert own.sum() > 0.3 * d.x.size
    np.testing.assert_allclose(d.display[own], 2 * d.depth[own] * v, rtol=1e-9)
    # along y the views never cross the tear: every point, both plateaus
    d = view_disparity(h, FRONT, scene, D, v, margin=0.0, axis="y", cuts=cuts)
    assert d.target.size > 1000 and {NEAR, FAR} <= set(np.round(d.depth, 6))
    np.testing.assert_allclose(d.display, 2 * d.depth * v, rtol=1e-9)
    assert abs(d.gain - 1.0) < 1e-9


def test_the_parallax_matrix_is_the_plateaus_own_z_identity_without_shear():
    scene = two_plateaus()
    h, _, cuts = torn_lens(scene, FRONT)
    par = parallax_matrices(h, FRONT, scene, D, OMEGA, cuts=cuts)
    own = np.abs(par.x) > par.depth * OMEGA + 2 * FRONT.pitch[1]
    assert own.sum() > 0.3 * own.size
    np.testing.assert_allclose(par.xx[own], par.depth[own], rtol=1e-9)
    np.testing.assert_allclose(par.yy[own], par.depth[own], rtol=1e-9)
    assert np.abs(par.xy[own]).max() < 1e-12 and np.abs(par.yx[own]).max() < 1e-12


def test_the_back_layer_mapping_follows_each_sides_lens():
    scene = two_plateaus()
    h, p, cuts = torn_lens(scene, FRONT)
    X, Y = FRONT.mesh()
    gx, gy = forward_map(h, FRONT, D, X, Y, cuts=cuts)
    # g(X) = X + D s1(X) with s1 = -p X: the magnification D/z of each plateau
    np.testing.assert_allclose(gx, X - D * p * X, rtol=0, atol=1e-15)
    np.testing.assert_allclose(gy, Y - D * p * Y, rtol=0, atol=1e-15)


def test_the_torn_qp_gives_each_side_its_exact_lens():
    # uniform weights, each side's power, no binding bound: the torn QP's minimum
    # is 0, reached by each side's own lens (a smooth layer cannot: ∂yy z = -P(x)
    # with P jumping forces a mixed term)
    scene = two_plateaus()
    grid = Grid.centered((40, 40), 0.2e-3)
    _, p, cuts = torn_lens(scene, grid)
    ny, nx = grid.shape
    inf = np.inf
    smooth = FrontProblem(grid, np.ones(grid.shape), p, 1.0, np.full((ny, nx - 1), -inf),
                          np.full((ny, nx - 1), inf), np.full((ny - 1, nx), -inf), np.full((ny - 1, nx), inf))
    torn = torn_problem(smooth, cuts)
    wxx, wyy, wc = data_weights(torn)
    k = int(np.argmax(cuts[0][0]))
    assert (wxx[:, k] == 0).all() and (wxx[:, k + 1] == 0).all() and (wyy[1:-1, k] == 1).all()
    assert (wc[:, k] == 0).all() and (wc[:, k - 1] == 1).all()
    sol = solve_piqp(torn)  # the whole torn grid at once
    ref = solve_piqp(smooth)
    assert sol.objective < 1e-6 * ref.objective
    sx, sy = gradient(sol.height, grid, cuts)
    hxx, _ = gradient(sx, grid, cuts)
    _, hyy = gradient(sy, grid, cuts)
    inner = (slice(3, -3), np.r_[3:k - 2, k + 3:nx - 3])
    np.testing.assert_allclose(hxx[inner], -p[inner], rtol=1e-3)
    np.testing.assert_allclose(hyy[inner], -p[inner], rtol=1e-3)
    # a whole straight tear splits the QP into two independent pieces (solve's path
    # for torn problems): they reach the same minimum and the same lenses
    assert torn_pieces(torn) == ("x", [(0, k + 1), (k + 1, nx)])
    split = solve(torn, solver="piqp", soft=False)
    assert split.solver.endswith("(2 pieces)")
    assert split.objective < 1e-6 * ref.objective
    sx, sy = gradient(split.height, grid, cuts)
    np.testing.assert_allclose(gradient(sx, grid, cuts)[0][inner], -p[inner], rtol=1e-3)
    np.testing.assert_allclose(gradient(sy, grid, cuts)[1][inner], -p[inner], rtol=1e-3)


def test_a_cut_mask_of_the_wrong_shape_is_a_clear_error():
    grid = Grid.centered((5, 6), 1e-4)
    with pytest.raises(ConfigError, match="cut_x must have shape"):
        Layer(np.zeros(grid.shape), grid, (np.zeros((5, 6), bool), None))
    # no cut at all is a smooth layer
    assert Layer(np.zeros(grid.shape), grid, (np.zeros((5, 5), bool), None)).cuts is None


def test_the_slm_resample_keeps_the_jump_and_each_sides_lens():
    # an SLM frame 10x finer than the layer: cells in the cut's interpolation cell take
    # their own side's lens (first-order continuation from the nearer node column:
    # error <= p (Δg/2)^2 / 2 plus the bilinear error along the cut, p Δg^2 / 8)
    from passive3d.slm.encoding import resample

    scene = two_plateaus()
    h, _, cuts = torn_lens(scene, FRONT)
    frame = Grid.centered((200, 200), 0.02e-3)
    X, Y = frame.mesh()
    side = np.where(X > 0, target_powers(FAR, D), target_powers(NEAR, D))
    exact = -0.5 * side * (X ** 2 + Y ** 2)
    torn, _ = resample(h, FRONT, frame, cuts=cuts)
    plain, _ = resample(h, FRONT, frame)
    g = FRONT.pitch[1]
    bound = np.abs(side) * (0.5 * (g / 2) ** 2 + g ** 2 / 8)
    assert (np.abs(torn - exact) <= bound * (1 + 1e-9)).all()
    # the plain bilinear ramps the jump over one layer cell
    assert (np.abs(plain - exact) > 10 * bound).any()


def test_a_torn_design_is_not_saved_without_its_cuts():
    from passive3d.design.core import Design
    from passive3d.designfile import design_bytes
    from passive3d.errors import DesignFileError
    from passive3d.geometry import synthetic

    scene = two_plateaus()
    h, _, cuts = torn_lens(scene, FRONT)
    design = Design(Layer(h, FRONT, cuts), Layer(np.zeros((4, 4)), Grid.centered((4, 4), 1e-4)), synthetic(),
                    scene, "refined")
    with pytest.raises(DesignFileError, match="torn layer"):
        design_bytes(design)
