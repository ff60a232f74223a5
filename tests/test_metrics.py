"""Metrics against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from passive3d.errors import ConfigError
from passive3d.metrics import disparity, psnr, rel_l1, rel_l2


def test_relative_norms_closed_form():
    ref = np.ones((4, 5))
    a = ref * 1.1
    assert math.isclose(rel_l1(a, ref), 0.1, rel_tol=1e-12)
    assert math.isclose(rel_l2(a, ref), 0.1, rel_tol=1e-12)
    assert rel_l1(ref, ref) == 0.0


def test_psnr_closed_form():
    ref = np.zeros((10, 10))
    ref[0, 0] = 1.0
    a = ref + 0.01  # MSE = 1e-4, peak 1 -> 40 dB
    assert math.isclose(psnr(a, ref), 40.0, rel_tol=1e-12)
    assert psnr(ref, ref) == math.inf


@pytest.mark.parametrize("shift", [-3.0, 0.0, 2.0, 4.4])
def test_disparity_recovers_a_known_shift(shift):
    x = np.arange(128, dtype=float)
    base = lambda s: np.exp(-0.5 * ((x - 60 - s) / 3.0) ** 2) + 0.5 * np.exp(-0.5 * ((x - 90 - s) / 5.0) ** 2)
    left = np.tile(base(0.0), (8, 1))
    right = np.tile(base(shift), (8, 1))
    # subpixel parabola refinement of a Gaussian correlation peak: ~0.1 px
    assert abs(disparity(left, right, max_shift=10) - shift) < 0.1


def test_mismatched_shapes_raise():
    with pytest.raises(ConfigError):
        rel_l1(np.ones(3), np.ones(4))
