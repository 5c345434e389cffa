"""Numba kernels of the per-triangle distortion (used by :mod:`flatscan.core.metrics.distortion`).

One pass over the triangles instead of a dozen ``(m, 3)`` temporaries: at a
megapixel (2.6 M triangles) the numpy version held ~1 GB of intermediates
and spent seconds in page faults (issue 15). The arithmetic is that of the
numpy formulas it replaces, term by term, so results agree to rounding.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["areas", "corner_means", "distortion_pass"]


@njit(cache=True, nogil=True)
def areas(V, ST, F, A3, signed):
    """Fill ``A3`` (m,) with the 3D areas and ``signed`` (m,) with the signed (s, t) areas.

    ``A3 = |(b - a) x (c - a)| / 2`` and ``signed = (e1_s e2_t - e1_t e2_s) / 2``
    (as :func:`flatscan.core.geometry.face_areas` and ``signed_areas``).
    Returns False when a vertex used by ``F`` has a non-finite coordinate.
    """
    finite = True
    for f in range(F.shape[0]):
        a, b, c = F[f, 0], F[f, 1], F[f, 2]
        e1x, e1y, e1z = V[b, 0] - V[a, 0], V[b, 1] - V[a, 1], V[b, 2] - V[a, 2]
        e2x, e2y, e2z = V[c, 0] - V[a, 0], V[c, 1] - V[a, 1], V[c, 2] - V[a, 2]
        nx = e1y * e2z - e1z * e2y
        ny = e1z * e2x - e1x * e2z
        nz = e1x * e2y - e1y * e2x
        A3[f] = 0.5 * math.sqrt(nx * nx + ny * ny + nz * nz)
        f1s, f1t = ST[b, 0] - ST[a, 0], ST[b, 1] - ST[a, 1]
        f2s, f2t = ST[c, 0] - ST[a, 0], ST[c, 1] - ST[a, 1]
        signed[f] = 0.5 * (f1s * f2t - f1t * f2s)
        if finite:
            for v in (a, b, c):
                for k in range(3):
                    finite &= math.isfinite(V[v, k])
                for k in range(2):
                    finite &= math.isfinite(ST[v, k])
    return finite


@njit(cache=True, nogil=True, inline="always")
def _angles(ax, ay, az, bx, by, bz, two_a):
    """Corner angles (radians) of the triangle with edges ``e01 = a``, ``e02 = b`` and twice its area."""
    cx, cy, cz = bx - ax, by - ay, bz - az  # e12
    return (math.atan2(two_a, ax * bx + ay * by + az * bz),
            math.atan2(two_a, -(ax * cx + ay * cy + az * cz)),
            math.atan2(two_a, bx * cx + by * cy + bz * cz))


@njit(cache=True, nogil=True, error_model="numpy")
def distortion_pass(V, ST, F, A3, signed, c, s1, s2, l2, linf, conformal, area_flat, ratio, angle, lo, hi):
    """Fill the per-triangle measures of :class:`TriangleDistortion` (NaN where ``A3 == 0``) for triangles ``lo:hi``.

    ``c`` is the global scale; ``A3``, ``signed`` come from :func:`areas`.
    The Jacobian is taken in each 3D triangle's own frame (x along
    ``e1``), its singular values in closed form. Every triangle on its own,
    so ranges can run on threads (the kernel releases the GIL).
    """
    nan = np.nan
    deg = 180.0 / math.pi
    for f in range(lo, hi):
        if not A3[f] > 0:
            s1[f] = s2[f] = l2[f] = linf[f] = conformal[f] = area_flat[f] = ratio[f] = nan
            angle[f, 0] = angle[f, 1] = angle[f, 2] = nan
            continue
        a, b, cc = F[f, 0], F[f, 1], F[f, 2]
        e1x, e1y, e1z = V[b, 0] - V[a, 0], V[b, 1] - V[a, 1], V[b, 2] - V[a, 2]
        e2x, e2y, e2z = V[cc, 0] - V[a, 0], V[cc, 1] - V[a, 1], V[cc, 2] - V[a, 2]
        f1s, f1t = ST[b, 0] - ST[a, 0], ST[b, 1] - ST[a, 1]
        f2s, f2t = ST[cc, 0] - ST[a, 0], ST[cc, 1] - ST[a, 1]
        nx = e1y * e2z - e1z * e2y
        ny = e1z * e2x - e1x * e2z
        nz = e1x * e2y - e1y * e2x
        l1 = math.sqrt(e1x * e1x + e1y * e1y + e1z * e1z)
        exx, exy, exz = e1x / l1, e1y / l1, e1z / l1
        two = 2 * A3[f]
        ux, uy, uz = nx / two, ny / two, nz / two
        eyx = uy * exz - uz * exy
        eyy = uz * exx - ux * exz
        eyz = ux * exy - uy * exx
        q2x = e2x * exx + e2y * exy + e2z * exz
        q2y = e2x * eyx + e2y * eyy + e2z * eyz
        j11 = c * f1s / l1
        j21 = c * f1t / l1
        j12 = (c * f2s - j11 * q2x) / q2y
        j22 = (c * f2t - j21 * q2x) / q2y
        plus = math.hypot(j11 + j22, j12 - j21)
        minus = math.hypot(j11 - j22, j12 + j21)
        p, q = 0.5 * (plus + minus), 0.5 * abs(plus - minus)
        s1[f], s2[f] = p, q
        l2[f] = math.sqrt(0.5 * (1.0 / p**2 + 1.0 / q**2))
        linf[f] = 1.0 / q
        conformal[f] = p / q
        area_flat[f] = c * c * abs(signed[f])
        ratio[f] = area_flat[f] / A3[f]
        g0, g1, g2 = _angles(f1s, f1t, 0.0, f2s, f2t, 0.0, 2 * abs(signed[f]))
        h0, h1, h2 = _angles(e1x, e1y, e1z, e2x, e2y, e2z, two)
        angle[f, 0] = (g0 - h0) * deg  # np.degrees of the difference
        angle[f, 1] = (g1 - h1) * deg
        angle[f, 2] = (g2 - h2) * deg


@njit(cache=True, nogil=True)
def corner_means(values, F, vertex_pixel, out):
    """Write into ``out`` (H, W) the mean of the finite ``values`` (m,) of the triangles at each vertex pixel.

    The sums run over corner 0 of every triangle, then corner 1, then
    corner 2 (the order of ``np.bincount`` over ``F[ok].T.ravel()``, so the
    same bits); pixels of vertices without a finite value are left as they are.
    """
    n = vertex_pixel.shape[0]
    tot = np.zeros(n)
    cnt = np.zeros(n)
    for k in range(3):
        for f in range(F.shape[0]):
            if math.isfinite(values[f]):
                tot[F[f, k]] += values[f]
                cnt[F[f, k]] += 1.0
    for v in range(n):
        if cnt[v] > 0:
            out[vertex_pixel[v, 0], vertex_pixel[v, 1]] = tot[v] / cnt[v]
