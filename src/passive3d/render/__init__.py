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
sampling=None, grid=None, engine="numba"|"numpy") -> Image``
    ``Image.values`` (radiance ratio, 1 = mirror sending the whole light to the camera),
    ``.grid`` (pixel grid on the focus plane), ``.lost`` / ``.missed`` (energy accounting),
    ``.seconds``.
    ``estimator="reference"`` (default, sampled positions x directions) or ``"hitplane"``
    (integral over hit points, converged without a sampling; telecentric cameras focused on
    z = 0, paraxial: :mod:`.hitplane`, ``fast_image``, ``HitSampling``).
``pair(design, light, camera, **kw) -> (target Image, display Image)``
``trace(scene_or_design, camera, side=..., optics=..., sampling=..., grid=...) -> TracedBundle``
and ``shade(bundle, light) -> Image``: trace a camera's rays once, light them many times
(the same numbers as ``image``; for interactive use with a small sampling).
``layer_grid(design)``: a dot-pitch grid over the whole front layer.
``lightfield(scene_or_design, alpha_in, side=..., optics=..., x_range=..., a_range=...,
bins=(n_x, n_alpha)) -> Lightfield`` (``values[α, x]``, ``x_edges``, ``a_edges``, ``lost``).

Conventions: a light at tangent ``l`` sends ``α_in = -l``; a camera at tangent
``v`` collects ``α_out`` near ``v``; a flat mirror lights the camera at ``v = -l``;
the half-vector is ``(v + l)/2`` (ERRATA 6). See docs/rendering.md.
"""

from .bundle import TracedBundle, shade, trace
from .cameras import OrthographicCamera, PerspectiveCamera
from .estimator import Sampling
from .hitplane import HitSampling, fast_image
from .image import Image, image, layer_grid, pair
from ..lightfield import Lightfield
from .lightfield import lightfield
from .lights import AreaLight, CollimatedLight, PointLight

__all__ = [
    "AreaLight", "CollimatedLight", "HitSampling", "Image", "Lightfield", "OrthographicCamera", "PerspectiveCamera",
    "PointLight", "Sampling", "TracedBundle", "fast_image", "image", "layer_grid", "lightfield", "pair", "shade", "trace",
]
