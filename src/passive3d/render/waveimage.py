"""The wave estimator as :func:`passive3d.render.image` runs it: the display simulated in wave optics.

:func:`wave_image` renders the display of a design from the phases its SLMs
show (:func:`passive3d.wave.display_image`) and returns it as an
:class:`~passive3d.render.core.Image` on the same pixel grid and in the same
units as the geometric estimators, so the two compare pixel for pixel. It is
the physical judge of a design, not a default: ``estimator="auto"`` never
picks it.

What it takes: the display side of a :class:`Design`, a telecentric
:class:`OrthographicCamera` with a positive acceptance, a collimated or point
light; the ``optics`` of the request is not read (the light's path is the
wave simulator's). Anything else is refused with a one-line
:class:`ConfigError`. ``RenderRequest.wave`` carries the
:class:`passive3d.wave.WaveSettings` (None: their defaults).

The result's ``meta["wave"]`` holds the run's plan (window, samples per
cell, padding, band, memory) and its energy account (``energy``: outgoing,
the losses per cause, the round-off residual and the fraction through the
pupil, as fractions of the incident power), ``n_samples`` and ``phases``.
``lost`` and ``missed`` are zero arrays: the wave account is global, not per
ray. ``sampling`` is ``Sampling(1, 1)`` (one value per pixel; the light's
disc is sampled by ``WaveSettings.n_directions`` instead).
"""

from __future__ import annotations

from ..design.core import Design
from ..errors import ConfigError
from ..scene import Scene
from ..wave import WaveSettings, display_image
from .cameras import Camera, OrthographicCamera
from .core import Image, RenderRequest, default_grid
from .estimator import Sampling
from .lights import CollimatedLight, Light, PointLight

#: The sampling recorded on a wave image: one value per pixel.
WAVE_SAMPLING = Sampling(1, 1)


def check_wave_inputs(obj: Scene | Design, light: Light, camera: Camera, side: str) -> Design:
    """The design a wave image is made of, or a one-line :class:`ConfigError` saying why not.

    Parameters
    ----------
    obj : Scene or Design
    light : Light
    camera : Camera
    side : {"target", "display"}

    Returns
    -------
    Design

    Raises
    ------
    ConfigError
        The target side, a bare scene, a camera other than a telecentric one
        of positive acceptance, or an area light.
    """
    if side != "display":
        raise ConfigError(f"the wave estimator images the display only (side={side!r}); render the target "
                          "with a geometric estimator")
    if not isinstance(obj, Design):
        raise ConfigError(f"the wave estimator needs a Design, got {type(obj).__name__}")
    if not isinstance(camera, OrthographicCamera) or camera.acceptance <= 0.0:
        raise ConfigError("the wave estimator needs a telecentric camera (ortho:VX,VY,ACCEPTANCE with a "
                          f"positive acceptance), got {camera!r}")
    if not isinstance(light, (CollimatedLight, PointLight)):
        raise ConfigError(f"the wave estimator takes collimated and point lights, not {type(light).__name__}")
    return obj


def wave_image(obj: Scene | Design, light: Light, camera: Camera, req: RenderRequest) -> Image:
    """The wave-optics image of a design's display, as an estimator of :func:`passive3d.render.image`.

    Parameters
    ----------
    obj : Design
    light : CollimatedLight or PointLight
    camera : OrthographicCamera
        Positive acceptance; any focus depth.
    req : RenderRequest
        Reads ``side`` (must be ``"display"``), ``grid`` (None: the scene's
        dots), ``progress`` (``(done, total)`` over the coherent members, a direction
        or emitter per wavelength) and ``wave`` (WaveSettings or None).

    Returns
    -------
    Image
        ``optics="wave"``, ``values`` in the renderer's units on ``grid``,
        ``meta["wave"]`` the plan and the energy account (module docstring).

    Raises
    ------
    ConfigError
        Inputs the wave estimator does not take (:func:`check_wave_inputs`).
    passive3d.wave.WaveError
        A run the simulator refuses (sampling, padding, memory), one line with the fix.
    """
    design = check_wave_inputs(obj, light, camera, req.side)
    settings = req.wave if req.wave is not None else WaveSettings()
    if not isinstance(settings, WaveSettings):
        raise ConfigError(f"wave= takes a passive3d.wave.WaveSettings, got {type(settings).__name__}")
    wim = display_image(design, light, camera, grid=req.grid or default_grid(design), settings=settings,
                        progress=req.progress)
    return Image(sampling=WAVE_SAMPLING, **wim.image_fields())
