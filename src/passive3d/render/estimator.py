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
point-sampled along the position axes: every sample stands for its
position cell, whose image in the light's coordinates is the parallelogram
spanned by the limited neighbour differences along the two position axes
(exact for a map that is linear within the cell), and the fraction of that
parallelogram inside the disc is integrated with exact chords. For a map
that is linear over the pixel the parallelograms of neighbouring samples
tile the pixel's image exactly, so a lobe whose slopes vary linearly over a
dot is integrated without bias; what remains is second order in the cell
size at the dot edges (slope jumps) the pixel straddles. Along the
camera-disc axes the light test is a plain hit test.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..grid import Grid
from ..progress import Steps
from .cameras import concentric_disc, outgoing_rays
from .lights import evaluate_light

#: Footprints whose area is below this fraction of the light disc's area
#: (thin or tiny parallelograms) are integrated by lines; larger ones by the
#: exact polygon/disc intersection, whose edge terms (each ~ r^2) cancel to
#: the footprint's area: at 1e-4 the round-off left is ~1e-12 of a sample.
AREA_SWITCH = 1e-4
#: Lines across the shorter edge of a thin footprint (a midpoint rule; along
#: the longer edge the chords are exact, so a line footprint is exact).
BOX_LINES = 4


@dataclass(frozen=True)
class Sampling:
    """Samples per pixel: ``n_pos^2`` positions times ``n_dir^2`` camera directions.

    The default (4, 16) is converged on the bas-relief bunnies: doubling the
    samples along either the position or the direction axes changes an
    image by < 1 % relative L1 (measured 0.08-0.21 % along positions,
    0.46-0.66 % along directions; tests/test_render.py), and a uniform
    glossy lobe as wide as the 1 deg light and camera is within 3 % of the
    quadrature of its slope distribution (second order in the position
    cell; 0.8 % at n_pos = 8). The direction axes
    are the slow ones: a camera focused on the front layer with a 1 deg
    acceptance sees a blur disc of depth x tan(0.5 deg) (0.32 mm, 4 dots, at
    37 mm), so its directions sample ~50 different dots, which no footprint
    smoothing can interpolate; along the position axes a pixel covers one
    lobe period and the footprint integral converges from 4x4 samples.

    Parameters
    ----------
    n_pos : int
        Stratified positions per pixel axis, in [1, 64].
    n_dir : int
        Stratified camera directions per axis, in [1, 64].
    shift : (su, sv, sa, sb)
        Each in [0, 1): moves the whole stratified grid by a fraction of a
        cell (a Cranley-Patterson rotation); draw it from a seeded generator
        with :meth:`with_seed` to get independent replicas.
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
        """Samples per pixel, ``n_pos^2 n_dir^2``."""
        return self.n_pos ** 2 * self.n_dir ** 2

    def with_seed(self, seed: int) -> "Sampling":
        """The same sampling with a ``shift`` drawn from ``numpy.random.default_rng(seed)``."""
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


def _minabs(f: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.where(np.abs(f) < np.abs(b), f, b)


def cell_edges(q: np.ndarray, alive: np.ndarray, axis: int) -> np.ndarray:
    """Limited neighbour difference of ``q`` along ``axis`` (the edge of a sample's cell image).

    Interior samples: the smaller in magnitude of the forward and backward
    differences (the smooth side of a slope jump at a dot edge, whichever
    its sign); border samples: the smaller of their one difference and the
    next one inward; dead neighbours are skipped (see
    :func:`passive3d.render.kernels._cell_edge`).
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
    e = _limit(fwd, bwd)
    e = np.where(af, e, 0.0)
    return np.moveaxis(e, -1, axis)


def _limit(f: np.ndarray, b: np.ndarray) -> np.ndarray:
    """:func:`_minabs` that treats NaN (a dead neighbour) as absent."""
    nf, nb_ = np.isnan(f), np.isnan(b)
    f0, b0 = np.nan_to_num(f), np.nan_to_num(b)
    return np.where(nf & nb_, 0.0, np.where(nf, b0, np.where(nb_, f0, _minabs(f0, b0))))


def _sector_or_triangle(ax, ay, bx, by, r):
    """Signed area of the disc ``|q| <= r`` inside the triangle (0, A, B)."""
    dx, dy = bx - ax, by - ay
    a = dx * dx + dy * dy
    a_safe = np.where(a > 0, a, 1.0)
    bq = ax * dx + ay * dy
    c = ax * ax + ay * ay - r * r
    disc = bq * bq - a * c
    s = np.sqrt(np.maximum(disc, 0.0))
    t0 = np.clip((-bq - s) / a_safe, 0.0, 1.0)
    t1 = np.clip((-bq + s) / a_safe, 0.0, 1.0)
    crosses = (a > 0) & (disc > 0) & (t1 > t0)
    t0 = np.where(crosses, t0, 1.0)
    t1 = np.where(crosses, t1, 1.0)
    px, py = ax + t0 * dx, ay + t0 * dy
    qx, qy = ax + t1 * dx, ay + t1 * dy
    rr = 0.5 * r * r
    return (rr * np.arctan2(ax * py - ay * px, ax * px + ay * py)
            + 0.5 * (px * qy - py * qx)
            + rr * np.arctan2(qx * by - qy * bx, qx * bx + qy * by))


def line_chord(qx, qy, r, ux, uy, e1x, e1y, k):
    """Line ``k`` of :data:`BOX_LINES` across a thin footprint, against the disc ``|q| <= r``.

    The line runs along the unit edge direction ``u`` through
    ``p = q + b e1`` (``b`` the line's midpoint offset in ``[-1/2, 1/2]``).
    Plain arithmetic: scalars (compiled in :mod:`passive3d.render.kernels`)
    or arrays (:func:`_lines`) alike.

    Parameters
    ----------
    qx, qy : float or ndarray
        Footprint centre relative to the disc's centre.
    r : float or ndarray
        Disc radius.
    ux, uy : float or ndarray
        Unit direction of the footprint's longer edge.
    e1x, e1y : float or ndarray
        The shorter edge.
    k : int
        Line index in ``[0, BOX_LINES)``.

    Returns
    -------
    h2
        Squared half-length of the line's chord of the disc (not positive: the line misses it).
    along
        ``p · u``: the chord spans ``-along ± sqrt(h2)`` along ``u``.
    """
    b = (k + 0.5) / BOX_LINES - 0.5
    px = qx + b * e1x
    py = qy + b * e1y
    perp = px * uy - py * ux
    return r * r - perp * perp, px * ux + py * uy


def _lines(qx, qy, r, e0x, e0y, e1x, e1y):
    """Disc fraction of a thin footprint: exact chords along ``e0``, midpoint lines across."""
    L2 = e0x * e0x + e0y * e0y
    L = np.sqrt(np.where(L2 > 0, L2, 1.0))
    ux, uy = e0x / L, e0y / L
    acc = np.zeros(np.broadcast_shapes(np.shape(qx), np.shape(L)))
    for k in range(BOX_LINES):
        h2, along = line_chord(qx, qy, r, ux, uy, e1x, e1y, k)
        h = np.sqrt(np.maximum(h2, 0.0))
        lo = np.maximum((-along - h) / L, -0.5)
        hi = np.minimum((-along + h) / L, 0.5)
        acc = acc + np.where((h2 > 0) & (hi > lo), hi - lo, 0.0)
    point = (qx * qx + qy * qy <= r * r).astype(float)
    return np.where(L2 > 0, acc / BOX_LINES, point)


def coverage(qx, qy, radius, e0x, e0y, e1x, e1y) -> np.ndarray:
    """Fraction of a parallelogram footprint inside the disc ``|q| <= radius``.

    The footprint is ``q + a e0 + b e1`` for ``a, b`` uniform in
    ``[-1/2, 1/2]``: the image of a sample's position cell under a map that
    is linear across the cell, with edges ``e0, e1`` (the limited neighbour
    differences along the two position axes). Its area inside the disc is
    the exact polygon/disc intersection: a signed sum over the four edges of
    the disc's part of the triangle (disc centre, edge), each a triangle
    where the edge runs inside the disc and a circular sector where it runs
    outside. Footprints thinner than :data:`AREA_SWITCH` of the disc use
    exact chords along the longer edge and :data:`BOX_LINES` lines across
    it (exact for a line); both edges zero is a plain hit test. A footprint
    that is not finite (a steep flank spreads the cell over everything)
    gets no light.

    Integrated over ``q`` the coverage is exactly the disc's area, so the
    estimator spreads each sample's light without creating or losing any.
    """
    swap = e1x * e1x + e1y * e1y > e0x * e0x + e0y * e0y
    e0x, e1x = np.where(swap, e1x, e0x), np.where(swap, e0x, e1x)
    e0y, e1y = np.where(swap, e1y, e0y), np.where(swap, e0y, e1y)
    r = radius
    ok = np.isfinite(e0x * e0x + e0y * e0y) & np.isfinite(e1x) & np.isfinite(e1y)
    det = e0x * e1y - e0y * e1x
    # the footprint lies within its half-diagonal of q: wholly outside or inside the disc
    half_diag = 0.5 * np.sqrt(np.maximum((e0x + e1x) ** 2 + (e0y + e1y) ** 2, (e0x - e1x) ** 2 + (e0y - e1y) ** 2))
    dist = np.sqrt(qx * qx + qy * qy)
    outside = (half_diag > 0) & (dist >= r + half_diag)
    inside = (half_diag > 0) & (dist + half_diag <= r)
    big = ok & (np.abs(det) >= AREA_SWITCH * r * r)
    hx, hy, kx, ky = 0.5 * e0x, 0.5 * e0y, 0.5 * e1x, 0.5 * e1y
    vx = (qx - hx - kx, qx + hx - kx, qx + hx + kx, qx - hx + kx)
    vy = (qy - hy - ky, qy + hy - ky, qy + hy + ky, qy - hy + ky)
    area = np.zeros(np.broadcast_shapes(np.shape(qx), np.shape(det)))
    for i in range(4):
        j = (i + 1) % 4
        area = area + _sector_or_triangle(vx[i], vy[i], vx[j], vy[j], r)
    frac = np.clip(area / np.where(big, det, 1.0), 0.0, 1.0)
    c = np.where(big, frac, np.where(ok, _lines(qx, qy, r, e0x, e0y, e1x, e1y), 0.0))
    return np.where(ok & outside, 0.0, np.where(ok & inside, 1.0, c))


def integrate_pixels(qx, qy, radius, weight, alive, smooth: bool = True
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixel value, lost and missed fractions from per-sample light coordinates.

    Arrays are shaped ``(..., n_pos, n_pos, n_dir, n_dir)``; the last four
    axes are the sample grid. ``smooth=False`` counts plain hits instead
    (the unbiased but slowly converging indicator estimator).
    """
    if smooth:
        e0x, e0y = cell_edges(qx, alive, -3), cell_edges(qy, alive, -3)  # along the pixel's x
        e1x, e1y = cell_edges(qx, alive, -4), cell_edges(qy, alive, -4)  # along the pixel's y
        c = coverage(qx, qy, radius, e0x, e0y, e1x, e1y)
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
    ``progress(done, total)`` (optional) is told the rows done of ``grid.ny``.
    """
    value = np.zeros(grid.shape)
    lost = np.zeros(grid.shape)
    missed = np.zeros(grid.shape)
    done = Steps(progress, grid.ny)
    for r0 in range(0, grid.ny, rows_per_chunk):
        rows = slice(r0, min(r0 + rows_per_chunk, grid.ny))
        x0, y0, ax, ay = camera_samples(grid, cam, sampling, rows)
        shape = x0.shape
        ex, ey, lx, ly, alive = backward(x0.ravel(), y0.ravel(), -ax.ravel(), -ay.ravel())
        qx, qy, rad, w = evaluate_light(light, ex, ey, lx, ly)
        v, lo, mi = integrate_pixels(*(t.reshape(shape) for t in (qx, qy, rad, w)),
                                     np.asarray(alive).reshape(shape), smooth)
        value[rows], lost[rows], missed[rows] = v, lo, mi
        done.advance(rows.stop - rows.start)
    return value, lost, missed
