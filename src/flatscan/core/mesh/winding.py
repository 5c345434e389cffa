"""One consistent winding for an orientable mesh whose file has some triangles reversed.

Exporters and hand-edited files sometimes reverse triangles (a mirrored
patch, a polygon soup re-assembled): an edge then runs the same way in both of
its triangles. Those triangles come out mirrored in the flat plane -- counted
as foldovers and tinted, although the map is exact. :func:`orient_consistently`
flips them so that every interior edge runs opposite ways in its two
triangles: a breadth-first walk over the triangles (scipy's
``breadth_first_order``) gives each the flip that agrees with its parent, and
the component keeps the winding of the majority of its triangles (the file's
front stays the front). A non-orientable component (a Moebius strip) cannot be
made consistent and is left as it is, for the verdict to say so.

Frames: index arrays only; the winding convention is the caller's.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order, connected_components

from flatscan.core.mesh.manifold import _manifold_pairs

__all__ = ["orient_consistently"]


def _pairs(F: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Triangles sharing an interior (two-triangle) edge and whether that edge runs the same way in both."""
    h1, h2, a, _ = _manifold_pairs(F, n, consistent=False)
    return h1 // 3, h2 // 3, a[h1] == a[h2]


def orient_consistently(F: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, bool]:
    """Flip triangles so that every interior edge runs opposite ways in its two triangles.

    Parameters
    ----------
    F : ndarray, shape (m, 3), int64
        Triangles on ``n`` vertices, no edge shared by more than two.
    n : int
        Number of vertices.

    Returns
    -------
    F : ndarray, shape (m, 3), int64
        The triangles, those flipped with their second and third corners
        swapped (``F`` itself when none is).
    flipped : ndarray, shape (m,), bool
        The triangles flipped (a per-corner table such as texture
        coordinates swaps the same corners).
    orientable : bool
        False when a component is non-orientable (then ``F`` is returned
        as given).
    """
    t1, t2, same = _pairs(F, n)
    none = np.zeros(len(F), bool)
    if not same.any():
        return F, none, True
    m = len(F)
    lo, hi = np.minimum(t1, t2), np.maximum(t1, t2)
    _, first = np.unique(lo * m + hi, return_index=True)
    A = coo_matrix((same[first].astype(np.int8) + 1, (lo[first], hi[first])), shape=(m, m)).tocsr()
    A = (A + A.T).tocsr()  # 1: the pair agrees, 2: one of the two must flip
    nc, label = connected_components(A, directed=False)
    parity = np.zeros(m, bool)
    for c in range(nc):
        root = int(np.flatnonzero(label == c)[0])
        order, pred = breadth_first_order(A, root, directed=False, return_predecessors=True)
        if len(order) < 2:
            continue
        kids = order[1:]
        differ = np.asarray(A[kids, pred[kids]]).ravel() == 2
        for node, d in zip(kids.tolist(), differ.tolist()):  # parents come first in breadth-first order
            parity[node] = parity[pred[node]] ^ d
        comp = order
        if 2 * int(parity[comp].sum()) > len(comp):  # keep the majority's winding
            parity[comp] = ~parity[comp]
    if np.any((parity[t1] ^ parity[t2]) != same):
        return F, none, False
    out = F.copy()
    out[parity] = out[parity][:, [0, 2, 1]]
    return out, parity, True
