"""Encoding and export of both 1920x1080 SLM frames of the bunny-front design (target <= 0.2 s).

Baseline, measured in the same run: the numpy reference encoding path and
Pillow's general PNG encoder. Times are the best of several repeats on a
shared machine (other jobs may run on its cores).
"""

from __future__ import annotations

import io
import tempfile
import time
from pathlib import Path

from PIL import Image

from passive3d.design.basrelief import claim1
from passive3d.scene import gallery
from passive3d.slm import SlmSettings, encode_design, export_frames
from passive3d.slm import frames as frames_module

REPEATS = 5


def best(fn, repeats=REPEATS):
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return min(ts)


def main() -> None:
    scene, geom = gallery.load("bunny-front")
    design = claim1(scene, geom)
    settings = SlmSettings.from_design(design)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        encode_design(design, settings)  # compile the kernels once

        def fast():
            export_frames(encode_design(design, settings), out)

        def baseline():
            frames = encode_design(design, settings, fast=False)
            orig = frames_module.encode_png

            def pil_png(a, level=1, palette=None):
                buf = io.BytesIO()
                img = Image.fromarray(a)
                if palette is not None:
                    img = img.convert("P")
                    img.putpalette(palette.tobytes())
                img.save(buf, format="PNG")
                return buf.getvalue()

            frames_module.encode_png = pil_png
            try:
                export_frames(frames, out, threads=1)
            finally:
                frames_module.encode_png = orig

        t_enc = best(lambda: encode_design(design, settings))
        t_fast = best(fast)
        t_base = best(baseline, 3)
    print("bench_slm: both 1920x1080 frames (bunny-front, claim1), shared 2-core machine")
    print(f"  encode only (fused kernels)        {t_enc * 1e3:8.1f} ms")
    print(f"  encode + export (this code)        {t_fast * 1e3:8.1f} ms   target <= 200 ms")
    print(f"  baseline (numpy path + Pillow PNG) {t_base * 1e3:8.1f} ms")
    print(f"  speed-up over baseline             {t_base / t_fast:8.2f} x")


if __name__ == "__main__":
    main()
