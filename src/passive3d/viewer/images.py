"""Arrays to PNG bytes for the viewer: rendered images, slope maps and SLM frames."""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps

from ..grid import Grid
from ..slm.png import encode_png

#: Display gamma of rendered images (sRGB-like), so dim glossy lobes stay visible.
DISPLAY_GAMMA = 2.2
#: Colour of pixels whose rays all left an aperture (no surface there).
LOST_RGB = np.array([28.0, 32.0, 52.0])
#: Palette index marking a slope beyond the layer's bound.
OVER_INDEX = 255
#: Largest width (columns) of a slope-map image; larger layers are block-averaged.
SLOPE_MAP_MAX_WIDTH = 480


def radiance_rgb(values: np.ndarray, lost: np.ndarray, exposure: float = 1.0) -> np.ndarray:
    """uint8 RGB of a radiance-ratio image: ``(exposure·v)^(1/γ)``, lost rays tinted.

    Row 0 is the grid's first row (smallest y): +x is right and +y is down.
    """
    g = np.clip(exposure * np.asarray(values, dtype=float), 0.0, 1.0) ** (1.0 / DISPLAY_GAMMA) * 255.0
    lo = np.clip(np.asarray(lost, dtype=float), 0.0, 1.0)[..., None]
    rgb = g[..., None] * (1.0 - lo) + LOST_RGB * lo
    return np.clip(np.rint(rgb), 0, 255).astype(np.uint8)


def radiance_png(values: np.ndarray, lost: np.ndarray, exposure: float = 1.0) -> bytes:
    """PNG bytes of :func:`radiance_rgb`."""
    return encode_png(radiance_rgb(values, lost, exposure))


def block_mean(a: np.ndarray, factor: int) -> np.ndarray:
    """Mean over ``factor x factor`` blocks (the ragged border is dropped)."""
    if factor <= 1:
        return np.asarray(a, dtype=float)
    ny, nx = (a.shape[0] // factor) * factor, (a.shape[1] // factor) * factor
    return a[:ny, :nx].reshape(ny // factor, factor, nx // factor, factor).mean(axis=(1, 3))


def slope_palette() -> np.ndarray:
    """255 diverging colours for slopes in ``[-S, S]`` and yellow for ``|s| > S``."""
    cmap = colormaps["RdBu_r"]
    cols = (np.array([cmap(t)[:3] for t in np.linspace(0.0, 1.0, 255)]) * 255).round().astype(np.uint8)
    return np.concatenate([cols, np.array([[255, 221, 0]], dtype=np.uint8)])


def slope_indices(slope: np.ndarray, bound: float) -> np.ndarray:
    """Palette indices of a slope map: ``[-bound, bound] -> 0..254``, beyond the bound -> 255."""
    s = np.asarray(slope, dtype=float)
    idx = np.rint((np.clip(s / bound, -1.0, 1.0) + 1.0) * 127.0).astype(np.uint8)
    idx[np.abs(s) > bound] = OVER_INDEX
    return idx


def slope_png(slope: np.ndarray, bound: float) -> bytes:
    """PNG of a layer's slope map against its bound (block-averaged to at most 480 columns).

    The maximum |slope| of a block can exceed its mean; an over-bound cell
    marks its whole block.
    """
    factor = max(1, int(np.ceil(slope.shape[1] / SLOPE_MAP_MAX_WIDTH)))
    mean = block_mean(slope, factor)
    idx = slope_indices(mean, bound)
    if factor > 1:
        over = block_mean((np.abs(slope) > bound).astype(float), factor) > 0
        idx[over] = OVER_INDEX
    return encode_png(idx, palette=slope_palette())


def grey_png(frame: np.ndarray) -> bytes:
    """PNG of an 8-bit frame as it is sent to the SLM."""
    return encode_png(np.ascontiguousarray(frame, dtype=np.uint8))


def grid_json(grid: Grid) -> dict:
    """A pixel grid for the page: shape, pitch (m) and extent ``[left, right, top, bottom]`` (m)."""
    l, r, b, t = grid.extent
    return {"shape": list(grid.shape), "pitch_m": list(grid.pitch), "extent_m": [l, r, t, b]}


def hex_colour(rgb) -> str:
    """``#rrggbb`` of an RGB triple of 0-255 values."""
    r, g, b = (int(c) for c in rgb[:3])
    return f"#{r:02x}{g:02x}{b:02x}"


def palette_stops(n: int = 17) -> list[str]:
    """``n`` evenly spaced colours of the slope palette from ``-bound`` to ``+bound`` (the page's colourbar)."""
    pal = slope_palette()[:OVER_INDEX]
    idx = np.rint(np.linspace(0, OVER_INDEX - 1, n)).astype(int)
    return [hex_colour(pal[i]) for i in idx]
