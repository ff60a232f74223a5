"""Self-occlusion of a height field within the display's angular range (paper Sec. 2 (iii)).

The method assumes that no ray within ``[-Ω_M, Ω_M]`` meets the surface
twice. :func:`occlusion_report` finds the samples of a height field that are
hidden from some direction inside that cone; any scene source can be checked
with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SceneError
from ..grid import Grid, gradient


@dataclass(frozen=True)
class OcclusionReport:
    """Samples of a height field hidden from some direction within ``±Ω_M``.

    ``hidden`` marks the samples; ``max_slope`` is the steepest |∇z| found
    (occlusion needs a slope above ``1/Ω_M`` along some line).
    """

    hidden: np.ndarray
    max_slope: float
    angular_range: float

    @property
    def count(self) -> int:
        """Number of hidden samples."""
        return int(self.hidden.sum())

    @property
    def fraction(self) -> float:
        """Hidden samples as a fraction of all samples."""
        return self.count / max(self.hidden.size, 1)

    def line(self) -> str:
        """The report as one line of text (with the method's assumption when samples are hidden)."""
        if self.count == 0:
            return (f"self-occlusion: none within ±{self.angular_range:g} "
                    f"(steepest slope {self.max_slope:.3g}, limit {1 / self.angular_range:.3g})")
        return (f"self-occlusion: {self.count} samples ({100 * self.fraction:.2f} %) are hidden from "
                f"some direction within ±{self.angular_range:g}; the method assumes none (Sec. 2 (iii)), "
                "so they will show the wrong surface")


#: Directions (rows, cols) probed for occlusion: the axes and the diagonals
#: of the square cone |αx|, |αy| <= Ω_M.
_DIRECTIONS = ((0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1))


def occlusion_report(depth: np.ndarray, grid: Grid, angular_range: float) -> OcclusionReport:
    """Find samples that some ray with direction tangents in ``[-Ω_M, Ω_M]²`` cannot reach.

    A ray reaching sample ``p`` with tangents ``α`` passes, at depth
    ``z < z_p``, over the lateral point ``p - α (z_p - z)``. It is blocked if
    the surface there is nearer than the ray. Along each probed direction
    (the cone's axes and corners, tangent ``Ω_M`` per axis) a neighbour ``k``
    samples away blocks ``p`` when ``z[p - k] < z_p - k Δ / Ω_M``.
    """
    if not (math.isfinite(angular_range) and angular_range > 0):
        raise SceneError(f"angular range must be positive, got {angular_range!r}")
    depth = np.asarray(depth, dtype=float)
    gx, gy = gradient(depth, grid)
    max_slope = float(np.max(np.hypot(gx, gy))) if depth.size else 0.0
    hidden = np.zeros(depth.shape, dtype=bool)
    zrange = float(depth.max() - depth.min()) if depth.size else 0.0
    dy, dx = grid.pitch
    # a blocker must lie within Ω_M·zrange laterally along each axis
    kmax_y = int(math.floor(angular_range * zrange / dy)) if zrange > 0 else 0
    kmax_x = int(math.floor(angular_range * zrange / dx)) if zrange > 0 else 0
    ny, nx = depth.shape
    for di, dj in _DIRECTIONS:
        kmax = min(kmax_y if di else 10**9, kmax_x if dj else 10**9)
        for k in range(1, kmax + 1):
            si, sj = k * di, k * dj
            if abs(si) >= ny or abs(sj) >= nx:
                break
            # ray climbs k samples toward -direction; rise per axis step is Δ/Ω_M
            rise = k * (dx if dj else dy) / angular_range
            tgt = depth[max(si, 0):ny + min(si, 0), max(sj, 0):nx + min(sj, 0)]
            blk = depth[max(-si, 0):ny + min(-si, 0), max(-sj, 0):nx + min(-sj, 0)]
            hidden[max(si, 0):ny + min(si, 0), max(sj, 0):nx + min(sj, 0)] |= blk < tgt - rise
    return OcclusionReport(hidden, max_slope, float(angular_range))
