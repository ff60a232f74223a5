"""Grey levels and phases: the look-up table of an 8-bit phase SLM, and quantisation.

A phase-only SLM shows one of 256 grey levels per cell; each level retards
the light by a phase given by the SLM's calibration. :class:`Lut` holds that
calibration as 256 phases (rad, relative to level 0, non-decreasing).

Quantisation rounds a wrapped phase to the *nearest* level of the table and
clamps to ``[0, 255]``: a phase above the last level's is shown by level 255;
no phase ever wraps to level 0 by rounding or by integer overflow.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import LutError, SlmError

N_LEVELS = 256
MAX_LEVEL = N_LEVELS - 1


@dataclass(frozen=True)
class Lut:
    """Grey level to phase (rad) of an 8-bit SLM.

    Parameters
    ----------
    phases : ndarray, shape (256,)
        Phase retardation (rad) of each grey level at the calibration
        wavelength, relative to level 0 (so ``phases[0] == 0``), non-decreasing.
    source : str
        Where it came from (``"linear"`` or a file name), for sidecars.
    step : float or None
        The constant phase step (rad) of a linear table, else None.
    """

    phases: np.ndarray
    source: str = "linear"
    step: float | None = None

    def __post_init__(self) -> None:
        p = np.asarray(self.phases, dtype=np.float64)
        validate_phases(p, self.source)
        p = p - p[0]
        p.setflags(write=False)
        object.__setattr__(self, "phases", p)

    @classmethod
    def linear(cls, step: float) -> "Lut":
        """A linear table: level ``g`` retards by ``g * step`` (rad)."""
        if not (math.isfinite(step) and step > 0):
            raise SlmError(f"phase step per grey level must be positive and finite, got {step!r}")
        return cls(np.arange(N_LEVELS) * step, "linear", float(step))

    @classmethod
    def for_range(cls, phase_range: float, levels_per_2pi: float | None = None) -> "Lut":
        """The linear table of an SLM with phase range ``T`` (rad).

        By default the 256 levels are spread evenly over ``[0, T)``
        (step ``T/256``; 256 levels per 2π when ``T = 2π``, Holoeye's
        convention). ``levels_per_2pi`` sets the step to ``2π/levels_per_2pi``.
        """
        check_phase_range(phase_range)
        if levels_per_2pi is None:
            return cls.linear(phase_range / N_LEVELS)
        if not (math.isfinite(levels_per_2pi) and levels_per_2pi > 0):
            raise SlmError(f"levels per 2pi must be positive, got {levels_per_2pi!r}")
        return cls.linear(2 * math.pi / levels_per_2pi)

    @property
    def span(self) -> float:
        """Phase of the last level (rad)."""
        return float(self.phases[-1])

    @property
    def max_step(self) -> float:
        """Largest phase step between consecutive levels (rad)."""
        return float(np.max(np.diff(self.phases)))

    def phase_of(self, grey: np.ndarray) -> np.ndarray:
        """The phase (rad) each grey level shows."""
        g = np.asarray(grey)
        if g.size and (g.min() < 0 or g.max() > MAX_LEVEL):
            raise SlmError(f"grey levels must be in [0, {MAX_LEVEL}]")
        return self.phases[g.astype(np.intp)]

    def to_json(self) -> dict:
        """The table as a sidecar entry: source, span, step (linear tables) and every level's phase."""
        d = {"source": self.source, "levels": N_LEVELS, "span_rad": self.span}
        if self.step is not None:
            d["step_rad"] = self.step
            d["levels_per_2pi"] = 2 * math.pi / self.step
        d["phases_rad"] = [float(v) for v in self.phases]
        return d


def check_phase_range(phase_range: float) -> None:
    """Raise :class:`SlmError` unless ``phase_range`` (rad) is positive and finite."""
    if isinstance(phase_range, bool) or not isinstance(phase_range, (int, float, np.floating)):
        raise SlmError(f"phase range must be a number of radians, got {phase_range!r}")
    if not (math.isfinite(phase_range) and phase_range > 0):
        raise SlmError(f"phase range must be > 0 rad, got {phase_range!r}")


def validate_phases(p: np.ndarray, source: str = "LUT") -> None:
    """Check a LUT's phases: shape (256,), finite, non-decreasing, not constant."""
    if p.shape != (N_LEVELS,):
        raise LutError(f"{source}: a LUT needs exactly {N_LEVELS} phases (one per grey level), "
                       f"got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise LutError(f"{source}: LUT phases must be finite")
    d = np.diff(p)
    if np.any(d < 0):
        g = int(np.argmax(d < 0))
        raise LutError(f"{source}: LUT phases must be non-decreasing; level {g + 1} "
                       f"({p[g + 1]:.6g} rad) is below level {g} ({p[g]:.6g} rad)")
    if p[-1] <= p[0]:
        raise LutError(f"{source}: LUT spans no phase (level 255 equals level 0)")


def read_lut(path: str | os.PathLike) -> Lut:
    """Read a LUT text file: 256 rows, one phase (rad) per row, or ``grey, phase`` pairs.

    Commas, tabs or spaces separate columns; ``#`` starts a comment. With two
    columns the first must be the grey levels 0..255 in order.

    Parameters
    ----------
    path : str or PathLike
        The text file.

    Returns
    -------
    Lut
        The table, named after the file.

    Raises
    ------
    LutError
        If the file is missing or unreadable, or its table is malformed.
    """
    path = Path(path)
    if not path.is_file():
        raise LutError(f"{path}: no such LUT file")
    rows: list[list[float]] = []
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise LutError(f"{path}: cannot read LUT ({exc})") from None
    for lineno, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.replace(",", " ").replace(";", " ").split()
        try:
            rows.append([float(v) for v in parts])
        except ValueError:
            raise LutError(f"{path}:{lineno}: not a number in {line!r}") from None
    widths = {len(r) for r in rows}
    if len(widths) > 1:
        raise LutError(f"{path}: rows have different numbers of columns {sorted(widths)}")
    if not rows:
        raise LutError(f"{path}: the LUT is empty; it needs {N_LEVELS} rows")
    table = np.asarray(rows, dtype=np.float64)
    if table.shape[1] == 2:
        if table.shape[0] == N_LEVELS and not np.array_equal(table[:, 0], np.arange(N_LEVELS)):
            raise LutError(f"{path}: the first column must list grey levels 0..255 in order")
        table = table[:, 1:]
    if table.shape[1] != 1:
        raise LutError(f"{path}: a LUT has one column (phase) or two (grey, phase), got {table.shape[1]}")
    return Lut(table[:, 0], source=path.name)


def format_lut(lut: Lut) -> str:
    """The text form :func:`read_lut` reads.

    Parameters
    ----------
    lut : Lut
        The table.

    Returns
    -------
    str
        A header comment and 256 ``grey, phase_rad`` rows at full precision.
    """
    lines = ["# grey, phase_rad"] + [f"{g}, {p!r}" for g, p in enumerate(lut.phases.tolist())]
    return "\n".join(lines) + "\n"


def quantise(wrapped: np.ndarray, lut: Lut) -> np.ndarray:
    """Nearest grey level of ``lut`` for each wrapped phase (rad); uint8, clamped to [0, 255].

    Parameters
    ----------
    wrapped : ndarray
        Phases (rad), normally in ``[0, P)`` with P the wrap period.
    lut : Lut
        The SLM's table.

    Returns
    -------
    ndarray of uint8
        Grey levels; phases beyond the last level's map to 255, never to 0.
    """
    w = np.asarray(wrapped)
    if lut.step is not None:
        # linear table: round-to-nearest is a scaled rint; clamp before the cast
        g = np.rint(w * (1.0 / lut.step))
        np.clip(g, 0, MAX_LEVEL, out=g)
        return g.astype(np.uint8)
    p = lut.phases
    hi = np.clip(np.searchsorted(p, w, side="left"), 1, MAX_LEVEL)
    lo = hi - 1
    pick_hi = (p[hi] - w) < (w - p[lo])
    g = np.where(pick_hi, hi, lo)
    g = np.where(w >= p[-1], MAX_LEVEL, g)
    g = np.where(w <= p[0], 0, g)
    return g.astype(np.uint8)
