"""Tests of the global-design figures (red/cyan fusion, disparity profiles)."""

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402

from passive3d.design.refine import Disparity  # noqa: E402
from passive3d.viz.global_figures import anaglyph, plot_disparity  # noqa: E402


def test_anaglyph_puts_the_left_view_in_red_and_the_right_in_cyan():
    left = np.zeros((4, 6))
    right = np.zeros((4, 6))
    left[:, 1] = 1.0  # a feature at column 1 in the left view ...
    right[:, 4] = 1.0  # ... and at column 4 in the right view
    rgb = anaglyph(left, right)
    assert rgb.shape == (4, 6, 3)
    np.testing.assert_array_equal(rgb[:, 1], [[1.0, 0.0, 0.0]] * 4)
    np.testing.assert_array_equal(rgb[:, 4], [[0.0, 1.0, 1.0]] * 4)
    assert rgb[:, [0, 2, 3, 5]].max() == 0.0


def test_disparity_gain_is_the_depth_contrast_shown():
    z = np.repeat([15e-3, 20e-3], 10)
    target = 2 * z * 0.2
    # a display that shows half of the depth contrast around the mean
    display = target.mean() + 0.5 * (target - target.mean())
    r = Disparity(np.arange(20) * 1e-4, np.zeros(20), z, target, display)
    assert abs(r.gain - 0.5) < 1e-12
    fig, ax = plot_disparity({"half": r}, 1e-4)
    assert len(ax.lines) == 2  # target and the display
    matplotlib.pyplot.close(fig)
