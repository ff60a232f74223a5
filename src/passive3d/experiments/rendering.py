"""The one place where the figure experiments pick an estimator and render an image.

Every experiment renders through :func:`render`. Under ``Context.estimator
== "auto"`` (the report) telecentric cameras with paraxial optics go to the
hit-plane estimator (:mod:`passive3d.render.hitplane`) with one hit table per
design, side and grid shared by every light and view, and a camera focused
at depth ``f`` is emulated on the estimator's z = 0 focus; other cameras,
targets with wide lobes and displays the hit-plane estimator does not render
use the reference. Under ``"reference"`` (``passive3d figure``) every image is
the reference's at ``Context.sampling``.

Sign conventions follow :mod:`passive3d.render`: a light at tangent ``l``
sends ``α_in = -l``, a camera at tangent ``v`` collects ``α_out ≈ v``, and a
mirror lights the camera at ``v = -l``. A point at depth ``c`` seen along
``v`` by a camera focused at depth ``f`` appears at ``x + (c - f) v``.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

from ..design.core import Design
from ..errors import ConfigError
from ..grid import Grid
from ..render import Image, OrthographicCamera, fast_image, image
from ..render import hitplane
from .context import ESTIMATORS, Context

#: Scenes whose bumps are at least this steep (S_BRDF; the synthetic scenes' matte
#: dots, beta = Omega_M = 0.2, and glossy ones, 0.05) have their *targets*
#: rendered by the reference estimator: on a uniform beta = 0.2 lobe (a 1 mm
#: plane at 15 mm, light (0.15, 0.06), camera on the axis) the hit-plane
#: estimator's mean is 15 % below the closed form pi r^2 / (16 beta^2), the
#: reference's at Sampling(4, 2) within 10 % (tests/test_report.py). Their
#: *displays* go to the hit-plane estimator when the back layer carries
#: Algorithm 1's folded bumps (Figs. 9-11: the sampled reference is about 2x
#: off there, docs/rendering.md), to the reference when it carries Eq. (7)'s
#: parabolas (Claim 1), which the hit-plane estimator does not render
#: (:func:`passive3d.render.hitplane.supported`). Narrow lobes agree (bunny,
#: step logos, character: 1-3 % rel. L1 where lit).
WIDE_LOBE_SLOPE = 0.05


def _pad_grid(grid: Grid, pad: int) -> Grid:
    (dy, dx), (y0, x0) = grid.pitch, grid.origin
    return Grid((grid.ny + 2 * pad, grid.nx + 2 * pad), grid.pitch, (y0 - pad * dy, x0 - pad * dx))


def _hit_table(design, side: str, grid: Grid, max_tangent: float, pad: int, ctx: Context):
    """A hit table of ``design``'s ``side`` over ``grid`` padded by ``pad`` pixels, cached in ``ctx``.

    The table depends only on the surface and the region it covers, so one
    per design, side and grid serves every light and view. Returns the
    table and the seconds spent building it in this call (0 when cached).
    """
    key = (id(design), side, grid, pad)
    tab = ctx.tables.get(key)
    if tab is not None and tab.max_tangent >= max_tangent:
        return tab, 0.0
    t0 = time.perf_counter()
    tab = hitplane.hit_table(design, side, _pad_grid(grid, pad), max_tangent, ctx.hit_sampling)
    dt = time.perf_counter() - t0
    ctx.tables[key] = tab
    ctx.table_seconds += dt
    return tab, dt


def _needs_reference(design, camera, side: str, ctx: Context) -> str:
    """Why ``camera``'s image of ``design``'s ``side`` goes to the reference estimator ('' if it does not)."""
    if ctx.estimator == "reference":
        return "reference"
    if not isinstance(design, Design):
        return "bare scene"  # no geometry: no angular range for a hit table
    telecentric = isinstance(camera, OrthographicCamera) and camera.acceptance > 0
    if not telecentric:
        return type(camera).__name__
    wide = design.scene.max_bump_slope() >= WIDE_LOBE_SLOPE
    if wide and (side == "target" or not hitplane.supported(
            replace(camera, focus_depth=0.0), "paraxial", design, side)):
        return "wide lobes"
    return ""


def render(design, light, camera, side: str, ctx: Context, grid: Grid | None = None,
           notes: list | None = None) -> Image:
    """One image of ``design``'s ``side``: the estimator ``ctx`` asks for, recorded in ``ctx.render_log``.

    Under ``ctx.estimator == "auto"`` telecentric cameras (any focus) with
    paraxial optics go to :func:`passive3d.render.hitplane.fast_image` with a
    hit table per design and side shared by every light and view. That
    estimator is focused on z = 0; a camera focused at depth ``f`` with view
    tangent ``v`` collects the rays leaving z = 0 at ``x_f + f α ≈ x_f + f v``,
    so its image is the z = 0 image on the grid moved by ``f v`` (labelled
    with the requested grid; only the depth-of-field blur differs). Other
    cameras, targets with lobes of ``S_BRDF >= WIDE_LOBE_SLOPE`` and the
    displays of such lobes that estimator does not render (parabolic bumps)
    use the reference estimator at ``ctx.sampling``. Under ``"reference"``
    every image is the reference's at ``ctx.sampling``.

    Parameters
    ----------
    design : Design or Scene
        A bare Scene (target side only) always goes to the reference.
    light, camera
        From :mod:`passive3d.render`.
    side : {"target", "display"}
    ctx : Context
        Estimator policy, samplings and the hit-table cache.
    grid : Grid, optional
        Pixel grid on the focus plane (default one pixel per dot of the scene).
    notes : list of str, optional
        Receives a line for every image the reference renders under ``"auto"``.

    Returns
    -------
    Image
        Its ``seconds`` include building the hit table when this call built it.
        ``ctx.render_log`` gets ``("reference", reason)`` or ``("hitplane",
        "focus emulated" | "")``.
    """
    if ctx.estimator not in ESTIMATORS:
        raise ConfigError(f"estimator must be one of {ESTIMATORS}, got {ctx.estimator!r}")
    why = _needs_reference(design, camera, side, ctx)
    if why:
        ctx.render_log.append(("reference", why))
        if notes is not None and why != "reference":
            n_pos, n_dir = ctx.sampling.n_pos, ctx.sampling.n_dir
            notes.append(f"reference estimator at Sampling{(n_pos, n_dir)} ({why})")
        return image(design, light, camera, side=side, sampling=ctx.sampling, grid=grid)
    grid = grid or design.scene.dot_grid
    ctx.render_log.append(("hitplane", "focus emulated" if camera.focus_depth != 0.0 else ""))
    f = float(camera.focus_depth)
    vx, vy = camera.direction
    om = design.geometry.angular_range
    # one table covers every view and light in the angular range (diagonal) plus the camera disc
    max_tan = max(math.hypot(om, om), math.hypot(vx, vy)) + camera.radius
    pad = 0 if f == 0.0 else int(math.ceil(abs(f) * max_tan / min(grid.pitch))) + 1
    tab, dt = _hit_table(design, side, grid, max_tan, pad, ctx)
    shifted = grid if f == 0.0 else Grid(grid.shape, grid.pitch, (grid.origin[0] + f * vy,
                                                                  grid.origin[1] + f * vx))
    cam0 = replace(camera, focus_depth=0.0)
    im = fast_image(design, light, cam0, side=side, grid=shifted, sampling=ctx.hit_sampling, table=tab)
    meta = dict(im.meta, focus_emulated=f, table_built_seconds=dt)
    return replace(im, grid=grid, camera=camera, seconds=im.seconds + dt, meta=meta)
