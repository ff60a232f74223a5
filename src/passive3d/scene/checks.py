"""Typed checks of scene-file values: types, units and ranges, with messages that name the key.

Each check takes a raw TOML value and its key path (``"depth.range[0]"``)
and returns the value in SI units or raises
:class:`~passive3d.errors.ConfigError` whose message starts with that path
and says how to fix it. :mod:`passive3d.scene.config` builds the scene-file
schema from them.
"""

from __future__ import annotations

import difflib
import math
from pathlib import Path
from typing import Any

from ..errors import ConfigError, Passive3DError
from ..units import parse_length, parse_slope


def fail(path: str, message: str) -> ConfigError:
    """The error for the value at key ``path``.

    Parameters
    ----------
    path : str
        Key path, e.g. ``"depth.range[0]"``.
    message : str
        What is wrong and how to fix it.

    Returns
    -------
    ConfigError
        ``"<path>: <message>"``, to be raised by the caller.
    """
    return ConfigError(f"{path}: {message}")


def table(value: Any, path: str) -> dict:
    """``value`` if it is a TOML table (``[path]`` section).

    Parameters
    ----------
    value : Any
    path : str
        Key path of the table.

    Returns
    -------
    dict
    """
    if not isinstance(value, dict):
        raise fail(path, f"must be a table ([{path}] section), got {type(value).__name__}")
    return value


def reject_unknown(table: dict, allowed: tuple[str, ...], path: str) -> None:
    """Refuse keys of ``table`` outside ``allowed``, suggesting the closest allowed key.

    Parameters
    ----------
    table : dict
    allowed : tuple of str
    path : str
        Key path of the table (``""`` at the top level).
    """
    for key in table:
        if key not in allowed:
            near = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f"did you mean {near[0]!r}? " if near else ""
            where = f"{path}.{key}" if path else str(key)
            raise ConfigError(f"{where}: unknown key; {hint}allowed here: {', '.join(allowed)}")


def require(table: dict, key: str, path: str, example: str) -> Any:
    """``table[key]``, or an error that shows ``example`` as the value to add.

    Parameters
    ----------
    table : dict
    key : str
    path : str
        Key path of the table.
    example : str
        A valid TOML value for the message, e.g. ``'"34 mm"'``.

    Returns
    -------
    Any
        The raw value.
    """
    if key not in table:
        raise ConfigError(f"{path}.{key}: missing; add e.g. {key} = {example}")
    return table[key]


def string(value: Any, path: str) -> str:
    """``value`` if it is a string.

    Parameters
    ----------
    value : Any
    path : str

    Returns
    -------
    str
    """
    if not isinstance(value, str):
        raise fail(path, f"must be a string in quotes, got {repr(value)[:60]}")
    return value


def name(value: Any, path: str, max_len: int = 64) -> str:
    """``value`` if it is a non-empty printable string of at most ``max_len`` characters.

    Names are echoed in messages and figures: control characters (terminal
    escapes) and line breaks are refused.

    Parameters
    ----------
    value : Any
    path : str
    max_len : int

    Returns
    -------
    str
    """
    v = string(value, path)
    if not v.strip():
        raise fail(path, "must not be empty")
    if len(v) > max_len or not v.isprintable():
        raise fail(path, f"must be printable text of at most {max_len} characters (no control characters), "
                         f"got {ascii(v)[:60]}")
    return v


def choice(value: Any, options: tuple[str, ...], path: str) -> str:
    """``value`` if it is one of ``options``, suggesting the closest one otherwise.

    Parameters
    ----------
    value : Any
    options : tuple of str
    path : str

    Returns
    -------
    str
    """
    value = string(value, path)
    if value not in options:
        near = difflib.get_close_matches(value, options, n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise fail(path, f"{value!r} is not one of {', '.join(repr(o) for o in options)}{hint}")
    return value


def boolean(value: Any, path: str) -> bool:
    """``value`` if it is ``true`` or ``false``.

    Parameters
    ----------
    value : Any
    path : str

    Returns
    -------
    bool
    """
    if not isinstance(value, bool):
        raise fail(path, f"must be true or false, got {value!r}")
    return value


def integer(value: Any, lo: int, hi: int, path: str) -> int:
    """``value`` if it is a whole number in ``[lo, hi]`` (booleans refused).

    Parameters
    ----------
    value : Any
    lo, hi : int
        Inclusive bounds.
    path : str

    Returns
    -------
    int
    """
    if isinstance(value, bool) or not isinstance(value, int):
        raise fail(path, f"must be a whole number in [{lo}, {hi}], got {value!r}")
    if not lo <= value <= hi:
        raise fail(path, f"{value} is outside [{lo}, {hi}]")
    return value


def number(value: Any, path: str) -> float:
    """``value`` as a float if it is a finite number without a unit.

    Parameters
    ----------
    value : Any
    path : str

    Returns
    -------
    float
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise fail(path, f"must be a number, got {value!r}")
    if not math.isfinite(value):
        raise fail(path, f"must be finite, got {value!r}")
    return float(value)


def length(value: Any, path: str, lo: float | None = None, hi: float | None = None,
           what: str = "length") -> float:
    """A length with its unit (``"34 mm"``) in metres, optionally within a plausible range.

    Parameters
    ----------
    value : Any
    path : str
    lo, hi : float, optional
        Plausible range (m); outside it the message suggests a unit slip.
    what : str
        Name of the quantity in that message.

    Returns
    -------
    float
        Metres.
    """
    try:
        v = parse_length(value)
    except Passive3DError as exc:
        raise fail(path, str(exc)) from None
    if lo is not None and v < lo or hi is not None and v > hi:
        raise fail(path, f"{value!r} is outside the plausible {what} range "
                         f"[{lo * 1e3:g} mm, {hi * 1e3:g} mm]; check the unit")
    return v


def positive_length(value: Any, path: str) -> float:
    """A length (m) that must be > 0.

    Parameters
    ----------
    value : Any
    path : str

    Returns
    -------
    float
        Metres.
    """
    v = length(value, path)
    if not v > 0:
        raise fail(path, f"must be positive, got {value!r}")
    return v


#: Lobe half-widths are slopes below this (an angle below 45 deg).
LOBE_SLOPE_MAX = 1.0


def slope(value: Any, path: str) -> float:
    """A BRDF lobe half-width: a slope in [0, 1) or an angle below 45 deg.

    Parameters
    ----------
    value : Any
    path : str

    Returns
    -------
    float
        The half-width as a slope (tangent).
    """
    try:
        v = parse_slope(value)
    except Passive3DError as exc:
        raise fail(path, str(exc)) from None
    if not 0 <= v < LOBE_SLOPE_MAX:
        raise fail(path, f"a lobe half-width must be a slope in [0, {LOBE_SLOPE_MAX:g}) (or an angle below "
                         f"{math.degrees(math.atan(LOBE_SLOPE_MAX)):g} deg), got {value!r}")
    return v


def items(value: Any, n: int | None, path: str, example: str) -> list:
    """``value`` if it is a list (of ``n`` entries when ``n`` is given).

    Parameters
    ----------
    value : Any
    n : int or None
        Required number of entries; ``None`` for any.
    path : str
    example : str
        A valid list for the message.

    Returns
    -------
    list
    """
    if not isinstance(value, list):
        raise fail(path, f"must be a list such as {example}, got {value!r}")
    if n is not None and len(value) != n:
        raise fail(path, f"must have {n} entries such as {example}, got {len(value)}")
    return value


def file_path(value: Any, path: str, base: Path, suffixes: tuple[str, ...]) -> Path:
    """A file name relative to ``base`` (the scene file's folder) with one of ``suffixes``.

    The file is not opened; the loaders check that it exists.

    Parameters
    ----------
    value : Any
    path : str
    base : Path
        Folder that relative names start from.
    suffixes : tuple of str
        Accepted lower-case suffixes (``".png"``).

    Returns
    -------
    Path
    """
    name = string(value, path)
    if not name:
        raise fail(path, "file name is empty")
    p = Path(name)
    if not p.is_absolute():
        p = base / p
    if p.suffix.lower() not in suffixes:
        raise fail(path, f"{name!r} has an unsupported type; use one of {', '.join(suffixes)}")
    return p


def bracket_depth(text: str) -> int:
    """Deepest nesting of ``[``/``{`` outside strings and comments of TOML text (a bound before parsing).

    A stray bracket in malformed TOML can only make the parser fail, which it
    then does with its own message.

    Parameters
    ----------
    text : str

    Returns
    -------
    int
    """
    depth = worst = 0
    quote = None
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if quote:
            if c == "\\" and quote == '"':
                i += 2
                continue
            if c == quote:
                quote = None
        elif c in "\"'":
            quote = c
        elif c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        elif c in "[{":
            depth += 1
            worst = max(worst, depth)
        elif c in "]}":
            depth = max(depth - 1, 0)
        i += 1
    return worst
