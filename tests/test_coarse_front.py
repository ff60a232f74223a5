"""The compiled check of the front layer's coarse copy: the same table as the numpy check, to the bit.

The hit-plane estimator reads the display's front slopes from the coarsest
copy of the layer whose bilinear interpolation reproduces every node to
``FRONT_COARSE_TOL`` (:func:`passive3d.render.hittable.coarse_front`). The
compiled scan stops at the first node it misses; the numpy path interpolates
the whole layer. Both use the same lookups, so the chosen copy, and every
image rendered from it, must be identical.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from passive3d.brdf import isotropic
from passive3d.design.basrelief import claim1
from passive3d.errors import ConfigError
from passive3d.geometry import DisplayGeometry
from passive3d.grid import Grid
from passive3d.optics.paraxial import sampled_surface
from passive3d.render import CollimatedLight, OrthographicCamera, hittable
from passive3d.render.hitplane import fast_image, hit_table
from passive3d.render.surfaces import DisplayArrays, display_arrays
from passive3d.scene import make_scene


@pytest.fixture(scope="module")
def design():
    """A small Claim-1 display (folded bumps, a parabolic front lens) of a glossy relief."""
    geo = DisplayGeometry(layer_distance=20e-3, slm_shape=(240, 240), slm_pitch=10e-6, angular_range=0.1)
    grid = Grid.centered((48, 48), 0.05e-3)
    yy, xx = np.meshgrid(grid.y, grid.x, indexing="ij")
    depth = 15e-3 + 0.3e-3 * np.exp(-(xx ** 2 + yy ** 2) / (0.4e-3) ** 2)
    dots = (np.indices((24, 24)).sum(axis=0) % 2)
    sc = make_scene("bump", depth, grid, dots, (isotropic(0.007), isotropic(0.02)), 0.1e-3)
    return claim1(sc, geo)


def _same(a, b):
    return all(np.array_equal(x, y) for x, y in zip(a, b))


def test_compiled_check_picks_the_numpy_checks_copy(design):
    arr = display_arrays(design)
    fast = hittable.coarse_front(arr)
    ref = hittable.coarse_front(arr, engine="numpy")
    assert fast[0].shape[0] < arr.front_slopes.shape[0]  # a smooth lens: a coarse copy is taken
    assert _same(fast, ref)
    # a layer no coarse copy reproduces (noise of 10 tolerances): both keep the layer's own table
    rng = np.random.default_rng(0)
    g = arr.front.grid
    rough = sampled_surface(arr.front.height + 10 * hittable.FRONT_COARSE_TOL * g.pitch[0]
                            * rng.standard_normal(g.shape), g)
    rarr = DisplayArrays(rough, arr.back, arr.layer_distance, arr.front_slopes, arr.back_slopes)
    fast, ref = hittable.coarse_front(rarr), hittable.coarse_front(rarr, engine="numpy")
    assert fast[0] is rarr.front_slopes and _same(fast, ref)
    # and at a tolerance every copy meets, both take the coarsest
    assert _same(hittable.coarse_front(rarr, tol=1.0), hittable.coarse_front(rarr, tol=1.0, engine="numpy"))


def test_display_image_is_bit_equal_with_either_check(design):
    light, cam = CollimatedLight((0.01, 0.004)), OrthographicCamera((0.0, 0.0))
    g = Grid.centered((12, 12), 0.1e-3)
    table = hit_table(design, "display", g, 0.05)
    fs, fg = hittable.coarse_front(display_arrays(design), engine="numpy")
    old = replace(table, extra=(fs, fg, table.extra[2]))
    fast = fast_image(design, light, cam, side="display", grid=g, table=table)
    ref = fast_image(design, light, cam, side="display", grid=g, table=old)
    assert fast.values.max() > 0
    for a, b in ((fast.values, ref.values), (fast.lost, ref.lost), (fast.missed, ref.missed)):
        assert np.array_equal(a, b)


def test_unknown_engine_is_refused(design):
    with pytest.raises(ConfigError, match="engine"):
        hittable.coarse_front(display_arrays(design), engine="cuda")


def test_table_size_without_packing_the_layers_is_the_built_tables(design):
    """``hit_table_nbytes`` sizes the display's table from the front layer alone: the same lattice."""
    g = Grid.centered((12, 12), 0.1e-3)
    for side in ("target", "display"):
        for tangent in (0.05, 0.2):
            tab = hit_table(design, side, g, tangent)
            assert hittable.hit_table_nbytes(design, side, g, tangent) == tab.nbytes
            ty, tx, h, *_ = hittable._lattice(design, side, g, tangent, hittable.HitSampling(), pack=False)
            assert (ty[0], tx[0], ty.size * h) == (tab.origin[0], tab.origin[1], tab.mx.shape[0] * tab.spacing)
