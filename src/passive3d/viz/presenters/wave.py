"""Presenter of Fig. 17: geometric vs wave-optics lightfields of a quadratic surface on SLMs."""

from __future__ import annotations

import math

from ...experiments.wave import WaveStudy
from ..wave_figures import plot_fig17
from .common import Figure


def present_wave_study(res: WaveStudy) -> Figure:
    """Fig. 17: the lightfields of every case and their TV distance to geometric optics.

    Parameters
    ----------
    res : WaveStudy

    Returns
    -------
    Figure
    """
    result, setup = res.result, res.setup
    fig, _ = plot_fig17(result)
    nums = {f"{k}: TV distance to geometric optics": f"{v:.3f} (stray light {result.stray.get(k, math.nan):.3f})"
            for k, v in result.distance.items()}
    nums["compute time"] = f"{res.seconds:.1f} s"
    cap = (f"A quadratic surface with one uniform bump (beta = {setup.beta:g}) per {setup.dot * 1e6:g} um dot, "
           f"collimated light at 0 deg, angular resolution {math.degrees(setup.delta_a):g} deg, "
           f"{setup.wavelength * 1e9:g} nm. (a) geometric optics; (b) wave optics of the continuous surface; "
           "(c-e) wave optics of the surface as SLMs of 1, 8 and 24 um pitch show it (wrapped to the phase "
           "range, 8-bit, constant per cell). 1 um is as good as the continuous surface, 8 um (the prototype) "
           "is close apart from weak side lobes, 24 um loses the lobe. TV distance: fraction of the light "
           "the wave model puts elsewhere than geometric optics, per dot.")
    return Figure(fig, cap, nums)
