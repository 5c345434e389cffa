"""The cleaned manifold mesh every flattening runs on, and its boundary loops.

A range-image triangulation (or a mesh file) is not always a 2-manifold:
two patches may touch at a single vertex (a *pinch* or bow-tie vertex, e.g.
two pixels that meet diagonally), and pieces that share only such vertices
are one component for a vertex-connectivity test but not one surface. A
flattening (and Tutte's theorem behind a fold-free start) needs one
edge-connected, manifold disk. :func:`manifold_mesh` makes it:

1. triangles that repeat a vertex, repeat an earlier triangle, or lie on an
   edge shared by more than two triangles are dropped;
2. two triangles are *adjacent* when they share an edge that exactly these
   two triangles use, traversed in opposite directions (consistent
   winding); the largest edge-connected component is kept (by triangle
   count; ties go to the component holding the lowest triangle index);
3. at every vertex the incident triangles form *fans* (groups connected
   through adjacent triangles around the vertex); a vertex with more than
   one fan is split into one vertex per fan (``pinch="split"``), or the
   triangles of all but its largest fan are dropped (``pinch="drop"``,
   repeated until no pinch remains, with step 2 redone each time).

Only ``F`` and the vertex count are needed (no coordinates): the result is
index arrays and maps between the old and new vertex ids.

:func:`boundary_loops` returns every boundary loop, longest first (libigl's
``boundary_loop`` returns only one loop, and on real scans often a fragment
of the outer one).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

__all__ = ["ManifoldMesh", "boundary_loops", "manifold_mesh"]


@dataclass(frozen=True, eq=False)
class ManifoldMesh:
    """An edge-connected manifold triangle mesh, with maps to the input.

    Attributes
    ----------
    F : ndarray, shape (m', 3), int64
        Kept triangles as indices into the new vertices, winding as in the
        input.
    vertex_old : ndarray, shape (n',), int64
        Input vertex of each new vertex (``V_new = V[vertex_old]``). A split
        pinch vertex appears several times.
    vertex_new : ndarray, shape (n,), int64
        First new vertex of each input vertex, ``-1`` when dropped.
    face_old : ndarray, shape (m',), int64
        Input triangle of each kept triangle.
    n_components : int
        Edge-connected components found (in the last pass).
    split_vertices : int
        Input vertices split into several (``pinch="split"``).
    dropped_fan_triangles : int
        Triangles dropped with the smaller fans (``pinch="drop"``).
    dropped_triangles : int
        All input triangles not kept (bad, non-manifold edge, other
        components, dropped fans).
    """

    F: np.ndarray
    vertex_old: np.ndarray
    vertex_new: np.ndarray
    face_old: np.ndarray
    n_components: int
    split_vertices: int
    dropped_fan_triangles: int
    dropped_triangles: int

    @property
    def n_vertices(self) -> int:
        return len(self.vertex_old)


def _check_faces(F, n) -> tuple[np.ndarray, int]:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"n: expected a non-negative integer, got {n!r}")
    F = np.asarray(F)
    if F.ndim != 2 or F.shape[1] != 3:
        raise ValueError(f"F: expected an array of shape (m, 3), got shape {F.shape}")
    if not np.issubdtype(F.dtype, np.integer):
        raise ValueError(f"F: expected an integer array, got dtype {F.dtype}")
    F = np.ascontiguousarray(F, dtype=np.int64)
    if len(F) and (F.min() < 0 or F.max() >= n):
        raise ValueError(f"F: vertex indices must lie in [0, {n}), got min {F.min()} and max {F.max()}")
    return F, int(n)


def _half_edges(F: np.ndarray, n: int):
    """Half-edge a->b of corner c of every triangle (c, a = F[t, c], b = F[t, c+1]), undirected key, edge id."""
    a = F.reshape(-1)
    b = F[:, [1, 2, 0]].reshape(-1)
    key = np.minimum(a, b) * n + np.maximum(a, b)
    _, eid, count = np.unique(key, return_inverse=True, return_counts=True)
    return a, b, eid, count


def _manifold_pairs(F: np.ndarray, n: int):
    """Pairs of half-edges (h1, h2) of the interior manifold edges (two triangles, opposite directions)."""
    a, b, eid, count = _half_edges(F, n)
    two = np.flatnonzero(count[eid] == 2)
    order = two[np.argsort(eid[two], kind="stable")]
    h1, h2 = order[0::2], order[1::2]
    ok = (a[h1] == b[h2]) & (b[h1] == a[h2])
    return h1[ok], h2[ok], a, b


def _drop_bad(F: np.ndarray, n: int) -> np.ndarray:
    """Keep mask: no repeated vertex, no duplicate of an earlier triangle, no edge with > 2 triangles."""
    keep = (F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 2] != F[:, 0])
    idx = np.flatnonzero(keep)
    if len(idx):
        _, first = np.unique(np.sort(F[idx], axis=1), axis=0, return_index=True)
        dup = np.ones(len(idx), bool)
        dup[first] = False
        keep[idx[dup]] = False
    idx = np.flatnonzero(keep)
    if len(idx):
        _, _, eid, count = _half_edges(F[idx], n)
        on = (count[eid] > 2).reshape(-1, 3).any(axis=1)
        keep[idx[on]] = False
    return keep


def _largest_component(F: np.ndarray, n: int) -> tuple[np.ndarray, int]:
    """Keep mask of the largest edge-connected component, and the number of components."""
    m = len(F)
    h1, h2, _, _ = _manifold_pairs(F, n)
    A = coo_matrix((np.ones(len(h1), np.int8), (h1 // 3, h2 // 3)), shape=(m, m))
    nc, label = connected_components(A, directed=False)
    sizes = np.bincount(label, minlength=nc)
    first = np.full(nc, m, np.int64)
    np.minimum.at(first, label, np.arange(m))
    best = np.lexsort((first, -sizes))[0]
    return label == best, int(nc)


def _fans(F: np.ndarray, n: int) -> np.ndarray:
    """Fan label of every corner (3 m,): corners of one vertex joined across its interior edges."""
    m = len(F)
    h1, h2, _, _ = _manifold_pairs(F, n)
    # Half-edge h = 3 t + c runs F[t, c] -> F[t, c + 1]; its twin runs back. Corner ids are 3 t + c.
    nxt = lambda h: (h // 3) * 3 + (h % 3 + 1) % 3
    src = np.concatenate([h1, nxt(h1)])  # corner of a in t1, corner of b in t1
    dst = np.concatenate([nxt(h2), h2])  # corner of a in t2 (h2 runs b -> a), corner of b in t2
    A = coo_matrix((np.ones(len(src), np.int8), (src, dst)), shape=(3 * m, 3 * m))
    _, label = connected_components(A, directed=False)
    return label


def manifold_mesh(F, n, *, pinch: str = "split") -> ManifoldMesh:
    """The largest edge-connected manifold piece of a triangle mesh.

    Parameters
    ----------
    F : array_like, shape (m, 3), int
        Triangles as indices into ``n`` vertices (any consistent winding).
    n : int
        Number of input vertices.
    pinch : {"split", "drop"}, keyword-only
        What to do with a vertex whose triangles form several fans: one new
        vertex per fan, or drop every fan but the largest (most triangles;
        ties: the fan with the lowest triangle index).

    Returns
    -------
    ManifoldMesh
        New vertices are numbered by input vertex, then (for a split
        vertex) by the lowest triangle index of their fan; input order is
        kept otherwise.

    Raises
    ------
    ValueError
        On bad arrays, an unknown ``pinch``, or when no valid triangle is left.
    """
    if pinch not in ("split", "drop"):
        raise ValueError(f"pinch: expected 'split' or 'drop', got {pinch!r}")
    F, n = _check_faces(F, n)
    face = np.flatnonzero(_drop_bad(F, n)) if len(F) else np.zeros(0, np.int64)
    if len(face) == 0:
        raise ValueError("F: no valid triangle (each repeats a vertex or lies on a non-manifold edge)")
    dropped_fans = 0
    while True:
        keep, nc = _largest_component(F[face], n)
        face = face[keep]
        Fk = F[face]
        label = _fans(Fk, n)
        corner_vertex = Fk.reshape(-1)
        # One fan id per (vertex, fan); the fans of a vertex ordered by their first corner.
        uniq_fan, first_corner = np.unique(label, return_index=True)
        fan_vertex = corner_vertex[first_corner]
        n_fans = np.bincount(fan_vertex, minlength=n)
        if pinch == "split" or not (n_fans > 1).any():
            break
        # Drop all but the largest fan of every pinch vertex, then redo the components.
        fan_size = np.bincount(label, minlength=label.max() + 1)[uniq_fan]
        order = np.lexsort((first_corner, -fan_size, fan_vertex))
        best = np.zeros(len(uniq_fan), bool)
        best[order[np.r_[True, fan_vertex[order][1:] != fan_vertex[order][:-1]]]] = True
        bad_fan = np.zeros(label.max() + 1, bool)
        bad_fan[uniq_fan[~best]] = True
        drop_tri = bad_fan[label].reshape(-1, 3).any(axis=1)
        dropped_fans += int(drop_tri.sum())
        face = face[~drop_tri]
    order = np.lexsort((first_corner, fan_vertex))
    new_of_fan = np.empty(label.max() + 1, np.int64)
    new_of_fan[uniq_fan[order]] = np.arange(len(order))
    F_new = new_of_fan[label].reshape(-1, 3)
    vertex_old = fan_vertex[order].astype(np.int64)
    vertex_new = np.full(n, -1, np.int64)
    firsts = np.r_[True, vertex_old[1:] != vertex_old[:-1]]
    vertex_new[vertex_old[firsts]] = np.flatnonzero(firsts)
    return ManifoldMesh(F=F_new, vertex_old=vertex_old, vertex_new=vertex_new, face_old=face,
                        n_components=nc, split_vertices=int((n_fans > 1).sum()),
                        dropped_fan_triangles=dropped_fans, dropped_triangles=int(len(F) - len(face)))


def boundary_loops(F) -> list[np.ndarray]:
    """Every boundary loop of a triangle mesh, longest first.

    A boundary half-edge is one whose edge no other triangle uses; loops
    follow the half-edges' direction (for counter-clockwise triangles the
    outer loop runs counter-clockwise and holes clockwise). Each boundary
    half-edge is used exactly once, so a vertex where two loops touch
    (a pinch) is visited once per loop.

    Parameters
    ----------
    F : array_like, shape (m, 3), int
        Triangles (indices ``0 .. n - 1`` with ``n = F.max() + 1``).

    Returns
    -------
    list of ndarray, each shape (k_i,), int64
        Vertex ids of each loop, the first vertex not repeated at the end;
        longest first, ties by the lowest first vertex. Empty for a closed
        surface.
    """
    F, n = _check_faces(F, int(np.asarray(F).max()) + 1 if np.size(F) else 0)
    if len(F) == 0:
        return []
    a, b, eid, count = _half_edges(F, n)
    bnd = np.flatnonzero(count[eid] == 1)
    a, b = a[bnd], b[bnd]
    order = np.argsort(a, kind="stable")
    a, b = a[order], b[order]
    start = np.searchsorted(a, np.arange(n + 1))  # outgoing half-edges of vertex v: start[v]:start[v+1]
    used = np.zeros(len(a), bool)
    nxt_free = start[:-1].copy()
    loops = []
    for h0 in range(len(a)):
        if used[h0]:
            continue
        loop = []
        h = h0
        while not used[h]:
            used[h] = True
            loop.append(a[h])
            v = b[h]
            while nxt_free[v] < start[v + 1] and used[nxt_free[v]]:
                nxt_free[v] += 1
            if nxt_free[v] >= start[v + 1]:
                break
            h = nxt_free[v]
        loops.append(np.asarray(loop, np.int64))
    loops.sort(key=lambda lp: (-len(lp), int(lp.min())))
    return loops
