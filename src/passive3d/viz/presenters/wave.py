"""Presenters of the wave experiments: Fig. 17 and the judge of a whole display in wave optics."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ...experiments.wave import DisplayJudge, WaveStudy  # noqa: E402
from ..render_figures import suptitle  # noqa: E402
from ..wave_figures import plot_fig17  # noqa: E402
from .common import RADIANCE, Figure, imshow_mm, ratio_text, with_sentence  # noqa: E402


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


def _plot_display_judge(res: DisplayJudge):
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4), constrained_layout=True)
    top = max(float(im.values.max()) for im in (res.target, res.geometric, res.wave))
    labels = ("target", f"geometric display (rel. L1 {res.errors['geometric']:.2f})",
              f"wave display (rel. L1 {res.errors['wave']:.2f})")
    for ax, im, lab in zip(axes, (res.target, res.geometric, res.wave), labels):
        shown = imshow_mm(ax, im.values, im.grid, vmax=top)
        ax.set_title(lab, fontsize=9)
    cb = fig.colorbar(shown, ax=list(axes), fraction=0.02, pad=0.01)
    cb.set_label(RADIANCE, fontsize=8)
    suptitle(fig, f"{res.name}: light ({res.light[0]:+.4f}, {res.light[1]:+.4f}), view ({res.view[0]:+.4f}, "
                 f"{res.view[1]:+.4f}); one grey scale", fontsize=10)
    return fig


def present_display_judge(res: DisplayJudge) -> Figure:
    """The whole display in wave optics beside its target and its geometric image.

    Parameters
    ----------
    res : DisplayJudge

    Returns
    -------
    Figure
    """
    fig = _plot_display_judge(res)
    e, plan = res.energy, res.plan
    nums = {"rel. L1 to the target: geometric / wave": f"{res.errors['geometric']:.3f} / {res.errors['wave']:.3f}",
            "rel. L1 wave vs geometric display": f"{res.errors['wave_vs_geometric']:.3f}",
            "mean brightness over the target's: geometric / wave":
                f"{ratio_text(res.mean_ratios['geometric'])} / {ratio_text(res.mean_ratios['wave'])}",
            "wave energy: outgoing / through the pupil": f"{e['outgoing']:.3f} / {e['pupil'][0]:.3f}",
            "wave losses: " + ", ".join(e["lost"]): ", ".join(f"{v:.3f}" for v in e["lost"].values()),
            "wave window": f"{plan['window_shape'][0]} x {plan['window_shape'][1]} samples of "
                           f"{plan['sample_pitch_m'] * 1e6:.3g} um ({plan['oversample']} per cell)",
            "render time": f"{res.seconds:.1f} s"}
    cap = (f"The {res.name} display simulated in wave optics from the phases its SLMs show (LUT, wrap, "
           "8 bits; the field through the front SLM, over D, off the back SLM and back through the front, "
           "imaged by a telecentric 1 deg camera), beside the target and the display in the ray model, at a "
           f"mirror pair (1 deg light sampled by {res.n_directions} plane waves). Energy fractions are of the "
           "power incident on the front SLM; the losses are light missing the SLMs or leaving the band. "
           "benchmarks/judge_wave.py runs the whole gallery over a grid of lights and views "
           "(docs/wave-display.md).")
    return Figure(fig, with_sentence(cap, res.renderers), nums)
