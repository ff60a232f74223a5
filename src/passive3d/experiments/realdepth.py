"""Does a display show real depth that looks right in both axes? Four physical measures.

Each measure compares the display of a :class:`~passive3d.design.core.Design`
with its own target, along x and along y:

1. **Depth gain** (:func:`depth_gains`): the traced disparity of every target
   point between the views ``±Ω_M`` (:func:`passive3d.design.refine.view_disparity`)
   against the target's exact ``2 z Ω_M``; its least-squares slope is 1 when
   the depth contrast is shown, its mean ratio 1 when the depth is.
2. **Lobe-centroid offsets** (:func:`lobe_offsets`): flatland rows (columns
   for y) through dot centres, lit by collimated light at incidence tangents
   spanning ``[-Ω_M, Ω_M]``. Every entering ray is traced through the target
   and through the display (:func:`passive3d.render.lightfield.forward_rays`)
   and tagged with the target dot its target ray meets. A dot's *lobe* under
   one incidence is all the light its tagged rays leave with; its centroid is
   the mean exit position carried back to the dot's depth, ``x_out - z_j
   α_out`` (where the dot appears from the lobe's directions), both sides
   averaged over the same entering rays: those that leave the target and the
   display (light the display loses at its layers' edges would otherwise
   move the centroid of what is left). The offset is
   display minus target, in dots: 0 where the display puts each dot's light
   where the target does, about ``δz α_in`` for a depth error ``δz`` (a lobe
   leaves around ``α_in``). No angular cut by default: a lobe cut at ``Ω_M``
   keeps the part of the dot whose slopes are in range, and its centroid then
   moves within the dot with the bump's slope-to-position map, which the
   display need not keep (folded bumps; a Claim-1 plane on 50 um cells moves
   it by 0.13 dot at a half-cut lobe, measured, against 0.001 uncut).
3. **Image errors** (:func:`direction_grid`, :func:`grid_errors`): relative
   L1 and mean brightness ratio of display images against target images over
   the lit pairs of a grid of lights x views (lit: target mean at least
   :data:`LIT_FRACTION` of the brightest target).
4. **Uniformity** (:func:`uniform_plane`, :func:`interior_cv`): the
   coefficient of variation of a one-material plane's display image away
   from its border.

Sign conventions follow :mod:`passive3d.render`: a light at tangent ``l``
sends ``α_in = -l``, a camera at ``v`` collects ``α_out ≈ v``; a flat mirror
keeps ``α`` (so a lobe's centre leaves at ``α_in``); a point at depth ``z``
seen along ``α`` crosses z = 0 at ``x + z α``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..design.core import Design
from ..design.refine import DISPARITY_AXES, Disparity, view_disparity
from ..errors import ConfigError
from ..metrics import rel_l1
from ..optics.paraxial import Rays, trace_target
from ..render.lightfield import forward_rays
from ..scene import Scene, make_scene, target_surface

__all__ = ["CV_BORDER", "LIT_FRACTION", "LOBE_ANGLES", "DepthGain", "ImageErrors", "LobeOffsets", "depth_gains",
           "direction_grid", "grid_errors", "interior_cv", "lobe_offsets", "uniform_plane"]

#: A pair is lit when its target's mean is at least this fraction of the brightest target's.
LIT_FRACTION = 0.05
#: Incidence tangents of the lobe study (uniform over [-Ω_M, Ω_M]).
LOBE_ANGLES = 21
#: Least rays a lobe needs on each side to have a centroid.
MIN_LOBE_RAYS = 4
#: Fraction of the footprint's width left out at each border by :func:`interior_cv`.
CV_BORDER = 0.1


@dataclass(frozen=True)
class DepthGain:
    """Depth shown along one axis, between the views ``±view``.

    Attributes
    ----------
    axis : {"x", "y"}
    margin : float
        Margin (m) of :func:`~passive3d.design.refine.view_disparity` (points
        whose views come nearer the front grid's edge are left out).
    gain, ratio : float
        :attr:`Disparity.gain` and :attr:`Disparity.ratio` (1 = the target's).
    points : int
        Target points measured.
    disparity : Disparity
        The traced disparities (m).
    """

    axis: str
    margin: float
    gain: float
    ratio: float
    points: int
    disparity: Disparity


def depth_gains(design: Design, margins: tuple = (0.0, None), view: float | None = None) -> tuple[DepthGain, ...]:
    """Depth gain and ratio along x and y of a design's front layer, at each margin.

    Parameters
    ----------
    design : Design
    margins : tuple of (float or None)
        Margins (m); None is view_disparity's default, one neighbourhood
        radius ``max z · view``.
    view : float, optional
        View tangent (default Ω_M).

    Returns
    -------
    tuple of DepthGain
        Axis-major: x at each margin, then y.
    """
    geo = design.geometry
    view = geo.angular_range if view is None else view
    out = []
    for axis in DISPARITY_AXES:
        for m in margins:
            d = view_disparity(design.front.height, design.front.grid, design.scene, geo.layer_distance, view,
                               margin=m, axis=axis, cuts=design.front.cuts)
            used = float(np.max(d.depth) * view) if m is None and d.depth.size else float(m or 0.0)
            out.append(DepthGain(axis, used, d.gain, d.ratio, int(d.target.size), d))
    return tuple(out)


@dataclass(frozen=True)
class LobeOffsets:
    """Lobe centroids of display and target dots along one axis (see the module docstring).

    Attributes
    ----------
    axis : {"x", "y"}
    incidence : ndarray, shape (n,)
        Incidence tangent ``α_in`` of each lobe.
    position : ndarray, shape (n,)
        Dot centre along ``axis`` (m).
    depth : ndarray, shape (n,)
        Mean target hit depth of the dot's rays (m).
    offset : ndarray, shape (n,)
        Display minus target centroid (dots), lobes lit on both sides.
    lobes : int
        Target lobes with at least :data:`MIN_LOBE_RAYS` rays (within ``cut``).
    dark : int
        Of those, lobes the display leaves (nearly) dark: fewer than
        :data:`MIN_LOBE_RAYS` of their rays leave it (the rest are lost at the
        layers' edges or outside the active back window).
    """

    axis: str
    incidence: np.ndarray
    position: np.ndarray
    depth: np.ndarray
    offset: np.ndarray
    lobes: int
    dark: int

    @property
    def median(self) -> float:
        """Median |offset| (dots); NaN without lobes."""
        return float(np.median(np.abs(self.offset))) if self.offset.size else float("nan")

    @property
    def p90(self) -> float:
        """90th percentile of |offset| (dots); NaN without lobes."""
        return float(np.percentile(np.abs(self.offset), 90)) if self.offset.size else float("nan")


def lobe_offsets(design: Design, axis: str = "x", n_angles: int = LOBE_ANGLES, n_rows: int = 9,
                 rays_per_dot: int = 16, against: str = "display", cut: float = np.inf) -> LobeOffsets:
    """Lobe-centroid offsets of a design's dots along ``axis`` (module docstring, measure 2).

    Parameters
    ----------
    design : Design
    axis : {"x", "y"}
        ``"x"``: rows through dot centres, incidence along x; ``"y"``: columns, incidence along y.
    n_angles : int
        Incidence tangents, uniform over ``[-Ω_M, Ω_M]``.
    n_rows : int
        Rows (columns) through dot centres, evenly spread over the scene (at most all of them).
    rays_per_dot : int
        Entering rays per dot width (stratified midpoints).
    against : {"display", "target"}
        What is compared with the target: its display, or the target itself (offsets 0: a check).
    cut : float
        Only exits with ``|α_out| <= cut`` count (default all: see the module docstring).

    Returns
    -------
    LobeOffsets
    """
    if axis not in DISPARITY_AXES:
        raise ConfigError(f"axis must be one of {DISPARITY_AXES}, got {axis!r}")
    if against not in ("display", "target"):
        raise ConfigError(f"against must be 'display' or 'target', got {against!r}")
    if n_angles < 1 or n_rows < 1 or rays_per_dot < 1:
        raise ConfigError("n_angles, n_rows and rays_per_dot must be >= 1")
    scene = design.scene
    om = design.geometry.angular_range
    dot = scene.dot_size
    dg = scene.dot_grid
    along = 1 if axis == "x" else 0  # Grid index of the axis
    across_all = dg.y if axis == "x" else dg.x
    n_dots = dg.shape[along]
    first = (dg.origin[along]) - 0.5 * dot
    pick = np.unique(np.linspace(0, len(across_all) - 1, min(n_rows, len(across_all))).round().astype(int))
    across = across_all[pick]
    zmin, zmax = scene.depth_range
    angles = np.linspace(-om, om, n_angles) if n_angles > 1 else np.zeros(1)
    surf = target_surface(scene)

    inc, row, u = [], [], []
    for a in angles:
        # entries whose target rays reach the footprint (the depth shifts them by z α)
        lo = first - max(zmax * a, zmin * a) - dot
        hi = first + n_dots * dot - min(zmax * a, zmin * a) + dot
        n = int(np.ceil((hi - lo) / dot * rays_per_dot))
        e = lo + (np.arange(n) + 0.5) * (hi - lo) / n
        for r in range(len(across)):
            inc.append(np.full(n, a))
            row.append(np.full(n, r))
            u.append(e)
    inc, row, u = np.concatenate(inc), np.concatenate(row), np.concatenate(u)
    w = across[row]
    zero = np.zeros_like(u)
    rays = Rays.make(u, w, inc, zero) if axis == "x" else Rays.make(w, u, zero, inc)

    tt = trace_target(surf, rays)
    hit = tt.hit_x if axis == "x" else tt.hit_y
    j = np.floor((hit - first) / dot).astype(int)
    t_alive = tt.out.alive & (j >= 0) & (j < n_dots)
    d_out = tt.out if against == "target" else forward_rays(design, "display", "paraxial", rays, window=True)

    def exits(out):
        return (out.x, out.ax) if axis == "x" else (out.y, out.ay)

    # lobes: (incidence, row, dot), its rays tagged by the target dot they meet
    key = (np.searchsorted(angles, inc) * len(across) + row) * n_dots + np.clip(j, 0, n_dots - 1)
    n_keys = len(angles) * len(across) * n_dots
    zt = np.bincount(key[t_alive], weights=tt.hit_z[t_alive], minlength=n_keys)
    nz = np.bincount(key[t_alive], minlength=n_keys)
    zj = zt / np.maximum(nz, 1)

    # both centroids over the same entering light: the rays that leave target and display
    joint = t_alive & tt.out.alive & d_out.alive

    def centroid(out):
        pos, a = exits(out)
        ok = joint & (np.abs(a) <= cut)
        s = np.bincount(key[ok], weights=(pos - zj[key] * a)[ok], minlength=n_keys)
        c = np.bincount(key[ok], minlength=n_keys)
        return s / np.maximum(c, 1), c

    ct, nt = centroid(tt.out)
    cd, nd = centroid(d_out)
    lit = np.bincount(key[t_alive & tt.out.alive & (np.abs(exits(tt.out)[1]) <= cut)],
                      minlength=n_keys) >= MIN_LOBE_RAYS
    both = lit & (nt >= MIN_LOBE_RAYS) & (nd >= MIN_LOBE_RAYS)
    idx = np.flatnonzero(both)
    k_dot = idx % n_dots
    k_ang = idx // (n_dots * len(across))
    return LobeOffsets(axis, angles[k_ang], first + (k_dot + 0.5) * dot, zj[idx], (cd[idx] - ct[idx]) / dot,
                       int(lit.sum()), int((lit & ~both).sum()))


def direction_grid(angular_range: float, n_lights: int = 5, n_views: int = 3, fraction: float = 0.5
                   ) -> tuple[list[tuple[float, float]], list[tuple[float, float]]]:
    """Light and view directions on square grids spanning ``±fraction Ω_M`` along x and y.

    Parameters
    ----------
    angular_range : float
        Ω_M (tangent).
    n_lights, n_views : int
        Directions per axis (``n x n`` of each); 1 gives the axis alone.
    fraction : float
        Half-width of each grid as a fraction of Ω_M.

    Returns
    -------
    (lights, views)
        Lists of ``(tx, ty)`` tangents (light directions ``l``, camera directions ``v``).
    """
    def axis(n):
        return np.linspace(-fraction, fraction, n) * angular_range if n > 1 else np.zeros(1)

    def square(n):
        return [(float(x), float(y)) for y in axis(n) for x in axis(n)]

    if n_lights < 1 or n_views < 1:
        raise ConfigError("n_lights and n_views must be >= 1")
    return square(n_lights), square(n_views)


@dataclass(frozen=True)
class ImageErrors:
    """Display images against target images over a grid's lit pairs.

    Attributes
    ----------
    pairs, lit : int
        Pairs compared, and of those lit.
    l1_median, l1_worst : float
        Relative L1 (display vs target) over the lit pairs.
    ratio_median : float
        Median display mean / target mean over the lit pairs.
    ratio_total : float
        Sum of display means / sum of target means over the lit pairs (the mean brightness ratio).
    l1 : tuple of float
        Per pair (NaN on dark pairs), in the order given.
    lit_mask : tuple of bool
    """

    pairs: int
    lit: int
    l1_median: float
    l1_worst: float
    ratio_median: float
    ratio_total: float
    l1: tuple
    lit_mask: tuple


def grid_errors(targets: list, displays: list, lit: np.ndarray | None = None) -> ImageErrors:
    """Relative L1 and brightness ratio of displays against targets, lit pairs only.

    Parameters
    ----------
    targets, displays : list of ndarray
        Images per pair (same shapes pairwise).
    lit : ndarray of bool, optional
        Which pairs are lit; default target mean >= :data:`LIT_FRACTION` x the brightest target's mean.

    Returns
    -------
    ImageErrors
    """
    if len(targets) != len(displays) or not targets:
        raise ConfigError("grid_errors needs as many displays as targets, at least one")
    tm = np.array([float(np.mean(t)) for t in targets])
    dm = np.array([float(np.mean(d)) for d in displays])
    lit = tm >= LIT_FRACTION * tm.max() if lit is None else np.asarray(lit, bool)
    if tm.max() <= 0:
        lit = np.zeros(len(tm), bool)
    l1 = np.array([rel_l1(d, t) if on else np.nan for t, d, on in zip(targets, displays, lit)])
    nan = float("nan")
    if not lit.any():
        return ImageErrors(len(tm), 0, nan, nan, nan, nan, tuple(l1), tuple(bool(v) for v in lit))
    return ImageErrors(len(tm), int(lit.sum()), float(np.median(l1[lit])), float(np.max(l1[lit])),
                       float(np.median(dm[lit] / tm[lit])), float(dm[lit].sum() / tm[lit].sum()),
                       tuple(float(v) for v in l1), tuple(bool(v) for v in lit))


def uniform_plane(scene: Scene, material: int | None = None) -> Scene:
    """A plane at the scene's median depth, of one of its materials, on the scene's grids.

    Parameters
    ----------
    scene : Scene
    material : int, optional
        Index into ``scene.brdfs``; default the material of most dots.

    Returns
    -------
    Scene
        Named ``<scene>-plane``.
    """
    if material is None:
        material = int(np.bincount(scene.materials.ravel()).argmax())
    if not 0 <= material < len(scene.brdfs):
        raise ConfigError(f"material must index the scene's {len(scene.brdfs)} BRDFs, got {material}")
    depth = float(np.median(scene.depth))
    plane = make_scene(f"{scene.name}-plane", np.full(scene.grid.shape, depth), scene.grid,
                       np.full(scene.materials.shape, material, dtype=np.int16), scene.brdfs, scene.dot_size,
                       description=f"plane at {depth * 1e3:.4g} mm, {scene.brdfs[material].name}")
    return replace(plane, dot_origin=scene.dot_origin)


def interior_cv(values: np.ndarray, border: float = CV_BORDER) -> float:
    """Coefficient of variation (std / mean) of an image away from its border.

    Parameters
    ----------
    values : ndarray, shape (ny, nx)
        An image covering the footprint.
    border : float
        Fraction of each dimension left out at each side (at least one pixel).

    Returns
    -------
    float
        NaN when the interior's mean is not positive.
    """
    v = np.asarray(values, dtype=float)
    if v.ndim != 2:
        raise ConfigError(f"interior_cv needs a 2D image, got shape {v.shape}")
    by = max(1, int(round(border * v.shape[0])))
    bx = max(1, int(round(border * v.shape[1])))
    inner = v[by:v.shape[0] - by, bx:v.shape[1] - bx]
    if inner.size == 0:
        raise ConfigError(f"border {border} leaves no interior in an image of shape {v.shape}")
    m = float(inner.mean())
    return float(inner.std() / m) if m > 0 else float("nan")
