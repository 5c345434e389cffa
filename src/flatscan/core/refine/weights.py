"""Robust per-triangle weights of the refinement's barrier: triangles that are not samples of the surface.

The barrier (:mod:`flatscan.core.refine.injective`) weighs every triangle by
its share of the surface area, and is smallest where each flat triangle has
its 3D shape. A triangle many times larger than the triangles around it is
not a sample of the surface but a span the triangulation drew across it: a
Delaunay hull's chord across a curved border (6,000 random points of a
cylinder patch triangulated in the unrolled plane: 43 hull triangles hold
16 % of the mesh's 3D area, up to 12,830 times their unrolled area), or a
bridge over a depth jump. Its 3D shape is no shape the flat map should have:
with the area weight, the barrier opened those few triangles and moved the
whole map up to 14 % of the extent off the cylinder's exact unrolling (the
exact unrolling's Sander L2 is 2,878 there).

:func:`barrier_weights` gives such a triangle (over :data:`OUTLIER_AREA`
times the median area of the triangles sharing a vertex with it) the weight
:data:`OUTLIER_WEIGHT` instead of 1: it stays in the barrier, so it still
cannot flip or collapse, but no longer pulls the map; the stress and its
neighbours place it. On the real captures of ``configs/real.yaml`` no
triangle is over 6.8 times that median (range grids are even), so their
refinement is unchanged.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["OUTLIER_AREA", "OUTLIER_WEIGHT", "barrier_weights", "outlier_triangles"]

#: A triangle over this many times the median area of the triangles sharing a vertex with it is an outlier:
#: on the random cylinder patches (seeds 0-3) the hull chords that moved the map are 10-680 times it; the
#: real captures' largest is 6.8 times it (the PrimeSense face), a random Delaunay interior's 13-21 times.
OUTLIER_AREA = 10.0
#: Barrier weight of an outlier triangle (1 for the others): a barrier still, no pull on the map.
OUTLIER_WEIGHT = 1e-8
_PASSES = 8  # rounds of outliers left out of their neighbours' medians (the cylinder patches: 2-3)


def outlier_triangles(A: np.ndarray, F: np.ndarray, *, factor: float = OUTLIER_AREA) -> np.ndarray:
    """Which triangles have over ``factor`` times the median area of the triangles sharing a vertex with them.

    Parameters
    ----------
    A : ndarray, shape (m,), float64
        Surface areas of the triangles, m^2.
    F : ndarray, shape (m, 3), int64
        Triangles.
    factor : float, keyword-only
        (>= 1.)

    Returns
    -------
    ndarray, shape (m,), bool
        False for a triangle sharing no vertex with another. (The median of
        an even count is its lower middle value.) The median leaves out the
        outliers already found, in a few rounds, so that a row of chords
        does not hide its own members.
    """
    if not factor >= 1.0:
        raise ValueError(f"factor: expected a number >= 1, got {factor!r}")
    m = len(F)
    n = int(F.max()) + 1 if m else 0
    M = sp.csr_matrix((np.ones(3 * m), (np.repeat(np.arange(m), 3), F.ravel())), shape=(m, n))
    T = (M @ M.T).tocoo()
    keep = T.row != T.col
    row, col = T.row[keep].astype(np.int64), T.col[keep]
    # one integer sort by (row, rank of the area) instead of a two-key lexsort (0.35 -> 0.05 s on 75,635 triangles)
    by_area = np.argsort(A, kind="stable")
    rank = np.empty(m, np.int64)
    rank[by_area] = np.arange(m)
    key = np.sort(row * m + rank[col])
    row, col = key // m, by_area[key % m]
    out = np.zeros(m, bool)
    for _ in range(_PASSES):
        # the outliers found so far do not set the scale of their neighbours: the hull's chords of a
        # cylinder patch lie side by side and raised each other's median (seed 0: two of 216 and 253
        # times their unrolled area were 5.5 and 5.9 times the median of all their neighbours)
        ok = ~out[col]
        r, vals = row[ok], A[col[ok]]
        count = np.bincount(r, minlength=m)
        start = np.r_[0, np.cumsum(count)[:-1]]
        med = np.zeros(m)
        has = count > 0
        med[has] = vals[start[has] + (count[has] - 1) // 2]
        new = out | (has & (A > factor * med))
        if (new == out).all():
            break
        out = new
    return out


def barrier_weights(A: np.ndarray, F: np.ndarray, factor: float | None = OUTLIER_AREA) -> np.ndarray:
    """Per-triangle multipliers of the barrier's area weights, shape (m,), float64: 1, or :data:`OUTLIER_WEIGHT`
    for an :func:`outlier_triangles` triangle (over ``factor`` times its neighbours' median area; None: none)."""
    if factor is None:
        return np.ones(len(F))
    return np.where(outlier_triangles(A, F, factor=factor), OUTLIER_WEIGHT, 1.0)
