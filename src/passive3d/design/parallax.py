"""The parallax a front layer gives each target point, in both axes at once.

A camera ray leaving the display at ``x`` (2D, at z = 0) with tangent ``v``
came from the back-layer point ``b = x + D s1(x) - D v``. The back point that
shows target point ``x^j`` is the one seen along the central view,
``b_j = x^j + D s1(x^j)``; from view ``v`` it appears where
``x + D s1(x) = b_j + D v`` (2D Newton). The *parallax matrix*

    M_j = d x / d v  (m per unit tangent, 2x2)

says how the point moves as the viewer moves. The target point at depth
``z_j`` moves by ``z_j v`` exactly, so the target's matrix is ``z_j I``. A
front layer that is locally the quadratic ``s1 = H x + c`` gives
``M = D (I + D H)^-1``: the diagonal is each axis's depth (``M_xx`` the
horizontal parallax of :func:`passive3d.design.refine.view_disparity`,
``M_yy`` the vertical), the off-diagonal a *shear*: a point that moves
sideways as the viewer moves up (``M_xy``), which no target shows.

Where the target's power ``p(x)`` varies, ``H = -p I`` is not a gradient
field (∂y H_yy must equal ∂x H_xy), so a front layer can trade depth in one
axis against shear; :func:`parallax_matrices` measures all three, and
:class:`Parallax` sums them up per design.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..grid import Cuts, Grid, bilinear, gradient
from ..scene import Scene
from .refine import target_bundles

#: Newton steps of the 2D view-ray inversion (the map x + D s1(x) is a
#: monotone perturbation of the identity, D |H| < 1): 10 reach ~1e-12 m.
NEWTON_STEPS = 10


@dataclasses.dataclass(frozen=True)
class Parallax:
    """The parallax matrices of the target points of one design (m per unit tangent).

    Parameters
    ----------
    x, y : ndarray, (n,)
        Target points (m, at z = 0).
    depth : ndarray, (n,)
        Their depths ``z_j`` (m).
    xx, xy, yx, yy : ndarray, (n,)
        ``M = [[xx, xy], [yx, yy]]``: ``xy`` is the horizontal motion per unit
        vertical view tangent. The target's is ``z_j I``.
    """

    x: np.ndarray
    y: np.ndarray
    depth: np.ndarray
    xx: np.ndarray
    xy: np.ndarray
    yx: np.ndarray
    yy: np.ndarray

    def gain(self, axis: str = "x") -> float:
        """Depth gain of one axis: least-squares slope of ``M_aa`` against ``z`` (1 = the target's).

        Parameters
        ----------
        axis : {"x", "y"}
            Which diagonal entry.

        Returns
        -------
        float
            How much of the target's depth contrast that axis's parallax shows
            (1.0 when the depth does not vary).
        """
        m = self.xx if axis == "x" else self.yy
        t = self.depth - self.depth.mean()
        den = float((t * t).sum())
        return float((t * (m - m.mean())).sum() / den) if den > 0 else 1.0

    def errors(self) -> np.ndarray:
        """Per point, the Frobenius norm of ``M / z - I`` (depth errors and shear together).

        Returns
        -------
        ndarray, (n,)
            Relative parallax error of each target point (0 = the target's).
        """
        z = self.depth
        return np.sqrt((self.xx / z - 1) ** 2 + (self.yy / z - 1) ** 2
                       + (self.xy / z) ** 2 + (self.yx / z) ** 2)

    def shear(self) -> float:
        """RMS shear relative to the depth, ``sqrt(mean((M_xy^2 + M_yx^2) / 2)) / mean(z)``.

        Returns
        -------
        float
            Cross-axis parallax per unit of the target's own parallax.
        """
        return float(np.sqrt(np.mean((self.xy ** 2 + self.yx ** 2) / 2)) / self.depth.mean())

    def summary(self) -> dict:
        """The measures of a design in one mapping (gains, shear, error median / 90th percentile / RMS).

        Returns
        -------
        dict
            ``gain_x``, ``gain_y``, ``shear``, ``error_median``, ``error_p90``,
            ``error_rms``, ``points``.
        """
        e = self.errors()
        return {"gain_x": self.gain("x"), "gain_y": self.gain("y"), "shear": self.shear(),
                "error_median": float(np.median(e)), "error_p90": float(np.percentile(e, 90)),
                "error_rms": float(np.sqrt(np.mean(e * e))), "points": int(e.size)}


def parallax_matrices(front: np.ndarray, grid: Grid, scene: Scene, D: float, view: float,
                      margin: float = 0.0, cuts: Cuts | None = None) -> Parallax:
    """The parallax matrix of every target point through a front layer (see the module docstring).

    Parameters
    ----------
    front : ndarray, grid.shape
        Front-layer heights (m).
    grid : Grid
        Their grid.
    scene : Scene
        The target (its points at the grid's nodes inside the footprint).
    D : float
        Layer distance (m).
    view : float
        Extreme view tangent ``v``: ``M`` is the central difference between
        the views ``±v`` along each axis.
    margin : float
        Points whose views leave the front grid less ``margin`` (m) on any
        side are dropped.
    cuts : (cut_x, cut_y), optional
        The front layer's tear (:attr:`passive3d.design.core.Layer.cuts`):
        slopes and their derivatives read one-sided there.

    Returns
    -------
    Parallax
        The matrices of the kept points.
    """
    sx, sy = gradient(front, grid, cuts)
    sxx, sxy = gradient(sx, grid, cuts)
    syx, syy = gradient(sy, grid, cuts)
    b = target_bundles(scene, grid, D)
    left, right, bottom, top = grid.extent
    lo_y, hi_y = min(bottom, top), max(bottom, top)
    r = b.depth * view
    keep = ((b.x - r > left + margin) & (b.x + r < right - margin)
            & (b.y - r > lo_y + margin) & (b.y + r < hi_y - margin))
    xj, yj, zj = b.x[keep], b.y[keep], b.depth[keep]
    bx = xj + D * bilinear(sx, grid, xj, yj)
    by = yj + D * bilinear(sy, grid, xj, yj)
    cols = []
    for vx, vy in ((view, 0.0), (0.0, view)):
        pos = []
        for sign in (-1.0, 1.0):
            gx, gy = bx + sign * D * vx, by + sign * D * vy
            x, y = xj + sign * zj * vx, yj + sign * zj * vy  # exact for a perfect lens
            for _ in range(NEWTON_STEPS):
                rx = x + D * bilinear(sx, grid, x, y) - gx
                ry = y + D * bilinear(sy, grid, x, y) - gy
                a = 1.0 + D * bilinear(sxx, grid, x, y)
                c = D * bilinear(sxy, grid, x, y)
                e = D * bilinear(syx, grid, x, y)
                d = 1.0 + D * bilinear(syy, grid, x, y)
                det = a * d - c * e
                x, y = x - (d * rx - c * ry) / det, y - (a * ry - e * rx) / det
            pos.append((x, y))
        cols.append(((pos[1][0] - pos[0][0]) / (2 * view), (pos[1][1] - pos[0][1]) / (2 * view)))
    (xx, yx), (xy, yy) = cols
    return Parallax(xj, yj, zj, xx, xy, yx, yy)
