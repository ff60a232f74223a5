"""What the viewer tells its user about a light and a view: degrees and the display's range.

A design reproduces its target for lighting and viewing tangents within
``[-Ω_M, Ω_M]`` per axis (the paper's assumption (i); ``DisplayGeometry.angular_range``,
the same box :func:`passive3d.design.feasibility.reach_window` grows the front
window by). Outside it the display is not designed to follow the target, so
the page says so in words beside the images rather than leaving the user with
a dark or wrong picture.

* A **collimated** light or the telecentric **camera** has one direction
  tangent; it is outside when ``|t_x| > Ω_M`` or ``|t_y| > Ω_M``.
* A **point** light at ``(H l_x, H l_y, -H)`` reaches the front layer's point
  ``(x, y, 0)`` with tangent ``(l_x - x/H, l_y - y/H)``; the check reports the
  fraction of the image's pixels (their centres on the front layer) lit from
  beyond ``Ω_M`` in either axis, and the range of tangents over the image.

The light disc's angular size and the camera's acceptance are not counted:
the check is on the central directions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import DisplayGeometry
from ..grid import Grid

__all__ = ["RangeCheck", "check_range", "degrees"]


def degrees(tangent: float) -> float:
    """The angle of a direction tangent, ``atan(t)`` in degrees.

    Parameters
    ----------
    tangent : float
        A direction tangent (dimensionless).

    Returns
    -------
    float
        The angle from the optical axis in degrees (signed as ``tangent``).
    """
    return math.degrees(math.atan(float(tangent)))


@dataclass(frozen=True)
class RangeCheck:
    """Whether a light and a view are inside the display's angular range.

    Parameters
    ----------
    omega_m : float
        Ω_M, the design's largest lighting and viewing tangent per axis.
    light_tangents : (x_min, x_max, y_min, y_max)
        Tangents toward the light over the image (one value per axis for a
        collimated light: ``x_min == x_max``).
    light_outside_fraction : float
        Fraction of the image's pixels lit from beyond Ω_M (0 or 1 for a
        collimated light).
    view_outside : bool
        Whether the camera's direction is beyond Ω_M in an axis.
    messages : tuple of str
        One ASCII line per problem (empty when both are inside).
    """

    omega_m: float
    light_tangents: tuple[float, float, float, float]
    light_outside_fraction: float
    view_outside: bool
    messages: tuple[str, ...]

    @property
    def ok(self) -> bool:
        """True when the light (everywhere on the image) and the view are inside the range."""
        return self.light_outside_fraction == 0.0 and not self.view_outside

    def to_json(self) -> dict:
        """The check as a JSON-ready dict (tangents dimensionless, angles in degrees)."""
        return {
            "ok": self.ok,
            "omega_m": self.omega_m,
            "omega_m_deg": degrees(self.omega_m),
            "light_tangents": list(self.light_tangents),
            "light_outside_fraction": self.light_outside_fraction,
            "view_outside": self.view_outside,
            "messages": list(self.messages),
        }


def _tan(t: float) -> str:
    return f"{t:+.4f} ({degrees(t):+.2f} deg)"


def _inside_fraction(t: np.ndarray, om: float) -> float:
    return float(np.mean(np.abs(t) <= om))


def check_range(geometry: DisplayGeometry, grid: Grid, light: str, l: tuple[float, float],
                v: tuple[float, float], height: float | None = None) -> RangeCheck:
    """Check a light and a telecentric view against the design's angular range Ω_M.

    Parameters
    ----------
    geometry : DisplayGeometry
        The display; its ``angular_range`` is Ω_M.
    grid : Grid
        The image's pixel grid on the front layer (m); a point light's
        tangents are evaluated at its pixel centres.
    light : {"collimated", "point"}
        The light's kind.
    l : (l_x, l_y)
        The light's direction tangent (collimated) or its position over
        the height (point: the light is at ``(H l_x, H l_y, -H)``).
    v : (v_x, v_y)
        The camera's direction tangent.
    height : float, optional
        H, a point light's height above the display (m); required for
        ``light="point"``.

    Returns
    -------
    RangeCheck
        The tangents, the fraction of the image lit from beyond Ω_M and one
        line per problem.
    """
    om = float(geometry.angular_range)
    lx, ly = float(l[0]), float(l[1])
    msgs: list[str] = []
    limit = f"Omega_M = {om:.4f} ({degrees(om):.2f} deg)"
    if light == "point":
        if height is None or not height > 0:
            raise ValueError("a point light needs a positive height")
        tx = lx - grid.x / height
        ty = ly - grid.y / height
        inside = _inside_fraction(tx, om) * _inside_fraction(ty, om)
        outside = 1.0 - inside
        tangents = (float(tx.min()), float(tx.max()), float(ty.min()), float(ty.max()))
        if outside > 0.0:
            msgs.append(f"point light at {height * 1e3:.0f} mm: {100 * outside:.0f} % of the image is lit from "
                        f"beyond {limit} (light tangents x {tangents[0]:+.3f}..{tangents[1]:+.3f}, "
                        f"y {tangents[2]:+.3f}..{tangents[3]:+.3f}); raise the light or centre it")
    else:
        tangents = (lx, lx, ly, ly)
        far = [f"{ax} {_tan(t)}" for ax, t in (("x", lx), ("y", ly)) if abs(t) > om]
        outside = 1.0 if far else 0.0
        if far:
            msgs.append(f"light beyond the display's angular range: {', '.join(far)} exceeds {limit}")
    vfar = [f"{ax} {_tan(float(t))}" for ax, t in (("x", v[0]), ("y", v[1])) if abs(float(t)) > om]
    if vfar:
        msgs.append(f"view beyond the display's angular range: {', '.join(vfar)} exceeds {limit}")
    return RangeCheck(om, tangents, outside, bool(vfar), tuple(msgs))
