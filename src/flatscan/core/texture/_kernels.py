"""Numba kernels for scan conversion (used by :mod:`flatscan.core.texture.raster`)."""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["blend", "board_colors", "scan_rows"]


@njit(cache=True, nogil=True)
def _draw(tri, XY, F, attrs, values, owner, eps, r0, r1):
    """Rasterise one triangle given in pixel coordinates (x = col, y = row), rows ``r0:r1`` only.

    A pixel centre ``(i, j)`` sits at ``x = j, y = i``. It is covered when all
    three normalised barycentric coordinates are ``>= -eps`` (edges and
    vertices inclusive); later triangles overwrite earlier ones.
    """
    w = owner.shape[1]
    k = attrs.shape[1]
    a, b, c = F[tri, 0], F[tri, 1], F[tri, 2]
    xa, ya = XY[a, 0], XY[a, 1]
    xb, yb = XY[b, 0], XY[b, 1]
    xc, yc = XY[c, 0], XY[c, 1]
    area = (xb - xa) * (yc - ya) - (xc - xa) * (yb - ya)
    if area == 0.0 or not np.isfinite(area):  # first: no integer conversion of a NaN below
        return
    y0 = min(ya, min(yb, yc))
    y1 = max(ya, max(yb, yc))
    i0 = max(int(np.ceil(y0 - 1e-9)), r0)
    i1 = min(int(np.floor(y1 + 1e-9)), r1 - 1)
    if i0 > i1:  # no pixel centre of these rows
        return
    inv = 1.0 / area
    x0 = min(xa, min(xb, xc))
    x1 = max(xa, max(xb, xc))
    j0 = max(int(np.ceil(x0 - 1e-9)), 0)
    j1 = min(int(np.floor(x1 + 1e-9)), w - 1)
    for i in range(i0, i1 + 1):
        y = float(i)
        for j in range(j0, j1 + 1):
            x = float(j)
            # Barycentric weight of a = signed area of (p, b, c) / area, etc.
            la = ((xb - x) * (yc - y) - (xc - x) * (yb - y)) * inv
            lb = ((xc - x) * (ya - y) - (xa - x) * (yc - y)) * inv
            lc = 1.0 - la - lb
            if la >= -eps and lb >= -eps and lc >= -eps:
                owner[i, j] = tri
                for q in range(k):
                    values[i, j, q] = la * attrs[a, q] + lb * attrs[b, q] + lc * attrs[c, q]


@njit(cache=True, nogil=True)
def scan_rows(XY, F, attrs, flipped, eps, values, owner, r0, r1):
    """Rasterise all triangles into rows ``r0:r1`` of ``values`` and ``owner``: non-flipped ones first, then flipped.

    Parameters
    ----------
    XY : (n, 2) float64, vertex positions in pixel coordinates (col, row).
    F : (m, 3) int64.
    attrs : (n, k) float64.
    flipped : (m,) bool.
    eps : float, barycentric tolerance.
    values : (h, w, k) float64, NaN where no triangle is drawn (filled in place).
    owner : (h, w) int64, -1 where no triangle is drawn (filled in place).
    r0, r1 : int, the rows drawn: bands of rows are independent (threads).
    """
    m = F.shape[0]
    for tri in range(m):
        if not flipped[tri]:
            _draw(tri, XY, F, attrs, values, owner, eps, r0, r1)
    for tri in range(m):
        if flipped[tri]:
            _draw(tri, XY, F, attrs, values, owner, eps, r0, r1)


@njit(cache=True, nogil=True)
def board_colors(st, o0, o1, square, c, out):
    """Fill ``out`` (p, 3) with the chessboard colour ``c[(a + b) % 2]`` of every point ``st`` (p, 2).

    ``(a, b) = floor((st - origin) / square)`` as int64; NaN where a
    coordinate is not finite. The arithmetic of the numpy version of
    :func:`flatscan.core.texture.chessboard.chessboard`, operation by operation.
    """
    for p in range(st.shape[0]):
        s, t = st[p, 0], st[p, 1]
        if not (np.isfinite(s) and np.isfinite(t)):
            out[p, 0] = out[p, 1] = out[p, 2] = np.nan
            continue
        a = np.int64(np.floor((s - o0) / square))
        b = np.int64(np.floor((t - o1) / square))
        k = (a + b) % 2
        out[p, 0], out[p, 1], out[p, 2] = c[k, 0], c[k, 1], c[k, 2]


@njit(cache=True, nogil=True)
def blend(out, colors, mask, alpha):
    """``out = float32((1 - alpha) * out + alpha * colors)`` in place where ``mask`` and the colour is finite.

    ``out`` (H, W, 3) float32, ``colors`` (H, W, 3) float64: the float32
    product, then the float64 sum, rounded to float32 (what numpy does with
    these dtypes).
    """
    keep = np.float32(1.0 - alpha)
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            if not (mask[i, j] and np.isfinite(colors[i, j, 0]) and np.isfinite(colors[i, j, 1])
                    and np.isfinite(colors[i, j, 2])):
                continue
            for k in range(3):
                out[i, j, k] = np.float32(np.float64(keep * out[i, j, k]) + alpha * colors[i, j, k])
