"""The compiled display trace (interleaved slope tables) against the foundation's numpy trace.

The kernels read both slope components of a layer from one ``(ny, nx, 2)``
table and multiply by inverse pitches; the numpy path
(:func:`passive3d.optics.paraxial.trace_display`) divides and reads two
arrays. The two are the same arithmetic up to round-off, on any grid shape,
including a single row or column (flatland layers), which the tables pad.
"""

from __future__ import annotations

import numpy as np
import pytest

from passive3d import gridkernels as gk
from passive3d.grid import Grid
from passive3d.optics.paraxial import Rays, sampled_surface, trace_display
from passive3d.render import kernels
from passive3d.render.surfaces import DisplayArrays, interleaved

#: Position tolerance (m): the index arithmetic differs by one rounding
#: (x * (1/p) vs x / p), ~1e-16 relative of a ~1 mm coordinate, amplified by
#: the layers' slope gradients over D = 35 mm: well below 1e-12 m.
POSITION_TOL = 1e-12
#: Direction tolerance (rad), for the same reason.
ANGLE_TOL = 1e-12


def _layers(shape, rng, pitch=8e-6):
    g = Grid.centered(shape, pitch)
    y, x = g.mesh()
    front = 4e-3 * (x ** 2 + y ** 2) / 2 + 2e-9 * rng.standard_normal(shape)
    back = -3e-3 * (x ** 2 + 0.5 * y ** 2) / 2 + 5e-9 * np.sin(x / 23e-6) * np.cos(y / 31e-6)
    return sampled_surface(front, g), sampled_surface(back, g)


@pytest.mark.parametrize("shape", [(96, 128), (1, 300), (300, 1)])
def test_interleaved_trace_equals_numpy_trace(shape):
    rng = np.random.default_rng(3)
    front, back = _layers(shape, rng)
    D = 35e-3
    arr = DisplayArrays(front, back, D, interleaved(front), interleaved(back))
    l, r, b, t = front.grid.extent
    n = 4000
    # a few rays start or land outside the layers: the footprint test must agree too
    x = rng.uniform(l * 1.1, r * 1.1, n)
    y = rng.uniform(t * 1.1, b * 1.1, n) if shape[0] > 1 else np.zeros(n)
    ax = rng.uniform(-0.01, 0.01, n)
    ay = rng.uniform(-0.01, 0.01, n) if shape[0] > 1 else np.zeros(n)
    if shape[1] == 1:
        x = np.zeros(n)
        ax = np.zeros(n)
    ref = trace_display(front, back, D, Rays.make(x, y, ax, ay)).out
    ox, oy, oax, oay, alive = kernels.trace_display_many(x, y, ax, ay, *arr.args())
    np.testing.assert_array_equal(alive, ref.alive)
    assert 0 < alive.sum() < n or shape[0] == 1 or shape[1] == 1
    np.testing.assert_allclose(ox, ref.x, rtol=0, atol=POSITION_TOL)
    np.testing.assert_allclose(oy, ref.y, rtol=0, atol=POSITION_TOL)
    np.testing.assert_allclose(oax, ref.ax, rtol=0, atol=ANGLE_TOL)
    np.testing.assert_allclose(oay, ref.ay, rtol=0, atol=ANGLE_TOL)


def test_table_pack_footprint_is_the_grids():
    g = Grid((5, 7), (8e-6, 10e-6), (1e-4, -2e-4))
    tp = gk.pack_table(g)
    l, r, b, t = g.extent
    assert (tp[gk.LEFT], tp[gk.RIGHT], tp[gk.TOP], tp[gk.BOTTOM]) == (l, r, t, b)
    assert tp[gk.IPY] == 1 / 8e-6 and tp[gk.IPX] == 1 / 10e-6
    assert np.array_equal(tp[:gk.GRID_PACK_SIZE], gk.pack_grid(g)) and gk.unpack_grid(tp) == g
