"""Experiments of the lighting figures: collimated sweeps (Figs. 10, 12, 13), point light (Fig. 11), grid (Fig. 15).

The camera looks along the axis unless said otherwise; every image goes
through :func:`passive3d.experiments.rendering.render`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..design.core import Design
from ..metrics import rel_l1
from ..progress import Progress, Steps, span
from ..render import CollimatedLight, Image, OrthographicCamera, PointLight
from ..render.surfaces import sampled_target
from .context import Context, design_of
from .measures import mean_ratio, rel_l1_or_none
from .parallax import Parallax, bas_relief_parallax
from .rendering import render


def light_row(design: Design, lights, ctx: Context, camera=None, notes: list | None = None,
              progress: Progress | None = None) -> tuple[list[Image], list[Image], float]:
    """Target and display images of ``design`` under each light of ``lights``.

    Parameters
    ----------
    design : Design
    lights : sequence of lights
    ctx : Context
    camera : camera, optional
        Default an orthographic camera on the axis.
    notes : list, optional
        Receives the renderer's notes.
    progress : callable(done, total), optional
        Told the lights done so far of all (:mod:`passive3d.progress`).

    Returns
    -------
    targets, displays : list of Image
    seconds : float
        Render time.
    """
    cam = camera or OrthographicCamera((0.0, 0.0))
    T, Dp, secs = [], [], 0.0
    lights = list(lights)
    steps = Steps(progress, len(lights))
    for light in lights:
        t = render(design, light, cam, "target", ctx, None, notes)
        d = render(design, light, cam, "display", ctx, None, notes)
        T.append(t)
        Dp.append(d)
        secs += t.seconds + d.seconds
        steps.advance()
    return T, Dp, secs


@dataclass(frozen=True)
class LightRow:
    """One scene under a row of collimated lights: images, errors and mean-brightness ratios."""

    name: str
    lights: tuple[tuple[float, float], ...]
    targets: tuple[Image, ...]
    displays: tuple[Image, ...]
    errors: tuple[float | None, ...]
    mean_ratios: tuple[float | None, ...]


@dataclass(frozen=True)
class CollimatedSweep:
    """Fig. 10: the synthetic surfaces under collimated light sweeping in x (at ``l_y = 0.3 Ω_M``)."""

    rows: tuple[LightRow, ...]
    seconds: float
    notes: tuple[str, ...]
    renderers: tuple


def collimated_sweep(ctx: Context, names: tuple[str, ...], n: int,
                     progress: Progress | None = None) -> CollimatedSweep:
    """Fig. 10: synthetic surfaces under ``n`` collimated lights across ``±Ω_M`` in x (fixed camera).

    Parameters
    ----------
    ctx : Context
    names : tuple of str
        Gallery scenes.
    n : int
        Lights.
    progress : callable(done, total), optional
        Told the lit pairs rendered of ``len(names) * n`` (:mod:`passive3d.progress`).

    Returns
    -------
    CollimatedSweep
    """
    log0 = len(ctx.render_log)
    rows, secs, notes = [], 0.0, []
    steps = Steps(progress, len(names) * n)
    for k, name in enumerate(names):
        d = design_of(ctx, name)
        om = d.geometry.angular_range
        lights = tuple((float(lx), 0.3 * om) for lx in np.linspace(-om, om, n))
        T, Dp, s = light_row(d, [CollimatedLight(l) for l in lights], ctx, notes=notes,
                             progress=span(progress, k * n, n, steps.total))
        steps.advance(n)
        secs += s
        rows.append(LightRow(name, lights, tuple(T), tuple(Dp), tuple(rel_l1_or_none(dd, t) for t, dd in zip(T, Dp)),
                             tuple(mean_ratio(dd, t) for t, dd in zip(T, Dp))))
    return CollimatedSweep(tuple(rows), secs, tuple(notes), tuple(ctx.render_log[log0:]))


@dataclass(frozen=True)
class PointSource:
    """A point light at several heights above the centre (Fig. 11).

    Attributes
    ----------
    name : str
        The scene.
    heights : tuple of float
        Metres.
    targets, displays : tuple of Image
    errors : tuple of float or None
        Relative L1 of each display image over its mean against the target's over its mean.
    beyond : tuple of float
        Fraction of the surface lit from beyond Ω_M (light tangent > Ω_M) per height.
    mean_ratios : tuple of float or None
        Mean brightness display / target per height.
    seconds : float
    notes : tuple of str
    renderers : tuple of (str, str)
    """

    name: str
    heights: tuple[float, ...]
    targets: tuple[Image, ...]
    displays: tuple[Image, ...]
    errors: tuple[float | None, ...]
    beyond: tuple[float, ...]
    mean_ratios: tuple[float | None, ...]
    seconds: float
    notes: tuple[str, ...]
    renderers: tuple


def _over_mean(im: Image) -> np.ndarray:
    return im.values / max(float(im.values.mean()), 1e-300)


def point_source(design: Design, ctx: Context, heights=(5e-3, 10e-3, 20e-3, 40e-3, 80e-3),
                 progress: Progress | None = None, name: str | None = None) -> PointSource:
    """A point source (a small sphere, radius 5 % of its height) above the centre at each height.

    Parameters
    ----------
    design : Design
    ctx : Context
    heights : sequence of float
        Heights above the front layer (m).
    progress : callable(done, total), optional
        Told the heights done so far of all (:mod:`passive3d.progress`).
    name : str, optional
        The scene's name in the result (default ``design.scene.name``).

    Returns
    -------
    PointSource
    """
    log0 = len(ctx.render_log)
    lights = [PointLight((0.0, 0.0, -float(h)), radius=0.05 * h) for h in heights]
    notes: list = []
    T, Dp, secs = light_row(design, lights, ctx, notes=notes, progress=progress)
    # the errors compare each image over its mean: the pattern, not the overall level
    errors = tuple(rel_l1_or_none(_over_mean(d), _over_mean(t)) for t, d in zip(T, Dp))
    sc = design.scene
    X, Y = sc.grid.mesh()
    om = design.geometry.angular_range
    beyond = tuple(float((np.hypot(X, Y) / (h + sc.depth) > om).mean()) for h in heights)
    return PointSource(name or sc.name, tuple(heights), tuple(T), tuple(Dp), errors, beyond,
                       tuple(mean_ratio(d, t) for t, d in zip(T, Dp)), secs, tuple(notes),
                       tuple(ctx.render_log[log0:]))


@dataclass(frozen=True)
class RabbitLights:
    """Fig. 12: the rabbits under collimated lights moving across the range, and their parallax.

    Attributes
    ----------
    names : tuple of str
    lights : tuple of (lx, ly)
    targets, displays : tuple of tuple of Image
        Per scene, per light.
    errors : tuple of tuple of float
        Relative L1 display vs target (NaN where the target is dark).
    parallax : Parallax
        Of ``bunny-front`` on its whole front layer.
    seconds : float
    renderers : tuple of (str, str)
    """

    names: tuple[str, ...]
    lights: tuple[tuple[float, float], ...]
    targets: tuple[tuple[Image, ...], ...]
    displays: tuple[tuple[Image, ...], ...]
    errors: tuple[tuple[float, ...], ...]
    parallax: Parallax
    seconds: float
    renderers: tuple


def synthetic_point_source(ctx: Context, name: str, heights, progress: Progress | None = None) -> PointSource:
    """Fig. 11: :func:`point_source` over the gallery design ``name``.

    Parameters
    ----------
    ctx : Context
    name : str
        Gallery scene.
    heights : sequence of float
        Metres.
    progress : callable(done, total), optional
        Told the heights done (:func:`point_source`).

    Returns
    -------
    PointSource
    """
    return point_source(design_of(ctx, name), ctx, heights, progress=progress, name=name)


def rabbit_lights(ctx: Context, names: tuple[str, ...] = ("bunny-front", "bunny-glossy"),
                  progress: Progress | None = None) -> RabbitLights:
    """Fig. 12 analogue: target and display of the rabbits under moving collimated light.

    Parameters
    ----------
    ctx : Context
    names : tuple of str
        Gallery scenes.
    progress : callable(done, total), optional
        Told the lit pairs rendered, four per scene, then the four parallax views
        (:mod:`passive3d.progress`).

    Returns
    -------
    RabbitLights
    """
    log0 = len(ctx.render_log)
    designs = [design_of(ctx, n) for n in names]
    om = designs[0].geometry.angular_range
    dirs = ((-0.5 * om, 0.0), (0.0, 0.0), (0.5 * om, 0.0), (0.0, 0.5 * om))
    T, Dp, errs, secs = [], [], [], 0.0
    total = len(designs) * len(dirs) + 4
    steps = Steps(progress, total)
    for k, design in enumerate(designs):
        t, d, s = light_row(design, [CollimatedLight(l) for l in dirs], ctx,
                            progress=span(progress, k * len(dirs), len(dirs), total))
        steps.advance(len(dirs))
        secs += s
        T.append(tuple(t))
        Dp.append(tuple(d))
        errs.append(tuple(rel_l1(b, a) if a.values.sum() > 0 else math.nan for a, b in zip(t, d)))
    par = bas_relief_parallax(ctx, "bunny-front", progress=span(progress, steps.done, 4, total))
    steps.finish()
    return RabbitLights(tuple(names), dirs, tuple(T), tuple(Dp), tuple(errs), par, secs + par.seconds,
                        tuple(ctx.render_log[log0:]))


def region_means(ims, mask: np.ndarray) -> list[tuple[float, float]]:
    """Mean of each image outside and inside ``mask`` (same shape as the images).

    Parameters
    ----------
    ims : sequence of Image
    mask : ndarray of bool

    Returns
    -------
    list of (outside, inside)
    """
    out = []
    for im in ims:
        v = im.values
        if v.shape != mask.shape:
            raise ValueError(f"image {v.shape} and material map {mask.shape} differ")
        out.append((float(v[~mask].mean()), float(v[mask].mean())))
    return out


@dataclass(frozen=True)
class AnisotropicLights:
    """Fig. 13: the step edge with anisotropic lobes under horizontal and vertical light.

    Attributes
    ----------
    name : str
    beta_major, beta_minor : float
        The background lobe's half-widths along x and y.
    light : float
        |l| of the four lights (the sum of the two half-widths).
    lights : tuple of (lx, ly)
    targets, displays : tuple of Image
    target_means, display_means : tuple of (background, logo)
    errors : tuple of float or None
    seconds : float
    design_seconds : dict
    admm_tol : float or None
    notes : tuple of str
    renderers : tuple of (str, str)
    """

    name: str
    beta_major: float
    beta_minor: float
    light: float
    lights: tuple[tuple[float, float], ...]
    targets: tuple[Image, ...]
    displays: tuple[Image, ...]
    target_means: tuple[tuple[float, float], ...]
    display_means: tuple[tuple[float, float], ...]
    errors: tuple[float | None, ...]
    seconds: float
    design_seconds: dict
    admm_tol: float | None
    notes: tuple[str, ...]
    renderers: tuple


def anisotropic_lights(ctx: Context, name: str = "step-edge-logos",
                       progress: Progress | None = None) -> AnisotropicLights:
    """Fig. 13: the step edge with anisotropic background and logos under horizontal and vertical light.

    The light's half-vector ``l/2`` lies between the minor and the major lobe
    half-width: the aligned lobe reflects, the other does not.

    Parameters
    ----------
    ctx : Context
    name : str
        Gallery scene.
    progress : callable(done, total), optional
        Told the four lights done (:mod:`passive3d.progress`).

    Returns
    -------
    AnisotropicLights
    """
    log0 = len(ctx.render_log)
    d = design_of(ctx, name)
    bx = max(b.beta_x for b in d.scene.brdfs)
    minor = min(b.beta_x for b in d.scene.brdfs)
    lmag = bx + minor
    dirs = ((lmag, 0.0), (-lmag, 0.0), (0.0, lmag), (0.0, -lmag))
    notes: list = []
    T, Dp, secs = light_row(d, [CollimatedLight(l) for l in dirs], ctx, notes=notes, progress=progress)
    mask = d.scene.materials.astype(bool)
    return AnisotropicLights(name, bx, minor, lmag, dirs, tuple(T), tuple(Dp), tuple(region_means(T, mask)),
                             tuple(region_means(Dp, mask)), tuple(rel_l1_or_none(dd, t) for t, dd in zip(T, Dp)),
                             secs, {name: ctx.design_seconds[name]} if name in ctx.design_seconds else {},
                             ctx.admm_tol, tuple(notes), tuple(ctx.render_log[log0:]))


def _masked_rel_l1(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> float:
    """Relative L1 of ``a`` against ``b`` over ``mask`` (0 where ``b`` is dark there)."""
    den = float(np.abs(b[mask]).sum())
    return float(np.abs(a[mask] - b[mask]).sum() / den) if den > 0 else 0.0


@dataclass(frozen=True)
class FrameError:
    """Errors of one frame of a lighting grid.

    Attributes
    ----------
    total : float
        The target's summed brightness.
    inside_total : float
        The same where all the target's (and sampled target's) rays stay on its surface.
    rel_l1 : float
        Display vs target over the whole image (NaN where the target is dark).
    masked_vs_target : float
        Display vs target inside.
    masked_vs_sampled : float or None
        Display vs the SLM-sampled target inside (None without it).
    """

    total: float
    inside_total: float
    rel_l1: float
    masked_vs_target: float
    masked_vs_sampled: float | None


@dataclass(frozen=True)
class LightingGrid:
    """Target, optional SLM-sampled target, and display over an n x n grid of collimated lights.

    Attributes
    ----------
    lights : ndarray (n, n, 2)
        Light tangents ``[row = ly, col = lx]``.
    targets, displays : tuple of tuple of Image
        Per light row, per light.
    sampled : tuple of tuple of Image or None
        The target as the back layer's cells sample it
        (:func:`passive3d.render.surfaces.sampled_target`).
    frames : tuple of FrameError
        Row-major.
    seconds : float
        Render time of targets and displays.
    renderers : tuple of (str, str)
    """

    lights: np.ndarray
    targets: tuple[tuple[Image, ...], ...]
    displays: tuple[tuple[Image, ...], ...]
    sampled: tuple[tuple[Image, ...], ...] | None
    frames: tuple[FrameError, ...]
    seconds: float
    renderers: tuple


def _frame_error(t: Image, d: Image, s: Image | None) -> FrameError:
    inside = (t.lost == 0) if s is None else (t.lost == 0) & (s.lost == 0)
    return FrameError(float(t.values.sum()), float(t.values[inside].sum()),
                      rel_l1(d, t) if t.values.sum() > 0 else math.nan,
                      _masked_rel_l1(d.values, t.values, inside),
                      None if s is None else _masked_rel_l1(d.values, s.values, inside))


def lighting_grid(design: Design, ctx: Context, n: int = 7, extent: float = 1.0, sampled: bool = False,
                  progress: Progress | None = None) -> LightingGrid:
    """Target (and SLM-sampled target) and display over an n x n grid of lights within ``±extent Ω_M``.

    The camera looks along the axis. The SLM-sampled target and the display
    should agree to the estimator's level; display and analytic target
    differ by what the SLM cells per dot do to a lobe (the dot-edge slope
    jump is smeared, the lobe narrows and peaks). The masked errors skip
    the camera's blur radius (depth x acceptance) around the target's border,
    where the target loses rays while the display continues its border dots.

    Parameters
    ----------
    design : Design
    ctx : Context
    n : int
        Lights per axis.
    extent : float
        Light tangents span ``±extent Ω_M``.
    sampled : bool
        Also render the SLM-sampled target.
    progress : callable(done, total), optional
        Told the lights done so far of all (:mod:`passive3d.progress`).

    Returns
    -------
    LightingGrid
    """
    log0 = len(ctx.render_log)
    om = design.geometry.angular_range
    ls = np.linspace(-extent * om, extent * om, n)
    cam = OrthographicCamera((0.0, 0.0))
    st = sampled_target(design) if sampled else None
    T, S, Dp, frames, secs = [], [], [], [], 0.0
    steps = Steps(progress, n * n)
    for ly in ls:
        rt, rs, rd = [], [], []
        for lx in ls:
            light = CollimatedLight((float(lx), float(ly)))
            t = render(design, light, cam, "target", ctx)
            s = render(st, light, cam, "target", ctx) if st is not None else None
            d = render(design, light, cam, "display", ctx)
            secs += t.seconds + d.seconds
            rt.append(t)
            rs.append(s)
            rd.append(d)
            frames.append(_frame_error(t, d, s))
            steps.advance()
        T.append(tuple(rt))
        S.append(tuple(rs))
        Dp.append(tuple(rd))
    return LightingGrid(np.stack(np.meshgrid(ls, ls), -1), tuple(T), tuple(Dp), tuple(S) if sampled else None,
                        tuple(frames), secs, tuple(ctx.render_log[log0:]))


#: Lit frames: those whose target holds at least this fraction of the brightest frame's light.
LIT_FRACTION = 0.05


def lit_frames(frames, masked: bool) -> list[FrameError]:
    """The frames whose target holds at least :data:`LIT_FRACTION` of the brightest frame's light.

    Parameters
    ----------
    frames : sequence of FrameError
    masked : bool
        Compare the light inside the mask (``inside_total``, and no frame is
        lit when all are dark) or over the whole image (``total``).

    Returns
    -------
    list of FrameError
    """
    key = (lambda e: e.inside_total) if masked else (lambda e: e.total)
    top = max(key(e) for e in frames)
    return [e for e in frames if (top > 0 or not masked) and key(e) >= LIT_FRACTION * top]


def lighting_grid_summary(grid: LightingGrid) -> dict:
    """Median errors over the lit frames (inside the mask) of a lighting grid.

    Parameters
    ----------
    grid : LightingGrid
        With or without its sampled target.

    Returns
    -------
    dict
        ``lighting_grid_rel_l1_median_lit_vs_target``,
        ``..._vs_sampled_target`` (None without the sampled target),
        ``..._unmasked`` (each None without lit frames), ``lit_frames`` and
        ``frames``.
    """
    lit = lit_frames(grid.frames, masked=True)

    def med(attr: str) -> float | None:
        values = [getattr(e, attr) for e in lit]
        return float(np.median(values)) if values and None not in values else None
    return {"lighting_grid_rel_l1_median_lit_vs_target": med("masked_vs_target"),
            "lighting_grid_rel_l1_median_lit_vs_sampled_target": med("masked_vs_sampled"),
            "lighting_grid_rel_l1_median_lit_unmasked": med("rel_l1"),
            "lit_frames": len(lit), "frames": len(grid.frames)}


#: Fig. 15 light tangents span ±this fraction of Ω_M: the character's glossy
#: lobe (β = 0.004) and gentle relief reflect only half-vectors up to ~0.02,
#: so lights beyond ±Ω_M/2 (h = l/2 > 0.01) leave most of it dark.
FIG15_RANGE = 0.5


def character_lighting_grid(ctx: Context, n: int, name: str = "character-stage",
                            progress: Progress | None = None) -> LightingGrid:
    """Fig. 15: the character on a stage under an n x n grid of lights within ``±FIG15_RANGE Ω_M``.

    Parameters
    ----------
    ctx : Context
    n : int
        Lights per axis.
    name : str
        Gallery scene.
    progress : callable(done, total), optional
        Told the lights done of ``n * n`` (:mod:`passive3d.progress`).

    Returns
    -------
    LightingGrid
    """
    return lighting_grid(design_of(ctx, name), ctx, n, extent=FIG15_RANGE, progress=progress)
