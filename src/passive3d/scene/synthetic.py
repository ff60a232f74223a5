"""Scenes with real depth (paper Sec. 6), for Algorithm 1.

Synthetic setup (Sec. 6.1, :func:`passive3d.geometry.synthetic`): D = 2 cm,
Ω_M = 0.2, S_M = 0.25, dots of Δd = 0.1 mm and depths in [1.5, 2] cm:

* :func:`step_edge` — two planes at two depths joined by a short smooth ramp;
* :func:`smooth_relief` — a landscape of smooth hills and a valley;
* :func:`tilted_plane` — one plane whose depth runs across the range;
* :func:`character_on_stage` — a rounded figure standing on a raised stage.

Each carries a checkerboard texture of a matte lobe (half-width Ω_M, the
Lambertian-like case of Sec. 6.1) and a glossy one, so features can be
followed between views (disparity, Fig. 9).

Prototype setup (Sec. 6.2, :func:`passive3d.geometry.prototype`): D = 35 mm,
S_M ≈ 0.02, Ω_M = 2 S_M; :func:`prototype_step_logos` is the Fig. 13 step
edge with a logo on each side, background and logos carrying anisotropic
lobes of opposite orientation.

All builders return a :class:`~passive3d.scene.Scene`; depths in metres.
"""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw
from scipy import ndimage

from ..brdf import Brdf, anisotropic, isotropic
from ..errors import SceneError
from ..grid import Grid
from .core import Scene, make_scene

#: Sec. 6.1 constants.
SYNTHETIC_DOT = 0.1e-3
SYNTHETIC_NEAR = 15e-3
SYNTHETIC_FAR = 20e-3
#: Default depths of the tilted plane and the relief (m): their slopes stay
#: within reach of the angular range (see the builders).
TILT_NEAR, TILT_FAR = 16.5e-3, 17.5e-3
RELIEF_NEAR, RELIEF_FAR = 16.8e-3, 18e-3
#: Default lateral size of the synthetic scenes (m): the 2 cm layer leaves a
#: margin of z Ω_M ≈ 4 mm around it for the neighbourhoods N(x^j).
SYNTHETIC_SIZE = (12e-3, 12e-3)


def _grid(size: tuple[float, float], dot: float, samples_per_dot: int) -> Grid:
    if samples_per_dot < 1:
        raise SceneError(f"samples_per_dot must be >= 1, got {samples_per_dot}")
    ny = int(round(size[0] / dot)) * samples_per_dot
    nx = int(round(size[1] / dot)) * samples_per_dot
    return Grid.centered((ny, nx), dot / samples_per_dot)


def _checker(n_dots: tuple[int, int], period: int) -> np.ndarray:
    i, j = np.indices(n_dots)
    return (((i // period) + (j // period)) % 2).astype(np.int16)


def _synthetic_brdfs(angular_range: float = 0.2) -> tuple[Brdf, Brdf]:
    return (isotropic(angular_range, name="matte"), isotropic(0.05, name="glossy"))


def _smoothstep(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _finish(name: str, depth: np.ndarray, grid: Grid, dot: float, period: int,
            description: str) -> Scene:
    n_dots = (grid.ny * grid.pitch[0] / dot, grid.nx * grid.pitch[1] / dot)
    mats = _checker((int(round(n_dots[0])), int(round(n_dots[1]))), period)
    return make_scene(name, depth, grid, mats, _synthetic_brdfs(), dot, description=description)


def step_edge(near: float = SYNTHETIC_NEAR, far: float = SYNTHETIC_FAR, ramp: float = 0.5e-3,
              size: tuple[float, float] = SYNTHETIC_SIZE, dot: float = SYNTHETIC_DOT,
              samples_per_dot: int = 2, checker_dots: int = 10) -> Scene:
    """Left half at ``near``, right half at ``far``, joined by a smooth ramp of width ``ramp`` (m)."""
    grid = _grid(size, dot, samples_per_dot)
    X, _ = grid.mesh()
    depth = near + (far - near) * _smoothstep((X + ramp / 2) / ramp)
    return _finish("synthetic-step", depth, grid, dot, checker_dots,
                   f"step edge {near * 1e3:g} mm | {far * 1e3:g} mm (Sec. 6.1)")


def tilted_plane(near: float = TILT_NEAR, far: float = TILT_FAR,
                 size: tuple[float, float] = SYNTHETIC_SIZE, dot: float = SYNTHETIC_DOT,
                 samples_per_dot: int = 2, checker_dots: int = 10) -> Scene:
    """A plane whose depth runs linearly from ``near`` (left edge) to ``far`` (right edge).

    The default tilt, 1 mm over 12 mm (slope 0.083), keeps the mirror
    direction (half-vector 0) well inside the matte lobe, whose facets span
    [-0.12, 0.28]. A 2 mm tilt (slope 0.17) leaves views with the light
    mirrored only the lobe's last 7 % ([-0.03, 0]): the target is dim there
    and a display on sampled SLM cells, which cannot keep a lobe's outermost
    facets, shows scattered glints instead (rel. L1 0.9 at 10 um cells, 0.6
    at 5 um). The full 15-20 mm range over 12 mm (slope 0.42) would turn
    every facet of both lobes out of the range, a dark target.
    """
    grid = _grid(size, dot, samples_per_dot)
    X, _ = grid.mesh()
    half = grid.size[1] / 2
    depth = near + (far - near) * (X + half) / (2 * half)
    return _finish("synthetic-tilt", depth, grid, dot, checker_dots,
                   f"plane tilted from {near * 1e3:g} to {far * 1e3:g} mm (Sec. 6.1)")


def smooth_relief(near: float = RELIEF_NEAR, far: float = RELIEF_FAR,
                  size: tuple[float, float] = SYNTHETIC_SIZE, dot: float = SYNTHETIC_DOT,
                  samples_per_dot: int = 2, checker_dots: int = 10) -> Scene:
    """Smooth hills (toward the viewer) and a valley, depths spanning ``[near, far]``.

    The default 1.2 mm of relief over hills ~3 mm wide keeps the steepest
    flanks (slope ~0.3) partly visible through the matte lobe (Ω_M + β = 0.4).
    """
    grid = _grid(size, dot, samples_per_dot)
    X, Y = grid.mesh()
    w = min(size) / 2
    bumps = (1.0 * np.exp(-(((X + 0.35 * w) ** 2 + (Y + 0.3 * w) ** 2) / (0.5 * w) ** 2))
             + 0.7 * np.exp(-(((X - 0.4 * w) ** 2 + (Y - 0.1 * w) ** 2) / (0.45 * w) ** 2))
             - 0.4 * np.exp(-(((X - 0.0 * w) ** 2 + (Y - 0.55 * w) ** 2) / (0.45 * w) ** 2)))
    b = (bumps - bumps.min()) / (bumps.max() - bumps.min())
    depth = far - (far - near) * b  # hills come toward the viewer
    return _finish("synthetic-relief", depth, grid, dot, checker_dots,
                   f"smooth relief, depths {near * 1e3:g}-{far * 1e3:g} mm (Sec. 6.1)")


def _figure_mask(shape: tuple[int, int]) -> np.ndarray:
    """A rounded pear-shaped figure (a Barbapapa-like character) on a raster."""
    ny, nx = shape
    s = 4
    img = Image.new("L", (nx * s, ny * s), 0)
    d = ImageDraw.Draw(img)

    def ell(cx, cy, rx, ry):
        d.ellipse([(cx - rx) * nx * s, (cy - ry) * ny * s, (cx + rx) * nx * s, (cy + ry) * ny * s], fill=255)

    ell(0.50, 0.60, 0.22, 0.22)   # body
    ell(0.50, 0.36, 0.14, 0.15)   # head
    ell(0.50, 0.48, 0.17, 0.12)   # waist
    return np.asarray(img.resize((nx, ny), Image.Resampling.BOX), dtype=float) / 255.0 > 0.5


def character_on_stage(far: float = 19e-3, stage_height: float = 0.5e-3, stage_blur: float = 1.0e-3,
                       figure_height: float = 0.7e-3, figure_ramp: float = 2.5e-3,
                       size: tuple[float, float] = SYNTHETIC_SIZE, dot: float = SYNTHETIC_DOT,
                       samples_per_dot: int = 2, checker_dots: int = 6) -> Scene:
    """A rounded figure rising ``figure_height`` from a stage ``stage_height`` above the floor at ``far``.

    The stage is a plateau whose edges are blurred over ``stage_blur`` (m,
    Gaussian σ), the figure a mound over a pear-shaped silhouette (Fig. 15's
    character) that rises over ``figure_ramp`` from its outline (a
    smoothstep of the distance to it). The defaults (depths 17.8-19 mm)
    keep the steepest slope at 0.48 and 0.7 % of the scene beyond the matte
    lobe's reach Ω_M + β = 0.4, with no self-occlusion within the range: a
    5 mm figure on a 1.5 mm stage would turn 60 % of the scene's facets out
    of the range and occlude itself. The figure is glossy (β = 0.1), the
    stage and floor carry the matte/glossy checkerboard.
    """
    grid = _grid(size, dot, samples_per_dot)
    X, Y = grid.mesh()
    w = min(size) / 2
    pitch = grid.pitch[0]
    stage = ((np.abs(X) < 0.8 * w) & (Y > -0.55 * w) & (Y < 0.8 * w))
    stage_prof = ndimage.gaussian_filter(stage.astype(float), sigma=stage_blur / pitch)
    fig = _figure_mask(grid.shape)
    dist = ndimage.distance_transform_edt(fig) * pitch
    mound = ndimage.gaussian_filter(_smoothstep(dist / figure_ramp), sigma=0.3e-3 / pitch)
    depth = far - stage_height * stage_prof - figure_height * mound / mound.max()
    n_dots = (int(round(grid.size[0] / dot)), int(round(grid.size[1] / dot)))
    mats = _checker(n_dots, checker_dots)
    fig_dots = _figure_mask(n_dots)
    mats = np.where(fig_dots, 2, mats).astype(np.int16)
    brdfs = (*_synthetic_brdfs(), isotropic(0.1, name="figure-glossy"))
    top = far - stage_height - figure_height
    return make_scene("synthetic-character", depth, grid, mats, brdfs, dot,
                      description=f"rounded figure up to {top * 1e3:g} mm on a stage over {far * 1e3:g} mm")


def _logo_masks(n_dots: tuple[int, int]) -> np.ndarray:
    """Two logos, a ring on the left half and a diamond on the right, True inside."""
    ny, nx = n_dots
    s = 4
    img = Image.new("L", (nx * s, ny * s), 0)
    d = ImageDraw.Draw(img)
    cy = 0.5 * ny * s
    r = 0.28 * ny * s
    cxl = 0.25 * nx * s
    d.ellipse([cxl - r, cy - r, cxl + r, cy + r], fill=255)
    d.ellipse([cxl - 0.55 * r, cy - 0.55 * r, cxl + 0.55 * r, cy + 0.55 * r], fill=0)
    cxr = 0.75 * nx * s
    d.polygon([(cxr, cy - r), (cxr + r, cy), (cxr, cy + r), (cxr - r, cy)], fill=255)
    d.polygon([(cxr, cy - 0.45 * r), (cxr + 0.45 * r, cy), (cxr, cy + 0.45 * r), (cxr - 0.45 * r, cy)], fill=0)
    return np.asarray(img.resize((nx, ny), Image.Resampling.BOX), dtype=float) / 255.0 > 0.5


def prototype_step_logos(near: float = 34e-3, far: float = 36e-3, ramp: float = 0.4e-3,
                         size: tuple[float, float] = (6.4e-3, 8.0e-3), dot: float = 80e-6,
                         samples_per_dot: int = 4, beta_major: float = 0.01,
                         beta_minor: float = 0.002) -> Scene:
    """The step edge of Fig. 13 for the prototype (D = 35 mm, S_M ≈ 0.02).

    Two planes at ``near`` and ``far`` (m) around the back layer, a logo on
    each, about half the display wide. The background lobe is anisotropic
    along x, the logos' along y (opposite orientations): under horizontally
    moving light the background is bright and the logos dark, and the
    reverse under vertical motion. ``beta_major`` = 0.01 is the bump slope
    range of Sec. 6.2.
    """
    grid = _grid(size, dot, samples_per_dot)
    X, _ = grid.mesh()
    depth = near + (far - near) * _smoothstep((X + ramp / 2) / ramp)
    n_dots = (int(round(size[0] / dot)), int(round(size[1] / dot)))
    mats = np.where(_logo_masks(n_dots), 1, 0).astype(np.int16)
    brdfs = (anisotropic(beta_major, "x", beta_minor, name="background-aniso-x"),
             anisotropic(beta_major, "y", beta_minor, name="logo-aniso-y"))
    return make_scene("prototype-step-logos", depth, grid, mats, brdfs, dot,
                      description=f"step {near * 1e3:g} | {far * 1e3:g} mm with two logos of opposite "
                                  "anisotropic lobes (Fig. 13)")


#: Builders by name, with the display preset each was made for.
SYNTHETIC_SCENES = {
    "synthetic-step": (step_edge, "synthetic"),
    "synthetic-relief": (smooth_relief, "synthetic"),
    "synthetic-tilt": (tilted_plane, "synthetic"),
    "synthetic-character": (character_on_stage, "synthetic"),
    "prototype-step-logos": (prototype_step_logos, "prototype"),
}
