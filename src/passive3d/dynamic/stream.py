"""The real-time Claim 1 path: SLM grey levels of both layers straight from a frame's scene.

:func:`passive3d.design.claim1` followed by :func:`passive3d.slm.encode_design`
builds both layers as float64 maps, resamples, wraps, quantises and checks
the sampling of every cell. For a sequence most of that repeats: the front
layer depends only on the base depth ``c`` and the shift ``t1``, and the
back layer's per-axis tables (the mapping ``f``, its bilinear depth
weights, the dots' 1D bump profiles, the separable mirror parabola) on
``c``, ``t1`` and the scene's grids and BRDF table, not on its depths or
materials. :class:`Claim1Stream` keeps those per ``c`` and writes each
layer's grey levels in one fused parallel pass (height, ``k z`` wrapped
modulo the period, rounded to the linear LUT's levels): the same numbers,
bit for bit, as the two-step path with a linear LUT and no flips (tested);
the front frame is reused while ``c`` does not change. The per-cell
Nyquist check of :func:`~passive3d.slm.encode_design` is not repeated per
frame: run it on a frame where the relief is largest.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from ..design.basrelief import (
    RESTORE_PEAKS,
    _clipped_parabola_1d,
    back_axes,
    front_window,
    mapping_g,
    powers,
    relief_tables,
)
from ..errors import ConfigError
from ..geometry import DisplayGeometry
from ..jit import KERNEL_OPTIONS
from ..scene import Scene
from ..slm.encoding import phase_per_height, wrap_period
from ..slm.kernels import wrap_grey
from ..slm.lut import Lut


@numba.njit(inline="always", **KERNEL_OPTIONS)
def _grey(z, k, period, inv_p, inv_s):  # pragma: no cover - compiled
    """The linear-LUT grey level of ``k z`` (the encoding stage's :func:`passive3d.slm.kernels.wrap_grey`)."""
    return np.uint8(wrap_grey(k * z, period, inv_p, inv_s)[1])


@numba.njit(parallel=True, **KERNEL_OPTIONS)
def _front_grey(hy, hx, k, period, step, out):  # pragma: no cover - compiled
    inv_p = 1.0 / period
    inv_s = 1.0 / step
    for i in numba.prange(hy.shape[0]):
        for j in range(hx.shape[0]):
            out[i, j] = _grey(hy[i] + hx[j], k, period, inv_p, inv_s)


@numba.njit(parallel=True, **KERNEL_OPTIONS)
def _column_lerp(depth, ix0, wx):  # pragma: no cover - compiled
    """``depth[a, b0] (1 - v) + depth[a, b1] v`` for every depth row ``a`` and SLM column."""
    dny, dnx = depth.shape
    nx = ix0.shape[0]
    out = np.empty((dny, nx))
    for a in numba.prange(dny):
        for j in range(nx):
            b0 = ix0[j]
            b1 = min(b0 + 1, dnx - 1)
            v = wx[j]
            out[a, j] = depth[a, b0] * (1 - v) + depth[a, b1] * v
    return out


@numba.njit(parallel=True, **KERNEL_OPTIONS)
def _back_grey(py, px, lerp, iy0, wy, materials, di, dj, hy, hx, c, k, period, step,
               out):  # pragma: no cover - compiled
    # the bilinear depth of claim1's kernel, its column step done once per depth row (same
    # operations in the same order, so the same bits)
    inv_p = 1.0 / period
    inv_s = 1.0 / step
    ny, nx = py.shape[0], px.shape[0]
    dny = lerp.shape[0]
    for i in numba.prange(ny):
        a0 = iy0[i]
        a1 = min(a0 + 1, dny - 1)
        w = wy[i]
        l0 = lerp[a0]
        l1 = lerp[a1]
        mrow = materials[di[i]]
        for j in range(nx):
            z = l0[j] * (1 - w) + l1[j] * w
            m = mrow[dj[j]]
            h = py[i] + px[j] + (z - c) + hx[m, j] + hy[m, i]
            out[i, j] = _grey(h, k, period, inv_p, inv_s)


@dataclass
class _Tables:
    """What a base depth fixes: the front frame and the back layer's per-axis tables."""

    key: tuple
    front: np.ndarray
    back: tuple = field(repr=False)


class Claim1Stream:
    """Claim 1 designs of a sequence's scenes, encoded to 8-bit SLM frames in one pass per layer.

    Parameters
    ----------
    geometry : DisplayGeometry
        The display; both layers on its SLM grid.
    t1 : (t1x, t1y)
        Claim 1's lens shift (tangents).
    lut : Lut, optional
        A linear grey-to-phase table; default linear over the display's phase range.
    bump_profile : {"folded", "parabola"}
        The back layer's micro-bumps, as :func:`passive3d.design.claim1`'s (default folded).
    restore_peaks : float
        Gain of the folded kinks' restoration, as :func:`passive3d.design.claim1`'s.
    dark_outside : bool
        Dark back layer beyond the footprint's image, as :func:`passive3d.design.claim1`'s.
    """

    def __init__(self, geometry: DisplayGeometry, t1: tuple[float, float] = (0.0, 0.0), lut: Lut | None = None,
                 bump_profile: str = "folded", restore_peaks: float = RESTORE_PEAKS,
                 dark_outside: bool = True):
        if bump_profile not in ("folded", "parabola"):
            raise ConfigError(f"bump_profile must be 'folded' or 'parabola', got {bump_profile!r}")
        self.bump_profile = bump_profile
        self.restore_peaks = float(restore_peaks)
        self.dark_outside = bool(dark_outside)
        self.geometry = geometry
        self.t1 = np.asarray(t1, dtype=float)
        self.lut = lut or Lut.for_range(geometry.phase_range)
        if self.lut.step is None:
            raise ConfigError("the real-time Claim 1 path needs a linear LUT")
        self.period = wrap_period(geometry.phase_range)
        self.k_front = phase_per_height("front", geometry.wavelength)
        self.k_back = phase_per_height("back", geometry.wavelength)
        self.grid = geometry.slm_grid()
        self._tables: _Tables | None = None

    def _prepare(self, scene: Scene, c: float) -> _Tables:
        key = (c, scene.grid, scene.dot_grid, scene.brdfs)
        if self._tables is not None and self._tables.key == key:
            return self._tables
        g = self.geometry
        D, S, bg = g.layer_distance, g.slope_bound, self.grid
        t1 = self.t1
        p1 = powers(c, D)[0]
        xmin, xmax, ymin, ymax = scene.footprint
        gx0, gy0 = mapping_g(c, D, t1, np.array(xmin), np.array(ymin))
        gx1, gy1 = mapping_g(c, D, t1, np.array(xmax), np.array(ymax))
        back_win = (float(min(gx0, gx1)), float(max(gx0, gx1)), float(min(gy0, gy1)), float(max(gy0, gy1)))
        # claim1's front window, clipped beyond at the front SLM's own bound
        win = front_window(scene, g, bg)
        fx1 = _clipped_parabola_1d(bg.x, p1, t1[0], win[0], win[1], g.front_slope_bound)
        fy1 = _clipped_parabola_1d(bg.y, p1, t1[1], win[2], win[3], g.front_slope_bound)
        front = np.empty(bg.shape, dtype=np.uint8)
        _front_grey(fy1, fx1, self.k_front, self.period, self.lut.step, front)
        py, px, fy, fx = back_axes(scene, g, c, t1, bg, back_win, True, self.dark_outside)
        # claim1's relief lookups and bumps (folded: their kinks restored for the back cells
        # seen on the target)
        iy0, wy, ix0, wx, di, dj, hy, hx = relief_tables(
            scene, fx, fy, self.bump_profile, (c / D) * float(min(bg.pitch)), self.restore_peaks, S * D / c)
        self._tables = _Tables(key, front, (py, px, iy0, wy, ix0, wx, di, dj, hy, hx))
        return self._tables

    def frame(self, scene: Scene, c: float | None = None,
              out: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Grey levels of both layers for ``scene``'s Claim 1 design.

        Parameters
        ----------
        scene : Scene
            The frame's target.
        c : float, optional
            Base depth (m); default the scene's median depth, as :func:`passive3d.design.claim1`.
        out : ndarray of uint8, shape geometry.slm_shape, optional
            Where the back frame is written (default a new array).

        Returns
        -------
        front, back : ndarray of uint8, shape geometry.slm_shape
            The front frame (shared while ``c`` stays the same: do not modify) and the back frame.
        """
        if c is None:
            c = float(np.median(scene.depth))
        tb = self._prepare(scene, c)
        py, px, iy0, wy, ix0, wx, di, dj, hy, hx = tb.back
        back = np.empty(self.grid.shape, dtype=np.uint8) if out is None else out
        lerp = _column_lerp(scene.depth, ix0, wx)
        _back_grey(py, px, lerp, iy0, wy, scene.materials.astype(np.intp), di, dj, hy, hx,
                   c, self.k_back, self.period, self.lut.step, back)
        return tb.front, back
