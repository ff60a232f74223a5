"""Cameras: which outgoing rays a pixel collects.

A pixel is a patch of a focus plane ``z = focus_depth`` (default 0, the front
layer; one pixel = one dot). Outgoing rays are recorded at z = 0 as
``(x, α_out)`` with ``α_out`` the direction tangent toward the viewer (the
ray travels along ``(α_out, -1)``); a ray through focus point ``x_f`` leaves
z = 0 at ``x_f + focus_depth · α_out``.

* :class:`OrthographicCamera` (telecentric): accepts ``α_out`` within a disc
  of radius ``tan(acceptance/2)`` around its view tangent ``v``.
* :class:`PerspectiveCamera` (pinhole with a finite aperture): its aperture
  is a disc of ``aperture_radius`` centred at ``position`` (z < 0); a pixel
  collects the rays from its focus point to every aperture point.

:func:`camera_params` packs a camera for the estimator kernels:
``[kind, a, b, c, d, focus_depth]`` with kind 0 (orthographic: ``a, b`` = v,
``c`` = disc radius) or kind 1 (perspective: ``a, b, c`` = position,
``d`` = aperture radius).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

#: Default acceptance (full angle, rad) of the prototype's telecentric lens (Sec. 5.3).
DEFAULT_ACCEPTANCE = math.radians(1.0)

KIND_ORTHOGRAPHIC = 0
KIND_PERSPECTIVE = 1


@dataclass(frozen=True)
class OrthographicCamera:
    """A telecentric camera looking from tangent ``direction`` with full ``acceptance`` angle.

    Parameters
    ----------
    direction : (vx, vy)
        View tangent ``v``: the camera collects ``α_out`` near it.
    acceptance : float
        Full acceptance angle (rad) in [0, π/2); the collected tangents lie
        within ``tan(acceptance / 2)`` of ``v``.
    focus_depth : float
        Depth ``z`` of the focus plane the pixels tile (m; 0: the front layer).
    """

    direction: tuple[float, float] = (0.0, 0.0)
    acceptance: float = DEFAULT_ACCEPTANCE
    focus_depth: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "direction", (float(self.direction[0]), float(self.direction[1])))
        if not all(math.isfinite(v) for v in self.direction):
            raise ConfigError(f"camera direction must be finite, got {self.direction}")
        if not (math.isfinite(self.acceptance) and 0 <= self.acceptance < math.pi / 2):
            raise ConfigError(f"camera acceptance must be in [0, 90) deg, got {self.acceptance!r} rad")
        if not math.isfinite(self.focus_depth):
            raise ConfigError("camera focus depth must be finite")

    @property
    def radius(self) -> float:
        """Radius of the accepted disc of tangents, ``tan(acceptance / 2)``."""
        return math.tan(self.acceptance / 2)

    def params(self) -> np.ndarray:
        """The packed ``[kind, vx, vy, radius, 0, focus_depth]`` of the kernels (module docstring)."""
        return np.array([KIND_ORTHOGRAPHIC, self.direction[0], self.direction[1], self.radius, 0.0,
                         self.focus_depth])


@dataclass(frozen=True)
class PerspectiveCamera:
    """A camera with its aperture (disc of ``aperture_radius``) at ``position`` (z < 0).

    Parameters
    ----------
    position : (x, y, z)
        Centre of the aperture (m), in front of the display (z < 0).
    aperture_radius : float
        Radius of the aperture disc (m); 0 is a pinhole.
    focus_depth : float
        Depth ``z`` of the focus plane the pixels tile (m; 0: the front layer).
    """

    position: tuple[float, float, float]
    aperture_radius: float = 1e-3
    focus_depth: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", tuple(float(v) for v in self.position))
        if len(self.position) != 3 or not all(math.isfinite(v) for v in self.position):
            raise ConfigError(f"camera position must be three finite numbers, got {self.position}")
        if self.position[2] >= min(0.0, self.focus_depth):
            raise ConfigError(f"a perspective camera must sit in front of the display (z < 0), got {self.position}")
        if not (math.isfinite(self.aperture_radius) and self.aperture_radius >= 0):
            raise ConfigError(f"aperture radius must be >= 0, got {self.aperture_radius!r}")

    def params(self) -> np.ndarray:
        """The packed ``[kind, x, y, z, aperture_radius, focus_depth]`` of the kernels (module docstring)."""
        x, y, z = self.position
        return np.array([KIND_PERSPECTIVE, x, y, z, self.aperture_radius, self.focus_depth])


Camera = OrthographicCamera | PerspectiveCamera


def camera_params(camera: Camera) -> np.ndarray:
    """The packed float64 parameter vector of ``camera``."""
    if not isinstance(camera, (OrthographicCamera, PerspectiveCamera)):
        raise ConfigError(f"not a camera: {camera!r}")
    return camera.params()


def concentric_disc(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shirley-Chiu equal-area map of the square ``[-1, 1]^2`` onto the unit disc."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    big_a = np.abs(a) > np.abs(b)
    safe_a = np.where(a == 0, 1.0, a)
    safe_b = np.where(b == 0, 1.0, b)
    r = np.where(big_a, a, b)
    phi = np.where(big_a, (math.pi / 4) * b / safe_a, math.pi / 2 - (math.pi / 4) * a / safe_b)
    r = np.where((a == 0) & (b == 0), 0.0, r)
    return r * np.cos(phi), r * np.sin(phi)


def outgoing_rays(params: np.ndarray, fx: np.ndarray, fy: np.ndarray, dx: np.ndarray,
                  dy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Collected rays for focus points ``(fx, fy)`` and unit-disc samples ``(dx, dy)``.

    Returns ``(x0, y0, ax, ay)``: where each ray crosses z = 0 (m) and its
    outgoing direction tangent ``α_out``.
    """
    kind = int(params[0])
    zf = params[5]
    if kind == KIND_ORTHOGRAPHIC:
        ax = params[1] + params[3] * dx + 0.0 * fx
        ay = params[2] + params[3] * dy + 0.0 * fy
    elif kind == KIND_PERSPECTIVE:
        h = zf - params[3]
        ax = (params[1] + params[4] * dx - fx) / h
        ay = (params[2] + params[4] * dy - fy) / h
    else:
        raise ConfigError(f"unknown camera kind {kind}")
    return fx + zf * ax, fy + zf * ay, ax, ay
