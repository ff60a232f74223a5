"""Experiments of the parallax figures: disparities of Figs. 9, 12 and 14 and the view sweep.

A point at depth ``c`` seen along ``v`` by a camera focused at depth ``f``
appears at ``x + (c - f) v``, so the views ``v = ±Ω`` of a plane at depth
``c`` are shifted by ``2 (c - f) Ω / Δd`` dots. Every view is lit from the
mirror direction (``l = -v``, half-vector 0), so only parallax changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..design.core import Design
from ..grid import Grid
from ..metrics import disparity as _xcorr_disparity
from ..progress import Progress, Steps, span
from ..render import CollimatedLight, Image, OrthographicCamera, layer_grid
from .context import Context, design_of
from .measures import rel_l1_or_none
from .rendering import render


def view(design: Design, v: float, side: str, ctx: Context, focus: float = 0.0, grid: Grid | None = None,
         notes: list | None = None) -> Image:
    """The image of ``design``'s ``side`` from view tangent ``(v, 0)`` with the light mirrored (``l = -v``).

    Parameters
    ----------
    design : Design
    v : float
        View tangent along x.
    side : {"target", "display"}
    ctx : Context
    focus : float
        Camera focus depth (m).
    grid : Grid, optional
        Pixel grid (default one pixel per dot).
    notes : list, optional
        Receives the renderer's notes.

    Returns
    -------
    Image
    """
    return render(design, CollimatedLight((-v, 0.0)), OrthographicCamera((v, 0.0), focus_depth=focus), side,
                  ctx, grid, notes)


def parallax_pairs(design: Design, ctx: Context, focus: float, grid: Grid | None = None, notes: list | None = None,
                   fraction: float = 1.0, progress: Progress | None = None) -> tuple[dict, float]:
    """The views ``v = ∓ fraction Ω_M`` of target and display.

    Parameters
    ----------
    design : Design
    ctx : Context
    focus : float
        Camera focus depth (m).
    grid : Grid, optional
    notes : list, optional
    fraction : float
        Fraction of Ω_M of the two view tangents.
    progress : callable(done, total), optional
        Told the images done so far of all (:mod:`passive3d.progress`).

    Returns
    -------
    pairs : dict
        ``{"target": (left, right), "display": (left, right)}`` of Images.
    seconds : float
        Render time of the four images.
    """
    om = design.geometry.angular_range
    pairs, secs = {}, 0.0
    steps = Steps(progress, 4)
    for side in ("target", "display"):
        left = view(design, -fraction * om, side, ctx, focus, grid, notes)
        steps.advance()
        right = view(design, fraction * om, side, ctx, focus, grid, notes)
        steps.advance()
        secs += left.seconds + right.seconds
        pairs[side] = (left, right)
    return pairs, secs


def disparity(left: Image, right: Image, cols: slice | None = None, max_shift: int | None = None) -> float:
    """Shift (pixels) of ``right`` against ``left`` by cross-correlation, over columns ``cols``.

    Parameters
    ----------
    left, right : Image
    cols : slice, optional
        Image columns used.
    max_shift : int, optional
        Search window (pixels); default a third of the width.

    Returns
    -------
    float
        Sub-pixel shift (pixels = dots on dot grids).
    """
    a, b = left.values, right.values
    if cols is not None:
        a, b = a[:, cols], b[:, cols]
    ms = max_shift or max(1, a.shape[1] // 3)
    return _xcorr_disparity(a, b, max_shift=min(ms, a.shape[1] - 1))


@dataclass(frozen=True)
class Parallax:
    """Disparity (dots) of the ``±Ω_M`` views of a design whose scene sits near one plane.

    Attributes
    ----------
    pairs : dict
        ``{"target": (left, right), "display": (left, right)}`` of Images.
    target, display : float
        Measured disparities (dots).
    expected : float
        ``2 c Ω_M / Δd``, ``c`` the base plane (Claim 1's ``c_m``, else the median depth).
    seconds : float
        Render time.
    """

    pairs: dict
    target: float
    display: float
    expected: float
    seconds: float


def parallax(design: Design, ctx: Context, grid: Grid | None = None, progress: Progress | None = None) -> Parallax:
    """Disparity of the ``±Ω_M`` views of a bas-relief, camera focused on the front layer (Figs. 9, 12, 14d).

    The whole relief sits near its base plane ``c``, so both target and
    display shift by ``2 c Ω_M / Δd`` between the two views.

    Parameters
    ----------
    design : Design
    ctx : Context
    grid : Grid, optional
        Pixel grid (default one pixel per dot; the report uses the whole
        front layer, :func:`passive3d.render.layer_grid`, so the shifted
        scene stays inside it).
    progress : callable(done, total), optional
        Told the images done of the four (:mod:`passive3d.progress`).

    Returns
    -------
    Parallax
    """
    pairs, secs = parallax_pairs(design, ctx, 0.0, grid, progress=progress)
    om = design.geometry.angular_range
    c = float(design.params.get("c_m", np.median(design.scene.depth)))
    nx = pairs["target"][0].values.shape[1]
    meas = {side: disparity(*pairs[side], max_shift=nx // 2 - 1) for side in pairs}
    return Parallax(pairs, meas["target"], meas["display"], 2 * c * om / design.scene.dot_size, secs)


def bas_relief_parallax(ctx: Context, name: str = "bunny-front", progress: Progress | None = None) -> Parallax:
    """:func:`parallax` of the gallery design ``name`` on a grid over its whole front layer.

    Parameters
    ----------
    ctx : Context
    name : str
        Gallery scene.
    progress : callable(done, total), optional
        Told the images done of the four (:mod:`passive3d.progress`).

    Returns
    -------
    Parallax
    """
    d = design_of(ctx, name)
    return parallax(d, ctx, layer_grid(d), progress=progress)


#: Disparities are measured between the views ``v = ±Ω_M/2`` (half the
#: baseline) and doubled: the synthetic scenes carry a 10-dot checker, whose
#: 20-dot period makes a cross-correlation ambiguous beyond ±10 dots, and the
#: full baseline shifts their nearest and farthest parts by up to 10 dots.
PARALLAX_BASELINE_FRACTION = 0.5
#: Search window of that measurement (dots): below half the checker period.
PARALLAX_MAX_SHIFT = 9
#: Fig. 9 regions stay this far (m) inside the image's outer columns: there
#: the scene's footprint ends (dark beyond it) and moves with the view, an
#: edge at the image border's depth that pulled the cross-correlation of the
#: step's left third off its checker shift (no match within the window).
PARALLAX_MARGIN = 1.0e-3


@dataclass(frozen=True)
class RegionDisparity:
    """Measured and expected disparity (dots, full ``±Ω_M`` baseline) of one column range.

    Attributes
    ----------
    label : str
    depth : float
        Mean target depth under the columns (m).
    expected : float
        ``2 (c - f) Ω_M / Δd``.
    target, display : float
        Measured on the half baseline and doubled.
    target_found, display_found : bool
        Whether the correlation peak lies inside the search window.
    window : float
        The search window on the full baseline (dots).
    """

    label: str
    depth: float
    expected: float
    target: float
    display: float
    target_found: bool
    display_found: bool
    window: float


def depth_disparities(design: Design, ctx: Context, focus: float, regions: dict, grid: Grid | None = None,
                      notes: list | None = None) -> tuple[tuple[RegionDisparity, ...], float]:
    """Measured and expected disparity of image column ranges (views ``±Ω_M/2``, doubled).

    Parameters
    ----------
    design : Design
    ctx : Context
    focus : float
        Camera focus depth f (m).
    regions : dict
        Label -> column slice of the image grid.
    grid : Grid, optional
    notes : list, optional

    Returns
    -------
    regions : tuple of RegionDisparity
        The expected value uses the mean target depth under each region's columns (all rows).
    seconds : float
    """
    om = design.geometry.angular_range
    k = PARALLAX_BASELINE_FRACTION
    views, secs = parallax_pairs(design, ctx, focus, grid, notes, fraction=k)
    sc = design.scene
    X = sc.grid.x
    depth_row = sc.depth[sc.depth.shape[0] // 2]
    out = []
    for rname, cols in regions.items():
        xs = views["target"][0].grid.x[cols]
        inside = (X >= xs.min()) & (X <= xs.max())
        c_mean = float(sc.depth[:, inside].mean()) if inside.any() else float(np.interp(xs, X, depth_row).mean())
        exp = 2 * (c_mean - focus) * om / sc.dot_size
        raw = [disparity(*views[side], cols, max_shift=PARALLAX_MAX_SHIFT) for side in ("target", "display")]
        ok = [abs(r) < PARALLAX_MAX_SHIFT - 0.5 for r in raw]
        out.append(RegionDisparity(rname, c_mean, exp, raw[0] / k, raw[1] / k, ok[0], ok[1],
                                   PARALLAX_MAX_SHIFT / k))
    return tuple(out), secs


@dataclass(frozen=True)
class SceneParallax:
    """Fig. 9 for one scene: its ``±Ω_M`` views focused at the middle depth and region disparities."""

    name: str
    focus: float
    pairs: dict
    regions: tuple[RegionDisparity, ...]


@dataclass(frozen=True)
class SurfaceParallax:
    """Fig. 9: the synthetic surfaces' parallax.

    Attributes
    ----------
    scenes : tuple of SceneParallax
    seconds : float
        Render time.
    design_seconds : dict
        Design time (s) per scene.
    admm_tol : float or None
    notes : tuple of str
        The renderer's notes.
    renderers : tuple of (str, str)
        ``(estimator, reason)`` of every image.
    """

    scenes: tuple[SceneParallax, ...]
    seconds: float
    design_seconds: dict
    admm_tol: float | None
    notes: tuple[str, ...]
    renderers: tuple


def _thirds(gx: np.ndarray) -> dict:
    x0, x1 = float(gx[0]), float(gx[-1])
    w3 = (x1 - x0) / 3
    regions = {"left third": np.nonzero((gx >= x0 + PARALLAX_MARGIN) & (gx <= x0 + w3))[0],
               "right third": np.nonzero((gx >= x1 - w3) & (gx <= x1 - PARALLAX_MARGIN))[0]}
    return {k: slice(int(v[0]), int(v[-1]) + 1) for k, v in regions.items()}


def surface_parallax(ctx: Context, names: tuple[str, ...], progress: Progress | None = None) -> SurfaceParallax:
    """Fig. 9: the ``±Ω_M`` views of the synthetic surfaces (Algorithm 1) with disparities per third.

    Parameters
    ----------
    ctx : Context
    names : tuple of str
        Gallery scenes with real depth.
    progress : callable(done, total), optional
        Told the steps done of five per scene, its four views and its regions'
        disparities (:mod:`passive3d.progress`).

    Returns
    -------
    SurfaceParallax
    """
    log0 = len(ctx.render_log)
    out, secs, notes = [], 0.0, []
    steps = Steps(progress, 5 * len(names))
    for name in names:
        d = design_of(ctx, name)
        lo, hi = d.scene.depth_range
        focus = 0.5 * (lo + hi)
        pairs, s = parallax_pairs(d, ctx, focus, notes=notes, progress=span(progress, steps.done, 4, steps.total))
        steps.advance(4)
        secs += s
        regions, s = depth_disparities(d, ctx, focus, _thirds(pairs["target"][0].grid.x), notes=notes)
        steps.advance()
        secs += s
        out.append(SceneParallax(name, focus, pairs, regions))
    return SurfaceParallax(tuple(out), secs, {n: ctx.design_seconds[n] for n in names if n in ctx.design_seconds},
                           ctx.admm_tol, tuple(notes), tuple(ctx.render_log[log0:]))


@dataclass(frozen=True)
class ViewSweep:
    """Target and display from view tangents ``(v, 0)`` with the light mirrored (``l = -v``).

    ``errors``: relative L1 display vs target per view (None where the target is dark).
    """

    views: np.ndarray
    targets: tuple[Image, ...]
    displays: tuple[Image, ...]
    errors: tuple[float | None, ...]
    seconds: float


def view_sweep(design: Design, ctx: Context, n: int = 7, notes: list | None = None,
               progress: Progress | None = None) -> ViewSweep:
    """Target and display from ``n`` view tangents across ``±Ω_M`` in x, light mirrored (Fig. 14).

    Parameters
    ----------
    design : Design
    ctx : Context
    n : int
        Views.
    notes : list, optional
    progress : callable(done, total), optional
        Told the views done so far of all (:mod:`passive3d.progress`).

    Returns
    -------
    ViewSweep
    """
    om = design.geometry.angular_range
    vs = np.linspace(-om, om, n)
    T, Dp, secs = [], [], 0.0
    steps = Steps(progress, n)
    for v in vs:
        light, cam = CollimatedLight((-float(v), 0.0)), OrthographicCamera((float(v), 0.0))
        t = render(design, light, cam, "target", ctx, None, notes)
        d = render(design, light, cam, "display", ctx, None, notes)
        T.append(t)
        Dp.append(d)
        secs += t.seconds + d.seconds
        steps.advance()
    return ViewSweep(vs, tuple(T), tuple(Dp), tuple(rel_l1_or_none(d, t) for t, d in zip(T, Dp)), secs)


#: Fig. 14 edge positions are read at this fraction of each plane's plateau.
EDGE_LEVEL = 0.5
#: Plateau of each plane: the median brightness this far (m) from the step's middle, on the plane's side.
EDGE_PLATEAU = (1.0e-3, 3.0e-3)


def edge_position(x: np.ndarray, profile: np.ndarray, plateau: float, start: float, toward: float) -> float:
    """Where ``profile`` first falls below ``EDGE_LEVEL * plateau`` going from ``start`` toward ``toward``.

    Parameters
    ----------
    x, profile : ndarray (n,)
        Positions (m, any order) and the profile there.
    plateau : float
        The plateau's level.
    start, toward : float
        Where the search starts and the direction it goes (m).

    Returns
    -------
    float
        The crossing (m), interpolated linearly between the two samples
        around it (sub-pixel); NaN without a crossing.
    """
    level = EDGE_LEVEL * plateau
    order = np.argsort(x) if toward > start else np.argsort(x)[::-1]
    xs, ps = x[order], profile[order]
    keep = (xs - start) * np.sign(toward - start) >= 0
    xs, ps = xs[keep], ps[keep]
    below = np.nonzero(ps < level)[0]
    if below.size == 0 or below[0] == 0:
        return math.nan
    k = int(below[0])
    x0, x1, p0, p1 = xs[k - 1], xs[k], ps[k - 1], ps[k]
    return float(x0 + (p0 - level) / (p0 - p1) * (x1 - x0))


@dataclass(frozen=True)
class BorderDisparity:
    """One border of the mirror step: its plane's depth and the disparities (dots) of the ``±Ω_M`` views.

    ``target`` / ``display`` are NaN where no edge was found.
    """

    name: str
    depth: float
    expected: float
    target: float
    display: float


def _border_shifts(pair, rows: np.ndarray, mid: float, sgn: float, dot: float) -> float:
    g = pair[0].grid
    shifts = []
    for im in pair:
        prof = im.values[rows].mean(axis=0)
        inner = (sgn * (g.x - mid) >= EDGE_PLATEAU[0]) & (sgn * (g.x - mid) <= EDGE_PLATEAU[1])
        plateau = float(np.median(prof[inner]))
        shifts.append(edge_position(g.x, prof, plateau, mid + sgn * EDGE_PLATEAU[0], mid))
    return (shifts[1] - shifts[0]) / dot


def step_edge_disparities(design: Design, pairs: dict, focus: float) -> tuple[BorderDisparity, ...]:
    """Disparity (dots) of the two borders of a mirror step between the views ``v = ±Ω_M``.

    Mirror planes carry no texture, so the features are where each plane
    ends at the dark ramp between them: the near plane's border (left of
    the step's middle) and the far plane's (right of it). Each border is
    located at half its plane's plateau in the column-mean profile over the
    scene's rows (sub-pixel), in both views; a border at depth ``c`` moves by
    ``2 (c - f) Ω_M / Δd`` dots between them (``f`` the camera's focus). The
    scene's outer edges are not used: the display's planes continue past
    the scene's footprint to the edge of its layers (Algorithm 1 designs the
    whole layer), so they have no edge there.

    Parameters
    ----------
    design : Design
    pairs : dict
        ``{"target": (left, right), "display": (left, right)}`` from :func:`parallax_pairs`.
    focus : float
        The camera's focus depth f (m).

    Returns
    -------
    tuple of BorderDisparity
        The near border, then the far one.
    """
    sc = design.scene
    om = design.geometry.angular_range
    X = sc.grid.x
    row = sc.depth[sc.depth.shape[0] // 2]
    mid = 0.5 * (X[0] + X[-1])
    _, _, y0, y1 = sc.footprint
    out = []
    for name, sgn in (("near border", -1.0), ("far border", 1.0)):
        meas = {}
        for side, pair in pairs.items():
            g = pair[0].grid
            rows = (g.y >= min(y0, y1) + 0.5e-3) & (g.y <= max(y0, y1) - 0.5e-3)
            meas[side] = _border_shifts(pair, rows, mid, sgn, sc.dot_size)
        c = float(np.interp(mid + sgn * np.array(EDGE_PLATEAU), X, row).mean())
        out.append(BorderDisparity(name, c, 2 * (c - focus) * om / sc.dot_size, meas["target"], meas["display"]))
    return tuple(out)


@dataclass(frozen=True)
class StepParallax:
    """Fig. 14: the mirror step's view sweep and the disparity of its borders.

    Attributes
    ----------
    name : str
    sweep : ViewSweep
    pairs : dict
        The ``±Ω_M`` views on the whole front layer, focused at ``focus``.
    borders : tuple of BorderDisparity
    focus : float
        The camera's focus depth (m): the back layer D.
    seconds : float
    design_seconds : dict
    admm_tol : float or None
    notes : tuple of str
    renderers : tuple of (str, str)
    """

    name: str
    sweep: ViewSweep
    pairs: dict
    borders: tuple[BorderDisparity, ...]
    focus: float
    seconds: float
    design_seconds: dict
    admm_tol: float | None
    notes: tuple[str, ...]
    renderers: tuple


def step_parallax(ctx: Context, n_views: int, name: str = "step-edge-mirror",
                  progress: Progress | None = None) -> StepParallax:
    """Fig. 14: the mirror step from a view sweep with mirrored light, and its border disparities.

    Parameters
    ----------
    ctx : Context
    n_views : int
        Views of the sweep.
    name : str
        Gallery scene.
    progress : callable(done, total), optional
        Told the images done of ``n_views`` view pairs and the four views of the
        disparities (:mod:`passive3d.progress`).

    Returns
    -------
    StepParallax
    """
    log0 = len(ctx.render_log)
    d = design_of(ctx, name)
    D = d.geometry.layer_distance
    notes: list = []
    total = n_views + 4
    sweep = view_sweep(d, ctx, n_views, notes, progress=span(progress, 0, n_views, total))
    pairs, s = parallax_pairs(d, ctx, D, layer_grid(d), notes, progress=span(progress, n_views, 4, total))
    borders = step_edge_disparities(d, pairs, D)
    return StepParallax(name, sweep, pairs, borders, D, sweep.seconds + s,
                        {name: ctx.design_seconds[name]} if name in ctx.design_seconds else {}, ctx.admm_tol,
                        tuple(notes), tuple(ctx.render_log[log0:]))
