"""Numba kernels of :func:`flatscan.core.interpolate.multires.upsample_st` (one pass per pixel).

At a megapixel the numpy version built a dozen ``(N, 2)`` and ``(N, 3)``
temporaries (0.35 s); here every pixel is located in its lattice cell and
combined in place. The arithmetic is that of the numpy formulas, operation
by operation (numba does not contract into fused multiply-adds without
``fastmath``), so the results are the same bit for bit
(tests/core/interpolate/test_multires.py keeps the numpy version).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["combine", "locate"]


@njit(cache=True, nogil=True, error_model="numpy")
def locate(pixels, r0, c0, step, ij, F, table, Hc, Wc, eps, tri, lam):
    """Fill ``tri`` (N,) and ``lam`` (N, 3) for the ``pixels`` (N, 2) inside a coarse triangle.

    A pixel's lattice position is ``q = (pixel - (r0, c0)) / step``; ``ij`` (nc, 2) float64 lattice
    positions of the coarse vertices; ``table`` (ncell, 2) the triangles of
    each cell (-1 where absent), tried in that order. A pixel is inside when
    its three barycentric coordinates are ``>= -eps``; ``tri`` stays -1 for
    the others. Barycentric coordinates as ``multires._barycentric``.
    """
    Wc1 = max(Wc - 1, 1)
    for n in range(pixels.shape[0]):
        q0 = (pixels[n, 0] - r0) / step
        q1 = (pixels[n, 1] - c0) / step
        ci = min(max(np.int64(np.floor(q0)), 0), max(Hc - 2, 0))
        cj = min(max(np.int64(np.floor(q1)), 0), max(Wc - 2, 0))
        tri[n] = -1
        for slot in range(2):
            t = table[ci * Wc1 + cj, slot]
            if t < 0:
                continue
            a, b, c = F[t, 0], F[t, 1], F[t, 2]
            e1x, e1y = ij[b, 0] - ij[a, 0], ij[b, 1] - ij[a, 1]
            e2x, e2y = ij[c, 0] - ij[a, 0], ij[c, 1] - ij[a, 1]
            px, py = q0 - ij[a, 0], q1 - ij[a, 1]
            det = e1x * e2y - e1y * e2x
            l1 = (px * e2y - py * e2x) / det
            l2 = (e1x * py - e1y * px) / det
            l0 = 1.0 - l1 - l2
            if l0 >= -eps and l1 >= -eps and l2 >= -eps:
                tri[n] = t
                lam[n, 0], lam[n, 1], lam[n, 2] = l0, l1, l2
                break


@njit(cache=True, nogil=True)
def combine(F, tri, lam, ST, out):
    """``out[n] = lam[n, 0] ST[a] + lam[n, 1] ST[b] + lam[n, 2] ST[c]`` for ``(a, b, c) = F[tri[n]]``."""
    for n in range(tri.shape[0]):
        a, b, c = F[tri[n], 0], F[tri[n], 1], F[tri[n], 2]
        for d in range(ST.shape[1]):
            out[n, d] = lam[n, 0] * ST[a, d] + lam[n, 1] * ST[b, d] + lam[n, 2] * ST[c, d]
