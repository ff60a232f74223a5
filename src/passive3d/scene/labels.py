"""Material maps and labels: images and text that pick a BRDF per dot.

``read_material_map`` reads an indexed (palette) or grayscale PNG as BRDF
indices; ``text_mask`` and ``image_mask`` render text (Pillow's FreeType
font) and logos to dot-resolution masks that select a BRDF. Every reader
raises :class:`~passive3d.errors.SceneError` naming the file and the fix.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from ..errors import SceneError
from .files import MAX_IMAGE_PIXELS, error_text, file_suffix, require_file


def read_material_map(path: str | Path) -> np.ndarray:
    """BRDF indices from an indexed (palette) PNG or a grayscale PNG of small integers.

    A palette PNG gives each pixel its palette index; a grayscale ("L" or
    16-bit) PNG gives its value. Colour images are refused (which colour
    would be which BRDF is ambiguous).
    """
    path = require_file(path, "material map")
    if file_suffix(path) != ".png":
        raise SceneError(f"material map {str(path)!r}: must be a PNG (indexed or grayscale)")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(path) as img:
                if img.size[0] * img.size[1] > MAX_IMAGE_PIXELS:
                    raise SceneError(f"material map {str(path)!r}: {img.size[1]}x{img.size[0]} pixels "
                                     f"exceeds the {MAX_IMAGE_PIXELS:,} pixel limit")
                img.load()
                mode = img.mode
                if mode in ("P", "L", "1"):
                    arr = np.asarray(img).astype(np.int64)
                elif mode in ("I;16", "I;16B", "I;16L", "I"):
                    arr = np.asarray(img).astype(np.int64)
                else:
                    raise SceneError(
                        f"material map {str(path)!r}: mode {mode} is not an index image; save it as an "
                        "indexed (palette) PNG or a grayscale PNG whose values 0..N-1 pick the BRDFs"
                    )
    except SceneError:
        raise
    except Exception as exc:
        raise SceneError(f"material map {str(path)!r}: cannot decode ({error_text(exc)})") from None
    if arr.ndim != 2 or min(arr.shape) < 1:
        raise SceneError(f"material map {str(path)!r}: expected a 2D image, got shape {arr.shape}")
    return arr


#: Largest canvas a label is drawn on (pixels: the scene's dots times the oversampling
#: squared); larger scenes draw with less oversampling, down to one pixel per dot.
MAX_LABEL_PIXELS = 64_000_000


def text_mask(text: str, shape: tuple[int, int], center: tuple[float, float], height: float,
              oversample: int = 8) -> np.ndarray:
    """Render ``text`` into a boolean mask of ``shape`` dots.

    Parameters
    ----------
    text : str
        The label (one line).
    shape : (ny, nx)
        Mask size in dots.
    center : (row, col)
        Centre of the text in dot units (fractional allowed).
    height : float
        Height of the text's ink box in dots.
    oversample : int
        Supersampling factor; a dot is inside when over half its area is ink.
    """
    if not text or not text.strip():
        raise SceneError("label text is empty")
    if not (math.isfinite(height) and height > 0):
        raise SceneError(f"label height must be positive, got {height!r}")
    ny, nx = shape
    if height > ny:
        raise SceneError(f"label height of {height:.4g} dots exceeds the scene's {ny} dots")
    if not all(math.isfinite(c) and abs(c) <= 4 * max(shape) for c in center):
        raise SceneError(f"label centre {center} (dots) lies far outside the scene")
    oversample = max(1, min(oversample, int(math.sqrt(MAX_LABEL_PIXELS / (ny * nx)))))
    size_px = max(4, int(round(height * oversample)))
    font = ImageFont.load_default(size=size_px)
    # measure, then scale the font so the ink box has the requested height
    box = font.getbbox(text)
    ink_h = max(box[3] - box[1], 1)
    font = ImageFont.load_default(size=max(4, int(round(size_px * size_px / ink_h))))
    box = font.getbbox(text)
    if (box[2] - box[0]) * (box[3] - box[1]) > MAX_LABEL_PIXELS:
        raise SceneError(f"label {text[:20]!r} is {(box[2] - box[0]) / oversample:.0f} dots wide, far wider "
                         f"than the scene's {nx}; shorten it or make it smaller")
    try:
        img = Image.new("L", (nx * oversample, ny * oversample), 0)
        draw = ImageDraw.Draw(img)
        tw, th = box[2] - box[0], box[3] - box[1]
        x = center[1] * oversample + oversample / 2 - tw / 2 - box[0]
        y = center[0] * oversample + oversample / 2 - th / 2 - box[1]
        draw.text((x, y), text, fill=255, font=font)
        small = img.resize((nx, ny), Image.Resampling.BOX)
    except Exception as exc:  # the font renderer's own limits, as one line
        raise SceneError(f"label {text[:20]!r}: cannot draw it ({error_text(exc)})") from None
    return np.asarray(small, dtype=float) / 255.0 > 0.5


def image_mask(path: str | Path, shape: tuple[int, int], center: tuple[float, float], width: float,
               invert: bool = False) -> np.ndarray:
    """A logo image as a boolean mask of ``shape`` dots (dark pixels are the logo).

    The logo is scaled to ``width`` dots (aspect kept), centred at ``center``
    (row, col) in dots; transparent pixels are background. ``invert`` makes
    light pixels the logo.
    """
    path = require_file(path, "logo")
    if not (math.isfinite(width) and width > 0):
        raise SceneError(f"logo width must be positive, got {width!r}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(path) as img:
                img.load()
                rgba = img.convert("RGBA")
    except Exception as exc:
        raise SceneError(f"logo {str(path)!r}: cannot decode ({error_text(exc)})") from None
    a = np.asarray(rgba, dtype=float) / 255.0
    lum = a[..., :3] @ np.array([0.299, 0.587, 0.114])
    ink = (lum > 0.5) if invert else (lum < 0.5)
    ink &= a[..., 3] > 0.5
    ih, iw = ink.shape
    out_w = max(1, int(round(width)))
    out_h = max(1, int(round(width * ih / iw)))
    if out_w > 2 * shape[1] or out_h > 2 * shape[0]:
        raise SceneError(f"logo {str(path)!r}: {out_w}x{out_h} dots is more than twice the scene's "
                         f"{shape[1]}x{shape[0]}; make it smaller")
    logo = Image.fromarray((ink * 255).astype(np.uint8)).resize((out_w, out_h), Image.Resampling.BOX)
    logo = np.asarray(logo, dtype=float) / 255.0 > 0.5
    mask = np.zeros(shape, dtype=bool)
    r0 = int(round(center[0] - (out_h - 1) / 2))
    c0 = int(round(center[1] - (out_w - 1) / 2))
    rs, cs = max(r0, 0), max(c0, 0)
    re, ce = min(r0 + out_h, shape[0]), min(c0 + out_w, shape[1])
    if rs >= re or cs >= ce:
        raise SceneError(f"logo {str(path)!r}: placed entirely outside the scene")
    mask[rs:re, cs:ce] = logo[rs - r0:re - r0, cs - c0:ce - c0]
    return mask
