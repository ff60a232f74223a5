"""Geometric rendering of targets and displays: images and flatland lightfields.

Public API (stable)
-------------------
Lights (:mod:`.lights`), tangents toward the light, metres, z < 0 in front:
    ``CollimatedLight(direction=(lx, ly), angular_size=rad)``
    ``PointLight(position=(x, y, z), radius=m)``  (a small sphere, inverse-square)
    ``AreaLight(position=(x, y, z), radius=m)``   (a Lambertian disc facing the display)
Cameras (:mod:`.cameras`):
    ``OrthographicCamera(direction=(vx, vy), acceptance=rad, focus_depth=m)``
    ``PerspectiveCamera(position=(x, y, z), aperture_radius=m, focus_depth=m)``
Sampling (:mod:`.estimator`): ``Sampling(n_pos=4, n_dir=16)``; ``.with_seed(seed)``.

``image(scene_or_design, light, camera, side="display"|"target", optics="paraxial"|"exact",
sampling=None, grid=None, engine="numba"|"numpy", smooth=True, progress=None,
estimator="reference"|"hitplane"|"wave"|"auto", hit_sampling=None, cache=None, wave=None) -> Image``
    ``Image.values`` (radiance ratio, 1 = mirror sending the whole light to the camera),
    ``.grid`` (pixel grid on the focus plane), ``.lost`` / ``.missed`` (energy accounting),
    ``.seconds``, ``.meta`` (``"estimator"``, ``"estimator_reason"``; hit plane:
    ``"focus_emulated"``, ``"table_built_seconds"``, ``"subpixels"``).
    ``estimator="reference"`` (default): sampled positions x directions, any camera and optics.
    ``"hitplane"``: the integral over hit points (converged without a sampling;
    :mod:`.hitplane`, ``fast_image``, ``HitSampling``), telecentric cameras with paraxial
    optics, a focus other than z = 0 emulated by moving the grid by ``f v``
    (:mod:`.hitimage`). ``"auto"``: the one chosen by
    ``choose_estimator(obj, camera, optics, side) -> (name, reason)`` (:mod:`.policy`: the
    hit plane where it applies and is validated, else the reference at ``sampling``).
    ``"wave"``: the display in wave optics from its SLM phases (:mod:`.waveimage`, telecentric
    cameras, ``wave=passive3d.wave.WaveSettings(...)``; plan and energy in ``meta["wave"]``);
    never chosen by ``"auto"``.
    ``cache=HitCache()`` keeps the hit-plane tables across calls (per design, side, grid);
    ``HitCache(cover="range")`` builds one per design for every view of its angular range.
    New estimators register in ``image.ESTIMATORS``: ``(obj, light, camera, RenderRequest) -> Image``.
``pair(design, light, camera, **kw) -> (target Image, display Image)``
``trace(scene_or_design, camera, side=..., optics=..., sampling=..., grid=...) -> TracedBundle``
and ``shade(bundle, light) -> Image``: trace a camera's rays once, light them many times
(the same numbers as ``image``; for interactive use with a small sampling).
``layer_grid(design)``: a dot-pitch grid over the whole front layer; ``default_grid(obj)``: one
pixel per dot of the scene (:mod:`.core`, with ``Image``, ``SIDES`` and ``resolve``).
``lightfield(scene_or_design, alpha_in, side=..., optics=..., x_range=..., a_range=...,
bins=(n_x, n_alpha)) -> Lightfield`` (``values[α, x]``, ``x_edges``, ``a_edges``, ``lost``).

Conventions: a light at tangent ``l`` sends ``α_in = -l``; a camera at tangent
``v`` collects ``α_out`` near ``v``; a flat mirror lights the camera at ``v = -l``;
the half-vector is ``(v + l)/2`` (ERRATA 6). See docs/rendering.md.
"""

from ..lightfield import Lightfield
from .bundle import TracedBundle, shade, trace
from .cameras import OrthographicCamera, PerspectiveCamera
from .core import Image, default_grid, layer_grid
from .estimator import Sampling
from .hitimage import HitCache
from .hitplane import HitSampling, fast_image
from .image import image, pair
from .lightfield import lightfield
from .lights import AreaLight, CollimatedLight, PointLight
from .policy import choose_estimator

__all__ = [
    "AreaLight", "CollimatedLight", "HitCache", "HitSampling", "Image", "Lightfield", "OrthographicCamera",
    "PerspectiveCamera", "PointLight", "Sampling", "TracedBundle", "choose_estimator", "default_grid", "fast_image",
    "image", "layer_grid", "lightfield", "pair", "shade", "trace",
]
