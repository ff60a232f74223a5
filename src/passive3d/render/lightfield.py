"""Flatland lightfields ``L(x_out, α_out)`` under a collimated light (Figs. 6, 16).

Rays enter along the row ``y = y0`` with ``α_in = -l + ε`` (``ε`` uniform
over the light's angular width, in x only), are traced forward through the
target or the display, and their exits are binned in ``(x_out, α_out)``.
Each bin holds the exiting power per unit ``x`` and ``α``, normalised so that
the incident lightfield has density 1 over the entry window: a perfect flat
mirror then gives 1 inside its sheared band. Rays that leave an aperture are
counted in :attr:`Lightfield.lost`. The result is a
:class:`~passive3d.lightfield.Lightfield` indexed ``values[α, x]``.
"""

from __future__ import annotations

import numpy as np

from ..design.core import Design
from ..errors import ConfigError
from ..lightfield import Lightfield
from ..optics.exact import trace_display_exact, trace_target_exact
from ..optics.paraxial import Rays, trace_display, trace_target
from ..scene import Scene, target_surface
from .surfaces import display_arrays


def forward_rays(obj: Scene | Design, side: str, optics: str, rays: Rays, window: bool = False) -> Rays:
    """Trace ``rays`` forward through the target or the display (paraxial or exact).

    ``window=True`` kills display rays whose back-layer hit falls outside the
    design's ``active_back`` window (the image of the target: elsewhere the
    target has no surface, so its rays are lost too).
    """
    if side == "target":
        scene = obj.scene if isinstance(obj, Design) else obj
        surf = target_surface(scene)
        return (trace_target if optics == "paraxial" else trace_target_exact)(surf, rays).out
    if side != "display":
        raise ConfigError(f"side must be 'target' or 'display', got {side!r}")
    if not isinstance(obj, Design):
        raise ConfigError("a display lightfield needs a Design")
    arr = display_arrays(obj)
    if optics == "paraxial":
        tr = trace_display(arr.front, arr.back, arr.layer_distance, rays)
        out, bx, by = tr.out, tr.back_x, tr.back_y
    elif optics == "exact":
        tr = trace_display_exact(arr.front, arr.back, arr.layer_distance, obj.geometry.refractive_index, rays)
        out, bx, by = tr.out, tr.hit_x, tr.hit_y
    else:
        raise ConfigError(f"optics must be 'paraxial' or 'exact', got {optics!r}")
    if window and obj.active_back is not None:
        x0, x1, y0, y1 = obj.active_back
        inside = (bx >= x0) & (bx <= x1) & (by >= y0) & (by <= y1)
        out = Rays(out.x, out.y, out.ax, out.ay, out.alive & inside)
    return out


def lightfield(obj: Scene | Design, alpha_in: float, *, side: str = "display", optics: str = "paraxial",
               x_range: tuple[float, float] | None = None, a_range: tuple[float, float] = (-0.2, 0.2),
               bins: tuple[int, int] = (200, 160), rays_per_bin: int = 8, angular_size: float = 0.0,
               y0: float = 0.0, seed: int = 0, window: bool = True) -> Lightfield:
    """The flatland lightfield of ``obj`` for incidence ``alpha_in`` (``α_in``, tangent).

    Parameters
    ----------
    obj : Scene or Design
        A design (either side) or a bare scene (target only).
    alpha_in : float
        Incident direction tangent (``α_in = -l``).
    side : {"display", "target"}
        What is traced.
    optics : {"paraxial", "exact"}
        The ray model.
    x_range : (x_min, x_max), optional
        Entry and binning window (m); default the scene's x extent.
    a_range : (a_min, a_max)
        Binning window of ``α_out``.
    bins : (n_x, n_alpha)
        Bins along x_out and α_out.
    rays_per_bin : int
        Entering rays per x bin (stratified, jittered with ``seed``).
    angular_size : float
        Full angular width of the light (rad); 0 = one direction.
    y0 : float
        The row the rays enter along (m).
    seed : int
        Seed of the entry jitter (and of the light's directions).
    window : bool
        Count display rays that meet the back layer outside the image of the
        target as lost (see :func:`forward_rays`).

    Returns
    -------
    Lightfield
        ``values[α, x]``, shape (n_alpha, n_x): exiting power per unit α_out
        relative to the incident power per unit x, on ``x_edges`` (m) and
        ``a_edges`` (tangent) spanning ``x_range`` and ``a_range``; ``lost``
        and ``outside`` the fractions of entering rays not binned.
    """
    scene = obj.scene if isinstance(obj, Design) else obj
    if x_range is None:
        l, r, _, _ = scene.footprint
        x_range = (l, r)
    nx, na = bins
    n = nx * rays_per_bin
    rng = np.random.default_rng(seed)
    x = x_range[0] + (np.arange(n) + rng.random(n)) * (x_range[1] - x_range[0]) / n
    eps = (rng.random(n) - 0.5) * np.tan(angular_size / 2) * 2 if angular_size > 0 else np.zeros(n)
    rays = Rays.make(x, np.full(n, y0), alpha_in + eps, np.zeros(n))
    out = forward_rays(obj, side, optics, rays, window=window)
    alive = out.alive
    xe = np.linspace(x_range[0], x_range[1], nx + 1)
    ae = np.linspace(a_range[0], a_range[1], na + 1)
    H, _, _ = np.histogram2d(out.ax[alive], out.x[alive], bins=(ae, xe))
    # density: power per unit x and α, relative to the incident density per unit x
    da = (a_range[1] - a_range[0]) / na
    values = H / (rays_per_bin * da)
    inside = H.sum() / n
    lost = float(1.0 - alive.mean())
    return Lightfield(values, xe, ae, alpha_in=float(alpha_in), lost=lost, outside=float(1.0 - lost - inside),
                      side=side, optics=optics)
