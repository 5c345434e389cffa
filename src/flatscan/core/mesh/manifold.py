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
index arrays and maps between the old and new vertex ids. Every edge fact is
read from :func:`flatscan.core.mesh.topology.edges` (boundary loops too:
:func:`flatscan.core.mesh.topology.boundary_loops`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from flatscan.core.mesh.topology import edges, faces_and_count

__all__ = ["ManifoldMesh", "manifold_mesh", "resolve_pinches", "vertex_rings"]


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
    component_sizes : tuple of int
        Vertex counts of the edge-connected components of the valid input
        triangles (first pass), largest first.
    nonmanifold_vertices : int
        Input vertices whose valid triangles form more than one fan (pinch
        or bow-tie vertices, hinges between pieces included); none is left.
    hinged_pieces, hinged_triangles : int
        Edge-connected pieces of the input (and their triangles) that were
        dropped although they shared a vertex with the kept piece.
    kept_component : int
        Index in ``component_sizes`` of the component the kept piece is
        taken from.
    """

    F: np.ndarray
    vertex_old: np.ndarray
    vertex_new: np.ndarray
    face_old: np.ndarray
    n_components: int
    split_vertices: int
    dropped_fan_triangles: int
    dropped_triangles: int
    component_sizes: tuple[int, ...] = ()
    nonmanifold_vertices: int = 0
    hinged_pieces: int = 0
    hinged_triangles: int = 0
    kept_component: int = 0

    @property
    def n_vertices(self) -> int:
        return int(len(self.vertex_old))


def _manifold_pairs(F: np.ndarray, n: int, consistent: bool = True):
    """Pairs of half-edges (h1, h2) of the interior manifold edges (two triangles; opposite directions
    unless ``consistent`` is False), and the tail and head vertex of every half-edge."""
    pairs = edges(F, n).pairs
    a = F.reshape(-1)
    b = F[:, [1, 2, 0]].reshape(-1)
    h1, h2 = pairs[:, 0], pairs[:, 1]
    if not consistent:
        return h1, h2, a, b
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
        t = edges(F[idx], n)
        on = (t.count[t.EMAP] > 2).reshape(-1, 3).any(axis=1)
        keep[idx[on]] = False
    return keep


def _edge_components(F: np.ndarray, n: int, consistent: bool = True) -> tuple[int, np.ndarray]:
    """Edge-connected component label of every triangle."""
    m = len(F)
    h1, h2, _, _ = _manifold_pairs(F, n, consistent)
    A = coo_matrix((np.ones(len(h1), np.int8), (h1 // 3, h2 // 3)), shape=(m, m))
    nc, label = connected_components(A, directed=False)
    return int(nc), label


def _largest_component(F: np.ndarray, n: int, consistent: bool = True,
                       need_boundary: bool = False) -> tuple[np.ndarray | None, int]:
    """Keep mask of the largest edge-connected component (by triangles; ties: lowest triangle index),
    among those with a boundary edge when ``need_boundary`` (None if there is none), and the count."""
    m = len(F)
    nc, label = _edge_components(F, n, consistent)
    sizes = np.bincount(label, minlength=nc)
    first = np.full(nc, m, np.int64)
    np.minimum.at(first, label, np.arange(m))
    order = np.lexsort((first, -sizes))
    if need_boundary:
        t = edges(F, n)
        open_ = np.zeros(nc, bool)
        open_[label[np.flatnonzero(t.count[t.EMAP] == 1) // 3]] = True
        order = order[open_[order]]
        if len(order) == 0:
            return None, nc
    return label == order[0], nc


def _fans(F: np.ndarray, n: int, consistent: bool = True) -> np.ndarray:
    """Fan label of every corner (3 m,): corners of one vertex joined across its interior edges."""
    m = len(F)
    h1, h2, a, b = _manifold_pairs(F, n, consistent)
    # Half-edge h = 3 t + c runs F[t, c] -> F[t, c + 1]; its twin runs back. Corner ids are 3 t + c.
    nxt = lambda h: (h // 3) * 3 + (h % 3 + 1) % 3  # noqa: E731 -- corner of b in h's triangle
    same = a[h2] == a[h1]  # h2 runs a -> b too (inconsistent winding, consistent=False only)
    src = np.concatenate([h1, nxt(h1)])  # corner of a in t1, corner of b in t1
    dst = np.concatenate([np.where(same, h2, nxt(h2)), np.where(same, nxt(h2), h2)])  # the same in t2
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
    F, n = faces_and_count(F, n)
    face = np.flatnonzero(_drop_bad(F, n)) if len(F) else np.zeros(0, np.int64)
    if len(face) == 0:
        raise ValueError("F: no valid triangle (each repeats a vertex or lies on a non-manifold edge)")
    return resolve_pinches(F, n, face, pinch=pinch)


def _pinch_count(F: np.ndarray, n: int, consistent: bool) -> int:
    """Vertices whose triangles form more than one fan."""
    label = _fans(F, n, consistent)
    _, first = np.unique(label, return_index=True)
    return int((np.bincount(F.reshape(-1)[first], minlength=n) > 1).sum())


def _has_boundary(F: np.ndarray, n: int) -> bool:
    return bool((edges(F, n).count == 1).any())


def _component_sizes(F: np.ndarray, n: int, label: np.ndarray) -> tuple[tuple[int, ...], np.ndarray]:
    """Vertex counts of the components ``label`` of the triangles, largest first (ties: lowest label),
    and the rank of each label in that order."""
    if not len(label) or label.max() == 0:
        return (int(len(np.unique(F))),), np.zeros(1, np.int64)
    key = np.unique(np.repeat(label.astype(np.int64), 3) * n + F.reshape(-1))
    counts = np.bincount(key // n)
    order = np.argsort(-counts, kind="stable")
    rank = np.empty(len(order), np.int64)
    rank[order] = np.arange(len(order))
    return tuple(int(c) for c in counts[order]), rank


def resolve_pinches(F, n: int, face, *, pinch: str = "drop", consistent: bool = True,
                    need_boundary: bool = False) -> ManifoldMesh | None:
    """Steps 2 and 3 of :func:`manifold_mesh` on the triangles ``face`` of ``F`` (already free of bad ones).

    Parameters
    ----------
    F : ndarray, shape (m, 3), int64
        Triangles as indices into ``n`` vertices.
    n : int
    face : ndarray, shape (k,), int64
        The triangles to use (indices into ``F``): none repeats a vertex or
        another triangle, no edge has more than two of them.
    pinch : {"split", "drop"}, keyword-only
    consistent : bool, keyword-only
        Two triangles are adjacent only when they traverse their shared
        edge in opposite directions (True, as in :func:`manifold_mesh`), or
        whenever they share an edge used by no other (False: meshes files
        whose winding may be inconsistent).
    need_boundary : bool, keyword-only
        Keep the largest component that has a boundary edge (a closed one
        cannot be flattened).

    Returns
    -------
    ManifoldMesh or None
        None when ``need_boundary`` and every component is closed.
    """
    face = np.asarray(face, np.int64)
    F0 = F[face]
    _, label0 = _edge_components(F0, n, consistent)
    sizes0, rank0 = _component_sizes(F0, n, label0)
    n_pinch = _pinch_count(F0, n, consistent)
    if len(sizes0) == 1 and n_pinch == 0 and (not need_boundary or _has_boundary(F0, n)):
        # Already one manifold piece (the common case): identity maps.
        used = np.unique(F0)
        vertex_new = np.full(n, -1, np.int64)
        vertex_new[used] = np.arange(len(used))
        return ManifoldMesh(F=vertex_new[F0], vertex_old=used, vertex_new=vertex_new, face_old=face,
                            n_components=1, split_vertices=0, dropped_fan_triangles=0,
                            dropped_triangles=int(len(F) - len(face)), component_sizes=sizes0)
    start = face
    dropped_fans = 0
    while True:
        keep, nc = _largest_component(F[face], n, consistent, need_boundary)
        if keep is None:
            return None
        face = face[keep]
        Fk = F[face]
        label = _fans(Fk, n, consistent)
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
    # Hinged pieces: first-pass components not kept that share a vertex with the kept piece.
    pos = np.searchsorted(start, face)
    kept_label = np.unique(label0[pos])
    on_kept = np.zeros(n, bool)
    on_kept[F0[np.isin(label0, kept_label)].reshape(-1)] = True
    other = ~np.isin(label0, kept_label)
    touch = np.unique(label0[other & on_kept[F0].any(axis=1)])
    hinged_tri = int(np.isin(label0, touch).sum())
    kept_rank = int(rank0[kept_label[0]])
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
                        dropped_fan_triangles=dropped_fans, dropped_triangles=int(len(F) - len(face)),
                        component_sizes=sizes0,
                        nonmanifold_vertices=n_pinch, hinged_pieces=int(len(touch)), hinged_triangles=hinged_tri,
                        kept_component=kept_rank)


def vertex_rings(F: np.ndarray, n: int, seed: np.ndarray, rings: int) -> np.ndarray:
    """Boolean (n,) mask of the vertices within ``rings`` edges of ``seed`` (vertex ids or an (n,) mask)."""
    mask = np.zeros(n, bool)
    mask[seed] = True
    for _ in range(rings):  # a triangle with a vertex in the set brings its other two (no adjacency matrix)
        mask[F[mask[F].any(axis=1)]] = True
    return mask
