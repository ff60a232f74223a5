"""Images of the target or of the display under one light and one camera.

:func:`image` is the entry point and the one place that picks a pixel
estimator: :data:`ESTIMATORS` maps each name to a function
``(obj, light, camera, RenderRequest) -> Image``, and ``estimator="auto"``
asks :func:`passive3d.render.policy.choose_estimator`. A new estimator is
one more entry in that table (and, if ``auto`` should pick it, one more
case in the rule).

The sampled reference (:func:`reference_image`) is defined here: the
paraxial path runs compiled kernels (:mod:`passive3d.render.kernels`);
``engine="numpy"`` runs the same trace with the foundation's vectorised
functions, and ``optics="exact"`` uses :mod:`passive3d.optics.exact`
(vectorised).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from ..design.core import Design
from ..errors import ConfigError
from ..grid import Grid
from ..gridkernels import pack_grid
from ..progress import Steps
from ..scene import Scene
from ..wave import WaveSettings
from . import kernels
from .cameras import Camera, camera_params
from .core import ENGINES, OPTICS, SIDES, Image, RenderRequest, backward_tracer, default_grid, layer_grid, resolve
from .estimator import Sampling, render_numpy
from .hitimage import HitCache, hitplane_image
from .hitplane import HitSampling
from .lights import Light, light_params
from .policy import REASON_REQUESTED, choose_estimator
from .surfaces import display_arrays, target_arrays
from .waveimage import wave_image

__all__ = ["ENGINES", "ESTIMATORS", "OPTICS", "SIDES", "Image", "backward_tracer", "default_grid", "image",
           "layer_grid", "pair", "reference_image"]

#: Bands of rows a compiled render is split into when a progress callback is given.
PROGRESS_BANDS = 20


def reference_image(obj: Scene | Design, light: Light, camera: Camera, req: RenderRequest) -> Image:
    """The sampled reference: positions x camera directions per pixel (any camera, either optics).

    Parameters
    ----------
    obj, light, camera
        As :func:`image`.
    req : RenderRequest
        Reads ``side``, ``optics``, ``sampling``, ``grid``, ``engine``,
        ``smooth`` and ``progress``.

    Returns
    -------
    Image
    """
    sampling = req.sampling or Sampling()
    grid = req.grid or default_grid(obj)
    side, optics, progress = req.side, req.optics, req.progress
    scene, design = resolve(obj, side)
    if req.engine not in ENGINES:
        raise ConfigError(f"engine must be one of {ENGINES}, got {req.engine!r}")
    if optics not in OPTICS:
        raise ConfigError(f"optics must be one of {OPTICS}, got {optics!r}")
    lp = light_params(light)
    cp = camera_params(camera)
    t0 = time.perf_counter()
    if req.engine == "numba" and optics == "paraxial":
        val = np.zeros(grid.shape)
        lost = np.zeros(grid.shape)
        miss = np.zeros(grid.shape)
        u, v, a, b = sampling.cell_centres()
        args = display_arrays(design).args() if side == "display" else target_arrays(scene).args()
        kernel = kernels.render_display if side == "display" else kernels.render_target
        # one call for the whole image, or bands of rows when someone watches the progress
        step = grid.ny if progress is None else max(1, -(-grid.ny // PROGRESS_BANDS))
        rows = Steps(progress, grid.ny)
        for r0 in range(0, grid.ny, step):
            r1 = min(r0 + step, grid.ny)
            pg = pack_grid(Grid((r1 - r0, grid.nx), grid.pitch, (grid.origin[0] + r0 * grid.pitch[0], grid.origin[1])))
            kernel(pg, u, v, a, b, cp, lp, *args, req.smooth, val[r0:r1], lost[r0:r1], miss[r0:r1])
            rows.advance(r1 - r0)
    else:
        tr = backward_tracer(obj, side, optics)
        val, lost, miss = render_numpy(tr, grid, lp, cp, sampling, smooth=req.smooth, progress=progress)
    return Image(val, grid, lost, miss, side, optics, light, camera, sampling,
                 time.perf_counter() - t0)


#: The pixel estimators by name, each ``(obj, light, camera, RenderRequest) -> Image``: the
#: sampled reference, the hit-plane estimator (:mod:`passive3d.render.hitimage`) and the
#: display in wave optics (:mod:`passive3d.render.waveimage`; never picked by ``"auto"``).
ESTIMATORS: dict[str, Callable[..., Image]] = {"reference": reference_image, "hitplane": hitplane_image,
                                               "wave": wave_image}
#: What ``image(..., estimator=)`` accepts: an estimator's name, or ``"auto"`` for the policy's choice.
ESTIMATOR_CHOICES = ("auto", *ESTIMATORS)


def image(obj: Scene | Design, light: Light, camera: Camera, *, side: str = "display",
          optics: str = "paraxial", sampling: Sampling | None = None, grid: Grid | None = None,
          engine: str = "numba", smooth: bool = True, progress=None, estimator: str = "reference",
          hit_sampling: HitSampling | None = None, cache: HitCache | None = None,
          wave: WaveSettings | None = None) -> Image:
    """Render the target or the display of ``obj`` as seen by ``camera`` under ``light``.

    Parameters
    ----------
    obj : Scene or Design
        A design (either side) or a bare scene (target only).
    light, camera
        From :mod:`passive3d.render.lights` / :mod:`passive3d.render.cameras`.
    side : {"display", "target"}
    optics : {"paraxial", "exact"}
        Exact optics always run on the numpy engine.
    sampling : Sampling
        The reference's samples per pixel (default 4x4 positions x 16x16 directions).
    grid : Grid
        Pixel grid on the focus plane; default one pixel per dot of the scene.
    engine : {"numba", "numpy"}
    smooth : bool
        Footprint-smoothed light test (default) or plain hit counting (reference).
    progress : callable(done, total), optional
        Told the pixel rows finished of ``grid.ny`` (the wave estimator: the
        coherent members propagated, ``passive3d.wave.n_members`` in all;
        :mod:`passive3d.progress`).
    estimator : {"reference", "hitplane", "wave", "auto"}
        ``"reference"``: the sampled estimator (any camera and optics).
        ``"hitplane"``: the converged hit-plane estimator (paraxial optics, an
        :class:`OrthographicCamera` with a positive acceptance; a focus
        other than z = 0 is emulated by moving the grid by ``f v``, see
        :mod:`passive3d.render.hitimage`). ``"auto"``: the one chosen by
        :func:`passive3d.render.policy.choose_estimator` (never ``"wave"``).
        ``"wave"``: the display simulated in wave optics from its SLM phases
        (:mod:`passive3d.render.waveimage`; the display side, a telecentric
        camera of positive acceptance, a collimated or point light; ``optics``
        is not read); its plan and energy account in ``meta["wave"]``.
    hit_sampling : HitSampling, optional
        Hit samples per dot of the hit-plane estimator.
    cache : HitCache, optional
        Where the hit-plane estimator keeps its tables across calls (None:
        one table built for this image alone).
    wave : WaveSettings, optional
        The wave estimator's settings (directions, phases, wavelengths, SLM
        realism; :class:`passive3d.wave.WaveSettings`, default its defaults).

    Returns
    -------
    Image
        With ``meta["estimator"]`` (the estimator used) and
        ``meta["estimator_reason"]`` (``"requested"``, or the policy's reason).
    """
    if estimator not in ESTIMATOR_CHOICES:
        raise ConfigError(f"estimator must be one of {ESTIMATOR_CHOICES}, got {estimator!r}")
    if estimator == "auto":
        name, reason = choose_estimator(obj, camera, optics, side)
    else:
        name, reason = estimator, REASON_REQUESTED
    req = RenderRequest(side, optics, sampling, grid, engine, smooth, progress, hit_sampling, cache, wave)
    im = ESTIMATORS[name](obj, light, camera, req)
    return replace(im, meta={**im.meta, "estimator": name, "estimator_reason": reason})


def pair(design: Design, light: Light, camera: Camera, **kw) -> tuple[Image, Image]:
    """``(target, display)`` images of a design under the same light and camera.

    Parameters
    ----------
    design : Design
    light, camera
        As :func:`image`.
    **kw
        Passed to :func:`image`.

    Returns
    -------
    (Image, Image)
    """
    return (image(design, light, camera, side="target", **kw),
            image(design, light, camera, side="display", **kw))
