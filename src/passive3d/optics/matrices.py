"""Paraxial ray-transfer matrices in flatland (paper Appendix A).

A ray is ``r = (x, α, 1)^T`` recorded at the plane z = 0. In 2D the same
matrices act on each axis separately (all the elements here are separable).
"""

from __future__ import annotations

import numpy as np


def transfer(d: float) -> np.ndarray:
    """Free-space transfer over depth ``d`` (m), T_d of Eq. (21): ``x += d α``."""
    return np.array([[1.0, d, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])


def lens(p: float, t: float = 0.0, x0: float = 0.0) -> np.ndarray:
    """Thin lens of power ``p`` (1/m) and shift ``t``, L of Eq. (26).

    Deflects by the slope of ``z1 = -p/2 (x - x0)^2 - t (x - x0)`` (Eq. 3 /
    ERRATA 2): ``α += -p (x - x0) - t``.
    """
    return np.array([[1.0, 0.0, 0.0], [-p, 1.0, p * x0 - t], [0.0, 0.0, 1.0]])


def mirror(s: float) -> np.ndarray:
    """Reflection on a surface of constant slope ``s``, M_s of Eq. (36): ``α += 2 s``."""
    return np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 2.0 * s], [0.0, 0.0, 1.0]])


def curved_mirror(p: float, t: float = 0.0) -> np.ndarray:
    """Reflection on ``z = -p/2 x^2 - t x``: ``α += 2(-p x - t)``."""
    return np.array([[1.0, 0.0, 0.0], [-2.0 * p, 1.0, -2.0 * t], [0.0, 0.0, 1.0]])


def target_plane(c: float, s: float = 0.0) -> np.ndarray:
    """A_v of a planar target at depth ``c`` with slope ``s``: ``T_c M_s T_c``."""
    return transfer(c) @ mirror(s) @ transfer(c)


def display(p1: float, t1: float, p2: float, t2: float, D: float) -> np.ndarray:
    """A_d of the two-layer display: ``L T_D M T_D L`` with parabolic layers."""
    L = lens(p1, t1)
    return L @ transfer(D) @ curved_mirror(p2, t2) @ transfer(D) @ L


def forward_display(p1: float, t1: float, D: float) -> np.ndarray:
    """A_d^f = T_D L (Eq. 27): from z = 0 to the back layer."""
    return transfer(D) @ lens(p1, t1)


def mapping(c: float, p1: float, t1: float, D: float) -> np.ndarray:
    """A_m = A_v^f (A_d^f)^{-1} (Eq. 32): back-layer ray to the target-plane ray."""
    return transfer(c) @ np.linalg.inv(forward_display(p1, t1, D))
