"""Parsing of quantities with units at the boundary; SI inside.

Config files and the command line accept strings such as ``"35 mm"``,
``"8 um"``, ``"633 nm"``, ``"2.25 deg"`` or ``"6pi"`` (a phase in radians).
They are converted once, here, to SI floats (metres, radians).
"""

from __future__ import annotations

import math
import re

from .errors import UnitError

_LENGTH = {
    "m": 1.0,
    "cm": 1e-2,
    "mm": 1e-3,
    "um": 1e-6,
    "µm": 1e-6,
    "μm": 1e-6,
    "micron": 1e-6,
    "nm": 1e-9,
}
_ANGLE = {
    "rad": 1.0,
    "mrad": 1e-3,
    "deg": math.pi / 180.0,
    "°": math.pi / 180.0,
}
_PHASE = {
    "rad": 1.0,
    "pi": math.pi,
    "π": math.pi,
}

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_PATTERN = re.compile(rf"^\s*({_NUMBER})?\s*\*?\s*([^\d\s.+\-][^\s]*)?\s*$")


def _parse(text: object, table: dict[str, float], kind: str, example: str) -> float:
    if isinstance(text, bool):
        raise UnitError(f"expected a {kind} with units such as {example!r}, got {text!r}")
    if isinstance(text, (int, float)):
        raise UnitError(
            f"missing unit: {text!r} is a bare number; write the {kind} with its unit, "
            f"e.g. {example!r}"
        )
    if not isinstance(text, str):
        raise UnitError(f"expected a {kind} string such as {example!r}, got {type(text).__name__}")
    match = _PATTERN.match(text)
    if match is None:
        raise UnitError(f"cannot parse {text!r} as a {kind}; write e.g. {example!r}")
    number, unit = match.groups()
    if unit is None:
        raise UnitError(f"missing unit in {text!r}; write the {kind} as e.g. {example!r}")
    if unit not in table:
        known = ", ".join(sorted(table))
        raise UnitError(f"unknown {kind} unit {unit!r} in {text!r}; use one of: {known}")
    if number is None and table is not _PHASE:
        raise UnitError(f"missing number in {text!r}; write the {kind} as e.g. {example!r}")
    value = (float(number) if number is not None else 1.0) * table[unit]
    if not math.isfinite(value):
        raise UnitError(f"{text!r} is not a finite {kind}")
    return value


def parse_length(text: object) -> float:
    """Parse a length such as ``"35 mm"`` into metres.

    Parameters
    ----------
    text : str
        Number followed by one of m, cm, mm, um (µm), nm.

    Returns
    -------
    float
        The length in metres.

    Raises
    ------
    UnitError
        If the unit is missing, unknown, or the string is malformed.
    """
    return _parse(text, _LENGTH, "length", "35 mm")


def parse_angle(text: object) -> float:
    """Parse an angle such as ``"2.25 deg"`` or ``"0.04 rad"`` into radians."""
    return _parse(text, _ANGLE, "angle", "2.25 deg")


def parse_phase(text: object) -> float:
    """Parse a phase such as ``"6pi"``, ``"2 pi"`` or ``"3.1 rad"`` into radians."""
    return _parse(text, _PHASE, "phase", "6pi")


def parse_slope(text: object) -> float:
    """Parse a dimensionless slope (a plain number or a numeric string) or an angle.

    A slope is a tangent, e.g. ``0.02``; an angle string (``"1.13 deg"``) is
    converted to its tangent. Angles must lie strictly between -90 and 90
    degrees: ``"200 deg"`` is refused, not read as ``tan(200 deg) = 0.36``.
    """
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        value = float(text)
    elif isinstance(text, str):
        try:
            value = float(text)
        except ValueError:
            angle = parse_angle(text)
            if not abs(angle) < math.pi / 2:
                raise UnitError(f"angle {text!r} is not between -90 and 90 deg; a slope is the tangent of "
                                "an angle inside that range") from None
            value = math.tan(angle)
    else:
        raise UnitError(f"expected a slope (number) or an angle string, got {text!r}")
    if not math.isfinite(value):
        raise UnitError(f"slope {text!r} is not finite")
    return value


def format_length(value_m: float) -> str:
    """Format a length in metres with a convenient unit (for messages)."""
    a = abs(value_m)
    if a >= 1e-2 or a == 0:
        return f"{value_m * 1e3:.4g} mm"
    if a >= 1e-6:
        return f"{value_m * 1e6:.4g} um"
    return f"{value_m * 1e9:.4g} nm"
