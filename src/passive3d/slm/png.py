"""A small, fast PNG writer for 8-bit grey and RGB frames.

SLM frames are large (1920x1080) and smooth; the PNG "Sub" row filter
(each byte minus the byte one pixel to its left, mod 256) followed by fast
zlib compression writes them faster and smaller than Pillow's encoder
(numbers below). Palette images (the Nyquist map) are written unfiltered,
as the PNG specification advises and Pillow does. The output is a standard
PNG (any reader decodes it to the same bytes).
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

# Kept over Pillow's PNG encoder (Pillow is a dependency already, for BMP; imageio's PNG writer is
# Pillow underneath), for speed and size, measured in one run of benchmarks/bench_handwritten.py
# (CPU time, shared 2-core machine): a 1920x1080 grey SLM frame takes 38-42 ms and 1393 kB here
# against 62-63 ms / 1665 kB for Pillow at compress_level=1 and 80-81 ms / 1827 kB at its
# default; a 640x480 RGB viewer image 16-18 ms / 608 kB against 31 ms / 786 kB. The Nyquist map
# (palette indices) was the exception while it was Sub-filtered (43-46 ms / 1447 kB against
# Pillow's unfiltered 39-41 ms / 1233 kB); unfiltered here too, it takes 42 ms / 1235 kB against
# Pillow's 45 ms / 1233 kB in the same run.
_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_SUB = 1  # PNG filter type "Sub"
_NONE = 0  # PNG filter type "None"


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def encode_png(image: np.ndarray, level: int = 1, palette: np.ndarray | None = None,
               text: dict[str, str] | None = None) -> bytes:
    """PNG bytes of a uint8 image of shape (h, w) (grey) or (h, w, 3) (RGB).

    With ``palette`` (uint8, shape (n, 3), n <= 256) a (h, w) image holds
    palette indices. ``text`` adds ``tEXt`` chunks (keyword -> Latin-1 text,
    e.g. ``{"Description": ...}``: the legend of a map whose pixels are data).

    Parameters
    ----------
    image : ndarray of uint8
        Row 0 is the top row of the picture.
    level : int
        zlib compression level (0-9).
    palette : ndarray of uint8, shape (n, 3), optional
    text : dict of str to str, optional

    Returns
    -------
    bytes
    """
    a = np.asarray(image)
    if a.dtype != np.uint8 or a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] != 3):
        raise ValueError(f"encode_png needs uint8 (h, w) or (h, w, 3), got {a.dtype} {a.shape}")
    h, w = a.shape[:2]
    bpp = 1 if a.ndim == 2 else 3
    flat = a.reshape(h, w * bpp)
    rows = np.empty((h, w * bpp + 1), dtype=np.uint8)
    if palette is None:
        rows[:, 0] = _SUB
        rows[:, 1:1 + bpp] = flat[:, :bpp]
        np.subtract(flat[:, bpp:], flat[:, :-bpp], out=rows[:, 1 + bpp:])  # wraps mod 256 (uint8)
    else:  # indices are labels, not intensities: differences of them do not compress (the PNG spec's advice)
        rows[:, 0] = _NONE
        rows[:, 1:] = flat
    colour_type = 0 if bpp == 1 else 2
    extra = b""
    if palette is not None:
        pal = np.asarray(palette)
        if bpp != 1 or pal.dtype != np.uint8 or pal.ndim != 2 or pal.shape[1] != 3 or not 1 <= len(pal) <= 256:
            raise ValueError("a palette is uint8 (n <= 256, 3) for a (h, w) index image")
        colour_type = 3
        extra = _chunk(b"PLTE", pal.tobytes())
    ihdr = struct.pack(">IIBBBBB", w, h, 8, colour_type, 0, 0, 0)
    for key, value in (text or {}).items():
        if not 1 <= len(key) <= 79:
            raise ValueError(f"a PNG text keyword has 1-79 characters, got {key!r}")
        extra += _chunk(b"tEXt", key.encode("latin-1") + b"\0" + value.encode("latin-1"))
    return (_SIGNATURE + _chunk(b"IHDR", ihdr) + extra
            + _chunk(b"IDAT", zlib.compress(rows.tobytes(), level)) + _chunk(b"IEND", b""))
