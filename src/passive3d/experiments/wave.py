"""Experiment of Fig. 17: geometric vs wave-optics lightfields of a quadratic surface on SLMs."""

from __future__ import annotations

import time
from dataclasses import dataclass

from ..wave.fig17 import Fig17Result, Fig17Setup, run
from .context import Context


@dataclass(frozen=True)
class WaveStudy:
    """Fig. 17's lightfields and distances (:class:`passive3d.wave.fig17.Fig17Result`) and its compute time (s)."""

    result: Fig17Result
    seconds: float

    @property
    def setup(self) -> Fig17Setup:
        """The study's setup (surface, pitches, sampling)."""
        return self.result.setup


def wave_study(ctx: Context | None, n_dots: int, fine_per_dot: int = 4) -> WaveStudy:
    """Fig. 17: geometric and wave lightfields of the quadratic surface on SLMs of several pitches.

    Parameters
    ----------
    ctx : Context or None
        Unused (no design, no image); accepted like every experiment's.
    n_dots : int
        Dots of the surface.
    fine_per_dot : int
        x bins per dot of the lightfields kept for figures.

    Returns
    -------
    WaveStudy
    """
    setup = Fig17Setup(n_dots=n_dots)
    t0 = time.perf_counter()
    result = run(setup, fine_per_dot=fine_per_dot)
    return WaveStudy(result, time.perf_counter() - t0)
