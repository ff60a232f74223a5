"""MP4 export of the renderer's animations: frames, sizes and brightness survive the encoder."""

from __future__ import annotations

import imageio.v2 as iio2
import numpy as np
import pytest

from passive3d.design.basrelief import claim1
from passive3d.errors import ConfigError
from passive3d.experiments.context import Context
from passive3d.experiments.lighting import point_source
from passive3d.render import Sampling
from passive3d.scene.gallery import load
from passive3d.viz.presenters.lighting import write_point_source
from passive3d.viz.render_figures import UPSCALE, save_animation, save_gif, save_video

#: libx264 at CRF 10 and the limited-range yuv420p round trip: grey levels
#: come back within a few of 255 away from edges (quantisation of the DCT
#: coefficients and of the 16-235 luma range, ~1-2 levels each).
FLAT_LEVEL_TOL = 4.0
#: Whole frames against the lossless GIF of the same frames: sharp edges
#: ring and chroma is subsampled 2x2, which costs a few levels on the
#: edge pixels only; the mean absolute difference stays below this.
FRAME_MEAN_TOL = 3.0
#: Pixels this far (in video pixels) from a bright/dark edge count as flat.
EDGE_MARGIN = 2


def decode(path) -> np.ndarray:
    reader = iio2.get_reader(path, format="FFMPEG")
    try:
        return np.stack([np.asarray(f, dtype=float) for f in reader])
    finally:
        reader.close()


def checker_frames(n: int = 8, shape=(7, 9)) -> list[np.ndarray]:
    """Frame k: left half bright / right half dark for even k, swapped for odd k; last frame mid grey."""
    frames = []
    for k in range(n):
        f = np.zeros(shape)
        half = shape[1] // 2
        if k % 2 == 0:
            f[:, :half] = 1.0
        else:
            f[:, half + 1:] = 1.0
        frames.append(f)
    frames[-1] = np.full(shape, 0.5)
    return frames


def test_mp4_keeps_frame_count_even_size_and_bright_dark_pattern(tmp_path):
    frames = checker_frames()
    path = save_video(frames, tmp_path / "pattern.mp4", fps=6)
    video = decode(path)
    h, w = frames[0].shape
    # yuv420p needs even sizes: 7x9 dots -> 21x27 -> padded to 22x28
    assert video.shape == (len(frames), h * UPSCALE + (h * UPSCALE) % 2, w * UPSCALE + (w * UPSCALE) % 2, 3)
    half = (w // 2) * UPSCALE
    left = slice(0, half - EDGE_MARGIN)
    right = slice(half + UPSCALE + EDGE_MARGIN, w * UPSCALE)
    for k, v in enumerate(video[:-1]):
        lit, dark = (left, right) if k % 2 == 0 else (right, left)
        assert abs(v[:, lit].mean() - 255) < FLAT_LEVEL_TOL, k
        assert abs(v[:, dark].mean() - 0) < FLAT_LEVEL_TOL, k
    assert abs(video[-1].mean() - 127.5) < FLAT_LEVEL_TOL  # 0.5 of the global maximum


def test_mp4_frames_match_the_gif_of_the_same_frames(tmp_path):
    """Both animations come from the same uint8 frames: the MP4 is the GIF up to compression."""
    ramp = np.add.outer(np.linspace(0, 0.5, 6), np.linspace(0, 0.5, 10))
    frames = [ramp * (k + 1) for k in range(4)]  # brighter step by step, one global scale
    gif = np.stack([np.asarray(f, dtype=float)[..., :3] for f in iio2.mimread(save_gif(frames, tmp_path / "a.gif"))])
    mp4 = decode(save_video(frames, tmp_path / "a.mp4"))
    assert mp4.shape[0] == gif.shape[0] == len(frames)
    assert np.mean(np.abs(mp4[:, :gif.shape[1], :gif.shape[2]] - gif)) < FRAME_MEAN_TOL
    # per-frame brightness (the global normalisation) survives to within the flat-level tolerance
    assert np.all(np.abs(mp4.mean(axis=(1, 2, 3)) - gif.mean(axis=(1, 2, 3))) < FLAT_LEVEL_TOL)


def test_failed_write_leaves_the_old_file_and_bad_requests_are_refused(tmp_path):
    path = save_video(checker_frames(), tmp_path / "keep.mp4")
    before = path.read_bytes()
    with pytest.raises(ConfigError):
        save_video([], path)
    with pytest.raises(ConfigError):
        save_video(checker_frames(), path, normalise="loud")
    assert path.read_bytes() == before
    with pytest.raises(ConfigError):
        save_animation(checker_frames(), tmp_path / "x.avi")
    assert not (tmp_path / "x.avi").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.mp4"]  # no temporary files left


def test_point_source_animation_is_written_as_mp4_and_gif(tmp_path):
    """The Fig. 11 writer (``passive3d figure point-source``) writes both; the MP4 holds the same per-frame-normalised frames.

    (A GIF writer merges identical consecutive frames into one longer frame,
    so the frames here must differ: the bunny's highlights move with height.)
    """
    scene, geom = load("bunny-behind")
    design = claim1(scene, geom)
    res = point_source(design, Context.reference(Sampling(1, 2)), heights=(5e-3, 20e-3, 80e-3))
    write_point_source(res, tmp_path)
    gif = np.stack([np.asarray(f, dtype=float)[..., :3] for f in iio2.mimread(tmp_path / "point-source.gif")])
    mp4 = decode(tmp_path / "point-source.mp4")
    assert mp4.shape[0] == gif.shape[0] == 3
    assert mp4.shape[1] % 2 == 0 and mp4.shape[2] % 2 == 0
    assert np.mean(np.abs(mp4[:, :gif.shape[1], :gif.shape[2]] - gif)) < FRAME_MEAN_TOL
    # every frame is normalised to its own maximum ("each"): each has a full-white pixel
    assert np.all(mp4.reshape(3, -1).max(axis=1) > 255 - FLAT_LEVEL_TOL)
