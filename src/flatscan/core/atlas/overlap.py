"""Overlaps in a flat map: a chart's boundary crossing itself, and texels covered by two triangles.

A fold-free map of a disk is one-to-one exactly when its boundary is a
simple closed curve; :func:`self_overlapping` tests that (every pair of
boundary edges that do not share a vertex). :func:`texel_cover_counts`
counts, per texel, the triangles whose interior holds its centre -- the
check of a whole atlas (what a renderer sees: two triangles writing one
texel).

Frames: ``ST`` (s, t) in any length unit; texel positions ``(x, y)`` =
(column, row) with pixel centres at half-integers.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from flatscan.core.mesh.topology import boundary_loops

__all__ = ["self_overlapping", "texel_cover_counts"]


def _cross(o, a, b):
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0])


def self_overlapping(ST: np.ndarray, F: np.ndarray) -> bool:
    """Whether the boundary of the flat mesh crosses itself (a fold-free disk map then overlaps).

    Parameters
    ----------
    ST : ndarray, shape (n, 2), float64
    F : ndarray, shape (m, 3), int64

    Returns
    -------
    bool
        True when two boundary edges without a common vertex intersect, or
        (several loops) when the loops cross each other.
    """
    loops = boundary_loops(F)
    if not loops:
        return False
    a = np.concatenate(loops)
    b = np.concatenate([np.roll(lp, -1) for lp in loops])
    P, Q = ST[a], ST[b]
    lo = np.minimum(P, Q)
    hi = np.maximum(P, Q)
    # candidate pairs by their boxes, in blocks (a few thousand boundary edges at most per chart)
    for s in range(0, len(a), 512):
        e = slice(s, s + 512)
        box = ((lo[e, None, 0] <= hi[None, :, 0]) & (lo[None, :, 0] <= hi[e, None, 0]) &
               (lo[e, None, 1] <= hi[None, :, 1]) & (lo[None, :, 1] <= hi[e, None, 1]))
        share = ((a[e, None] == a[None, :]) | (a[e, None] == b[None, :]) |
                 (b[e, None] == a[None, :]) | (b[e, None] == b[None, :]))
        i, j = np.nonzero(box & ~share)
        if not len(i):
            continue
        i = i + s
        p, q, r, t = P[i], Q[i], P[j], Q[j]
        d1, d2 = _cross(p, q, r), _cross(p, q, t)
        d3, d4 = _cross(r, t, p), _cross(r, t, q)
        if np.any((d1 * d2 < 0) & (d3 * d4 < 0)):
            return True
    return False


@njit(cache=True)
def _count(XY, F, h, w, out):
    for f in range(F.shape[0]):
        x0, y0 = XY[F[f, 0], 0], XY[F[f, 0], 1]
        x1, y1 = XY[F[f, 1], 0], XY[F[f, 1], 1]
        x2, y2 = XY[F[f, 2], 0], XY[F[f, 2], 1]
        area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        if area == 0.0:
            continue
        sg = 1.0 if area > 0 else -1.0
        eps = 1e-9 * abs(area)
        c0 = max(int(np.floor(min(x0, x1, x2))), 0)
        c1 = min(int(np.ceil(max(x0, x1, x2))), w - 1)
        r0 = max(int(np.floor(min(y0, y1, y2))), 0)
        r1 = min(int(np.ceil(max(y0, y1, y2))), h - 1)
        for r in range(r0, r1 + 1):
            py = r + 0.5
            for c in range(c0, c1 + 1):
                px = c + 0.5
                e0 = sg * ((x1 - x0) * (py - y0) - (y1 - y0) * (px - x0))
                e1 = sg * ((x2 - x1) * (py - y1) - (y2 - y1) * (px - x1))
                e2 = sg * ((x0 - x2) * (py - y2) - (y0 - y2) * (px - x2))
                if e0 > eps and e1 > eps and e2 > eps:
                    out[r, c] += 1


def texel_cover_counts(XY: np.ndarray, F: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """How many triangles hold each texel's centre strictly inside (edges shared by two count for none).

    Parameters
    ----------
    XY : ndarray, shape (n, 2), float64
        Texel positions ``(x, y)`` = (column, row); texel ``(r, c)`` has its
        centre at ``(c + 0.5, r + 0.5)``.
    F : ndarray, shape (m, 3), int64
    size : (h, w)

    Returns
    -------
    ndarray, shape (h, w), int32
        0 off the map, 1 where one triangle covers the texel; above 1 where
        triangles overlap.
    """
    h, w = (int(x) for x in size)
    out = np.zeros((h, w), np.int32)
    _count(np.ascontiguousarray(XY, np.float64), np.ascontiguousarray(F, np.int64), h, w, out)
    return out
