"""Built-in scenes, each with the display it was made for.

``GALLERY`` maps a name to a :class:`GalleryEntry`; ``load(name)`` builds
the scene and its display geometry.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from PIL import Image, ImageDraw
from scipy import ndimage

from ..brdf import isotropic, mirror
from ..errors import SceneError
from ..geometry import DisplayGeometry, prototype
from ..grid import Grid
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
                     relief_height: float = 5e-6, background_beta: float = 0.007) -> Scene:
    """A bas-relief rabbit standing out of a plane at ``depth`` (Figs. 3, 7, 12).

    The rabbit is a mirror-like relief bulging toward the viewer by
    ``relief_height``; the background plane has an isotropic uniform lobe of
    half-width ``background_beta``. ``size`` is (height, width) in metres.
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
    brdfs = (isotropic(background_beta, name="background-glossy"), mirror("rabbit-mirror"))
    return make_scene("bas-relief-bunny", depth_field, grid, materials, brdfs, dot_size,
                      description=f"bas-relief rabbit at {depth * 1e3:.4g} mm, mirror rabbit on a glossy plane")


@dataclass(frozen=True)
class GalleryEntry:
    """A built-in scene: how to build it and the display it was made for."""

    description: str
    build: Callable[[], Scene]
    display: Callable[[], DisplayGeometry]


GALLERY: dict[str, GalleryEntry] = {
    "bunny-front": GalleryEntry(
        "bas-relief rabbit 2 mm in front of the back layer (c = 33 mm, D = 35 mm), Fig. 3 top",
        lambda: bas_relief_bunny(33e-3), prototype),
    "bunny-behind": GalleryEntry(
        "bas-relief rabbit 2 mm behind the back layer (c = 37 mm, D = 35 mm), Fig. 3 bottom",
        lambda: bas_relief_bunny(37e-3), prototype),
}


def load(name: str) -> tuple[Scene, DisplayGeometry]:
    """Build gallery scene ``name`` and the display it was made for."""
    if name not in GALLERY:
        raise SceneError(f"unknown gallery scene {name!r}; available: {', '.join(sorted(GALLERY))}")
    entry = GALLERY[name]
    return entry.build(), entry.display()
