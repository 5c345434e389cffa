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

from flatscan.refine.manifold import boundary_loops

__all__ = ["tutte_start", "signed_areas_of"]


def signed_areas_of(X: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Signed area of every triangle of ``F`` in the plane ``X (n, 2)``, shape (m,)."""
    a, b, c = X[F[:, 0]], X[F[:, 1]], X[F[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def tutte_start(V: np.ndarray, F: np.ndarray, loops: list[np.ndarray] | None = None) -> np.ndarray:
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

    Returns
    -------
    ndarray, shape (n, 2), float64
        ``(s, t)`` with the outer loop counter-clockwise on a circle, scaled
        so the flat area equals the surface area, centred at the origin.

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
        c = n + j
        extra.append(np.column_stack([np.roll(lp, -1), lp, np.full(len(lp), c)]))
    Fa = np.vstack([F] + extra) if extra else F
    na = n + len(loops) - 1
    i = Fa[:, [0, 1, 2, 1, 2, 0]].ravel()
    j = Fa[:, [1, 2, 0, 0, 1, 2]].ravel()
    A = sp.coo_matrix((np.ones(len(i)), (i, j)), shape=(na, na)).tocsr()
    A.data[:] = 1.0  # an edge counts once, whichever triangles share it
    deg = np.asarray(A.sum(axis=1)).ravel()
    L = (sp.diags(deg) - A).tocsr()
    seg = np.linalg.norm(V[np.roll(outer, -1)] - V[outer], axis=1)
    arc = np.r_[0.0, np.cumsum(seg)[:-1]] / seg.sum()
    area3 = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1).sum()
    radius = np.sqrt(area3 / np.pi)
    X = np.zeros((na, 2))
    X[outer, 0] = radius * np.cos(2 * np.pi * arc)
    X[outer, 1] = radius * np.sin(2 * np.pi * arc)
    fixed = np.zeros(na, bool)
    fixed[outer] = True
    free = np.flatnonzero(~fixed)
    if len(free):
        lu = splu(L[free][:, free].tocsc())
        X[free] = lu.solve(np.ascontiguousarray(-(L[free][:, outer] @ X[outer])))
    X = X[:n]
    flat = np.abs(signed_areas_of(X, F)).sum()
    X = X - X.mean(axis=0)
    return X * np.sqrt(area3 / flat) if flat > 0 else X
