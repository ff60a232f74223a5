"""The folded bumps' kinks snapped onto SLM cell edges (``design_back_layer(..., snap_kinks=True)``).

A folded bump's slope is linear between its two kinks (the lobe's extremes, a
quarter and three quarters of a dot), so on a uniform lobe of half-width β a
half-dot segment that covers a whole number ``n`` of cells, its kinks on cell
edges, is read at the cell centres as the midpoint quantiles of the lobe,
``β (2 (k + 1/2) / n - 1)`` for ``k = 0 .. n-1``, whatever the phase of the
dot image on the cells. The tests check that closed form on the cells of a
plane whose dot images span a non-whole number of cells.
"""

import numpy as np
import pytest

from passive3d.brdf import Brdf
from passive3d.design import backlayer as bl
from passive3d.design.algorithm1 import algorithm1
from passive3d.geometry import DisplayGeometry
from passive3d.grid import Grid, bilinear, gradient
from passive3d.scene import make_scene

#: Round-off of the recovered bump slopes (fractions of β): the kernel's
#: ``z t / D - s1`` undone in double precision.
ROUND_OFF = 1e-9
BETA = 0.01
DEPTH = 15e-3
DOT = 0.1e-3


def _plane():
    """A glossy plane at 15 mm, D = 20 mm, 10 um cells: a dot's image spans 13.33 cells."""
    geo = DisplayGeometry(layer_distance=20e-3, slm_shape=(400, 400), slm_pitch=10e-6,
                          angular_range=0.2, slope_bound_override=0.25)
    grid = Grid.centered((30, 30), 0.1e-3)
    brdf = Brdf("glossy-x", BETA, 0.0, "uniform")
    scene = make_scene("glossy-plane", np.full(grid.shape, DEPTH), grid, None, (brdf,), DOT)
    return scene, geo


def _bump_fractions(scene, geo, snap):
    """Per central row of back cells, the folded fractions ``(b / β + 1) / 2`` of the x bump slope
    ``b`` of each half-dot segment in turn (the kink restoration off); and the dot image in cells."""
    d = algorithm1(scene, geo, front_shape=(30, 30))
    bg = geo.slm_grid()
    D = geo.layer_distance
    cmap = bl._coarse_map(d.front.height, d.front.grid, D, bg)
    fx, fy, s2x, _, kind = bl._back_slopes(scene, d.front.height, d.front.grid, bg, cmap, geo, True, True,
                                           0.0, True, snap_kinks=snap)
    s1x, _ = gradient(d.front.height, d.front.grid)
    rows = range(bg.ny // 2 - 20, bg.ny // 2 + 20)
    inside = np.nonzero((kind[bg.ny // 2] == bl.VISIBLE))[0]
    cols = slice(inside[0] + 20, inside[-1] - 20)  # away from the footprint's edge
    cells = DOT / (bg.pitch[1] * float(np.median(np.gradient(fx[bg.ny // 2, cols], bg.x[cols]))))
    out = []
    for i in rows:
        # Eq. (15) undone: s2 = z t / D - s1(f), t the bump's slope on a plane
        b = (s2x[i, cols] + bilinear(s1x, d.front.grid, fx[i, cols], fy[i, cols])) * D / DEPTH
        u = (b / BETA + 1.0) / 2.0
        # the half-dot segment of each cell, from the target point it shows: kinks at 1/4, 3/4 of a dot
        seg = np.floor(2.0 * ((fx[i, cols] - scene.dot_origin[1]) / DOT + 0.5) - 0.5).astype(int)
        ids = np.unique(seg)[1:-1]  # the first and last segments are cut by the window
        out.append([u[seg == k] for k in ids])
    return out, cells


def test_snapped_segments_read_the_lobe_at_its_midpoint_quantiles():
    scene, geo = _plane()
    segments, cells = _bump_fractions(scene, geo, snap=True)
    assert abs(cells - 20 / 15 * 10) < 0.05  # the plane's lens: magnification D / z
    half = cells / 2
    lengths = set()
    for row in segments:
        for run in row:
            n = run.size
            lengths.add(n)
            k = np.arange(n) + 0.5
            expect = k / n if run[-1] > run[0] else 1.0 - k / n
            np.testing.assert_allclose(run, expect, atol=ROUND_OFF)
            # conservation: no net slope over a segment (the height comes back at every kink)
            # and the closed-form second moment of n midpoint quantiles of a uniform lobe
            b = BETA * (2 * run - 1)
            assert abs(b.mean()) < ROUND_OFF * BETA
            np.testing.assert_allclose(np.mean(b * b), BETA ** 2 * (1 - 1 / n ** 2) / 3, rtol=1e-9)
    # every kink moved by less than half a cell: segments of floor or ceil of half a dot image
    assert lengths == {int(np.floor(half)), int(np.ceil(half))}


def test_unsnapped_segments_depend_on_the_phase_on_the_cells():
    # the default layout samples each segment at the phase its dot image falls on:
    # the closed form above fails on most segments (what the snapping removes)
    scene, geo = _plane()
    segments, _ = _bump_fractions(scene, geo, snap=False)
    bad = total = 0
    for run in segments[len(segments) // 2]:
        k = np.arange(run.size) + 0.5
        expect = k / run.size if run[-1] > run[0] else 1.0 - k / run.size
        bad += not np.allclose(run, expect, atol=1e-3)
        total += 1
    assert total > 10 and bad > total / 2


@pytest.mark.parametrize("snap", [False, True])
def test_the_option_is_recorded(snap):
    scene, geo = _plane()
    d = algorithm1(scene, geo, front_shape=(30, 30), snap_kinks=snap)
    assert d.params["back"]["snap_kinks"] is snap
