"""Numba kernels of the projected-Newton refinement: per-triangle PSD Hessians in closed form.

The barrier of a triangle is an isotropic function of the singular values
``s1 >= s2 > 0`` of its Jacobian ``J = U diag(s1, s2) V^T``,
``psi = alpha (s1^2 + s2^2) + beta (s1^-2 + s2^-2)`` (the symmetric
Dirichlet energy for ``alpha = beta = 1``, Sander's squared L2 stretch
``|J^-1|^2 / 2`` for ``alpha = 0, beta = 1/2``). Its Hessian in ``J`` has
the analytic eigensystem of Smith, de Goes and Kim ("Analytic eigensystems
for isotropic distortion energies", ACM TOG 2019), in 2D: the scaling
modes ``U diag(1, 0) V^T`` and ``U diag(0, 1) V^T`` with eigenvalues
``psi_11, psi_22`` (``psi_12 = 0`` here), the twist ``U [[0, -1], [1, 0]] V^T
/ sqrt 2`` with ``(psi_1 + psi_2) / (s1 + s2)`` and the flip
``U [[0, 1], [1, 0]] V^T / sqrt 2`` with ``(psi_1 - psi_2) / (s1 - s2)``.
Clamping the negative ones at zero makes each triangle's 6 x 6 Hessian
positive semi-definite (projected Newton), with no eigensolver.

The stress term's Hessian is kept per vertex (2 x 2 blocks): the landmark
positions are held fixed in it (see :mod:`flatscan.core.refine._newton`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from flatscan.core.refine._kernels import DET_MIN, _jac

__all__ = ["barrier_hessian", "stress_hessian", "stress_scale"]


@njit(cache=True, inline="always")
def _svd2(j00, j01, j10, j11):
    """``J = U diag(s1, s2) V^T`` with rotations U (angle phi) and V (angle theta); s2 < 0 when det J < 0."""
    e, f = 0.5 * (j00 + j11), 0.5 * (j00 - j11)
    g, h = 0.5 * (j10 + j01), 0.5 * (j10 - j01)
    q, r = np.sqrt(e * e + h * h), np.sqrt(f * f + g * g)
    a1, a2 = np.arctan2(g, f), np.arctan2(h, e)
    return q + r, q - r, 0.5 * (a2 + a1), 0.5 * (a2 - a1)


@njit(cache=True)
def barrier_hessian(X, F, R, Aw, alpha, beta, G, H):
    """Energy ``sum_t Aw_t psi(J_t)``; adds its gradient to ``G (n, 2)``; writes ``H (m, 6, 6)``.

    ``H[t]`` is triangle t's projected (PSD) Hessian over its vertex dofs
    ``(F[t, 0].s, F[t, 0].t, F[t, 1].s, ...)``. Returns inf (and leaves
    ``G``, ``H`` partly written) when a triangle has ``det J <= 0``.
    """
    m = F.shape[0]
    total = 0.0
    gv = np.empty((3, 2))
    Q = np.empty((4, 2, 2))
    lam = np.empty(4)
    q6 = np.empty(6)
    for t in range(m):
        a, b, c = F[t, 0], F[t, 1], F[t, 2]
        j00, j01, j10, j11 = _jac(X, F, R, t)  # the barrier's own Jacobian (core.refine._kernels)
        det = j00 * j11 - j01 * j10
        if not det > DET_MIN:
            return np.inf
        s1, s2, phi, theta = _svd2(j00, j01, j10, j11)
        s2 = det / s1  # q - r cancels to 0 (or below) on a sliver whose det J is still positive
        w = Aw[t]
        i1, i2 = 1.0 / (s1 * s1), 1.0 / (s2 * s2)
        total += w * (alpha * (s1 * s1 + s2 * s2) + beta * (i1 + i2))
        p1 = 2.0 * alpha * s1 - 2.0 * beta * i1 / s1
        p2 = 2.0 * alpha * s2 - 2.0 * beta * i2 / s2
        d3 = 1.0 / (s1 * s2) ** 3
        lam[0] = 2.0 * alpha + 6.0 * beta * i1 * i1
        lam[1] = 2.0 * alpha + 6.0 * beta * i2 * i2
        lam[2] = max(0.0, 2.0 * alpha - 2.0 * beta * (s1 * s1 - s1 * s2 + s2 * s2) * d3)  # twist
        lam[3] = max(0.0, 2.0 * alpha + 2.0 * beta * (s1 * s1 + s1 * s2 + s2 * s2) * d3)  # flip
        cu, su, cv, sv = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
        # U = [[cu, -su], [su, cu]]; V^T = [[cv, -sv], [sv, cv]]; columns u_k of U, rows v_k of V^T
        u0x, u0y, u1x, u1y = cu, su, -su, cu
        v0x, v0y, v1x, v1y = cv, -sv, sv, cv
        r2 = 1.0 / np.sqrt(2.0)
        for r_ in range(2):
            ur0 = u0x if r_ == 0 else u0y
            ur1 = u1x if r_ == 0 else u1y
            for c_ in range(2):
                vc0 = v0x if c_ == 0 else v0y
                vc1 = v1x if c_ == 0 else v1y
                Q[0, r_, c_] = ur0 * vc0
                Q[1, r_, c_] = ur1 * vc1
                Q[2, r_, c_] = r2 * (ur1 * vc0 - ur0 * vc1)
                Q[3, r_, c_] = r2 * (ur1 * vc0 + ur0 * vc1)
        # dJ / dx_v = g_v (row vector over J's columns): b -> R[0, :], c -> R[1, :], a -> -(both)
        gv[1, 0], gv[1, 1] = R[t, 0, 0], R[t, 0, 1]
        gv[2, 0], gv[2, 1] = R[t, 1, 0], R[t, 1, 1]
        gv[0, 0], gv[0, 1] = -gv[1, 0] - gv[2, 0], -gv[1, 1] - gv[2, 1]
        for v in range(3):
            for r_ in range(2):
                # dpsi/dJ = p1 Q0 + p2 Q1
                d0 = p1 * Q[0, r_, 0] + p2 * Q[1, r_, 0]
                d1 = p1 * Q[0, r_, 1] + p2 * Q[1, r_, 1]
                G[F[t, v], r_] += w * (d0 * gv[v, 0] + d1 * gv[v, 1])
        for i in range(6):
            for j in range(6):
                H[t, i, j] = 0.0
        for k in range(4):
            if lam[k] == 0.0:
                continue
            for v in range(3):
                for r_ in range(2):
                    q6[2 * v + r_] = Q[k, r_, 0] * gv[v, 0] + Q[k, r_, 1] * gv[v, 1]
            lk = w * lam[k]
            for i in range(6):
                for j in range(6):
                    H[t, i, j] += lk * q6[i] * q6[j]
    return total


@njit(cache=True)
def stress_hessian(X, lv, D, w, B):
    """Per-vertex 2 x 2 blocks ``B (n, 2, 2)`` of the stress Hessian, landmarks held fixed, made PSD.

    A pair's term ``w (|x_i - x_l| - D_li)^2`` has the Hessian
    ``2 w (u u^T + (1 - D_li / |x_i - x_l|) (I - u u^T))`` in ``x_i``
    (``u`` the unit direction); the second factor is clamped at zero. A
    landmark's own block sums its pairs' terms in ``x_l``.
    """
    k, n = D.shape
    for i in range(n):
        B[i, 0, 0] = 0.0
        B[i, 0, 1] = 0.0
        B[i, 1, 0] = 0.0
        B[i, 1, 1] = 0.0
    L = np.zeros((k, 3))
    for i in range(n):
        xi, yi = X[i, 0], X[i, 1]
        h00, h01, h11 = 0.0, 0.0, 0.0
        for l in range(k):
            j = lv[l]
            if j == i:
                continue
            dx, dy = xi - X[j, 0], yi - X[j, 1]
            d = np.sqrt(dx * dx + dy * dy)
            if d <= 0.0:
                continue
            ux, uy = dx / d, dy / d
            s = max(0.0, 1.0 - D[l, i] / d)
            a00 = 2.0 * w * (ux * ux + s * (1.0 - ux * ux))
            a01 = 2.0 * w * (ux * uy - s * ux * uy)
            a11 = 2.0 * w * (uy * uy + s * (1.0 - uy * uy))
            h00 += a00
            h01 += a01
            h11 += a11
            L[l, 0] += a00
            L[l, 1] += a01
            L[l, 2] += a11
        B[i, 0, 0] += h00
        B[i, 0, 1] += h01
        B[i, 1, 0] += h01
        B[i, 1, 1] += h11
    for l in range(k):
        j = lv[l]
        B[j, 0, 0] += L[l, 0]
        B[j, 0, 1] += L[l, 1]
        B[j, 1, 0] += L[l, 1]
        B[j, 1, 1] += L[l, 2]


@njit(cache=True)
def stress_scale(X, lv, D):
    """The factor ``s`` minimising ``sum_{l, i} (s |x_i - x_lv[l]| - D_li)^2``: ``sum d D / sum d^2`` (0 if no pair)."""
    k, n = D.shape
    num, den = 0.0, 0.0
    for l in range(k):
        j = lv[l]
        for i in range(n):
            if i == j:
                continue
            dx, dy = X[i, 0] - X[j, 0], X[i, 1] - X[j, 1]
            d = np.sqrt(dx * dx + dy * dy)
            num += d * D[l, i]
            den += d * d
    return num / den if den > 0.0 else 0.0
