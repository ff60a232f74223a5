"""Built-in scenes, each with the display it was made for.

``GALLERY`` maps a name to a :class:`GalleryEntry`; ``load(name)`` builds
the scene and its display geometry. Every entry also names the design
method it is meant for (Claim 1 for bas-reliefs and single planes, the
global Algorithm 1 for scenes with real depth) and the paper figure it
follows. The scenes are kept small (a few hundred samples a side) so that
each one designs in seconds.

=====================  ==========  ======================================
scene                  display     paper
=====================  ==========  ======================================
bunny-front/-behind    prototype   Figs. 3, 7, 12 (mirror rabbit)
bunny-glossy           prototype   Fig. 12 (rabbit with a wider BRDF)
step-edge-logos        prototype   Fig. 13 (two planes, opposite
                                   anisotropic BRDFs in the logos;
                                   built by scene.synthetic)
step-edge-mirror       prototype   Fig. 14 (mirror, larger depth step)
character-stage        prototype   Fig. 15 (rounded character on a stage,
                                   details in another BRDF)
planes-fig6-*          synthetic   Fig. 6 (a 1 cm plane at 1 or 1.5 cm)
synthetic-*            synthetic   Sec. 6.1 (depths 1.5-2 cm, 0.1 mm dots;
                                   built by scene.synthetic)
=====================  ==========  ======================================
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np
from PIL import Image, ImageDraw
from scipy import ndimage

from ..brdf import isotropic, mirror
from ..errors import SceneError
from ..geometry import DisplayGeometry, prototype, synthetic
from ..grid import Grid
from . import synthetic as synthetic_scenes
from .core import Scene, make_scene


def bunny_mask(shape: tuple[int, int]) -> np.ndarray:
    """A rabbit silhouette (body, head, two ears, tail) on a ``shape`` raster, True inside."""
    ny, nx = shape
    scale = 4
    img = Image.new("L", (nx * scale, ny * scale), 0)
    d = ImageDraw.Draw(img)

    def ell(cx, cy, rx, ry, angle=0.0):
        # rotated ellipse as a polygon; coordinates in units of the raster size
        t = np.linspace(0, 2 * np.pi, 90, endpoint=False)
        ca, sa = np.cos(np.radians(angle)), np.sin(np.radians(angle))
        px = rx * np.cos(t)
        py = ry * np.sin(t)
        xs = (cx + ca * px - sa * py) * nx * scale
        ys = (cy + sa * px + ca * py) * ny * scale
        d.polygon(list(zip(xs.tolist(), ys.tolist())), fill=255)

    ell(0.45, 0.62, 0.27, 0.22)            # body
    ell(0.70, 0.42, 0.13, 0.13)            # head
    ell(0.66, 0.21, 0.045, 0.16, -12.0)    # back ear
    ell(0.77, 0.22, 0.045, 0.15, 14.0)     # front ear
    ell(0.18, 0.55, 0.07, 0.07)            # tail
    ell(0.62, 0.83, 0.12, 0.05)            # front paw
    ell(0.30, 0.84, 0.12, 0.05)            # hind paw
    small = img.resize((nx, ny), Image.Resampling.BOX)
    return np.asarray(small, dtype=float) / 255.0 > 0.5


def relief_from_mask(mask: np.ndarray, pitch: float, height: float, rounding: float) -> np.ndarray:
    """A smooth, rounded relief of ``height`` (m) over ``mask``; 0 outside.

    The profile rises like ``1 - exp(-d / rounding)`` with the distance ``d``
    from the silhouette's edge, then is Gaussian-smoothed over ``rounding/2``
    so its slopes are continuous.
    """
    dist = ndimage.distance_transform_edt(mask) * pitch
    prof = 1.0 - np.exp(-dist / rounding)
    prof = ndimage.gaussian_filter(prof, sigma=0.5 * rounding / pitch, mode="constant")
    return height * prof / max(prof.max(), 1e-30)


def bas_relief_bunny(depth: float = 33e-3, size: tuple[float, float] = (4.8e-3, 6.4e-3),
                     dot_size: float = 80e-6, samples_per_dot: int = 10,
                     relief_height: float = 5e-6, background_beta: float = 0.007,
                     rabbit_beta: float = 0.0) -> Scene:
    """A bas-relief rabbit standing out of a plane at ``depth`` (Figs. 3, 7, 12).

    The rabbit is a mirror-like relief bulging toward the viewer by
    ``relief_height``; the background plane has an isotropic uniform lobe of
    half-width ``background_beta``. ``size`` is (height, width) in metres.
    ``rabbit_beta > 0`` gives the rabbit an isotropic lobe instead of the
    mirror (Fig. 12, "wider BRDF").
    """
    pitch = dot_size / samples_per_dot
    ny = int(round(size[0] / dot_size)) * samples_per_dot
    nx = int(round(size[1] / dot_size)) * samples_per_dot
    grid = Grid.centered((ny, nx), pitch)
    mask = bunny_mask((ny, nx))
    relief = relief_from_mask(mask, pitch, relief_height, rounding=0.35e-3)
    depth_field = depth - relief  # the relief comes toward the viewer (smaller z)
    dots = bunny_mask((ny // samples_per_dot, nx // samples_per_dot))
    materials = np.where(dots, 1, 0).astype(np.int16)
    rabbit = mirror("rabbit-mirror") if rabbit_beta == 0 else isotropic(rabbit_beta, name="rabbit-glossy")
    brdfs = (isotropic(background_beta, name="background-glossy"), rabbit)
    kind = "mirror" if rabbit_beta == 0 else "glossy"
    return make_scene("bas-relief-bunny", depth_field, grid, materials, brdfs, dot_size,
                      description=f"bas-relief rabbit at {depth * 1e3:.4g} mm, {kind} rabbit on a glossy plane")


def _grid_for(size: tuple[float, float], dot_size: float, samples_per_dot: int) -> tuple[Grid, tuple[int, int]]:
    dots = (int(round(size[0] / dot_size)), int(round(size[1] / dot_size)))
    grid = Grid.centered((dots[0] * samples_per_dot, dots[1] * samples_per_dot), dot_size / samples_per_dot)
    return grid, dots


def step_edge_mirror(near: float = 32e-3, far: float = 38e-3) -> Scene:
    """The Fig. 13 step edge with mirror planes and a larger step (Fig. 14).

    Built from :func:`passive3d.scene.synthetic.prototype_step_logos` with
    both BRDFs replaced by mirrors (the logos then vanish, as in Fig. 14).
    """
    base = synthetic_scenes.prototype_step_logos(near=near, far=far, ramp=0.6e-3)
    return replace(base, name="step-edge-mirror", brdfs=(mirror("plane-mirror"), mirror("logo-mirror")),
                   description=f"step {near * 1e3:g} | {far * 1e3:g} mm, mirror planes (Fig. 14)")


def _ellipse_mask(X: np.ndarray, Y: np.ndarray, cx: float, cy: float, rx: float, ry: float) -> np.ndarray:
    return ((X - cx) / rx) ** 2 + ((Y - cy) / ry) ** 2 <= 1.0


def character_stage(depth: float = 34e-3, size: tuple[float, float] = (4.8e-3, 6.4e-3),
                    dot_size: float = 80e-6, samples_per_dot: int = 6,
                    stage_height: float = 4e-6, character_height: float = 8e-6,
                    body_beta: float = 0.004) -> Scene:
    """A rounded, pear-shaped character standing on a stage, as a bas-relief (Fig. 15).

    The stage is a rounded slab ``stage_height`` in front of a plane at
    ``depth``; the character rises ``character_height`` further. Body,
    stage and floor share an isotropic lobe ``body_beta``; the character's
    details (eyes, mouth) are mirrors, so they light up at other angles.
    The reliefs are kept within the prototype's slope budget (Claim 1),
    so their edges shade with the light instead of being clipped dark.
    """
    grid, dots = _grid_for(size, dot_size, samples_per_dot)
    h, w = size

    def masks(g: Grid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        X, Y = g.mesh()
        # stage: a wide slab in the lower third, rounded ends
        stage = (np.abs(X) <= 0.40 * w) & (Y >= 0.16 * h) & (Y <= 0.40 * h)
        # character: pear = big lower ellipse + smaller head ellipse, standing on the stage
        body = _ellipse_mask(X, Y, 0.0, 0.02 * h, 0.20 * w, 0.22 * h)
        head = _ellipse_mask(X, Y, 0.0, -0.20 * h, 0.12 * w, 0.17 * h)
        character = body | head
        eyes = (_ellipse_mask(X, Y, -0.045 * w, -0.24 * h, 0.022 * w, 0.035 * h)
                | _ellipse_mask(X, Y, 0.045 * w, -0.24 * h, 0.022 * w, 0.035 * h))
        R = np.hypot(X / (0.09 * w), (Y + 0.17 * h) / (0.07 * h))
        mouth = (np.abs(R - 1.0) < 0.22) & (Y > -0.15 * h)
        return stage, character, eyes | mouth

    stage, character, _ = masks(grid)
    pitch = grid.pitch[0]
    relief = (relief_from_mask(stage, pitch, stage_height, rounding=0.35e-3)
              + relief_from_mask(character, pitch, character_height, rounding=0.45e-3))
    dot_grid = Grid.centered(dots, dot_size)
    _, _, details = masks(dot_grid)
    materials = np.where(details, 1, 0).astype(np.int16)
    brdfs = (isotropic(body_beta, name="body-glossy"), mirror("details-mirror"))
    return make_scene("character-stage", depth - relief, grid, materials, brdfs, dot_size,
                      description=f"rounded character on a stage at {depth * 1e3:.4g} mm, mirror details")


def textured_plane(depth: float, size: tuple[float, float] = (2e-3, 10e-3), dot_size: float = 0.1e-3,
                   samples_per_dot: int = 2, beta: float = 0.2, name: str = "plane") -> Scene:
    """A flat target of width ``size[1]`` at ``depth`` with one isotropic lobe (Fig. 6).

    ``beta = Ω_M`` is the paper's Lambertian case (bumps spanning the whole
    visible half-vector range, S_BRDF = Ω_M).
    """
    grid, dots = _grid_for(size, dot_size, samples_per_dot)
    brdf = isotropic(beta, name="lambertian" if beta >= 0.2 else f"glossy-{beta:g}")
    return make_scene(name, np.full(grid.shape, depth), grid, None, (brdf,), dot_size,
                      description=f"{size[1] * 1e3:.3g} mm plane at {depth * 1e3:.4g} mm, {brdf.name}")


def _fig6_display(slope_bound: float) -> DisplayGeometry:
    """The Fig. 6 display (D = 2 cm, Ω_M = 0.2) with slope bound S_M, layers 4 mm x 20 mm."""
    return synthetic(slm_shape=(200, 1000), slm_pitch=20e-6, slope_bound_override=slope_bound)


@dataclass(frozen=True)
class GalleryEntry:
    """A built-in scene: how to build it, the display it was made for, and its design method."""

    description: str
    build: Callable[[], Scene]
    display: Callable[[], DisplayGeometry]
    method: str = "claim1"
    figure: str = ""


GALLERY: dict[str, GalleryEntry] = {
    "bunny-front": GalleryEntry(
        "bas-relief rabbit 2 mm in front of the back layer (c = 33 mm, D = 35 mm), Fig. 3 top",
        lambda: bas_relief_bunny(33e-3), prototype, "claim1", "Figs. 3, 7, 12"),
    "bunny-behind": GalleryEntry(
        "bas-relief rabbit 2 mm behind the back layer (c = 37 mm, D = 35 mm), Fig. 3 bottom",
        lambda: bas_relief_bunny(37e-3), prototype, "claim1", "Fig. 3"),
    "bunny-glossy": GalleryEntry(
        "bas-relief rabbit at 34 mm with a glossy (beta 0.002) rabbit, Fig. 12 right",
        lambda: bas_relief_bunny(34e-3, rabbit_beta=0.002), prototype, "claim1", "Fig. 12"),
    "step-edge-logos": GalleryEntry(
        "step edge, planes at 34 and 36 mm, aniso-x background, aniso-y logos (prototype), Fig. 13",
        lambda: replace(synthetic_scenes.prototype_step_logos(), name="step-edge-logos"),
        prototype, "algorithm1", "Fig. 13"),
    "step-edge-mirror": GalleryEntry(
        "step edge, mirror planes at 32 and 38 mm (prototype), Fig. 14",
        step_edge_mirror, prototype, "algorithm1", "Fig. 14"),
    "character-stage": GalleryEntry(
        "rounded character on a stage, bas-relief at 34 mm, mirror eyes and mouth (prototype), Fig. 15",
        character_stage, prototype, "claim1", "Fig. 15"),
    "planes-fig6-10mm": GalleryEntry(
        "1 cm Lambertian plane at 1 cm, D = 2 cm, Omega_M = 0.2, S_M = 0.4 (feasible), Fig. 6b top",
        lambda: textured_plane(10e-3, name="planes-fig6-10mm"), lambda: _fig6_display(0.4), "claim1", "Fig. 6b"),
    "planes-fig6-15mm": GalleryEntry(
        "1 cm Lambertian plane at 1.5 cm, D = 2 cm, S_M = 0.3 (feasible), Fig. 6c bottom",
        lambda: textured_plane(15e-3, name="planes-fig6-15mm"), lambda: _fig6_display(0.3), "claim1", "Fig. 6c"),
    "planes-fig6-10mm-glossy": GalleryEntry(
        "1 cm glossy (S_BRDF = 0.04) plane at 1 cm, S_M = 0.3 (feasible), Fig. 6d top",
        lambda: textured_plane(10e-3, beta=0.04, name="planes-fig6-10mm-glossy"),
        lambda: _fig6_display(0.3), "claim1", "Fig. 6d"),
    "synthetic-step": GalleryEntry(
        "Sec. 6.1: step 15 | 20 mm with a 2 mm ramp (no self-occlusion at Omega_M = 0.2), matte/glossy checker",
        lambda: synthetic_scenes.step_edge(ramp=2e-3), synthetic, "algorithm1", "Sec. 6.1"),
    "synthetic-relief": GalleryEntry(
        "Sec. 6.1: smooth hills and a valley, depths 16.8-18 mm (slopes kept in the angular range), matte/glossy checker",
        synthetic_scenes.smooth_relief, synthetic, "algorithm1", "Sec. 6.1"),
    "synthetic-tilt": GalleryEntry(
        "Sec. 6.1: plane tilted from 16.5 to 17.5 mm (slope 0.083, the mirror direction inside the matte lobe), matte/glossy checker",
        synthetic_scenes.tilted_plane, synthetic, "algorithm1", "Sec. 6.1"),
    "synthetic-character": GalleryEntry(
        "Sec. 6.1: a rounded glossy figure on a stage, depths 17.8-19 mm, matte/glossy checker",
        synthetic_scenes.character_on_stage, synthetic, "algorithm1", "Sec. 6.1"),
}


def names() -> list[str]:
    """Gallery scene names in listing order."""
    return list(GALLERY)


def load(name: str) -> tuple[Scene, DisplayGeometry]:
    """Build gallery scene ``name`` and the display it was made for."""
    if name not in GALLERY:
        near = difflib.get_close_matches(name, list(GALLERY), n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise SceneError(f"unknown gallery scene {name!r}{hint}; available: {', '.join(GALLERY)}")
    entry = GALLERY[name]
    return entry.build(), entry.display()
