"""How the figure experiments render an image: through the renderer's one estimator policy.

Every experiment renders through :func:`render`, which hands the choice to
:func:`passive3d.render.image` (``estimator="auto"``: the rule of
:func:`passive3d.render.choose_estimator`, hit tables kept in ``ctx.hits``)
or, under ``Context.estimator == "reference"`` (``passive3d figure``),
renders every image with the reference at ``Context.sampling``; ``wave=``
renders a display in wave optics (the judge, never the policy's choice). No module of
the experiments picks an estimator itself; each image's choice is logged in
``ctx.render_log`` for the captions.

Sign conventions follow :mod:`passive3d.render`: a light at tangent ``l``
sends ``α_in = -l``, a camera at tangent ``v`` collects ``α_out ≈ v``, and a
mirror lights the camera at ``v = -l``. A point at depth ``c`` seen along
``v`` by a camera focused at depth ``f`` appears at ``x + (c - f) v``.
"""

from __future__ import annotations

from ..errors import ConfigError
from ..grid import Grid
from ..progress import Progress
from ..render import Image, image
from ..render.policy import REASON_FOCUS, WIDE_LOBE_SLOPE
from ..wave import WaveSettings
from .context import ESTIMATORS, Context

__all__ = ["WIDE_LOBE_SLOPE", "render"]


def render(design, light, camera, side: str, ctx: Context, grid: Grid | None = None,
           notes: list | None = None, wave: WaveSettings | None = None,
           progress: Progress | None = None) -> Image:
    """One image of ``design``'s ``side``: the estimator ``ctx`` asks for, recorded in ``ctx.render_log``.

    Parameters
    ----------
    design : Design or Scene
        A bare Scene renders its target only.
    light, camera
        From :mod:`passive3d.render`.
    side : {"target", "display"}
    ctx : Context
        Estimator policy (``"auto"`` or ``"reference"``), samplings and the hit-table cache.
    grid : Grid, optional
        Pixel grid on the focus plane (default one pixel per dot of the scene).
    notes : list of str, optional
        Receives a line for every image the reference renders under ``"auto"``.
    wave : WaveSettings, optional
        Render the display in wave optics (``estimator="wave"``, whatever
        ``ctx`` asks): the physical judge, never chosen by the policy.
    progress : callable(done, total), optional
        The image's own loop (rows, or the wave run's members; :func:`passive3d.render.image`).

    Returns
    -------
    Image
        Its ``seconds`` include building the hit table when this call built it.
        ``ctx.render_log`` gets ``("reference", reason)``, ``("hitplane",
        "focus emulated" | "")`` or ``("wave", "<n> directions")``.
    """
    if ctx.estimator not in ESTIMATORS:
        raise ConfigError(f"estimator must be one of {ESTIMATORS}, got {ctx.estimator!r}")
    if wave is not None:
        ctx.render_log.append(("wave", f"{wave.n_directions} directions"))
        return image(design, light, camera, side=side, grid=grid, estimator="wave", wave=wave, progress=progress)
    if ctx.estimator == "reference":
        ctx.render_log.append(("reference", "reference"))
        return image(design, light, camera, side=side, sampling=ctx.sampling, grid=grid, progress=progress)
    im = image(design, light, camera, side=side, grid=grid, sampling=ctx.sampling, hit_sampling=ctx.hit_sampling,
               estimator="auto", cache=ctx.hits, progress=progress)
    kind, why = im.meta["estimator"], im.meta["estimator_reason"]
    if kind == "reference":
        if notes is not None:
            notes.append(f"reference estimator at Sampling{(ctx.sampling.n_pos, ctx.sampling.n_dir)} ({why})")
        ctx.render_log.append(("reference", why))
    else:
        ctx.render_log.append(("hitplane", "focus emulated" if why == REASON_FOCUS else ""))
    return im
