"""Compile every numba kernel the command line uses once, on small inputs, into the on-disk cache.

numba compiles a kernel the first time it is called with a new set of
argument types and caches the machine code on disk (:mod:`passive3d.jit`);
the code depends on the types (float64 arrays of so many dimensions, their
layout), never on the sizes. So a 6 x 6 pixel image compiles exactly what a
full-size render needs, in a fraction of its time, and the first real run
afterwards loads its kernels instead of compiling them. :func:`warm_kernels`
runs each compiled path of the pipeline once that way: the Claim 1 and
refined (Algorithm 1) designs, both sides of the reference and hit-plane
estimators (paraxial), the SLM encoding and the wave display. ``make demo``
runs it (``passive3d warm``) before the demo; after an edit of any source
file the package's kernels are stale and the next run (or ``passive3d warm``)
compiles them again.

Every exercise is a pure computation whose result is dropped; nothing is
written but numba's cache.
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from .brdf import isotropic, mirror
from .design.basrelief import claim1
from .design.core import Design
from .design.refine import refined
from .geometry import DisplayGeometry
from .grid import Grid
from .progress import Progress, Steps
from .render import CollimatedLight, HitCache, OrthographicCamera, PointLight, Sampling, image
from .scene import Scene, gallery, make_scene
from .slm import SlmSettings, encode_design
from .wave import WaveSettings, display_image

__all__ = ["EXERCISES", "warm_kernels"]

#: Pixels per axis of the warm-up images (sizes do not change the compiled code).
PIXELS = 6


def _small_geometry() -> DisplayGeometry:
    """A 160 x 160 SLM of 50 um cells at D = 20 mm (the tests' small display)."""
    return DisplayGeometry(layer_distance=20e-3, slm_shape=(160, 160), slm_pitch=50e-6, angular_range=0.1,
                           slope_bound_override=0.3)


def _small_step() -> Scene:
    """A two-depth step (12 | 18 mm) of 80 x 80 samples: real depth, for Algorithm 1."""
    grid = Grid.centered((80, 80), 0.1e-3)
    X, _ = grid.mesh()
    t = np.clip((X + 0.3e-3) / 0.6e-3, 0, 1)
    return make_scene("step", 12e-3 + 6e-3 * t * t * (3 - 2 * t), grid, None, (isotropic(0.05),), 0.2e-3)


def _small_grid(design: Design) -> Grid:
    """``PIXELS`` x ``PIXELS`` pixels at the centre of the scene's dot grid."""
    g = design.scene.dot_grid
    return Grid.centered((PIXELS, PIXELS), g.pitch)


def _bunny() -> Design:
    scene, geom = gallery.load("bunny-behind")
    return claim1(scene, geom)


def _renders(design: Design) -> None:
    light, camera = CollimatedLight((0.004, 0.0)), OrthographicCamera((-0.004, 0.0))
    grid = _small_grid(design)
    for side in ("target", "display"):
        image(design, light, camera, side=side, grid=grid, sampling=Sampling(1, 2), estimator="reference")
        cache = HitCache()
        # a second light under the same camera: the display's gather over the kept camera weights
        for lit in (light, CollimatedLight((0.006, 0.002))):
            image(design, lit, camera, side=side, grid=grid, estimator="hitplane", cache=cache)


def _slm(design: Design) -> None:
    g = design.geometry
    encode_design(design, SlmSettings(wavelength=g.wavelength, pitch=g.slm_pitch, phase_range=g.phase_range,
                                      shape=g.slm_shape))


def _refined() -> None:
    refined(_small_step(), _small_geometry(), front_shape=(20, 20), iterations=1)


def _wave() -> None:
    geom = DisplayGeometry(layer_distance=10e-3, slm_shape=(64, 64), slm_pitch=8e-6, angular_range=0.04)
    grid = Grid.centered((40, 40), 8e-6)
    scene = make_scene("plane", np.full(grid.shape, 9e-3), grid, None, (mirror(),), 40e-6)
    design = claim1(scene, geom)
    # a collimated light's plane waves one by one (this small window's frequency step is coarse), the
    # same snapped to the window's frequency grid (shifted spectra, as in every full-size collimated
    # run; periodic windows always snap) and a point light
    sun, camera = CollimatedLight((0.004, 0.0)), OrthographicCamera((-0.004, 0.0))
    runs = ((sun, WaveSettings(n_directions=1)), (sun, WaveSettings(n_directions=1, boundary="periodic")),
            (PointLight((0.0, 0.0, -50e-3), 1e-3), WaveSettings(n_directions=1)))
    for light, settings in runs:
        display_image(design, light, camera, settings=settings)


#: What :func:`warm_kernels` runs: name -> exercise (a design, when it takes one, is the bunny's).
EXERCISES: dict[str, Callable[..., None]] = {
    "renders (reference and hit-plane, both sides)": _renders,
    "SLM frames": _slm,
    "refined design (Algorithm 1)": _refined,
    "wave display": _wave,
}


def warm_kernels(progress: Progress | None = None) -> dict[str, float]:
    """Run every exercise of :data:`EXERCISES` once, so their kernels are compiled and cached on disk.

    Parameters
    ----------
    progress : callable(done, total), optional
        Told the exercises done, the Claim 1 design first (:mod:`passive3d.progress`).

    Returns
    -------
    dict
        Exercise name -> wall seconds it took (compiling, or loading from the cache).
    """
    steps = Steps(progress, len(EXERCISES) + 1)
    seconds = {}
    t0 = time.perf_counter()
    design = _bunny()
    seconds["Claim 1 design"] = time.perf_counter() - t0
    steps.advance()
    for name, run in EXERCISES.items():
        t0 = time.perf_counter()
        run(design) if run in (_renders, _slm) else run()
        seconds[name] = time.perf_counter() - t0
        steps.advance()
    return seconds
