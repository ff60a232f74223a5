"""Compiled (numba) passes of the front-layer QP's solvers.

:func:`_k_rhs`, :func:`_k_delta` and :func:`_k_update` are one fused pass
each per ADMM half-iteration (:mod:`passive3d.design.qp.admm`), with the
scalar soft-box prox :func:`_soft_box_1` of the softened Eq. (18);
:func:`_k_hessian_apply` applies the cost's Hessian for the
conjugate-gradient polish (:mod:`passive3d.design.qp.polish`). The
operators match :mod:`passive3d.design.qp.operators` (Neumann second
differences, mixed difference at cell centres).

Serial on purpose: a pass takes 0.1-1.5 ms, and on the loaded 2-core machine
the numba-parallel versions measured 36x (192x108) and 7x (384x216) slower.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ...jit import KERNEL_OPTIONS


@nb.njit(**KERNEL_OPTIONS, inline="always")
def _soft_box_1(a, lo, hi, g, S):
    """Scalar prox of 1/2 (v-a)^2 + g/2 [(v-hi)_+^2 + (lo-v)_+^2] over |v| <= S."""
    v = a
    if a > hi or a < lo:
        vb = (a + g * (hi + lo)) / (1.0 + 2.0 * g)
        if vb > hi and vb < lo:
            v = vb
        elif a > hi:
            vu = (a + g * hi) / (1.0 + g)
            if vu >= lo:
                v = vu
        else:
            vl = (a + g * lo) / (1.0 + g)
            if vl <= hi:
                v = vl
    if v > S:
        v = S
    elif v < -S:
        v = -S
    return v


@nb.njit(**KERNEL_OPTIONS)
def _k_rhs(u1, u2, u3, v1, v2, l1, l2, l3, m1, m2, dx, dy, sigma, out):
    """``out = Lxx(u1-l1) + Lyy(u2-l2) + 2 Mxy'(u3-l3) + σ (Dx'(v1-m1) + Dy'(v2-m2))``."""
    ny, nx = out.shape
    ixx = 1.0 / (dx * dx)
    iyy = 1.0 / (dy * dy)
    ixy = 2.0 / (dx * dy)
    sx = sigma / dx
    sy = sigma / dy
    for i in nb.prange(ny):
        for j in range(nx):
            a = u1[i, j] - l1[i, j]
            acc = 0.0
            if j > 0:
                acc += (u1[i, j - 1] - l1[i, j - 1] - a) * ixx
                acc += (v1[i, j - 1] - m1[i, j - 1]) * sx
            if j < nx - 1:
                acc += (u1[i, j + 1] - l1[i, j + 1] - a) * ixx
                acc -= (v1[i, j] - m1[i, j]) * sx
            b = u2[i, j] - l2[i, j]
            if i > 0:
                acc += (u2[i - 1, j] - l2[i - 1, j] - b) * iyy
                acc += (v2[i - 1, j] - m2[i - 1, j]) * sy
            if i < ny - 1:
                acc += (u2[i + 1, j] - l2[i + 1, j] - b) * iyy
                acc -= (v2[i, j] - m2[i, j]) * sy
            # Mxy' c at node (i, j): c[i-1,j-1] - c[i,j-1] - c[i-1,j] + c[i,j]
            c = 0.0
            if i > 0 and j > 0:
                c += u3[i - 1, j - 1] - l3[i - 1, j - 1]
            if i < ny - 1 and j > 0:
                c -= u3[i, j - 1] - l3[i, j - 1]
            if i > 0 and j < nx - 1:
                c -= u3[i - 1, j] - l3[i - 1, j]
            if i < ny - 1 and j < nx - 1:
                c += u3[i, j] - l3[i, j]
            out[i, j] = acc + c * ixy


@nb.njit(**KERNEL_OPTIONS)
def _k_delta(rhs, prev, out):
    """``out = rhs - prev`` (rounded to ``out``'s precision), then ``prev = rhs``."""
    ny, nx = rhs.shape
    for i in range(ny):
        for j in range(nx):
            out[i, j] = rhs[i, j] - prev[i, j]
            prev[i, j] = rhs[i, j]


@nb.njit(**KERNEL_OPTIONS)
def _k_update(z, u1, u2, u3, v1, v2, l1, l2, l3, m1, m2, du1, du2, du3, dv1, dv2,
              wxx, wyy, px, py, cxx, cyy, ccc, lox, hix, loy, hiy, dx, dy, rho, alpha, soft, g, S, sigma,
              norms, check):
    """Relaxed u/v updates (closed-form proxes) and dual ascent, in one pass.

    ``cxx, cyy, ccc`` are the reciprocals ``1/(w + ρ)`` of the data proxes;
    ``px, py`` the target powers of ``-∂xx z`` and ``-∂yy z`` per node.
    With ``check``, writes the u/v changes into ``du*``/``dv*`` and the squared
    norms ``|Kz - u|^2, |Kz|^2, |u|^2, |λ|^2`` (in the splitting's metric) into
    ``norms``; otherwise skips that bookkeeping.
    """
    ny, nx = z.shape
    ixx = 1.0 / (dx * dx)
    iyy = 1.0 / (dy * dy)
    ixy = 1.0 / (dx * dy)
    idx = 1.0 / dx
    idy = 1.0 / dy
    beta = 1.0 - alpha
    rows = np.zeros((ny, 4))
    for i in nb.prange(ny):
        npr = 0.0
        nk = 0.0
        nu = 0.0
        nl = 0.0
        for j in range(nx):
            zc = z[i, j]
            # Lxx, Lyy (Neumann symmetric)
            k1 = 0.0
            if j > 0:
                k1 += (z[i, j - 1] - zc) * ixx
            if j < nx - 1:
                k1 += (z[i, j + 1] - zc) * ixx
            k2 = 0.0
            if i > 0:
                k2 += (z[i - 1, j] - zc) * iyy
            if i < ny - 1:
                k2 += (z[i + 1, j] - zc) * iyy
            r = alpha * k1 + beta * u1[i, j]
            uo = u1[i, j]
            un = (rho * (r + l1[i, j]) - wxx[i, j] * px[i, j]) * cxx[i, j]
            u1[i, j] = un
            l1[i, j] += r - un
            if check:
                du1[i, j] = un - uo
                npr += (k1 - un) ** 2
                nk += k1 * k1
                nu += un * un
                nl += l1[i, j] ** 2
            r = alpha * k2 + beta * u2[i, j]
            uo = u2[i, j]
            un = (rho * (r + l2[i, j]) - wyy[i, j] * py[i, j]) * cyy[i, j]
            u2[i, j] = un
            l2[i, j] += r - un
            if check:
                du2[i, j] = un - uo
                npr += (k2 - un) ** 2
                nk += k2 * k2
                nu += un * un
                nl += l2[i, j] ** 2
            if i < ny - 1 and j < nx - 1:
                k3 = (z[i + 1, j + 1] - z[i + 1, j] - z[i, j + 1] + zc) * ixy
                r = alpha * k3 + beta * u3[i, j]
                uo = u3[i, j]
                un = rho * (r + l3[i, j]) * ccc[i, j]
                u3[i, j] = un
                l3[i, j] += r - un
                if check:
                    du3[i, j] = un - uo
                    npr += 2.0 * (k3 - un) ** 2
                    nk += 2.0 * k3 * k3
                    nu += 2.0 * un * un
                    nl += 2.0 * l3[i, j] ** 2
            if j < nx - 1:
                s = (z[i, j + 1] - zc) * idx
                r = alpha * s + beta * v1[i, j]
                vo = v1[i, j]
                b = r + m1[i, j]
                if soft:
                    vn = _soft_box_1(b, lox[i, j], hix[i, j], g, S)
                else:
                    vn = min(max(b, lox[i, j]), hix[i, j])
                v1[i, j] = vn
                m1[i, j] += r - vn
                if check:
                    dv1[i, j] = vn - vo
                    npr += sigma * (s - vn) ** 2
                    nk += sigma * s * s
                    nu += sigma * vn * vn
                    nl += sigma * m1[i, j] ** 2
            if i < ny - 1:
                s = (z[i + 1, j] - zc) * idy
                r = alpha * s + beta * v2[i, j]
                vo = v2[i, j]
                b = r + m2[i, j]
                if soft:
                    vn = _soft_box_1(b, loy[i, j], hiy[i, j], g, S)
                else:
                    vn = min(max(b, loy[i, j]), hiy[i, j])
                v2[i, j] = vn
                m2[i, j] += r - vn
                if check:
                    dv2[i, j] = vn - vo
                    npr += sigma * (s - vn) ** 2
                    nk += sigma * s * s
                    nu += sigma * vn * vn
                    nl += sigma * m2[i, j] ** 2
        rows[i, 0] = npr
        rows[i, 1] = nk
        rows[i, 2] = nu
        rows[i, 3] = nl
    if check:
        for k in range(4):
            norms[k] = rows[:, k].sum()


@nb.njit(**KERNEL_OPTIONS)
def _k_hessian_apply(z, wxx, wyy, wc, dx, dy, t1, t2, t3, out):
    """``out = Q z`` with ``Q = Lxx Wxx Lxx + Lyy Wyy Lyy + 2 Mxy' Wc Mxy`` (the cost's Hessian)."""
    ny, nx = z.shape
    ixx = 1.0 / (dx * dx)
    iyy = 1.0 / (dy * dy)
    ixy = 1.0 / (dx * dy)
    for i in range(ny):
        for j in range(nx):
            zc = z[i, j]
            k1 = 0.0
            if j > 0:
                k1 += z[i, j - 1] - zc
            if j < nx - 1:
                k1 += z[i, j + 1] - zc
            t1[i, j] = wxx[i, j] * k1 * ixx
            k2 = 0.0
            if i > 0:
                k2 += z[i - 1, j] - zc
            if i < ny - 1:
                k2 += z[i + 1, j] - zc
            t2[i, j] = wyy[i, j] * k2 * iyy
            if i < ny - 1 and j < nx - 1:
                t3[i, j] = wc[i, j] * (z[i + 1, j + 1] - z[i + 1, j] - z[i, j + 1] + zc) * ixy
    for i in range(ny):
        for j in range(nx):
            a = t1[i, j]
            acc = 0.0
            if j > 0:
                acc += (t1[i, j - 1] - a) * ixx
            if j < nx - 1:
                acc += (t1[i, j + 1] - a) * ixx
            b = t2[i, j]
            if i > 0:
                acc += (t2[i - 1, j] - b) * iyy
            if i < ny - 1:
                acc += (t2[i + 1, j] - b) * iyy
            c = 0.0
            if i > 0 and j > 0:
                c += t3[i - 1, j - 1]
            if i < ny - 1 and j > 0:
                c -= t3[i, j - 1]
            if i > 0 and j < nx - 1:
                c -= t3[i - 1, j]
            if i < ny - 1 and j < nx - 1:
                c += t3[i, j]
            out[i, j] = acc + 2.0 * c * ixy

