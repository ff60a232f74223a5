"""Light sources for rendering: collimated, point (small sphere) and area (disc).

Directions are given as *direction tangents toward the light* ``l = (lx, ly)``:
a light at tangent ``l`` sends rays with paraxial incidence ``α_in = -l``
(DESIGN.md conventions; a flat mirror then lights a camera at ``v = -l``).
Positions are in metres; the viewer side is ``z < 0``.

Each light is tested against an *exit ray* found by tracing backwards from
the camera: a point ``E`` on the plane z = 0 and a unit direction ``w``
(``w_z < 0``) pointing toward the light side. :func:`light_params` packs a
light into a float array that the estimator kernels read:

``[kind, a, b, c, d, e]``

* :data:`LIGHT_COLLIMATED`: ``a, b`` = tangent ``l``, ``c`` = tan(Δa/2).
* :data:`LIGHT_POINT` (sphere): ``a, b, c`` = centre ``(x, y, z)``, ``d`` = radius.
* :data:`LIGHT_AREA` (disc facing the display): ``a, b, c`` = centre, ``d`` = radius.

Everything that depends on the kind lives here: the light classes and
their :meth:`params`, the vectorised reference :func:`evaluate_light`, its
compiled per-ray twin :func:`light_eval`, and the collimated light's
square-root-free frame for the hit-plane estimator (:func:`light_frame`,
:func:`light_eval_framed`). A new light type is a class, a kind constant
and a branch in each of the two evaluations.

Radiometry. A collimated light has unit radiance over its angular disc
measured in tangent space (the paraxial model: uniform irradiance on the
display, no foreshortening, as in the paper's Sec. 3.2). Point and area
sources have unit radiance in physical units: each ray carries the factor
``cos^4 θ`` (θ toward the source's centre) that converts a tangent-space area into a projected solid angle
(``dΩ cos θ = cos^4 θ d^2(tan)``), so irradiance follows the inverse-square
law with the cosine of incidence.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from ..errors import ConfigError
from ..jit import KERNEL_OPTIONS

#: Default angular size of a collimated light (rad): an LED at the focus of a
#: lens subtends 0.5-1 deg in the prototype (Sec. 5.2).
DEFAULT_ANGULAR_SIZE = math.radians(1.0)

#: Light kinds: ``params()[0]`` of each light class.
LIGHT_COLLIMATED = 0
LIGHT_POINT = 1
LIGHT_AREA = 2


def _finite(name: str, *values: float) -> None:
    """Raise :class:`ConfigError` unless every value is a finite number."""
    for v in values:
        if not (isinstance(v, (int, float)) and math.isfinite(v)):
            raise ConfigError(f"light {name} must be finite, got {v!r}")


def _front_position(light, what: str) -> None:
    """Store ``light.position`` as three floats; :class:`ConfigError` unless it is finite and at z < 0."""
    object.__setattr__(light, "position", tuple(float(v) for v in light.position))
    _finite("position", *light.position)
    if len(light.position) != 3 or light.position[2] >= 0:
        raise ConfigError(f"{what} must sit in front of the display (z < 0), got {light.position}")


@dataclass(frozen=True)
class CollimatedLight:
    """A distant light toward tangent ``direction`` with full angular size ``angular_size`` (rad).

    Rays arrive with ``α_in = -direction + ε``, ``|ε| <= tan(angular_size / 2)``.

    Parameters
    ----------
    direction : (lx, ly)
        Tangent toward the light's centre.
    angular_size : float
        Full angle the light subtends (rad), in (0, π/2).
    """

    direction: tuple[float, float] = (0.0, 0.0)
    angular_size: float = DEFAULT_ANGULAR_SIZE

    def __post_init__(self) -> None:
        object.__setattr__(self, "direction", (float(self.direction[0]), float(self.direction[1])))
        _finite("direction", *self.direction)
        if not (math.isfinite(self.angular_size) and 0 < self.angular_size < math.pi / 2):
            raise ConfigError(f"light angular size must be in (0, 90) deg, got {self.angular_size!r} rad")

    @property
    def radius(self) -> float:
        """Radius of the light's disc of directions, as a gnomonic tangent."""
        return math.tan(self.angular_size / 2)

    def params(self) -> np.ndarray:
        """The packed ``[kind, lx, ly, radius, 0, 0]`` of the kernels (module docstring)."""
        return np.array([LIGHT_COLLIMATED, self.direction[0], self.direction[1], self.radius, 0.0, 0.0])


@dataclass(frozen=True)
class PointLight:
    """A small spherical source of ``radius`` centred at ``position``.

    Parameters
    ----------
    position : (x, y, z)
        Centre of the sphere (m), in front of the display (z < 0).
    radius : float
        Radius of the sphere (m), in (0, |z|).
    """

    position: tuple[float, float, float]
    radius: float = 0.5e-3

    def __post_init__(self) -> None:
        _front_position(self, "a point light")
        if not (math.isfinite(self.radius) and 0 < self.radius < abs(self.position[2])):
            raise ConfigError(f"point light radius must be in (0, |z|), got {self.radius!r} m")

    def params(self) -> np.ndarray:
        """The packed ``[kind, x, y, z, radius, 0]`` of the kernels (module docstring)."""
        x, y, z = self.position
        return np.array([LIGHT_POINT, x, y, z, self.radius, 0.0])


@dataclass(frozen=True)
class AreaLight:
    """A Lambertian disc emitter of ``radius`` at ``position``, facing the display.

    Parameters
    ----------
    position : (x, y, z)
        Centre of the disc (m), in front of the display (z < 0).
    radius : float
        Radius of the disc (m), positive.
    """

    position: tuple[float, float, float]
    radius: float = 5e-3

    def __post_init__(self) -> None:
        _front_position(self, "an area light")
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise ConfigError(f"area light radius must be positive, got {self.radius!r} m")

    def params(self) -> np.ndarray:
        """The packed ``[kind, x, y, z, radius, 0]`` of the kernels (module docstring)."""
        x, y, z = self.position
        return np.array([LIGHT_AREA, x, y, z, self.radius, 0.0])


Light = CollimatedLight | PointLight | AreaLight


def light_params(light: Light) -> np.ndarray:
    """The packed float64 parameter vector of ``light`` (see the module docstring)."""
    if not isinstance(light, Light):
        raise ConfigError(f"not a light: {light!r}")
    return light.params()


def evaluate_light(params: np.ndarray, ex: np.ndarray, ey: np.ndarray, lx: np.ndarray,
                   ly: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Where exit rays point relative to a light (vectorised reference).

    Parameters
    ----------
    params : ndarray
        From :func:`light_params`.
    ex, ey : ndarray
        Exit points on z = 0 (m).
    lx, ly : ndarray
        Exit direction tangents toward the light side (the ray travels along
        ``(lx, ly, -1)``).

    Returns
    -------
    qx, qy : ndarray
        Offset of the ray from the light's centre in the light's own smooth
        2D coordinates (gnomonic tangents for directional tests, normalised
        positions for the disc emitter).
    radius : ndarray
        Radius of the light in the same coordinates; the ray hits the light
        iff ``qx^2 + qy^2 <= radius^2``.
    weight : ndarray
        Radiometric weight of the ray (1, or ``cos^4 θ``).
    """
    kind = int(params[0])
    n = np.sqrt(lx * lx + ly * ly + 1.0)
    wx, wy, wz = lx / n, ly / n, -1.0 / n
    if kind == LIGHT_COLLIMATED:
        Lx, Ly, Lz = _unit(params[1], params[2], -1.0)
        qx, qy = _gnomonic(Lx, Ly, Lz, wx, wy, wz)
        return qx, qy, np.full_like(qx, params[3]), np.ones_like(qx)
    dx, dy, dz = params[1] - ex, params[2] - ey, params[3] + 0.0 * ex
    dist = np.sqrt(dx * dx + dy * dy + dz * dz)
    weight = (dz / dist) ** 4  # toward the source's centre
    if kind == LIGHT_POINT:
        Lx, Ly, Lz = dx / dist, dy / dist, dz / dist
        qx, qy = _gnomonic(Lx, Ly, Lz, wx, wy, wz)
        s = np.minimum(params[4] / dist, 1.0)
        radius = s / np.sqrt(np.maximum(1.0 - s * s, 1e-300))
        return qx, qy, radius, weight
    if kind == LIGHT_AREA:
        h = -params[3]
        s = h / (-wz)  # path length to the emitter plane z = params[3]
        X = ex + s * wx
        Y = ey + s * wy
        return (X - params[1]) / h, (Y - params[2]) / h, np.full_like(X, params[4] / h), weight
    raise ConfigError(f"unknown light kind {kind}")


def _unit(x, y, z):
    n = np.sqrt(x * x + y * y + z * z)
    return x / n, y / n, z / n


def _gnomonic(Lx, Ly, Lz, wx, wy, wz):
    """Gnomonic coordinates of unit direction ``w`` in a frame around unit ``L``.

    ``|q| = tan(angle(w, L))``; directions more than 90 deg away get a huge ``|q|``.
    The frame is ``t1 = normalize(e_y × L)``, ``t2 = L × t1``, which is smooth
    for directions near ``-z``.
    """
    # t1 = (Lz, 0, -Lx) / norm   (e_y x L)
    n1 = np.sqrt(Lz * Lz + Lx * Lx)
    t1x, t1z = Lz / n1, -Lx / n1
    # t2 = L x t1
    t2x = Ly * t1z
    t2y = Lz * t1x - Lx * t1z
    t2z = -Ly * t1x
    c = Lx * wx + Ly * wy + Lz * wz
    c = np.where(c > 1e-12, c, 1e-12)
    qx = (t1x * wx + t1z * wz) / c
    qy = (t2x * wx + t2y * wy + t2z * wz) / c
    return qx, qy


# -- compiled evaluation -------------------------------------------------------------

@nb.njit(**KERNEL_OPTIONS)
def _gnomonic1(Lx, Ly, Lz, wx, wy, wz):
    """Per-ray :func:`_gnomonic`."""
    n1 = math.sqrt(Lz * Lz + Lx * Lx)
    t1x = Lz / n1
    t1z = -Lx / n1
    t2x = Ly * t1z
    t2y = Lz * t1x - Lx * t1z
    t2z = -Ly * t1x
    c = Lx * wx + Ly * wy + Lz * wz
    if not c > 1e-12:
        c = 1e-12
    return (t1x * wx + t1z * wz) / c, (t2x * wx + t2y * wy + t2z * wz) / c


@nb.njit(**KERNEL_OPTIONS)
def light_eval(light, ex, ey, lx, ly):
    """Per-ray version of :func:`evaluate_light` (compiled).

    Parameters
    ----------
    light : ndarray, shape (6,)
        From :func:`light_params`.
    ex, ey : float
        Exit point on z = 0 (m).
    lx, ly : float
        Exit direction tangents toward the light side.

    Returns
    -------
    qx, qy, radius, weight : float
        As :func:`evaluate_light`.
    """
    n = math.sqrt(lx * lx + ly * ly + 1.0)
    wx = lx / n
    wy = ly / n
    wz = -1.0 / n
    kind = light[0]
    if kind == LIGHT_COLLIMATED:
        m = math.sqrt(light[1] * light[1] + light[2] * light[2] + 1.0)
        qx, qy = _gnomonic1(light[1] / m, light[2] / m, -1.0 / m, wx, wy, wz)
        return qx, qy, light[3], 1.0
    dx = light[1] - ex
    dy = light[2] - ey
    dz = light[3]
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    weight = (dz / dist) ** 4
    if kind == LIGHT_POINT:
        qx, qy = _gnomonic1(dx / dist, dy / dist, dz / dist, wx, wy, wz)
        s = min(light[4] / dist, 1.0)
        return qx, qy, s / math.sqrt(max(1.0 - s * s, 1e-300)), weight
    h = -light[3]
    s = h / (-wz)
    return (ex + s * wx - light[1]) / h, (ey + s * wy - light[2]) / h, light[4] / h, weight


def light_frame(lp: np.ndarray) -> np.ndarray:
    """Gnomonic frame ``(t1x, t1z, t2x, t2y, t2z, Lx, Ly, Lz)`` of a collimated light (zeros otherwise).

    The same frame as :func:`_gnomonic`; with it a collimated light's
    coordinates of an exit tangent ``l`` are
    ``q = (t1 · (l, -1), t2 · (l, -1)) / (L · (l, -1))`` — no normalisation
    of the exit direction, no square root (see :func:`light_eval_framed`).

    Parameters
    ----------
    lp : ndarray, shape (6,)
        From :func:`light_params`.

    Returns
    -------
    ndarray, shape (8,)
    """
    if int(lp[0]) != LIGHT_COLLIMATED:
        return np.zeros(8)
    L = np.array([lp[1], lp[2], -1.0]) / math.sqrt(lp[1] ** 2 + lp[2] ** 2 + 1.0)
    n1 = math.hypot(L[2], L[0])
    t1x, t1z = L[2] / n1, -L[0] / n1
    return np.array([t1x, t1z, L[1] * t1z, L[2] * t1x - L[0] * t1z, -L[1] * t1x, L[0], L[1], L[2]])


@nb.njit(**KERNEL_OPTIONS)
def light_eval_framed(light, frame, ex, ey, lx, ly):
    """:func:`light_eval`, with a square-root-free path for a collimated light.

    Exit rays nearly perpendicular to the light's direction take the
    general path.

    Parameters
    ----------
    light : ndarray, shape (6,)
        From :func:`light_params`.
    frame : ndarray, shape (8,)
        From :func:`light_frame`.
    ex, ey, lx, ly : float
        As :func:`light_eval`.

    Returns
    -------
    qx, qy, radius, weight : float
        As :func:`light_eval`.
    """
    if light[0] == LIGHT_COLLIMATED:
        c = frame[5] * lx + frame[6] * ly - frame[7]
        if c > 1e-6:
            return ((frame[0] * lx - frame[1]) / c, (frame[2] * lx + frame[3] * ly - frame[4]) / c,
                    light[3], 1.0)
    return light_eval(light, ex, ey, lx, ly)
