"""Packing scenes and designs into the flat arrays the kernels trace."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..brdf import bump_height_1d, bump_slope_1d, mirror
from ..design.core import Design
from ..grid import Grid
from ..gridkernels import pack_grid, pack_table
from ..optics.paraxial import SampledSurface, sampled_surface, surface_z_range
from ..scene import Scene, target_height, target_surface

#: Samples of the tabulated unit Gaussian bump (same resolution as :mod:`passive3d.brdf`).
GAUSSIAN_TABLE_SAMPLES = 4097


def _gaussian_tables() -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(-0.5, 0.5, GAUSSIAN_TABLE_SAMPLES)
    return bump_slope_1d(t, 1.0, 1.0, "gaussian"), bump_height_1d(t, 1.0, 1.0, "gaussian")


@dataclass(frozen=True)
class TargetArrays:
    """A scene as flat arrays for :func:`passive3d.render.kernels.render_target`.

    ``depth, gx, gy``: smooth depth (m) and its slopes on the scene's grid,
    whose grid pack is ``gg`` (:func:`passive3d.gridkernels.pack_grid`);
    ``mats``: material per dot, ``dg = (dot_oy, dot_ox, dot)`` the dot
    lattice (m), ``brdf``: ``(beta_x, beta_y, gaussian?)`` per material,
    ``gslope, gheight``: the unit Gaussian bump's tables, ``zr``: depth
    range (m) padded by the tallest bump.
    """

    depth: np.ndarray
    gx: np.ndarray
    gy: np.ndarray
    gg: np.ndarray
    mats: np.ndarray
    dg: np.ndarray
    brdf: np.ndarray
    gslope: np.ndarray
    gheight: np.ndarray
    zr: np.ndarray

    def args(self) -> tuple:
        """The arrays in the order the target kernels take them."""
        return (self.depth, self.gx, self.gy, self.gg, self.mats, self.dg, self.brdf, self.gslope,
                self.gheight, self.zr)


def target_arrays(scene: Scene) -> TargetArrays:
    """Pack a scene for the target kernels.

    Parameters
    ----------
    scene : Scene
        The target.

    Returns
    -------
    TargetArrays
        Its depth, slopes, materials, BRDF table and depth range as flat arrays.
    """
    surf = target_surface(scene)
    brdf = np.array([[b.beta_x for b in scene.brdfs], [b.beta_y for b in scene.brdfs],
                     [0.0 if b.lobe == "uniform" else 1.0 for b in scene.brdfs]])
    gs, gh = _gaussian_tables()
    return TargetArrays(
        np.ascontiguousarray(scene.depth, dtype=float), np.ascontiguousarray(surf.gx),
        np.ascontiguousarray(surf.gy), pack_grid(scene.grid),
        np.ascontiguousarray(scene.materials, dtype=np.int64),
        np.array([scene.dot_origin[0], scene.dot_origin[1], scene.dot_size]), brdf, gs, gh,
        np.array(surface_z_range(surf)))


@dataclass(frozen=True)
class DisplayArrays:
    """A design's two layers as flat arrays for :func:`passive3d.render.kernels.render_display`.

    ``front_slopes`` / ``back_slopes`` hold each layer's slopes interleaved,
    shape ``(ny, nx, 2)`` with ``[..., 0] = dz/dx`` and ``[..., 1] = dz/dy``,
    so one bilinear lookup reads both components from the same cache lines.
    Build once per design (:func:`display_arrays`, ~50 ms at 1920 x 1080) and
    pass to :func:`passive3d.render.trace` / :func:`passive3d.render.image`
    when rendering the same design many times.
    """

    front: SampledSurface
    back: SampledSurface
    layer_distance: float
    front_slopes: np.ndarray
    back_slopes: np.ndarray

    def args(self) -> tuple:
        """The arrays in the order the display kernels take them (slope tables with their table packs, D)."""
        return (self.front_slopes, pack_table(self.front.grid), self.back_slopes,
                pack_table(self.back.grid), float(self.layer_distance))


def interleaved(surface: SampledSurface) -> np.ndarray:
    """Slopes of a sampled surface as one C-contiguous ``(ny, nx, 2)`` array, at least 2 x 2.

    A single row or column is repeated: bilinear interpolation between two
    equal rows is the edge-clamped lookup of the one row, so the kernels need
    no special case (the footprint test uses the surface's own grid).
    """
    t = np.stack([surface.sx, surface.sy], axis=-1)
    if t.shape[0] == 1:
        t = np.repeat(t, 2, axis=0)
    if t.shape[1] == 1:
        t = np.repeat(t, 2, axis=1)
    return np.ascontiguousarray(t, dtype=float)


def display_arrays(design: Design) -> DisplayArrays:
    """Pack a design's two layers for the display kernels.

    Parameters
    ----------
    design : Design
        The display.

    Returns
    -------
    DisplayArrays
        Both layers as sampled surfaces and interleaved ``(ny, nx, 2)`` slope tables.
    """
    front = sampled_surface(design.front.height, design.front.grid, design.front.cuts)
    back = sampled_surface(design.back.height, design.back.grid)
    return DisplayArrays(front, back, design.geometry.layer_distance, interleaved(front), interleaved(back))


def sampled_target(design: Design) -> Scene:
    """The target as the display's back layer samples it: a bump-free mirror scene.

    The back layer of a Claim 1 design holds the relief ``ζ(f(x))`` on its
    SLM grid (Eq. 4, 33), so the target it can reproduce is the analytic
    target (smooth depth + micro-bumps) sampled at the images ``f(x_ij)`` of
    the back-layer cells, with slopes from the same finite differences as the
    display's (:func:`passive3d.optics.paraxial.sampled_surface`). Rendering
    this scene separates what the SLM sampling does to a lobe (the slope jump
    at every dot edge is smeared over two cells, which narrows and peaks the
    lobe) from what the display optics do. Designs without a base plane
    (``design.base_depth``) are sampled on the scene's own grid.
    """
    scene = design.scene
    c = design.base_depth
    if c is None:
        grid = scene.grid
    else:
        D = design.geometry.layer_distance
        t1 = design.shift
        bg = design.back.grid
        py, px = (c / D) * bg.pitch[0], (c / D) * bg.pitch[1]
        oy, ox = (c / D) * bg.origin[0] + c * t1[1], (c / D) * bg.origin[1] + c * t1[0]
        l, r, t, b = scene.footprint
        j0, j1 = int(np.ceil((l - ox) / px)), int(np.floor((r - ox) / px))
        i0, i1 = int(np.ceil((t - oy) / py)), int(np.floor((b - oy) / py))
        grid = Grid((i1 - i0 + 1, j1 - j0 + 1), (py, px), (oy + i0 * py, ox + j0 * px))
    height = target_height(scene, grid)
    return Scene(f"{scene.name}-sampled", height, grid, np.zeros_like(scene.materials), (mirror(),),
                 scene.dot_size, scene.dot_origin, "target sampled on the back layer's grid")
