"""The wave experiments: Fig. 17 and the wave judge of a whole display.

Fig. 17 compares geometric and wave lightfields of a quadratic surface on
SLMs; :func:`display_judge` judges a whole display in wave optics against its
target.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from ..metrics import rel_l1
from ..progress import Progress, Steps, span
from ..render import CollimatedLight, Image, OrthographicCamera
from ..wave import WaveSettings
from ..wave.fig17 import Fig17Result, Fig17Setup, run
from .context import Context, design_of
from .measures import mean_ratio
from .rendering import render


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


@dataclass(frozen=True)
class DisplayJudge:
    """A gallery display in wave optics beside its target and its geometric image, under one light and view.

    Attributes
    ----------
    name : str
        The gallery scene.
    light, view : (float, float)
        Tangents of the collimated light and the telecentric camera (its mirror direction).
    target, geometric, wave : Image
        The target (geometric), the display by the geometric policy and the
        display in wave optics (:mod:`passive3d.render.waveimage`).
    errors : dict
        Relative L1 to the target of ``"geometric"`` and ``"wave"``, and of
        the wave image to the geometric one (``"wave_vs_geometric"``).
    mean_ratios : dict
        Mean brightness over the target's, ``"geometric"`` and ``"wave"``.
    energy : dict
        The wave run's account (fractions of the incident power): outgoing,
        losses per cause, the round-off residual, through the pupil.
    plan : dict
        The wave run's window, samples per cell, padding (``WavePlan.to_json``).
    n_directions : int
        Plane waves sampling the light's disc.
    seconds : float
        Render time of the three images.
    renderers : tuple of (str, str)
        ``(estimator, reason)`` per image.
    """

    name: str
    light: tuple[float, float]
    view: tuple[float, float]
    target: Image
    geometric: Image
    wave: Image
    errors: dict
    mean_ratios: dict
    energy: dict
    plan: dict
    n_directions: int
    seconds: float
    renderers: tuple


def display_judge(ctx: Context, name: str, n_directions: int, light_fraction: tuple[float, float] = (0.0, 0.2),
                  progress: Progress | None = None) -> DisplayJudge:
    """The judge of one display: target, geometric display and wave display at a mirror pair.

    Parameters
    ----------
    ctx : Context
        Designs (cached) and the estimator policy of the geometric images.
    name : str
        A gallery scene (its frames must be encodable: the prototype's scenes).
    n_directions : int
        Plane waves sampling the 1 deg light's disc (the wave image's rel. L1 to
        64 directions is ~4 % at 16 on bunny-front, docs/wave-display.md).
    light_fraction : (float, float)
        The light's tangent as fractions of the angular range Ω; the camera
        looks from its mirror direction.
    progress : callable(done, total), optional
        Told the steps done of ``n_directions + 2``: the target, the geometric
        display, then each plane wave of the wave display (:mod:`passive3d.progress`).

    Returns
    -------
    DisplayJudge
    """
    log0 = len(ctx.render_log)
    design = design_of(ctx, name)
    om = design.geometry.angular_range
    light = CollimatedLight((light_fraction[0] * om, light_fraction[1] * om))
    cam = OrthographicCamera((-light.direction[0], -light.direction[1]))
    t0 = time.perf_counter()
    total = n_directions + 2
    steps = Steps(progress, total)
    tgt = render(design, light, cam, "target", ctx)
    steps.advance()
    geo = render(design, light, cam, "display", ctx)
    steps.advance()
    wav = render(design, light, cam, "display", ctx, wave=WaveSettings(n_directions=n_directions),
                 progress=span(progress, 2, n_directions, total))
    steps.finish()
    errors = {"geometric": rel_l1(geo, tgt), "wave": rel_l1(wav, tgt), "wave_vs_geometric": rel_l1(wav, geo)}
    ratios = {"geometric": mean_ratio(geo, tgt), "wave": mean_ratio(wav, tgt)}
    return DisplayJudge(name, light.direction, cam.direction, tgt, geo, wav, errors, ratios,
                        wav.meta["wave"]["energy"], wav.meta["wave"]["plan"], n_directions,
                        time.perf_counter() - t0, tuple(ctx.render_log[log0:]))
