"""Partially coherent reflectance (Eq. 41) of a full 1920x1080 layer at three wavelengths (target <= 2 s).

The layer is the back layer of the bunny-front design (wrapped at 633 nm,
shown at 620, 633 and 646 nm), Δa = 1°. Baseline, measured in the same run:
numpy.fft (one thread) and scipy.ndimage's moving average. Best of several
repeats on a shared machine.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy import ndimage

from passive3d.design.basrelief import claim1
from passive3d.scene import gallery
from passive3d.slm import SlmSettings, encode_design
from passive3d.wave import modulation, partially_coherent_2d

WAVELENGTHS = (620e-9, 633e-9, 646e-9)
DELTA_A = math.radians(1.0)
REPEATS = 3


def best(fn, repeats=REPEATS):
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return min(ts)


def baseline(phase, pitch, lam0):
    out = []
    for lam in WAVELENGTHS:
        a = np.exp(1j * phase * (lam0 / lam))
        R = np.fft.fftshift(np.abs(np.fft.fft2(a)) ** 2)
        ny, nx = R.shape
        wx = max(1, int(round(DELTA_A / (lam / (nx * pitch)))))
        wy = max(1, int(round(DELTA_A / (lam / (ny * pitch)))))
        R = ndimage.uniform_filter1d(R, wx, axis=1, mode="wrap")
        R = ndimage.uniform_filter1d(R, wy, axis=0, mode="wrap")
        out.append(R / R.sum())
    return out


def ours(phase, pitch, lam0):
    return [partially_coherent_2d(modulation(phase, lam0, lam), (pitch, pitch), lam, DELTA_A)[2]
            for lam in WAVELENGTHS]


def main() -> None:
    scene, geom = gallery.load("bunny-front")
    design = claim1(scene, geom)
    settings = SlmSettings.from_design(design)
    back = encode_design(design, settings, ("back",))[0]
    phase = back.encoded.wrapped.astype(np.float64)
    pitch, lam0 = settings.pitch, settings.wavelength
    t_ours = best(lambda: ours(phase, pitch, lam0))
    t_base = best(lambda: baseline(phase, pitch, lam0))
    # both compute the same reflectance (up to the baseline's integer box width)
    a = ours(phase, pitch, lam0)[1]
    b = baseline(phase, pitch, lam0)[1]
    rel = np.abs(a / a.sum() - b).sum()
    print("bench_wave: partially coherent reflectance, 1920x1080 layer, 3 wavelengths, shared 2-core machine")
    print(f"  this code (scipy.fft workers, O(n) fractional box) {t_ours:7.3f} s   target <= 2 s")
    print(f"  baseline (numpy.fft, ndimage moving average)       {t_base:7.3f} s")
    print(f"  speed-up over baseline                             {t_base / t_ours:7.2f} x")
    print(f"  L1 difference of the normalised reflectances        {rel:7.2e} (integer vs fractional box)")


if __name__ == "__main__":
    main()
