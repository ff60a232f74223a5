"""Pixel integration: stratified camera samples and footprint-smoothed light hits.

A pixel value is a phase-space integral (radiance ratio)

    I = 1/(A Ω_c) ∫_pixel ∫_camera  W(E, w) · 1[exit ray hits the light]  dα dx

over the pixel area ``A`` on the focus plane and the camera's disc of
directions / aperture ``Ω_c``. Each collected ray is traced *backwards*
(light and camera swap roles under reciprocity: a ray entering at ``(x, -α_out)``
leaves at ``(x_in, -α_in)``, so its exit tangent is the light direction
``l = -α_in`` it needs). Because paraxial maps conserve phase-space volume,
integrating over the camera side is the same integral as over the light side.

Samples sit on a regular 4D grid per pixel: ``n_pos x n_pos`` cell centres
over the pixel area and ``n_dir x n_dir`` cells over the camera disc
(Shirley-Chiu equal-area map). The indicator of the light's disc is not
point-sampled: every sample stands for its grid cell, whose image in the
light's coordinates is estimated from the neighbouring samples (minmod
differences, so jumps at dot edges do not blur), and the fraction of that
footprint inside the disc is integrated in closed form (an edge or line
footprint: error functions; a wide footprint: Gaussian). This is a
consistent estimator (footprints shrink with the grid) that converges far
faster than counting hits when the light or camera is small beside the
spread of a lobe.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import erf

from ..errors import ConfigError
from ..grid import Grid
from .cameras import concentric_disc, outgoing_rays
from .lights import evaluate_light

#: Footprints whose minor standard deviation is below this fraction of the
#: light's radius are treated as line footprints (error functions along the
#: major axis); wider ones as 2D Gaussians (exact in the small-light limit).
LINE_FOOTPRINT_FRACTION = 0.5
#: Variance of a sample's footprint along each grid axis, in units of the
#: squared neighbour difference. A uniform cell has 1/12, but Gaussian
#: footprints of deviation 0.6 cells sum to a constant over a lattice to
#: 2e-3 (ripple 2 exp(-2 π^2 0.36)), so sums over samples do not alias.
FOOTPRINT_VARIANCE = 0.36
#: Grid axes whose neighbour differences make the footprint: the two position
#: axes only. Smoothing across the camera-disc axes would leak light out of
#: the camera's own boundary (a mirror seen with camera disc = light disc
#: would lose ~9 %), while along the position axes the slope maps of lobes
#: are smooth within a dot.
FOOTPRINT_AXES = 2


@dataclass(frozen=True)
class Sampling:
    """Samples per pixel: ``n_pos^2`` positions times ``n_dir^2`` camera directions.

    The default (4, 16) is converged on the bas-relief bunnies: doubling the
    samples along either the position or the direction axes changes an
    image by < 1 % relative L1 (measured 0.1-0.3 % along positions,
    0.4-0.7 % along directions; tests/test_render.py). The direction axes
    are the slow ones: a camera focused on the front layer with a 1 deg
    acceptance sees a blur disc of depth x tan(0.5 deg) (0.32 mm, 4 dots, at
    37 mm), so its directions sample ~50 different dots, which no footprint
    smoothing can interpolate; along the position axes a pixel covers one
    lobe period and the footprint integral converges from 4x4 samples.

    ``shift`` (each in [0, 1)) moves the whole stratified grid by a fraction of
    a cell (a Cranley-Patterson rotation); draw it from a seeded generator with
    :meth:`with_seed` to get independent replicas.
    """

    n_pos: int = 4
    n_dir: int = 16
    shift: tuple[float, float, float, float] = (0.5, 0.5, 0.5, 0.5)

    def __post_init__(self) -> None:
        for name in ("n_pos", "n_dir"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and 1 <= v <= 64):
                raise ConfigError(f"sampling.{name} must be an integer in [1, 64], got {v!r}")
        object.__setattr__(self, "shift", tuple(float(s) % 1.0 for s in self.shift))

    @property
    def per_pixel(self) -> int:
        return self.n_pos ** 2 * self.n_dir ** 2

    def with_seed(self, seed: int) -> "Sampling":
        rng = np.random.default_rng(seed)
        return Sampling(self.n_pos, self.n_dir, tuple(rng.random(4)))

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Unit-cell coordinates: ``(u, v)`` in [-1/2, 1/2] and disc ``(a, b)`` in [-1, 1]."""
        u = (np.arange(self.n_pos) + self.shift[0]) / self.n_pos - 0.5
        v = (np.arange(self.n_pos) + self.shift[1]) / self.n_pos - 0.5
        a = 2 * ((np.arange(self.n_dir) + self.shift[2]) / self.n_dir) - 1
        b = 2 * ((np.arange(self.n_dir) + self.shift[3]) / self.n_dir) - 1
        return u, v, a, b


def camera_samples(grid: Grid, cam: np.ndarray, sampling: Sampling, rows: slice
                   ) -> tuple[np.ndarray, ...]:
    """Outgoing rays of pixel rows ``rows``, shaped ``(rows, nx, n_pos, n_pos, n_dir, n_dir)``."""
    u, v, a, b = sampling.cell_centres()
    ys = grid.y[rows]
    xs = grid.x
    dy, dx = grid.pitch
    FY = ys[:, None, None, None, None, None] + dy * v[None, None, :, None, None, None]
    FX = xs[None, :, None, None, None, None] + dx * u[None, None, None, :, None, None]
    A = a[None, None, None, None, :, None]
    B = b[None, None, None, None, None, :]
    DX, DY = concentric_disc(np.broadcast_to(B, np.broadcast_shapes(A.shape, B.shape)),
                             np.broadcast_to(A, np.broadcast_shapes(A.shape, B.shape)))
    shape = np.broadcast_shapes(FY.shape, FX.shape, DX.shape)
    FX, FY, DX, DY = (np.broadcast_to(t, shape) for t in (FX, FY, DX, DY))
    return outgoing_rays(cam, FX, FY, DX, DY)


def _minmod(f: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.where(f * b <= 0, 0.0, np.where(np.abs(f) < np.abs(b), f, b))


def cell_edges(q: np.ndarray, alive: np.ndarray, axis: int) -> np.ndarray:
    """Limited neighbour difference of ``q`` along ``axis``.

    Interior samples: minmod of forward and backward differences; border
    samples: minmod of their one difference and the next one inward; dead
    neighbours are skipped (see :func:`passive3d.render.kernels._edge`).
    """
    n = q.shape[axis]
    if n == 1:
        return np.zeros_like(q)
    qf = np.moveaxis(q, axis, -1)
    af = np.moveaxis(alive, axis, -1)
    d = np.where(af[..., 1:] & af[..., :-1], qf[..., 1:] - qf[..., :-1], np.nan)  # d[k] = q[k+1]-q[k]
    fwd = np.full(qf.shape, np.nan)
    bwd = np.full(qf.shape, np.nan)
    fwd[..., :-1] = d
    bwd[..., 1:] = d
    if n > 2:
        bwd[..., 0] = d[..., 1]   # border: the next difference inward
        fwd[..., -1] = d[..., -2]
    e = _mm(fwd, bwd)
    e = np.where(af, e, 0.0)
    return np.moveaxis(e, -1, axis)


def _mm(f: np.ndarray, b: np.ndarray) -> np.ndarray:
    nf, nb_ = np.isnan(f), np.isnan(b)
    f0, b0 = np.nan_to_num(f), np.nan_to_num(b)
    return np.where(nf & nb_, 0.0, np.where(nf, b0, np.where(nb_, f0, _minmod(f0, b0))))


def _chord(q1, q2, r, s1):
    a = np.sqrt(np.maximum(r * r - q2 * q2, 0.0))
    s1s = np.where(s1 > 0, s1, 1.0)
    c = np.where(s1 > 0, 0.5 * (erf((a - q1) / (math.sqrt(2) * s1s)) - erf((-a - q1) / (math.sqrt(2) * s1s))),
                 (np.abs(q1) <= a).astype(float))
    return np.where(a > 0, c, 0.0)


def coverage(qx, qy, radius, sxx, sxy, syy) -> np.ndarray:
    """Fraction of a footprint (covariance ``S``, centre ``q``) inside the disc ``|q| <= radius``.

    Principal axes of ``S``: if the minor deviation is below
    ``LINE_FOOTPRINT_FRACTION · radius`` the footprint is a line along the
    major axis (Gaussian of deviation ``σ1``) crossing the disc's chord:
    ``Φ((a - q1)/σ1) - Φ((-a - q1)/σ1)`` with ``a = sqrt(r^2 - q2^2)``, averaged over
    the minor deviation by 3-node Gauss-Hermite quadrature; else a
    2D Gaussian ``π r^2 N(q; 0, S + r^2/4 I)`` (the disc's own variance
    added, so that its integral over q is exactly the disc's area).
    """
    tr = sxx + syy
    det = sxx * syy - sxy * sxy
    disc = np.sqrt(np.maximum(0.25 * (sxx - syy) ** 2 + sxy * sxy, 0.0))
    l1 = 0.5 * tr + disc
    l2 = np.maximum(0.5 * tr - disc, 0.0)
    # major axis direction
    ex = np.where(np.abs(sxy) > 0, l1 - syy, np.where(sxx >= syy, 1.0, 0.0))
    ey = np.where(np.abs(sxy) > 0, sxy, np.where(sxx >= syy, 0.0, 1.0))
    en = np.sqrt(ex * ex + ey * ey)
    en = np.where(en > 0, en, 1.0)
    ex, ey = ex / en, ey / en
    q1 = qx * ex + qy * ey
    q2 = -qx * ey + qy * ex
    s1 = np.sqrt(l1)
    s2 = np.sqrt(l2)
    r = radius
    h = math.sqrt(3.0) * s2  # 3-node Gauss-Hermite average over the minor axis
    line = (_chord(q1, q2 - h, r, s1) + 4.0 * _chord(q1, q2, r, s1) + _chord(q1, q2 + h, r, s1)) / 6.0
    v = 0.25 * r * r
    gxx, gyy, gxy = sxx + v, syy + v, sxy
    gdet = gxx * gyy - gxy * gxy
    # a footprint spread over a huge area (steep flank) or lost to round-off: no light
    ok = np.isfinite(gdet) & (gdet > 0)
    safe = np.where(ok, gdet, 1.0)
    quad = np.maximum((gyy * qx * qx - 2 * gxy * qx * qy + gxx * qy * qy) / safe, 0.0)
    gauss = np.where(ok, 0.5 * r * r / np.sqrt(safe) * np.exp(-0.5 * quad), 0.0)
    return np.where(s2 < LINE_FOOTPRINT_FRACTION * r, line, gauss)


def integrate_pixels(qx, qy, radius, weight, alive, smooth: bool = True
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixel value, lost and missed fractions from per-sample light coordinates.

    Arrays are shaped ``(..., n_pos, n_pos, n_dir, n_dir)``; the last four
    axes are the sample grid. ``smooth=False`` counts plain hits instead
    (the unbiased but slowly converging indicator estimator).
    """
    if smooth:
        S = [np.zeros_like(qx) for _ in range(3)]
        for axis in range(-4, -4 + FOOTPRINT_AXES):
            ex = cell_edges(qx, alive, axis)
            ey = cell_edges(qy, alive, axis)
            S[0] += ex * ex * FOOTPRINT_VARIANCE
            S[1] += ex * ey * FOOTPRINT_VARIANCE
            S[2] += ey * ey * FOOTPRINT_VARIANCE
        c = coverage(qx, qy, radius, S[0], S[1], S[2])
    else:
        c = (qx * qx + qy * qy <= radius * radius).astype(float)
    c = np.where(alive, c, 0.0)
    axes = (-4, -3, -2, -1)
    value = np.mean(c * weight, axis=axes)
    lost = np.mean(~alive, axis=axes)
    missed = np.mean(np.where(alive, 1.0 - c, 0.0), axis=axes)
    return value, lost, missed


def render_numpy(backward, grid: Grid, light: np.ndarray, cam: np.ndarray, sampling: Sampling,
                 smooth: bool = True, rows_per_chunk: int = 8, progress=None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Render with a vectorised backward tracer ``backward(x0, y0, ax, ay) -> (ex, ey, lx, ly, alive)``.

    ``(x0, y0)`` and ``(ax, ay)`` are where the collected rays cross z = 0 and
    their *incoming* tangents (``-α_out``); the tracer returns exit points,
    exit tangents toward the light side and which rays survived.
    """
    value = np.zeros(grid.shape)
    lost = np.zeros(grid.shape)
    missed = np.zeros(grid.shape)
    for r0 in range(0, grid.ny, rows_per_chunk):
        rows = slice(r0, min(r0 + rows_per_chunk, grid.ny))
        x0, y0, ax, ay = camera_samples(grid, cam, sampling, rows)
        shape = x0.shape
        ex, ey, lx, ly, alive = backward(x0.ravel(), y0.ravel(), -ax.ravel(), -ay.ravel())
        qx, qy, rad, w = evaluate_light(light, ex, ey, lx, ly)
        v, lo, mi = integrate_pixels(*(t.reshape(shape) for t in (qx, qy, rad, w)),
                                     np.asarray(alive).reshape(shape), smooth)
        value[rows], lost[rows], missed[rows] = v, lo, mi
        if progress is not None:
            progress(rows.stop - rows.start)
    return value, lost, missed
