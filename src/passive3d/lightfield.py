"""The :class:`Lightfield`: a flatland lightfield binned over (α_out, x_out).

One type for every producer: the geometric renderer
(:func:`passive3d.render.lightfield.lightfield`, rays traced through a target
or a display) and the wave-optics study (:mod:`passive3d.wave.lightfield`,
Eq. 42 and its geometric counterpart). Both index their values the same way,
``values[α, x]``: rows are outgoing tangents α_out (increasing), columns are
positions x_out at z = 0 (increasing), so ``imshow(values, origin="lower",
extent=lf.extent)`` shows x across and α up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ConfigError


def edges_from_centres(centres: np.ndarray) -> np.ndarray:
    """Bin edges of a uniform grid of bin centres.

    Parameters
    ----------
    centres : ndarray, shape (n,)
        Uniformly increasing bin centres, ``n >= 2``.

    Returns
    -------
    ndarray, shape (n + 1,)
        ``centres - step/2`` followed by ``centres[-1] + step/2``, with
        ``step = centres[1] - centres[0]``.
    """
    c = np.asarray(centres, dtype=np.float64)
    step = c[1] - c[0]
    return np.concatenate([c - step / 2, [c[-1] + step / 2]])


@dataclass(frozen=True)
class Lightfield:
    """A binned flatland lightfield ``L(x_out, α_out)``.

    Parameters
    ----------
    values : ndarray, shape (n_alpha, n_x)
        Exiting power density per unit tangent α_out in each bin, indexed
        ``values[α, x]`` (rows: α, columns: x). The normalisation is the
        producer's: the renderer's is relative to the incident density per
        unit x (a flat mirror gives 1 inside its band), the wave study's a
        fraction of the layer's power (``Σ values · dalpha`` is the fraction
        that lands on the grid).
    x_edges : ndarray, shape (n_x + 1,)
        Bin edges in x_out (m), increasing.
    a_edges : ndarray, shape (n_alpha + 1,)
        Bin edges in α_out (tangent), increasing.
    alpha : ndarray, shape (n_alpha,), optional
        The tangent each row stands for; default the centres of ``a_edges``.
        The wave study evaluates rows at these tangents exactly.
    alpha_in : float
        Incident direction tangent.
    delta_a : float
        Angular resolution (tangent) the values were blurred with; 0 for none.
    lost : float
        Fraction of the entering rays that left an aperture (renderer).
    outside : float
        Fraction that exited outside the binned window (renderer).
    side : str
        ``"target"`` or ``"display"`` for rendered lightfields, ``""`` otherwise.
    optics : str
        ``"paraxial"`` or ``"exact"`` (renderer), ``"wave"`` or ``"geometric"``
        (wave study).

    Raises
    ------
    ConfigError
        If the edges are not increasing 1D arrays matching ``values``'s shape.
    """

    values: np.ndarray
    x_edges: np.ndarray
    a_edges: np.ndarray
    alpha: np.ndarray | None = None
    alpha_in: float = 0.0
    delta_a: float = 0.0
    lost: float = 0.0
    outside: float = 0.0
    side: str = ""
    optics: str = ""

    def __post_init__(self) -> None:
        v = np.asarray(self.values)
        xe, ae = np.asarray(self.x_edges), np.asarray(self.a_edges)
        if v.ndim != 2 or xe.ndim != 1 or ae.ndim != 1 or v.shape != (ae.size - 1, xe.size - 1):
            raise ConfigError(f"lightfield values {v.shape} need edges of (n_alpha + 1, n_x + 1) entries, "
                              f"got {ae.shape} and {xe.shape}")
        if np.any(np.diff(xe) <= 0) or np.any(np.diff(ae) <= 0):
            raise ConfigError("lightfield bin edges must increase")
        alpha = 0.5 * (ae[1:] + ae[:-1]) if self.alpha is None else np.asarray(self.alpha)
        if alpha.shape != (v.shape[0],):
            raise ConfigError(f"lightfield alpha has shape {alpha.shape}, its values {v.shape[0]} rows")
        object.__setattr__(self, "alpha", alpha)

    @property
    def shape(self) -> tuple[int, int]:
        """``(n_alpha, n_x)``."""
        return self.values.shape

    @property
    def x(self) -> np.ndarray:
        """Bin centres in x_out (m), shape (n_x,)."""
        return 0.5 * (self.x_edges[1:] + self.x_edges[:-1])

    @property
    def dalpha(self) -> float:
        """Step of the α grid (tangent): ``alpha[1] - alpha[0]``."""
        return float(self.alpha[1] - self.alpha[0])

    @property
    def mass(self) -> np.ndarray:
        """Fraction of the power in each (α, x) bin, ``values · dalpha``, shape (n_alpha, n_x)."""
        return self.values * self.dalpha

    @property
    def on_grid(self) -> float:
        """Fraction of the power that lands on the (α, x) grid."""
        return float(self.mass.sum())

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``imshow`` extent ``(x0, x1, α0, α1)`` with x in mm and α (tangent) on the vertical axis."""
        return (self.x_edges[0] * 1e3, self.x_edges[-1] * 1e3, self.a_edges[0], self.a_edges[-1])
