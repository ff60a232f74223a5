"""The project's own exceptions.

Every error raised at a boundary (files, CLI, configuration, user arrays) is a
:class:`Passive3DError`, so callers can catch one type and show its message.
"""

from __future__ import annotations


class Passive3DError(Exception):
    """Base class of every error passive3d raises on bad input."""


class UnitError(Passive3DError, ValueError):
    """A quantity string could not be parsed or has the wrong dimension."""


class ConfigError(Passive3DError, ValueError):
    """A configuration value (key, range, type) is invalid."""


class SceneError(Passive3DError, ValueError):
    """A scene (depth field, material map, BRDF table) is invalid."""


class DesignFileError(Passive3DError, ValueError):
    """A design file is missing, corrupt, truncated or of the wrong schema."""


class FeasibilityError(Passive3DError):
    """A requested design violates the display's slope or depth limits."""


class OutputPathError(Passive3DError, ValueError):
    """An output file or folder cannot be written where it was asked for."""


class SweepError(Passive3DError, RuntimeError):
    """A sweep on Dask cannot finish: a task does not load on a worker, kills its workers, or no worker is left."""
