"""The lighting grid's summary: medians over the lit frames, with or without the sampled target."""

from __future__ import annotations

import numpy as np

from passive3d.experiments.lighting import FrameError, LightingGrid, lighting_grid_summary


def _grid(sampled: bool) -> LightingGrid:
    # three frames: the last holds 1 % of the brightest one's light inside the mask (< 5 %: not lit)
    frames = (FrameError(2.0, 1.0, 0.30, 0.10, 0.05 if sampled else None),
              FrameError(2.0, 0.5, 0.50, 0.20, 0.07 if sampled else None),
              FrameError(2.0, 0.01, 0.90, 0.90, 0.90 if sampled else None))
    return LightingGrid(np.zeros((1, 3, 2)), (), (), () if sampled else None, frames, 0.0, ())


def test_summary_with_the_sampled_target():
    got = lighting_grid_summary(_grid(True))
    assert got == {"lighting_grid_rel_l1_median_lit_vs_target": (0.10 + 0.20) / 2,
                   "lighting_grid_rel_l1_median_lit_vs_sampled_target": (0.05 + 0.07) / 2,
                   "lighting_grid_rel_l1_median_lit_unmasked": (0.30 + 0.50) / 2, "lit_frames": 2, "frames": 3}


def test_summary_without_the_sampled_target_has_none_there():
    got = lighting_grid_summary(_grid(False))  # was a TypeError (the median of None)
    assert got["lighting_grid_rel_l1_median_lit_vs_sampled_target"] is None
    assert got["lighting_grid_rel_l1_median_lit_vs_target"] == (0.10 + 0.20) / 2 and got["lit_frames"] == 2
