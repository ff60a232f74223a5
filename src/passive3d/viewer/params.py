"""Validation of the viewer's query parameters: every value checked, unknown keys refused.

Each endpoint has a table of allowed parameters; :func:`parse_query` turns a
raw query string into typed values or raises :class:`QueryError` (HTTP 400)
with a message naming the parameter and the allowed range. Units are in the
parameter names (``h_mm``, ``size_deg``); tangents are dimensionless.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from urllib.parse import parse_qs

from ..errors import Passive3DError

#: Largest accepted direction tangent (45 degrees): far outside any display's
#: range, but keeps the paraxial tracer finite.
MAX_TANGENT = 1.0
#: Longest accepted query string (characters).
MAX_QUERY_LENGTH = 2048
#: A decimal number in ASCII (``float()`` alone also takes other scripts' digits and "nan").
_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?", re.ASCII)
#: A client token: ASCII letters, digits, '_' and '-'.
_TOKEN = re.compile(r"[A-Za-z0-9_-]+", re.ASCII)


class QueryError(Passive3DError, ValueError):
    """A request parameter is missing, unknown, repeated or out of range (HTTP 400)."""

    status = 400


@dataclass(frozen=True)
class Number:
    """A finite float in ``[lo, hi]``."""

    lo: float
    hi: float
    default: float | None = None

    def parse(self, name: str, text: str) -> float:
        """The value of query parameter ``name`` given as ``text``; :class:`QueryError` if it is not in range."""
        if not _NUMBER.fullmatch(text):
            raise QueryError(f"parameter {name!r} must be a decimal number in ASCII digits, got {text[:40]!r}")
        v = float(text)
        if not math.isfinite(v) or not (self.lo <= v <= self.hi):
            raise QueryError(f"parameter {name!r} must be in [{self.lo:g}, {self.hi:g}], got {text[:40]!r}")
        return v


@dataclass(frozen=True)
class Choice:
    """One of a fixed set of words."""

    options: tuple[str, ...]
    default: str | None = None

    def parse(self, name: str, text: str) -> str:
        """``text`` if it is one of the options; :class:`QueryError` otherwise."""
        if text not in self.options:
            raise QueryError(f"parameter {name!r} must be one of {', '.join(self.options)}; got {text[:40]!r}")
        return text


@dataclass(frozen=True)
class Token:
    """A short ASCII word (letters, digits, ``_``, ``-``), such as a page's client token."""

    max_length: int = 32
    default: str | None = ""

    def parse(self, name: str, text: str) -> str:
        """``text`` if it is 1 to ``max_length`` such characters; :class:`QueryError` otherwise."""
        if not (0 < len(text) <= self.max_length and _TOKEN.fullmatch(text)):
            raise QueryError(f"parameter {name!r} must be 1 to {self.max_length} ASCII letters, digits, '_' or "
                             f"'-'; got {text[:40]!r}")
        return text


RENDER = {
    "side": Choice(("target", "display")),
    "lx": Number(-MAX_TANGENT, MAX_TANGENT, 0.0),
    "ly": Number(-MAX_TANGENT, MAX_TANGENT, 0.0),
    "vx": Number(-MAX_TANGENT, MAX_TANGENT, 0.0),
    "vy": Number(-MAX_TANGENT, MAX_TANGENT, 0.0),
    "light": Choice(("collimated", "point"), "collimated"),
    "h_mm": Number(1.0, 10000.0, 100.0),
    "size_deg": Number(0.01, 20.0, 1.0),
    "radius_mm": Number(0.01, 50.0, 0.5),
    "optics": Choice(("paraxial", "exact"), "paraxial"),
    "quality": Choice(("draft", "fine"), "draft"),
    "exposure": Number(0.01, 1000.0, 1.0),
    "seq": Number(0.0, 1e15, 0.0),
    "client": Token(),
}
SLOPES = {
    "layer": Choice(("front", "back")),
    "axis": Choice(("x", "y")),
}
FRAME = {
    "layer": Choice(("front", "back")),
    "download": Choice(("0", "1"), "0"),
}
#: The light and view of a render, for the range check (``/api/range.json``).
RANGE = {k: RENDER[k] for k in ("lx", "ly", "vx", "vy", "light", "h_mm")}
NONE: dict = {}


def parse_query(query: str, spec: dict) -> dict:
    """Typed parameters of ``query`` by ``spec``; defaults filled in.

    Raises
    ------
    QueryError
        On an over-long query, unknown or repeated keys, a missing required
        key (no default) or a value outside its type or range.
    """
    if len(query) > MAX_QUERY_LENGTH:
        raise QueryError(f"query string longer than {MAX_QUERY_LENGTH} characters")
    try:
        raw = parse_qs(query, keep_blank_values=True, strict_parsing=False, max_num_fields=64,
                       errors="strict")
    except (ValueError, UnicodeDecodeError) as exc:
        raise QueryError(f"malformed query string ({exc})") from None
    unknown = sorted(set(raw) - set(spec))
    if unknown:
        allowed = ", ".join(sorted(spec)) or "none"
        raise QueryError(f"unknown parameter(s) {', '.join(repr(k[:40]) for k in unknown)}; allowed: {allowed}")
    out: dict = {}
    for name, kind in spec.items():
        values = raw.get(name)
        if values is None:
            if kind.default is None:
                raise QueryError(f"parameter {name!r} is required")
            out[name] = kind.default
            continue
        if len(values) > 1:
            raise QueryError(f"parameter {name!r} given {len(values)} times")
        out[name] = kind.parse(name, values[0].strip())
    return out
