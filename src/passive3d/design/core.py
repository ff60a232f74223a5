"""The :class:`Design`: both display layers on their grids, with what they were made for."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry import DisplayGeometry
from ..grid import Grid
from ..scene import Scene


@dataclass(frozen=True)
class Layer:
    """One display layer: a height field (m) sampled on its grid.

    For the front layer the height is the *deflection profile* z1 of the
    paper: a ray is deflected by its slope at each crossing, with (η - 1)
    folded in. The SLM stage converts it to a physical height or phase.
    """

    height: np.ndarray
    grid: Grid


@dataclass(frozen=True)
class Design:
    """A two-layer display design.

    Parameters
    ----------
    front, back : Layer
        The front (lens) layer at z = 0 and the back (mirror) layer at z = D.
    geometry : DisplayGeometry
        The display it was designed for.
    scene : Scene
        The target it reproduces.
    method : str
        How it was made (``"claim1"``, ``"algorithm1"``, ...).
    params : dict
        Method parameters (e.g. plane depth ``c``, shift ``t1``), JSON-able.
    active_front, active_back : (x_min, x_max, y_min, y_max)
        The windows of each layer that must reproduce the target (m): the
        target's footprint at z = 0 and its image on the back layer.
    provenance : dict
        Version, time, command, timings.
    """

    front: Layer
    back: Layer
    geometry: DisplayGeometry
    scene: Scene
    method: str
    params: dict = field(default_factory=dict)
    active_front: tuple[float, float, float, float] | None = None
    active_back: tuple[float, float, float, float] | None = None
    provenance: dict = field(default_factory=dict)
