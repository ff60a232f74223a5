"""BRDFs as micro-facet bumps (paper Sec. 3.2).

A BRDF of a dot of size Δd is realised by a bump whose distribution of
slopes *is* the BRDF (micro-facet model). In the paraxial model a facet of
slope ``s`` reflects a ray ``α_in`` to ``α_in + 2 s``, so the BRDF is a
function of the half-vector ``h = (α_out - α_in) / 2`` (ERRATA 6).

Meaning of "width" (ERRATA 5)
-----------------------------
Throughout passive3d the width ``β`` of a lobe is the **half-width of its
facet-slope distribution**, i.e. of the half-vector lobe: the bump's slopes
cover ``[-β, β]``. Reflected light for a fixed ``α_in`` therefore spreads over
``α_out ∈ α_in + 2 s0 + [-2β, 2β]`` (twice as wide, since reflection doubles
slopes). The Eq. (7) paraboloid ``(β/Δd)(x - x0)^2`` has exactly this slope
range over a dot.

Cropping (Fig. 5b)
------------------
Under lighting and viewing tangents within ``[-Ω_M, Ω_M]`` only half-vectors
``|h| <= Ω_M`` are ever seen, so facet slopes beyond Ω_M waste light. A
cropped lobe keeps only the slopes ``[-min(β, Ω_M), min(β, Ω_M)]``: its shape
inside the visible window is unchanged (a uniform lobe stays uniform, a
Gaussian lobe is truncated), and all of the dot's light goes to visible
directions.

Lobe shapes
-----------
* ``uniform``: slopes uniform over ``[-β, β]`` (Eq. 6-7): a paraboloid bump.
* ``gaussian``: slopes normally distributed with standard deviation ``β/2``,
  truncated to ``[-β, β]`` (a glossy lobe); the bump is the integral of the
  quantile function along each axis.

A 2D bump is separable, ``ζ(u, v) = g_x(u) + g_y(v)``, so its slope
distribution is the product of the two axis lobes: isotropic lobes have
``β_x = β_y``, anisotropic ones differ (Figs. 13, 15), a mirror has both zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr, ndtri

from .errors import SceneError

LOBES = ("uniform", "gaussian")


@dataclass(frozen=True)
class Brdf:
    """A half-vector BRDF realised by a separable micro-bump.

    Parameters
    ----------
    name : str
        Label, e.g. ``"mirror"`` or ``"aniso-x"``.
    beta_x, beta_y : float
        Half-widths of the facet-slope distribution along x and y
        (dimensionless tangents; see the module docstring).
    lobe : {"uniform", "gaussian"}
        Shape of each axis' slope distribution.
    """

    name: str
    beta_x: float = 0.0
    beta_y: float = 0.0
    lobe: str = "uniform"

    def __post_init__(self) -> None:
        for axis, b in (("beta_x", self.beta_x), ("beta_y", self.beta_y)):
            if not (isinstance(b, (int, float)) and math.isfinite(b) and 0.0 <= b < 1.0):
                raise SceneError(f"BRDF {self.name!r}: {axis} must be in [0, 1), got {b!r}")
        if self.lobe not in LOBES:
            raise SceneError(f"BRDF {self.name!r}: lobe must be one of {LOBES}, got {self.lobe!r}")

    @property
    def is_mirror(self) -> bool:
        """Whether the lobe has zero width on both axes (a flat mirror dot)."""
        return self.beta_x == 0.0 and self.beta_y == 0.0

    @property
    def max_slope(self) -> float:
        """S_BRDF: the largest |slope| of the bump along either axis."""
        return max(self.beta_x, self.beta_y)

    def cropped(self, angular_range: float) -> "Brdf":
        """The same lobe with both half-widths clipped to the visible half-vectors ``|h| <= Ω_M`` (Fig. 5b).

        Parameters
        ----------
        angular_range : float
            Ω_M, the display's angular range (tangent).

        Returns
        -------
        Brdf
            A new BRDF of the same name and lobe.
        """
        return Brdf(
            self.name,
            min(self.beta_x, angular_range),
            min(self.beta_y, angular_range),
            self.lobe,
        )

    def to_json(self) -> dict:
        """The BRDF as a JSON-ready dict (``name``, ``beta_x``, ``beta_y``, ``lobe``)."""
        return {"name": self.name, "beta_x": self.beta_x, "beta_y": self.beta_y, "lobe": self.lobe}

    @classmethod
    def from_json(cls, d: dict) -> "Brdf":
        """The BRDF of a dict written by :meth:`to_json` (``lobe`` defaults to ``"uniform"``)."""
        return cls(str(d["name"]), float(d["beta_x"]), float(d["beta_y"]), str(d.get("lobe", "uniform")))


def mirror(name: str = "mirror") -> Brdf:
    """A perfect mirror: no bump."""
    return Brdf(name, 0.0, 0.0)


def isotropic(beta: float, name: str | None = None, lobe: str = "uniform") -> Brdf:
    """An isotropic lobe of half-width ``beta`` (Eq. 7 in 2D)."""
    return Brdf(name or f"iso-{beta:g}", beta, beta, lobe)


def anisotropic(beta: float, axis: str, minor: float = 0.0, name: str | None = None,
                lobe: str = "uniform") -> Brdf:
    """A lobe of half-width ``beta`` along ``axis`` ('x' or 'y') and ``minor`` across it."""
    if axis == "x":
        return Brdf(name or f"aniso-x-{beta:g}", beta, minor, lobe)
    if axis == "y":
        return Brdf(name or f"aniso-y-{beta:g}", minor, beta, lobe)
    raise SceneError(f"anisotropic axis must be 'x' or 'y', got {axis!r}")


# -- 1D profiles ------------------------------------------------------------

def _gaussian_quantile(q: np.ndarray) -> np.ndarray:
    """Quantile of a standard normal truncated to [-2, 2] (in units of σ)."""
    lo, hi = ndtr(-2.0), ndtr(2.0)
    return ndtri(lo + q * (hi - lo))


def bump_slope_1d(u: np.ndarray, beta: float, dot: float, lobe: str) -> np.ndarray:
    """Slope of a 1D bump at local coordinate ``u ∈ [-Δd/2, Δd/2]``.

    The slope is the lobe's quantile function of ``q = u/Δd + 1/2``, so a
    uniformly sampled dot has exactly the lobe's slope distribution.
    """
    if beta == 0.0:
        return np.zeros_like(u)
    q = np.clip(u / dot + 0.5, 0.0, 1.0)
    if lobe == "uniform":
        return beta * (2.0 * q - 1.0)
    # gaussian: σ = β/2, truncated at ±2σ = ±β
    return (beta / 2.0) * _gaussian_quantile(q)


def bump_height_1d(u: np.ndarray, beta: float, dot: float, lobe: str) -> np.ndarray:
    """Height of a 1D bump with zero mean over the dot (m).

    ``uniform``: ``(β/Δd)(u^2 - Δd^2/12)`` — Eq. (7) minus its mean.
    ``gaussian``: the integral of :func:`bump_slope_1d` (computed by a
    fine cumulative sum), minus its mean.
    """
    if beta == 0.0:
        return np.zeros_like(u)
    if lobe == "uniform":
        return (beta / dot) * (u * u - dot * dot / 12.0)
    t, h = _integrated(bump_slope_1d, beta, dot, lobe)
    h -= np.trapezoid(h, t) / dot
    return np.interp(u, t, h)


def _integrated(slope, beta: float, dot: float, lobe: str, n: int = 4097) -> tuple[np.ndarray, np.ndarray]:
    """``(t, h)``: a 1D profile's ``slope(t, beta, dot, lobe)`` integrated from the dot's left edge.

    Trapezoids on ``n`` samples across the dot.
    """
    t = np.linspace(-dot / 2, dot / 2, n)
    s = slope(t, beta, dot, lobe)
    return t, np.concatenate([[0.0], np.cumsum(0.5 * (s[1:] + s[:-1]) * np.diff(t))])


def fold_fraction(q: np.ndarray) -> np.ndarray:
    """Triangle map of the dot fraction ``q ∈ [0, 1]`` onto itself, covering ``[0, 1]`` twice.

    ``1/2 → 1`` over the first quarter, ``1 → 0`` over the middle half and
    ``0 → 1/2`` over the last quarter; ``|dF/dq| = 2`` everywhere, so a
    uniformly sampled dot visits every fraction equally often and a bump
    whose slope is the lobe's quantile of ``F(q)`` has the lobe's slope
    distribution, like :func:`bump_slope_1d`.
    """
    q = np.clip(q, 0.0, 1.0)
    return np.where(q < 0.25, 0.5 + 2.0 * q, np.where(q < 0.75, 1.5 - 2.0 * q, 2.0 * q - 1.5))


def display_bump_slope_1d(u: np.ndarray, beta: float, dot: float, lobe: str) -> np.ndarray:
    """Slope of the display's bump at ``u ∈ [-Δd/2, Δd/2]``: the lobe's quantile of :func:`fold_fraction`.

    Same slope distribution as Eq. (7)'s parabola (the BRDF depends on that
    distribution only, the dot being below the viewer's resolution), but the
    slope is continuous: it is the lobe's median (0) at both dot edges, rises
    to +β at a quarter, falls to -β at three quarters and comes back. A
    sampled SLM layer reproduces it without the slope jump the parabola has at
    every dot edge, which cell-sized slope differences smear into a narrower,
    peaked lobe; and its height is 0 at every dot edge for every material
    (:func:`display_bump_height_1d`), so dots of different lobes join without
    a height step.
    """
    if beta == 0.0:
        return np.zeros_like(np.asarray(u, dtype=float))
    q = np.clip(np.asarray(u, dtype=float) / dot + 0.5, 0.0, 1.0)
    return bump_slope_1d((fold_fraction(q) - 0.5) * dot, beta, dot, lobe)


def display_bump_height_1d(u: np.ndarray, beta: float, dot: float, lobe: str) -> np.ndarray:
    """Height of the display's bump (:func:`display_bump_slope_1d`), 0 at both dot edges (m).

    ``uniform``: ``2βΔd q^2`` for ``q <= 1/4``, ``βΔd (1/4 - 2 (q - 1/2)^2)``
    up to ``q = 3/4``, then ``2βΔd (1 - q)^2`` (``q = u/Δd + 1/2``).
    ``gaussian``: the integral of the slope (a fine cumulative sum).
    """
    u = np.asarray(u, dtype=float)
    if beta == 0.0:
        return np.zeros_like(u)
    q = np.clip(u / dot + 0.5, 0.0, 1.0)
    if lobe == "uniform":
        return beta * dot * np.where(q <= 0.25, 2.0 * q * q,
                                     np.where(q <= 0.75, 0.25 - 2.0 * (q - 0.5) ** 2,
                                              2.0 * (1.0 - q) ** 2))
    t, h = _integrated(display_bump_slope_1d, beta, dot, lobe)
    h -= np.linspace(0.0, h[-1], h.size)  # round-off of the (zero) total rise
    return np.interp(u, t, h)


# -- 2D bump fields ---------------------------------------------------------

def local_coordinates(x: np.ndarray, y: np.ndarray, dot_origin: tuple[float, float], dot: float
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Dot index ``(i, j)`` and local coordinates ``(u, v)`` of points ``(x, y)``.

    ``dot_origin`` is the centre ``(y0, x0)`` of dot ``[0, 0]``.
    """
    fj = (x - dot_origin[1]) / dot + 0.5
    fi = (y - dot_origin[0]) / dot + 0.5
    j = np.floor(fj).astype(np.intp)
    i = np.floor(fi).astype(np.intp)
    u = (fj - j - 0.5) * dot
    v = (fi - i - 0.5) * dot
    return i, j, u, v


def bump_field(x: np.ndarray, y: np.ndarray, materials: np.ndarray, brdfs: tuple[Brdf, ...],
               dot_origin: tuple[float, float], dot: float, slopes: bool = True
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Micro-bump height and slopes at arbitrary points.

    Parameters
    ----------
    x, y : ndarray
        Points (m), any matching shapes.
    materials : ndarray of int, shape (ny_dots, nx_dots)
        Index into ``brdfs`` per dot. Points outside the dot grid take the
        nearest dot's material.
    brdfs : tuple of Brdf
        The BRDF table.
    dot_origin : (y0, x0)
        Centre of dot ``[0, 0]`` (m).
    dot : float
        Dot size Δd (m).

    Returns
    -------
    height, slope_x, slope_y : ndarray
        Bump height (m) and its slopes at the points.
    """
    i, j, u, v = local_coordinates(x, y, dot_origin, dot)
    i = np.clip(i, 0, materials.shape[0] - 1)
    j = np.clip(j, 0, materials.shape[1] - 1)
    m = materials[i, j]
    h = np.zeros(np.broadcast(x, y).shape)
    sx = np.zeros_like(h)
    sy = np.zeros_like(h)
    for k, b in enumerate(brdfs):
        if b.is_mirror:
            continue
        sel = m == k
        if not np.any(sel):
            continue
        us, vs = u[sel], v[sel]
        h[sel] = bump_height_1d(us, b.beta_x, dot, b.lobe) + bump_height_1d(vs, b.beta_y, dot, b.lobe)
        if slopes:
            sx[sel] = bump_slope_1d(us, b.beta_x, dot, b.lobe)
            sy[sel] = bump_slope_1d(vs, b.beta_y, dot, b.lobe)
    return h, sx, sy


def lobe_density(h: np.ndarray, beta: float, lobe: str) -> np.ndarray:
    """Probability density of facet slope ``h`` along one axis (the half-vector lobe)."""
    h = np.asarray(h, dtype=float)
    if beta == 0.0:
        raise ValueError("a mirror lobe is a delta; it has no density")
    inside = np.abs(h) <= beta
    if lobe == "uniform":
        return np.where(inside, 1.0 / (2.0 * beta), 0.0)
    sigma = beta / 2.0
    norm = ndtr(2.0) - ndtr(-2.0)
    pdf = np.exp(-0.5 * (h / sigma) ** 2) / (sigma * math.sqrt(2 * math.pi) * norm)
    return np.where(inside, pdf, 0.0)
