"""Compiled grid helpers against :mod:`passive3d.grid`: the same numbers, to the bit."""

from __future__ import annotations

import numpy as np
import pytest

from passive3d import gridkernels as gk
from passive3d.grid import Grid, bilinear


def _points(g: Grid, rng, n=3000):
    """Points over the grid's footprint and beyond (clamped lookups), a few exactly on samples."""
    l, r, b, t = g.extent
    wx, wy = r - l, b - t
    x = rng.uniform(l - 0.3 * wx, r + 0.3 * wx, n)
    y = rng.uniform(t - 0.3 * wy, b + 0.3 * wy, n)
    x[:50], y[:50] = g.x[rng.integers(0, g.nx, 50)], g.y[rng.integers(0, g.ny, 50)]
    return x, y


@pytest.mark.parametrize("shape", [(6, 9), (1, 9), (9, 1), (1, 1), (2, 2)])
def test_bilinear_is_the_grids_to_the_bit(shape):
    rng = np.random.default_rng(1)
    g = Grid(shape, (7e-6, 11e-6), (-3e-5, 2e-5))
    v = rng.standard_normal(shape)
    x, y = _points(g, rng)
    want = bilinear(v, g, x, y)
    pack = gk.pack_grid(g)
    got = np.array([gk.bilinear(v, pack, xi, yi) for xi, yi in zip(x, y)])
    np.testing.assert_array_equal(got, want)
    (oy, ox), (py, px) = g.origin, g.pitch
    halves = np.array([gk.bilinear_at(v, *gk.bilinear_index(shape[0], shape[1], oy, ox, py, px, xi, yi))
                       for xi, yi in zip(x, y)])
    np.testing.assert_array_equal(halves, want)


def test_interleaved_lookup_and_its_gradient():
    rng = np.random.default_rng(2)
    g = Grid((8, 12), (5e-6, 4e-6), (1e-5, -2e-5))
    table = np.ascontiguousarray(rng.standard_normal(g.shape + (2,)))
    t = gk.pack_table(g)
    x, y = _points(g, rng, 500)
    for xi, yi in zip(x, y):
        a, ax, ay, b, bx, by = gk.bilinear2_grad(table, t, xi, yi)
        assert gk.bilinear2(table, t, xi, yi) == (a, b)
        # the table lookup multiplies by the inverse pitch: round-off from the grid's division
        assert abs(a - bilinear(table[..., 0], g, xi, yi)) <= 1e-12
        assert abs(b - bilinear(table[..., 1], g, xi, yi)) <= 1e-12
    # derivatives: exact for a table that is linear in x and y, 0 across a clamped border
    X, Y = g.mesh()
    lin = np.ascontiguousarray(np.stack([3.0 * X - 2.0 * Y, 0.5 * X + 4.0 * Y], axis=-1))
    cx, cy = g.x.mean(), g.y.mean()
    a, ax, ay, b, bx, by = gk.bilinear2_grad(lin, t, cx, cy)
    np.testing.assert_allclose([ax, ay, bx, by], [3.0, -2.0, 0.5, 4.0], rtol=1e-9)
    _, ax, ay, _, bx, by = gk.bilinear2_grad(lin, t, g.x[-1] + 1e-3, cy)
    assert ax == 0.0 and bx == 0.0 and ay != 0.0


def test_pixels_and_footprints_are_the_grids():
    g = Grid((5, 7), (8e-6, 10e-6), (1e-4, -2e-4))
    pack = gk.pack_grid(g)
    assert gk.unpack_grid(pack) == g
    for p in range(g.ny * g.nx):
        iy, ix, y, x = gk.pixel(pack, p)
        assert (iy, ix) == divmod(p, g.nx) and (y, x) == (g.y[iy], g.x[ix])
    rng = np.random.default_rng(3)
    x, y = _points(g, rng, 2000)
    l, r, b, t = g.extent
    x[:4], y[:4] = (l, r, l, r), (t, b, b, t)  # footprint corners are inside
    want = g.contains(x, y)
    table = gk.pack_table(g)
    assert 0 < want.sum() < want.size
    assert [gk.contains(pack, xi, yi) for xi, yi in zip(x, y)] == list(want)
    assert [gk.inside(table, xi, yi) for xi, yi in zip(x, y)] == list(want)
