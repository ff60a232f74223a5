"""Figures of rendered images and lightfields (Figs. 9, 10, 11, 14d, 15, 16).

Every plotting function takes and returns ``(fig, ax)``; none calls ``plt.show()``.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..errors import ConfigError  # noqa: E402
from ..io import atomic_write_bytes  # noqa: E402
from ..lightfield import Lightfield  # noqa: E402
from ..render.image import Image  # noqa: E402


def suptitle(fig, text: str, fontsize: float = 10, **kw):
    """``fig.suptitle(text)`` wrapped to the figure's width (a narrow figure keeps its whole title).

    Parameters
    ----------
    fig : matplotlib Figure
    text : str
        Lines already broken (newlines) stay broken.
    fontsize : float
    **kw
        Passed to ``Figure.suptitle``.

    Returns
    -------
    matplotlib Text
    """
    width = max(int(fig.get_figwidth() * 72 / (0.55 * fontsize)), 20)
    return fig.suptitle("\n".join(textwrap.fill(t, width) for t in text.split("\n")), fontsize=fontsize, **kw)


def _mm_extent(im: Image):
    l, r, b, t = im.grid.extent
    return (l * 1e3, r * 1e3, b * 1e3, t * 1e3)


def plot_image(im: Image, fig=None, ax=None, vmax: float | None = None, title: str | None = None):
    """One rendered image in grey, axes in mm."""
    if ax is None:
        fig, ax = plt.subplots(figsize=(4, 3))
    ax.imshow(im.values, cmap="gray", vmin=0, vmax=vmax or max(float(im.values.max()), 1e-12),
              extent=_mm_extent(im), interpolation="nearest")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    if title:
        ax.set_title(title, fontsize=8)
    return fig, ax


#: ``gid`` of the lines that draw a scale bar (an annotation, not data: they need no legend entry).
SCALE_BAR = "scale-bar"


def scale_bar(ax, pitch: float, width_px: int, x0: float = 0.0, y0: float | None = None,
              height_px: int | None = None) -> None:
    """A white bar with its length in mm at the bottom left of an image drawn in pixel coordinates.

    Parameters
    ----------
    ax : matplotlib Axes
        Axes showing an image with one unit per pixel (``imshow`` without ``extent``).
    pitch : float
        Pixel size (m).
    width_px : int
        Width (pixels) of one tile of the image; the bar is a round length near a quarter of it.
    x0, y0 : float
        Bottom-left corner of the tile (pixels; ``y0`` defaults to the image's bottom row).
    height_px : int, optional
        Height of the tile (pixels; sets the bar's offset from the bottom).
    """
    span = 0.25 * width_px * pitch
    length = 10.0 ** np.floor(np.log10(span))
    for m in (5.0, 2.0):
        if m * length <= span:
            length *= m
            break
    n = length / pitch
    if y0 is None:
        y0 = ax.images[-1].get_array().shape[0] - 0.5 if ax.images else 0.0
    h = height_px or width_px
    x = x0 + 0.06 * width_px
    y = y0 - 0.06 * h
    ax.plot([x, x + n], [y, y], color="white", lw=2.5, solid_capstyle="butt", gid=SCALE_BAR)
    ax.plot([x, x + n], [y, y], color="black", lw=0.6, solid_capstyle="butt", gid=SCALE_BAR)
    ax.text(x + n / 2, y - 0.03 * h, f"{length * 1e3:g} mm", color="white", fontsize=6, ha="center",
            va="bottom", bbox={"facecolor": "black", "alpha": 0.4, "pad": 0.5, "lw": 0})


def plot_lighting_grid(targets: list[list[Image]], displays: list[list[Image]], lights: np.ndarray,
                       fig=None, ax=None, sampled: list[list[Image]] | None = None):
    """Target, optional SLM-sampled target, and display blocks over an n x n grid of lights (Fig. 15).

    One grey scale for every image (the brightest target pixel), with a colour bar and a scale bar.
    """
    n = len(targets)
    blocks = [targets] + ([sampled] if sampled is not None else []) + [displays]
    own = ax is None
    if ax is None:
        fig, ax = plt.subplots(figsize=(6 * len(blocks) + 1, 6))
    vmax = max(max(float(im.values.max()) for row in targets for im in row), 1e-12)
    rows = []
    for i in range(n):
        parts = []
        for k, blk in enumerate(blocks):
            b = np.concatenate([im.values for im in blk[i]], axis=1)
            if k:
                parts.append(np.full((b.shape[0], 4), np.nan))
            parts.append(b)
        rows.append(np.concatenate(parts, axis=1))
    mosaic = np.concatenate(rows, axis=0)
    shown = ax.imshow(mosaic, cmap="gray", vmin=0, vmax=vmax, interpolation="nearest")
    ax.set_axis_off()
    first = targets[0][0]
    h, w = first.values.shape
    scale_bar(ax, first.grid.pitch[1], w, 0.0, mosaic.shape[0] - 0.5, h)
    cb = fig.colorbar(shown, ax=ax, fraction=0.025, pad=0.01, shrink=0.8)
    cb.set_label("radiance / light's radiance", fontsize=8)
    lx = lights[..., 0]
    names = "target | SLM-sampled target | display" if sampled is not None else "target (left) vs display (right)"
    ax.set_title(f"{'Lighting grid: ' if own else ''}{names}: {n}x{n} light tangents in [{lx.min():.3g}, "
                 f"{lx.max():.3g}] (lx across, ly down each block), camera on axis", fontsize=9)
    return fig, ax


def plot_row(images: list[Image], labels: list[str], fig=None, ax=None, vmax=None, cbar: str | None = None):
    """A strip of images side by side (viewpoint sweep, light sweep), with a scale bar in mm.

    ``cbar``: the label of a colour bar beside the strip (none without it).
    """
    if ax is None:
        fig, ax = plt.subplots(figsize=(2.2 * len(images), 2.4))
    vmax = vmax or max(max(float(im.values.max()) for im in images), 1e-12)
    strip = np.concatenate([np.pad(im.values, ((0, 0), (0, 2)), constant_values=np.nan) for im in images],
                           axis=1)
    shown = ax.imshow(strip, cmap="gray", vmin=0, vmax=vmax, interpolation="nearest")
    h, w = images[0].values.shape
    for k, lab in enumerate(labels):
        ax.text(k * (w + 2) + 1, -1, lab, fontsize=7, va="bottom")
    scale_bar(ax, images[0].grid.pitch[1], w, 0.0, h - 0.5, h)
    ax.set_axis_off()
    if cbar:
        cb = fig.colorbar(shown, ax=ax, fraction=0.02, pad=0.01)
        cb.set_label(cbar, fontsize=7)
        cb.ax.tick_params(labelsize=6)
    return fig, ax


def anaglyph(left: Image, right: Image) -> np.ndarray:
    """Red/cyan fusion of two views (Figs. 9, 14d): left in red, right in green and blue."""
    m = max(float(left.values.max()), float(right.values.max()), 1e-12)
    rgb = np.zeros(left.values.shape + (3,))
    rgb[..., 0] = left.values / m
    rgb[..., 1] = right.values / m
    rgb[..., 2] = right.values / m
    return np.clip(rgb, 0, 1)


def _view_text(im: Image) -> str:
    v = getattr(im.camera, "direction", None)
    return f"view v = ({v[0]:+.4g}, {v[1]:+.4g})" if v is not None else "view"


def anaglyph_key(ax, left: Image, right: Image) -> None:
    """Legend of a red/cyan fusion: which view is red and which is cyan (their camera tangents)."""
    from matplotlib.patches import Patch

    ax.legend([Patch(color="red"), Patch(color="cyan"), Patch(color="white", ec="0.6")],
              [f"red: {_view_text(left)}", f"cyan: {_view_text(right)}", "white: both"],
              loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=3, fontsize=6, frameon=False,
              handlelength=1.2, columnspacing=0.8)


def plot_parallax(pairs: list[tuple[Image, Image]], labels: list[str], fig=None, ax=None):
    """Red/cyan fusions of the leftmost and rightmost views, one per row entry (target, display).

    Each panel's legend says which view is red and which cyan.
    """
    own = ax is None
    if ax is None:
        fig, ax = plt.subplots(1, len(pairs), figsize=(4.5 * len(pairs), 3.6))
    axes = np.atleast_1d(ax)
    for a, (l, r), lab in zip(axes, pairs, labels):
        a.imshow(anaglyph(l, r), extent=_mm_extent(l), interpolation="nearest")
        a.set_title(lab, fontsize=8)
        a.set_xlabel("x (mm)")
        a.set_ylabel("y (mm)")
        anaglyph_key(a, l, r)
    if own:
        suptitle(fig, "Parallax: the two extreme views fused, left view red, right view cyan", fontsize=10)
        fig.tight_layout()
    return fig, ax


def lightfield_overlay(target: Lightfield, display: Lightfield) -> np.ndarray:
    """RGB: target in green, display in red (Fig. 16); yellow where they agree."""
    m = max(float(np.percentile(target.values[target.values > 0], 99)) if np.any(target.values > 0) else 1.0,
            1e-12)
    rgb = np.zeros(target.values.shape + (3,))
    rgb[..., 0] = display.values / m
    rgb[..., 1] = target.values / m
    return np.clip(rgb, 0, 1)[::-1]


def overlay_key(ax) -> None:
    """Legend of :func:`lightfield_overlay`'s colours: target green, display red, yellow where both."""
    from matplotlib.patches import Patch

    ax.legend([Patch(color="lime"), Patch(color="red"), Patch(color="yellow")], ["target", "display", "both"],
              loc="upper right", fontsize=6, framealpha=0.7)


def plot_lightfield_overlay(target: Lightfield, display: Lightfield, fig=None, ax=None, title: str = "",
                            key: bool = True):
    """Target and display lightfields in one panel (:func:`lightfield_overlay`), x in mm; ``(fig, ax)``.

    ``key``: draw the colour key (:func:`overlay_key`).
    """
    if ax is None:
        fig, ax = plt.subplots(figsize=(4, 3))
    ax.imshow(lightfield_overlay(target, display), extent=target.extent, aspect="auto",
              interpolation="nearest")
    ax.set_xlabel("x_out (mm)")
    ax.set_ylabel("α_out (tangent)")
    ax.set_title(title, fontsize=8)
    if key:
        overlay_key(ax)
    return fig, ax


#: Each rendered pixel becomes UPSCALE x UPSCALE pixels of an animation frame.
UPSCALE = 3
#: Constant-quality setting of the MP4 encoder (libx264 CRF 10 of 0-51: visually lossless).
VIDEO_QUALITY = 8.0
NORMALISE = ("global", "each")
VIDEO_FORMATS = ("gif", "mp4")
#: What installs the MP4 encoder (imageio's FFMPEG plugin and its bundled ffmpeg).
VIDEO_EXTRA = "pip install 'passive3d[video]'"


def require_video(formats: tuple[str, ...] = VIDEO_FORMATS) -> None:
    """Check, before any rendering, that the encoders of ``formats`` are installed.

    Parameters
    ----------
    formats : tuple of str
        Animation formats to be written (:data:`VIDEO_FORMATS`).

    Raises
    ------
    ConfigError
        One line naming the extra to install, if ``"mp4"`` is asked for and
        imageio-ffmpeg is missing.
    """
    import importlib.util

    if "mp4" in formats and importlib.util.find_spec("imageio_ffmpeg") is None:
        raise ConfigError(f"MP4 output needs imageio-ffmpeg, which is not installed: {VIDEO_EXTRA}")


def animation_frames(frames: list[np.ndarray], normalise: str = "global", even: bool = False) -> np.ndarray:
    """Grey float frames -> uint8 RGB frames ``(n, h, w, 3)``, each pixel ``UPSCALE``-fold.

    ``normalise``: ``"global"`` (one scale for the whole sequence, Fig. 10)
    or ``"each"`` (every frame to its own maximum, Fig. 11). ``even`` pads the
    frames by repeating their last row/column to even sizes (yuv420p video).
    """
    if normalise not in NORMALISE:
        raise ConfigError(f"normalise must be one of {NORMALISE}, got {normalise!r}")
    if not frames:
        raise ConfigError("an animation needs at least one frame")
    if normalise == "each":
        frames = [f / max(float(f.max()), 1e-12) for f in frames]
    else:
        m = max(max(float(f.max()) for f in frames), 1e-12)
        frames = [f / m for f in frames]
    data = np.stack([np.repeat(np.repeat((np.clip(f, 0, 1) * 255).round().astype(np.uint8), UPSCALE, 0),
                               UPSCALE, 1) for f in frames])
    if even:
        h, w = data.shape[1:3]
        data = np.pad(data, ((0, 0), (0, h % 2), (0, w % 2)), mode="edge")
    return np.repeat(data[..., None], 3, axis=-1)


def save_gif(frames: list[np.ndarray], path: str | Path, fps: float = 6.0, normalise: str = "global") -> Path:
    """Write grey frames as a looping GIF atomically (see :func:`animation_frames`)."""
    import io

    import imageio.v3 as iio

    data = animation_frames(frames, normalise)
    buf = io.BytesIO()
    iio.imwrite(buf, data, extension=".gif", duration=1000.0 / fps, loop=0)
    atomic_write_bytes(Path(path), buf.getvalue())
    return Path(path)


def save_video(frames: list[np.ndarray], path: str | Path, fps: float = 6.0, normalise: str = "global") -> Path:
    """Write grey frames as an H.264 MP4 (libx264, yuv420p, even frame size) atomically.

    Encoded by ffmpeg (imageio's FFMPEG plugin) into a private temporary
    directory, then moved into place with
    :func:`passive3d.io.atomic_write_bytes`, so a failed encode never
    leaves a partial video at ``path``. Frames as in :func:`animation_frames`.
    """
    import tempfile

    import imageio.v2 as iio2

    require_video(("mp4",))
    data = animation_frames(frames, normalise, even=True)
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp) / "video.mp4"
        writer = iio2.get_writer(tmp_path, format="FFMPEG", mode="I", fps=float(fps), codec="libx264",
                                 pixelformat="yuv420p", quality=VIDEO_QUALITY, macro_block_size=2,
                                 ffmpeg_log_level="error")
        try:
            for frame in data:
                writer.append_data(frame)
        finally:
            writer.close()
        atomic_write_bytes(Path(path), tmp_path.read_bytes())
    return Path(path)


def save_animation(frames: list[np.ndarray], path: str | Path, fps: float = 6.0,
                   normalise: str = "global") -> Path:
    """:func:`save_gif` or :func:`save_video` by the suffix of ``path`` (``.gif`` / ``.mp4``)."""
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix not in VIDEO_FORMATS:
        raise ConfigError(f"animations are written as {VIDEO_FORMATS}, got {Path(path).name!r}")
    return (save_gif if suffix == "gif" else save_video)(frames, path, fps=fps, normalise=normalise)
