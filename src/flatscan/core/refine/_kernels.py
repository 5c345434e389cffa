"""Numba kernels of the injective refinement (energy, gradient, injective step bound).

Serial on purpose: each kernel takes a few milliseconds, and on a shared
2-core machine a parallel region's synchronisation cost 10-50 times more
than the work (measured). Sums run in a fixed chunk order, so the result
does not depend on the machine's threads.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["barrier_energy", "barrier_grad", "max_step", "min_det", "stress_energy", "stress_grad"]

_CHUNKS = 32
#: A det J at or below this counts as collapsed (the barrier is infinite there): det^3 underflows to 0
#: below ~1e-108 and det^2 below ~1e-162, and the Hessian's 1 / det^3 then raises ZeroDivisionError in
#: numba; a Tutte embedding can hold exponentially small triangles
DET_MIN = 1e-100


@njit(cache=True)
def stress_energy(X, lv, D, w):
    """``w * sum_{l, i != lv[l]} (|X_i - X_lv[l]| - D[l, i])^2``."""
    k, n = D.shape
    part = np.zeros(_CHUNKS)
    size = (n + _CHUNKS - 1) // _CHUNKS
    for c in range(_CHUNKS):
        s = 0.0
        for i in range(c * size, min(n, (c + 1) * size)):
            xi, yi = X[i, 0], X[i, 1]
            for l in range(k):
                j = lv[l]
                if j == i:
                    continue
                dx, dy = xi - X[j, 0], yi - X[j, 1]
                r = np.sqrt(dx * dx + dy * dy) - D[l, i]
                s += r * r
        part[c] = s
    return w * part.sum()


@njit(cache=True)
def stress_grad(X, lv, D, w, G):
    """Add the gradient of :func:`stress_energy` to ``G (n, 2)``; return the energy."""
    k, n = D.shape
    part = np.zeros(_CHUNKS)
    gl = np.zeros((_CHUNKS, k, 2))
    size = (n + _CHUNKS - 1) // _CHUNKS
    for c in range(_CHUNKS):
        s = 0.0
        for i in range(c * size, min(n, (c + 1) * size)):
            xi, yi = X[i, 0], X[i, 1]
            gx, gy = 0.0, 0.0
            for l in range(k):
                j = lv[l]
                if j == i:
                    continue
                dx, dy = xi - X[j, 0], yi - X[j, 1]
                d = np.sqrt(dx * dx + dy * dy)
                r = d - D[l, i]
                s += r * r
                f = 2.0 * w * r / d if d > 0 else 0.0
                gx += f * dx
                gy += f * dy
                gl[c, l, 0] -= f * dx
                gl[c, l, 1] -= f * dy
            G[i, 0] += gx
            G[i, 1] += gy
        part[c] = s
    for c in range(_CHUNKS):
        for l in range(k):
            G[lv[l], 0] += gl[c, l, 0]
            G[lv[l], 1] += gl[c, l, 1]
    return w * part.sum()


@njit(cache=True, inline="always")
def _jac(X, F, R, t):
    """Jacobian J = E R (E = [x1 - x0, x2 - x0]) of triangle t and the edge matrix E."""
    a, b, c = F[t, 0], F[t, 1], F[t, 2]
    e00, e10 = X[b, 0] - X[a, 0], X[b, 1] - X[a, 1]
    e01, e11 = X[c, 0] - X[a, 0], X[c, 1] - X[a, 1]
    j00 = e00 * R[t, 0, 0] + e01 * R[t, 1, 0]
    j01 = e00 * R[t, 0, 1] + e01 * R[t, 1, 1]
    j10 = e10 * R[t, 0, 0] + e11 * R[t, 1, 0]
    j11 = e10 * R[t, 0, 1] + e11 * R[t, 1, 1]
    return j00, j01, j10, j11


@njit(cache=True, inline="always")
def _chi(det, eps):
    """``det`` itself when ``eps == 0``, else ``(det + sqrt(eps^2 + det^2)) / 2`` (> 0 for any det)."""
    if eps == 0.0:
        return det, 1.0
    r = np.sqrt(eps * eps + det * det)
    if det >= 0.0:
        return 0.5 * (det + r), 0.5 * (1.0 + det / r)
    # det < 0: the same values without the cancellation of det + r
    q = eps * eps / (r - det)
    return 0.5 * q, 0.5 * q / r


@njit(cache=True)
def barrier_energy(X, F, R, Aw, eps, alpha):
    """Barrier energy ``sum_t Aw_t (e(J_t) - 4)``.

    ``eps = 0``: ``e = |J|^2 (alpha + 1 / det^2) - 2 alpha + 2``, inf as soon
    as a det J <= 0: the symmetric Dirichlet energy ``|J|^2 + |J^-1|^2`` for
    ``alpha = 1``; twice Sander's squared L2 stretch ``|J^-1|^2`` (plus 2)
    for ``alpha = 0``. ``eps > 0`` (untangling): Garanzha et al.'s
    ("Foldover-free maps in 50 lines of code", 2021) ``e = (|J|^2 + det^2 + 1)
    / chi(det, eps)``, finite for any J, whose minimum is also the isometry
    (``e = 4``) and which does not reward collapsing a folded triangle.
    """
    m = F.shape[0]
    part = np.zeros(_CHUNKS)
    size = (m + _CHUNKS - 1) // _CHUNKS
    for c in range(_CHUNKS):
        s = 0.0
        for t in range(c * size, min(m, (c + 1) * size)):
            j00, j01, j10, j11 = _jac(X, F, R, t)
            det = j00 * j11 - j01 * j10
            if eps == 0.0 and not det > DET_MIN:
                s = np.inf
                break
            ch, _ = _chi(det, eps)
            fro = j00 * j00 + j01 * j01 + j10 * j10 + j11 * j11
            if eps == 0.0:
                s += Aw[t] * (fro * (alpha + 1.0 / (ch * ch)) - 2.0 * alpha - 2.0)
            else:
                s += Aw[t] * ((fro + det * det + 1.0) / ch - 4.0)
        part[c] = s
    return part.sum()


@njit(cache=True)
def _barrier_tri_grad(X, F, R, Aw, T, eps, alpha):
    m = F.shape[0]
    part = np.zeros(_CHUNKS)
    size = (m + _CHUNKS - 1) // _CHUNKS
    for c in range(_CHUNKS):
        s = 0.0
        for t in range(c * size, min(m, (c + 1) * size)):
            j00, j01, j10, j11 = _jac(X, F, R, t)
            det = j00 * j11 - j01 * j10
            if eps == 0.0 and not det > DET_MIN:
                s = np.inf
                continue
            ch, dch = _chi(det, eps)
            fro = j00 * j00 + j01 * j01 + j10 * j10 + j11 * j11
            if eps == 0.0:
                inv2 = 1.0 / (ch * ch)
                s += Aw[t] * (fro * (alpha + inv2) - 2.0 * alpha - 2.0)
                # dE/dJ = p J - q cof(J): 2 J (alpha + 1/det^2) - 2 |J|^2 / det^3 cof(J)
                p = 2.0 * Aw[t] * (alpha + inv2)
                q = 2.0 * Aw[t] * fro * inv2 / ch
            else:
                num = fro + det * det + 1.0
                s += Aw[t] * (num / ch - 4.0)
                # dE/dJ = 2 J / chi + (2 det / chi - num chi' / chi^2) cof(J)
                p = 2.0 * Aw[t] / ch
                q = -Aw[t] * (2.0 * det / ch - num * dch / (ch * ch))
            g00 = p * j00 - q * j11
            g01 = p * j01 + q * j10
            g10 = p * j10 + q * j01
            g11 = p * j11 - q * j00
            # dE/dE = dE/dJ R^T: column 0 -> vertex b, column 1 -> vertex c
            T[t, 1, 0] = g00 * R[t, 0, 0] + g01 * R[t, 0, 1]
            T[t, 1, 1] = g10 * R[t, 0, 0] + g11 * R[t, 0, 1]
            T[t, 2, 0] = g00 * R[t, 1, 0] + g01 * R[t, 1, 1]
            T[t, 2, 1] = g10 * R[t, 1, 0] + g11 * R[t, 1, 1]
            T[t, 0, 0] = -T[t, 1, 0] - T[t, 2, 0]
            T[t, 0, 1] = -T[t, 1, 1] - T[t, 2, 1]
        part[c] = s
    return part.sum()


@njit(cache=True)
def barrier_grad(X, F, R, Aw, G, T, eps, alpha):
    """Add the gradient of :func:`barrier_energy` to ``G``; ``T (m, 3, 2)`` is scratch; return the energy."""
    s = _barrier_tri_grad(X, F, R, Aw, T, eps, alpha)
    if not np.isfinite(s):
        return s
    for t in range(F.shape[0]):
        for v in range(3):
            G[F[t, v], 0] += T[t, v, 0]
            G[F[t, v], 1] += T[t, v, 1]
    return s


@njit(cache=True)
def max_step(X, P, F):
    """Largest ``t`` (capped at 1e30) with every signed area of ``X + t P`` positive on ``[0, t)``.

    Per triangle the signed area is a quadratic ``a t^2 + b t + c`` with
    ``c > 0``; its smallest positive root bounds the step (Smith and
    Schaefer, "Bijective parameterization with free boundaries", 2015).
    Triangles with ``c <= 0`` (already flipped) do not bound it, so while
    untangling no positive triangle ever flips.
    """
    m = F.shape[0]
    best = np.full(_CHUNKS, 1e30)
    size = (m + _CHUNKS - 1) // _CHUNKS
    for ch in range(_CHUNKS):
        tmin = 1e30
        for t in range(ch * size, min(m, (ch + 1) * size)):
            i, j, k = F[t, 0], F[t, 1], F[t, 2]
            u1, v1 = X[j, 0] - X[i, 0], X[j, 1] - X[i, 1]
            u2, v2 = X[k, 0] - X[i, 0], X[k, 1] - X[i, 1]
            p1, q1 = P[j, 0] - P[i, 0], P[j, 1] - P[i, 1]
            p2, q2 = P[k, 0] - P[i, 0], P[k, 1] - P[i, 1]
            a = p1 * q2 - q1 * p2
            b = u1 * q2 + p1 * v2 - v1 * p2 - q1 * u2
            c = u1 * v2 - v1 * u2
            if not c > 0.0:
                continue  # already flipped or collapsed: only positive triangles bound the step
            root = 1e30
            if abs(a) <= 1e-300 * (abs(b) + abs(c)) or a == 0.0:
                if b < 0.0:
                    root = -c / b
            else:
                disc = b * b - 4.0 * a * c
                if disc >= 0.0:
                    sq = np.sqrt(disc)
                    # stable roots: q = -(b + sign(b) sq) / 2, roots q / a and c / q
                    qq = -0.5 * (b + sq) if b >= 0.0 else -0.5 * (b - sq)
                    r1 = qq / a
                    r2 = c / qq if qq != 0.0 else 1e30
                    if r1 > 0.0 and r1 < root:
                        root = r1
                    if r2 > 0.0 and r2 < root:
                        root = r2
            tmin = min(tmin, root)
        best[ch] = tmin
    return best.min()


@njit(cache=True)
def min_det(X, F, R):
    """Smallest det J over the triangles."""
    m = F.shape[0]
    best = np.full(_CHUNKS, np.inf)
    size = (m + _CHUNKS - 1) // _CHUNKS
    for c in range(_CHUNKS):
        b = np.inf
        for t in range(c * size, min(m, (c + 1) * size)):
            j00, j01, j10, j11 = _jac(X, F, R, t)
            d = j00 * j11 - j01 * j10
            b = min(b, d)
        best[c] = b
    return best.min()


@njit(cache=True)
def dot(a, b):
    """Sum of ``a * b`` over all entries (serial: no BLAS threads for these short vectors)."""
    x, y = a.ravel(), b.ravel()
    s = 0.0
    for i in range(x.size):
        s += x[i] * y[i]
    return s


@njit(cache=True)
def two_loop_first(G, S, Y, rho, alpha):
    """First loop of L-BFGS over the pairs newest first: returns q; fills ``alpha``."""
    q = G.copy()
    for k in range(S.shape[0] - 1, -1, -1):
        a = rho[k] * dot(S[k], q)
        alpha[k] = a
        q -= a * Y[k]
    return q


@njit(cache=True)
def two_loop_second(r, S, Y, rho, alpha):
    """Second loop of L-BFGS, oldest first, in place on ``r``."""
    for k in range(S.shape[0]):
        b = rho[k] * dot(Y[k], r)
        r += (alpha[k] - b) * S[k]
    return r


@njit(cache=True)
def area_grad(X, F, w, G):
    """``w * sum_t signed area_t``; adds its gradient to ``G`` (non-zero on boundary edges only)."""
    s = 0.0
    for t in range(F.shape[0]):
        a, b, c = F[t, 0], F[t, 1], F[t, 2]
        s += 0.5 * ((X[b, 0] - X[a, 0]) * (X[c, 1] - X[a, 1]) - (X[b, 1] - X[a, 1]) * (X[c, 0] - X[a, 0]))
        # d(area)/dx_a = 1/2 (y_b - y_c, x_c - x_b), cyclically
        G[a, 0] += 0.5 * w * (X[b, 1] - X[c, 1])
        G[a, 1] += 0.5 * w * (X[c, 0] - X[b, 0])
        G[b, 0] += 0.5 * w * (X[c, 1] - X[a, 1])
        G[b, 1] += 0.5 * w * (X[a, 0] - X[c, 0])
        G[c, 0] += 0.5 * w * (X[a, 1] - X[b, 1])
        G[c, 1] += 0.5 * w * (X[b, 0] - X[a, 0])
    return w * s
