"""Quantities with units at the boundary: angles are angles."""

from __future__ import annotations

import math

import pytest

from passive3d.errors import UnitError
from passive3d.units import parse_slope


@pytest.mark.parametrize("text", ["200 deg", "-170 deg", "90 deg", "-90 deg", "3.2 rad"])
def test_slopes_refuse_angles_outside_a_quarter_turn(text):
    """tan(200 deg) = 0.36 used to pass as a slope; no angle outside (-90, 90) deg has a slope."""
    with pytest.raises(UnitError, match="between -90 and 90 deg"):
        parse_slope(text)


@pytest.mark.parametrize("text, tangent", [("45 deg", 1.0), ("-30 deg", -1 / math.sqrt(3)), ("0.02", 0.02)])
def test_slopes_of_angles_are_their_tangents(text, tangent):
    assert parse_slope(text) == pytest.approx(tangent, rel=1e-12)
