"""Lights and cameras for the display simulator, and the sampling of a light's extent.

The simulator takes the renderer's lights and cameras (``CollimatedLight``,
``PointLight``, ``OrthographicCamera`` of :mod:`passive3d.render`) through the
packed parameter vectors their ``params()`` method returns, so this module
does not import the renderer:

* light ``[0, lx, ly, tan(Δa/2), 0, 0]``: collimated toward tangent ``l``;
* light ``[1, x, y, z, radius, 0]``: a small sphere at ``(x, y, z)``, z < 0;
* camera ``[0, vx, vy, tan(acceptance/2), 0, focus_depth]``: telecentric.

It also accepts its own :class:`Collimated`, :class:`Spherical` and
:class:`Telecentric`.

Partial coherence
-----------------
A light of finite extent is spatially incoherent: the image is the sum of the
intensities of its points' coherent images (Eq. 41 averages the coherent
reflectance over the source's directions). A collimated light of angular
radius ``r`` (tangent) is sampled by ``n`` plane waves whose direction tangents
``-l + ε`` fill the disc ``|ε| <= r`` on a sunflower (Vogel) spiral, each of
weight ``π r² / n`` (the disc's area in tangent space, the renderer's unit
radiance); or, with the camera reading each member at several directions
(:func:`spiral_clusters`), the spiral of ``n k`` directions grouped around
that of ``n``, each group's weight its share of the ``n k``. A point light of radius R at height H is sampled by ``n`` emitters
on the disc of radius R facing the display, each a spherical wave of weight
``π R² / (n H²)``: seen from the display the emitters fill the light's disc
of tangent radius R/H, as the collimated light's directions fill its disc.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .farfield import WaveError

#: kinds of the packed light and camera vectors (passive3d.render.lights / cameras)
KIND_COLLIMATED = 0
KIND_POINT = 1
KIND_ORTHOGRAPHIC = 0
GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))


@dataclass(frozen=True)
class Collimated:
    """A distant light toward tangent ``direction`` whose directions fill a disc of tangent ``radius``."""

    direction: tuple[float, float]
    radius: float

    @property
    def centre(self) -> tuple[float, float]:
        """The central incident tangent ``α_in = -l``."""
        return (-self.direction[0], -self.direction[1])


@dataclass(frozen=True)
class Spherical:
    """A small sphere of ``radius`` (m) at ``position`` (x, y, z), z < 0."""

    position: tuple[float, float, float]
    radius: float

    @property
    def height(self) -> float:
        """Distance of the sphere's centre in front of the display, ``-z`` (m)."""
        return -self.position[2]


@dataclass(frozen=True)
class Telecentric:
    """A telecentric camera: a pupil of tangent ``radius`` around ``direction``, focused at ``focus_depth``."""

    direction: tuple[float, float]
    radius: float
    focus_depth: float = 0.0


Source = Collimated | Spherical


def _params(obj, what: str) -> np.ndarray:
    if not hasattr(obj, "params"):
        raise WaveError(f"not a {what}: {obj!r}")
    p = np.asarray(obj.params(), dtype=np.float64)
    if p.shape != (6,) or not np.all(np.isfinite(p)):
        raise WaveError(f"{what} {obj!r} has no valid parameter vector")
    return p


def source_of(light) -> Source:
    """The simulator's description of ``light`` (see the module docstring)."""
    if isinstance(light, (Collimated, Spherical)):
        return light
    p = _params(light, "light")
    kind = int(p[0])
    if kind == KIND_COLLIMATED:
        return Collimated((float(p[1]), float(p[2])), float(p[3]))
    if kind == KIND_POINT:
        return Spherical((float(p[1]), float(p[2]), float(p[3])), float(p[4]))
    raise WaveError(f"the wave simulator takes collimated and point lights, not {type(light).__name__}; "
                    "render an area light with the geometric estimators")


def pupil_of(camera) -> Telecentric:
    """The simulator's description of ``camera`` (telecentric only)."""
    if isinstance(camera, Telecentric):
        return camera
    p = _params(camera, "camera")
    if int(p[0]) != KIND_ORTHOGRAPHIC:
        raise WaveError(f"the wave simulator images with a telecentric pupil; {type(camera).__name__} is "
                        "not one: use an OrthographicCamera")
    if not p[3] > 0:
        raise WaveError("the camera's acceptance must be positive for a wave image")
    return Telecentric((float(p[1]), float(p[2])), float(p[3]), float(p[5]))


def disc_samples(n: int, radius: float) -> np.ndarray:
    """``n`` points filling a disc of ``radius`` evenly (Vogel spiral), shape (n, 2).

    Point k sits at radius ``R sqrt((k + ½)/n)`` and angle ``k`` times the
    golden angle; each stands for an equal area ``π R²/n``.
    """
    if n < 1:
        raise WaveError(f"a light needs at least one sample, got {n}")
    k = np.arange(n)
    r = radius * np.sqrt((k + 0.5) / n)
    a = k * GOLDEN_ANGLE
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


def spiral_clusters(n: int, k: int, radius: float) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """The spiral of ``n k`` points (:func:`disc_samples`) grouped around the spiral of ``n``.

    Each of the ``n k`` points joins the nearest point of the ``n``-point
    spiral; a group's centre is the mean of its points and its weight its
    share of the disc (``π R²`` times its count over ``n k``).

    Parameters
    ----------
    n : int
        Groups (>= 1).
    k : int
        Points per group on average (>= 1).
    radius : float
        Disc radius R.

    Returns
    -------
    centres : ndarray, shape (n, 2)
    weights : ndarray, shape (n,)
        Sum ``π R²``.
    members : list of ndarray, shape (count, 2)
        Each group's points.
    """
    seeds = disc_samples(n, radius)
    fine = disc_samples(n * k, radius)
    near = np.argmin(((fine[:, None, :] - seeds[None, :, :]) ** 2).sum(axis=2), axis=1)
    members = [fine[near == i] for i in range(n)]
    keep = [i for i in range(n) if len(members[i])]
    members = [members[i] for i in keep]
    centres = np.array([m.mean(axis=0) for m in members])
    weights = np.array([math.pi * radius * radius * len(m) / (n * k) for m in members])
    return centres, weights, members


def line_samples(n: int, radius: float) -> np.ndarray:
    """``n`` tangents evenly filling ``[-radius, radius]`` along x (midpoints), shape (n, 2)."""
    if n < 1:
        raise WaveError(f"a light needs at least one sample, got {n}")
    t = radius * (2 * (np.arange(n) + 0.5) / n - 1)
    return np.stack([t, np.zeros(n)], axis=1)


def central_tangent(source: Source) -> tuple[float, float]:
    """The incident direction tangent at the optical axis (the carrier's direction)."""
    if isinstance(source, Collimated):
        return source.centre
    x, y, z = source.position
    return (-x / -z, -y / -z)


def angular_radius(source: Source) -> float:
    """The tangent radius of the light's disc of directions (``R/H`` for a point light)."""
    return source.radius if isinstance(source, Collimated) else source.radius / source.height


def incident_spread(source: Source, aperture: tuple[float, float]) -> float:
    """Largest departure (tangent) of an incident direction from the carrier's, over an aperture (W_y, W_x)."""
    r = angular_radius(source)
    if isinstance(source, Collimated):
        return r
    # the incident tangent (x_d - x)/H departs from its value at the axis by x_d/H
    return r + 0.5 * max(aperture) / source.height
