"""Errors of the SLM encoding stage (all :class:`~passive3d.errors.Passive3DError`)."""

from __future__ import annotations

from ..errors import Passive3DError


class SlmError(Passive3DError, ValueError):
    """An SLM setting (phase range, levels, orientation, frame size) is invalid."""


class LutError(SlmError):
    """A grey-to-phase look-up table is malformed (shape, order, values)."""


class SamplingError(SlmError):
    """The SLM grid cannot sample the design (coverage or Nyquist bound, Eq. 43)."""
