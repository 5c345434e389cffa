"""Fold-free starting maps for the injective refinement.

:func:`tutte_start` is Tutte's barycentric embedding (W. T. Tutte, "How to
draw a graph", 1963; Floater 2003 for triangulations): the longest boundary
loop is fixed on a circle, spaced by its 3D edge lengths, and every other
vertex is the mean of its neighbours. With a strictly convex boundary and
positive weights the map of a disk is an embedding: no triangle flips or
collapses. A disk with holes is not a disk, so each inner boundary loop is
first closed by a fan of triangles around one extra vertex (dropped
afterwards); the holes then come out as convex-combination polygons.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from flatscan.core.geometry import signed_areas
from flatscan.core.mesh.topology import boundary_loops

__all__ = ["convex_outline", "mean_value_weights", "tutte_start"]


def convex_outline(P: np.ndarray) -> np.ndarray | None:
    """Positions for a boundary loop on the convex hull of its current positions ``P (k, 2)``.

    The hull's corners keep their places and the loop vertices between two
    corners are spread over the hull edge by their arc length along the
    loop. Returns None when the hull's corners do not occur along the loop
    in the loop's own (counter-clockwise) order.
    """
    from scipy.spatial import ConvexHull

    hull = ConvexHull(P).vertices  # counter-clockwise
    k = len(P)
    rel = (hull - hull.min()) % k
    start = int(hull[np.argmin(rel)])
    hull = np.roll(hull, -int(np.argmin(rel)))
    rel = (hull - start) % k
    if not np.all(np.diff(rel) > 0):
        return None
    order = np.roll(np.arange(k), -start)
    cl = np.r_[0.0, np.cumsum(np.linalg.norm(P[np.roll(order, -1)] - P[order], axis=1))]
    ring = np.vstack([P[hull], P[hull[:1]]])
    anchors = np.append(rel, k)
    out = np.empty_like(P)
    for a in range(len(hull)):
        lo, hi = anchors[a], anchors[a + 1]
        frac = (cl[lo:hi] - cl[lo]) / (cl[hi] - cl[lo])
        out[order[lo:hi]] = ring[a] + frac[:, None] * (ring[a + 1] - ring[a])
    return out


def tutte_start(V: np.ndarray, F: np.ndarray, loops: list[np.ndarray] | None = None, *,
                outer_positions: np.ndarray | None = None, weights: str = "uniform") -> np.ndarray:
    """Tutte embedding of a disk-like mesh (holes filled), scaled to the surface area.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        Vertex positions, metres.
    F : ndarray, shape (m, 3), int64
        Triangles of a connected manifold mesh, counter-clockwise in the
        package's convention (positive signed area for a faithful map).
    loops : list of ndarray, optional
        Its boundary loops, longest first (:func:`boundary_loops`).
    outer_positions : ndarray, shape (len(loops[0]), 2), optional, keyword-only
        A convex polygon for the outer loop (e.g. :func:`convex_outline`);
        default a circle, spaced by the loop's 3D edge lengths.
    weights : {"uniform", "mean-value"}, keyword-only
        Tutte's barycentric weights, or Floater's mean value weights of the
        surface (:func:`mean_value_weights`; the fan vertex of a hole sits
        at its loop's 3D centroid).

    Returns
    -------
    ndarray, shape (n, 2), float64
        ``(s, t)`` with the outer loop counter-clockwise, scaled so the
        flat area equals the surface area, centred at the origin.

    Raises
    ------
    ValueError
        When the mesh has no boundary.
    """
    n = len(V)
    loops = boundary_loops(F) if loops is None else loops
    if not loops:
        raise ValueError("F: the mesh has no boundary loop (a closed surface has no Tutte embedding)")
    outer = loops[0]
    # Close every inner loop by a fan around a new vertex; the fan runs each boundary edge backwards.
    extra = []
    for j, lp in enumerate(loops[1:]):
        extra.append(np.column_stack([np.roll(lp, -1), lp, np.full(len(lp), n + j)]))
    Fa = np.vstack([F] + extra) if extra else F
    na = n + len(loops) - 1
    if weights == "mean-value":
        Va = np.vstack([V] + [V[lp].mean(axis=0, keepdims=True) for lp in loops[1:]])
        A = mean_value_weights(Va, Fa)
    else:
        i = Fa[:, [0, 1, 2, 1, 2, 0]].ravel()
        j = Fa[:, [1, 2, 0, 0, 1, 2]].ravel()
        A = sp.coo_matrix((np.ones(len(i)), (i, j)), shape=(na, na)).tocsr()
        A.data[:] = 1.0  # an edge counts once, whichever triangles share it
    L = (sp.diags(np.asarray(A.sum(axis=1)).ravel()) - A).tocsr()
    area3 = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1).sum()
    X = np.zeros((na, 2))
    if outer_positions is None:
        seg = np.linalg.norm(V[np.roll(outer, -1)] - V[outer], axis=1)
        arc = np.r_[0.0, np.cumsum(seg)[:-1]] / seg.sum()
        radius = np.sqrt(area3 / np.pi)
        X[outer] = radius * np.column_stack([np.cos(2 * np.pi * arc), np.sin(2 * np.pi * arc)])
    else:
        X[outer] = outer_positions
    fixed = np.zeros(na, bool)
    fixed[outer] = True
    free = np.flatnonzero(~fixed)
    if len(free):
        lu = splu(L[free][:, free].tocsc())
        X[free] = lu.solve(np.ascontiguousarray(-(L[free][:, outer] @ X[outer])))
    X = X[:n]
    flat = np.abs(signed_areas(X, F)).sum()
    X = X - X.mean(axis=0)
    return X * np.sqrt(area3 / flat) if flat > 0 else X


def mean_value_weights(V: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
    """Floater's mean value weights of the surface, ``W[i, j] > 0`` for every edge (n, n).

    ``W[i, j] = sum (tan(a / 2)) / |v_j - v_i|`` over the two angles ``a`` at
    ``v_i`` beside the edge (Floater, "Mean value coordinates", 2003):
    positive, and a vertex of a planar mesh is exactly its neighbours'
    weighted mean, so a convex-combination solve with these weights keeps a
    flat patch where it is (Floater's shape-preserving map).
    """
    n = len(V)
    rows, cols, vals = [], [], []
    for c in range(3):
        i, j, k = F[:, c], F[:, (c + 1) % 3], F[:, (c + 2) % 3]
        eij, eik = V[j] - V[i], V[k] - V[i]
        lij, lik = np.linalg.norm(eij, axis=1), np.linalg.norm(eik, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):  # a zero-length edge: weight 0 below
            cos = np.clip(np.einsum("ij,ij->i", eij, eik) / (lij * lik), -1.0, 1.0)
            t = np.tan(0.5 * np.arccos(cos))  # the angle at i between ij and ik borders both edges
            wj, wk = t / lij, t / lik
        rows += [i, i]
        cols += [j, k]
        vals += [np.where(np.isfinite(wj), wj, 0.0), np.where(np.isfinite(wk), wk, 0.0)]
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()
