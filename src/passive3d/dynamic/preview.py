"""The preview of a sequence: what a viewer sees of target and display under a moving light.

Each frame's design is rendered (target and display side by side, the
estimator chosen by :func:`passive3d.render.policy.choose_estimator`) under a
collimated light whose direction moves along a line over the sequence, seen
by a telecentric camera on the axis; the pictures are labelled (axes in mm,
one fixed colour scale, frame time and light direction in the title) and
encoded as an MP4 (imageio-ffmpeg, when installed) or a GIF (Pillow).
"""

from __future__ import annotations

import io
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from PIL import Image as PILImage

from ..design.core import Design
from ..pictures import mm_image, new_figure
from ..render import CollimatedLight, OrthographicCamera, image

#: Container formats of the preview.
PREVIEW_FORMATS = ("mp4", "gif")


def light_path(frames: int, sweep: float, axis: str = "x") -> list[tuple[float, float]]:
    """Directions (tangents) of the moving light: from ``-sweep`` to ``+sweep`` along ``axis``.

    Parameters
    ----------
    frames : int
        Number of frames.
    sweep : float
        Largest tangent of the light's direction.
    axis : {"x", "y"}
        Direction of travel.

    Returns
    -------
    list of (lx, ly)
    """
    ts = np.linspace(-sweep, sweep, frames) if frames > 1 else np.zeros(1)
    return [(float(t), 0.0) if axis == "x" else (0.0, float(t)) for t in ts]


def render_pair(design: Design, light: tuple[float, float], estimator: str = "auto") -> tuple[np.ndarray, np.ndarray, object]:
    """Target and display images of ``design`` under a collimated light from ``light``.

    Parameters
    ----------
    design : Design
        One frame's design.
    light : (lx, ly)
        Light direction (tangents).
    estimator : str
        Passed to :func:`passive3d.render.image`.

    Returns
    -------
    target, display : ndarray
        Radiance ratios on the design's default pixel grid.
    grid : Grid
        That grid (m).
    """
    lt = CollimatedLight(light)
    cam = OrthographicCamera((0.0, 0.0))
    tgt = image(design, lt, cam, side="target", estimator=estimator)
    dsp = image(design, lt, cam, side="display", estimator=estimator)
    return tgt.values, dsp.values, tgt.grid


def preview_frame(target: np.ndarray, display: np.ndarray, grid, title: str, vmax: float) -> np.ndarray:
    """One labelled preview picture as an RGB array (uint8, shape (h, w, 3)).

    Parameters
    ----------
    target, display : ndarray
        Radiance ratios (1 = mirror sending all the light to the camera).
    grid : Grid
        Their pixel grid (m).
    title : str
        Frame title (time, light).
    vmax : float
        Top of the colour scale, the same in every frame.

    Returns
    -------
    ndarray of uint8
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig, (a, b) = new_figure(2, height=3.0)
    mm_image(a, target, grid, "radiance ratio", "target", vmin=0.0, vmax=vmax)
    mm_image(b, display, grid, "radiance ratio", "display", vmin=0.0, vmax=vmax)
    fig.suptitle(title, fontsize=9)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    rgb = np.asarray(canvas.buffer_rgba())[..., :3].copy()
    h, w = rgb.shape[0] // 2 * 2, rgb.shape[1] // 2 * 2  # even sizes for H.264
    return rgb[:h, :w]


def encode_video(pictures: Sequence[np.ndarray], fps: float, fmt: str = "auto") -> tuple[bytes, str]:
    """Encode pictures as a video: ``(bytes, "mp4" or "gif")``.

    Parameters
    ----------
    pictures : sequence of ndarray (h, w, 3) uint8
        The frames, all of one size.
    fps : float
        Playback rate.
    fmt : {"auto", "mp4", "gif"}
        ``auto``: MP4 where imageio-ffmpeg is installed, else GIF.

    Returns
    -------
    data : bytes
    fmt : str
        The format written.
    """
    if fmt == "auto":
        try:
            import imageio_ffmpeg  # noqa: F401

            fmt = "mp4"
        except ImportError:
            fmt = "gif"
    if fmt == "mp4":
        import imageio.v2 as imageio

        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "preview.mp4"
            writer = imageio.get_writer(path, fps=fps, codec="libx264", quality=8, macro_block_size=2,
                                        ffmpeg_log_level="error")
            try:
                for pic in pictures:
                    writer.append_data(pic)
            finally:
                writer.close()
            return path.read_bytes(), "mp4"
    imgs = [PILImage.fromarray(p) for p in pictures]
    buf = io.BytesIO()
    imgs[0].save(buf, format="GIF", save_all=True, append_images=imgs[1:],
                 duration=max(20, int(round(1000 / fps))), loop=0)
    return buf.getvalue(), "gif"
