"""Registry of design methods, so the CLI and library pick one by name.

Each entry maps a method name to a callable ``(scene, geometry, **options) -> Design``.
"""

from __future__ import annotations

from typing import Callable

from ..errors import ConfigError
from .algorithm1 import algorithm1
from .basrelief import claim1
from .refine import refined

METHODS: dict[str, Callable] = {
    "claim1": claim1,
    "algorithm1": algorithm1,
    "refined": refined,
}


def get_method(name: str) -> Callable:
    """The design function registered as ``name``.

    Parameters
    ----------
    name : str
        A key of :data:`METHODS` (``"claim1"``, ``"algorithm1"``, ``"refined"``).

    Returns
    -------
    callable
        ``(scene, geometry, **options) -> Design``.

    Raises
    ------
    ConfigError
        If no method has that name.
    """
    try:
        return METHODS[name]
    except KeyError:
        raise ConfigError(f"unknown design method {name!r}; available: {', '.join(sorted(METHODS))}") from None

