"""The edges of a triangle mesh, its boundary and its orientability: one table, built once, read by every check.

Every edge fact of flatscan is read from :func:`edges` (as gpytoolbox's
``edges`` / ``boundary_edges`` / ``boundary_loops`` build on each other):

* :func:`edges` -- the undirected edges ``E``, the triangles on each, the edge
  of every half-edge and the two half-edges of every two-triangle edge, in one
  compiled counting-sort pass (linear in the triangles, where ``np.unique`` of
  the keys sorts 8 million of them at 1280x1024);
* :func:`grid_edge_map` -- the edge of every half-edge of a range-image grid
  mesh read off its pixels, with no table at all (the pinch pass of
  :mod:`flatscan.core.mesh.gridpinch`, run several times per capture);
* :func:`boundary_edges` -- the half-edges no other triangle shares;
* :func:`boundary_loops` -- those chained into loops, longest first;
* :func:`boundary_loop_lengths` -- the length of each connected piece of the
  boundary (the quality verdict's inner/outer loop ratio and its loop count);
* :func:`is_non_orientable` -- whether any winding per triangle makes every
  manifold edge consistent (a Moebius strip has none).

Half-edge ``h = 3 t + c`` of triangle ``t`` runs ``F[t, c] -> F[t, (c + 1) % 3]``.
Only ``F`` and the vertex count are needed (no coordinates), except for lengths.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from flatscan.core.geometry import check_faces

__all__ = ["EdgeTable", "faces_and_count", "boundary_edges", "boundary_loop_lengths", "boundary_loops", "boundary_pieces", "edges",
           "grid_edge_map", "is_non_orientable"]

# Buckets (the edges of one lower vertex) longer than this are sorted by mergesort, not by insertion.
_INSERTION_MAX = 32


@dataclass(frozen=True, eq=False)
class EdgeTable:
    """The undirected edges of a triangle mesh.

    Attributes
    ----------
    E : ndarray, shape (u, 2), int64
        Each edge once, ``E[:, 0] < E[:, 1]``, sorted by (lower, upper) vertex.
    count : ndarray, shape (u,), int64
        Triangles on each edge (1: boundary, 2: interior, more: non-manifold).
    EMAP : ndarray, shape (3 m,), int32
        The edge of every half-edge ``h = 3 t + c`` (libigl's ``EMAP``, row-major).
    pairs : ndarray, shape (p, 2), int64
        The two half-edges of every edge with exactly two triangles, in the
        order of ``E``, the lower half-edge first.
    n : int
        Number of vertices.
    """

    E: np.ndarray
    count: np.ndarray
    EMAP: np.ndarray
    pairs: np.ndarray
    n: int


def faces_and_count(F, n=None) -> tuple[np.ndarray, int]:
    """``F`` checked by :func:`flatscan.core.geometry.check_faces` (empty allowed) and ``n`` (default
    ``F.max() + 1``), or a ValueError naming the bad one; at most 2**31 / 3 triangles (int32 half-edge ids)."""
    if n is not None and (isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0):
        raise ValueError(f"n: expected a non-negative integer, got {n!r}")
    if n is None:  # from the indices themselves (a bad F is then named by check_faces)
        A = np.asarray(F)
        ok = A.ndim == 2 and A.shape[1:] == (3,) and A.size and np.issubdtype(A.dtype, np.integer)
        n = int(A.max()) + 1 if ok else 0
    F = check_faces(F, int(n), allow_empty=True)
    if 3 * len(F) >= 2**31:
        raise ValueError(f"F: at most {(2**31 - 1) // 3} triangles, got {len(F)}")
    return F, int(n)


def edges(F, n: int | None = None) -> EdgeTable:
    """The edge table of a triangle mesh.

    Parameters
    ----------
    F : array_like, shape (m, 3), int
        Triangles (any winding; repeated vertices and non-manifold edges allowed).
    n : int, optional
        Number of vertices (default ``F.max() + 1``).

    Returns
    -------
    EdgeTable

    Raises
    ------
    ValueError
        Naming ``F`` or ``n``: not an (m, 3) integer array, an index outside
        ``[0, n)``.
    """
    F, n = faces_and_count(F, n)
    E, count, emap, pairs = _edge_kernel(F, np.int64(n), _INSERTION_MAX)
    return EdgeTable(E=E, count=count, EMAP=emap, pairs=pairs, n=n)


@njit(cache=True, nogil=True)
def _edge_kernel(F, n, insertion_max):
    """:func:`edges` in three linear passes: bucket the half-edges by lower vertex, sort each bucket by
    upper vertex (stably, so a bucket's half-edges stay in half-edge order), read the groups off.

    The outputs are counted before they are allocated (a megapixel mesh's
    half-edge-sized buffers would be hundreds of MB of mostly unused pages).
    """
    m = F.shape[0]
    start = np.zeros(n + 1, np.int64)
    for f in range(m):
        for k in range(3):
            start[min(F[f, k], F[f, (k + 1) % 3]) + 1] += 1
    for v in range(n):
        start[v + 1] += start[v]
    hi = np.empty(3 * m, np.int32)
    half = np.empty(3 * m, np.int32)
    pos = start[:n].copy()
    for f in range(m):  # in half-edge order, so each bucket starts stable
        for k in range(3):
            a, b = F[f, k], F[f, (k + 1) % 3]
            lo = min(a, b)
            hi[pos[lo]] = max(a, b)
            half[pos[lo]] = 3 * f + k
            pos[lo] += 1
    u = 0
    p = 0
    for v in range(n):
        s, t = start[v], start[v + 1]
        if t - s > insertion_max:
            o = np.argsort(hi[s:t], kind="mergesort")
            hi[s:t] = hi[s:t][o]
            half[s:t] = half[s:t][o]
        else:
            for x in range(s + 1, t):  # stable insertion sort of the bucket
                kx, hx = hi[x], half[x]
                y = x - 1
                while y >= s and hi[y] > kx:
                    hi[y + 1], half[y + 1] = hi[y], half[y]
                    y -= 1
                hi[y + 1], half[y + 1] = kx, hx
        x = s
        while x < t:
            y = x + 1
            while y < t and hi[y] == hi[x]:
                y += 1
            p += y - x == 2
            u += 1
            x = y
    E = np.empty((u, 2), np.int64)
    count = np.empty(u, np.int64)
    emap = np.empty(3 * m, np.int32)
    pairs = np.empty((p, 2), np.int64)
    u = 0
    p = 0
    for v in range(n):
        x, t = start[v], start[v + 1]
        while x < t:
            y = x + 1
            while y < t and hi[y] == hi[x]:
                y += 1
            E[u, 0], E[u, 1], count[u] = v, hi[x], y - x
            for z in range(x, y):
                emap[half[z]] = u
            if y - x == 2:
                pairs[p, 0], pairs[p, 1] = half[x], half[x + 1]
                p += 1
            u += 1
            x = y
    return E, count, emap, pairs


def grid_edge_map(F: np.ndarray, vertex_pixel: np.ndarray, width: int) -> np.ndarray:
    """The edge of every half-edge of a grid mesh, from its pixels: :attr:`EdgeTable.EMAP` without the sort.

    An edge of a grid triangle joins a pixel to its right, lower, lower-right
    or lower-left neighbour, so ``4 * v + d`` (``v`` the vertex of the smaller
    pixel index ``row * width + col``, ``d`` 0, 1, 2 or 3 for those
    neighbours) names it uniquely. The ids are not dense: they lie in
    ``[0, 4 n)``.

    Parameters
    ----------
    F : ndarray, shape (m, 3), int64
        Triangles of a grid mesh (each edge between 8-neighbour pixels).
    vertex_pixel : ndarray, shape (n, 2), int64
        ``(row, col)`` pixel of every vertex.
    width : int
        Columns of the pixel grid.

    Returns
    -------
    ndarray, shape (3 m,), int32
        The edge id of half-edge ``h = 3 t + c``.
    """
    if 4 * len(vertex_pixel) >= 2**31:
        raise ValueError(f"vertex_pixel: at most {(2**31 - 1) // 4} vertices, got {len(vertex_pixel)}")
    pix = vertex_pixel[:, 0].astype(np.int64) * width + vertex_pixel[:, 1]
    return _grid_kernel(np.ascontiguousarray(F, dtype=np.int64), pix, np.int64(width))


@njit(cache=True, nogil=True)
def _grid_kernel(F, pix, W):
    m = F.shape[0]
    out = np.empty(3 * m, np.int32)
    for t in range(m):
        for e in range(3):
            a, b = F[t, e], F[t, (e + 1) % 3]
            pa, pb = pix[a], pix[b]
            lo, v = (pa, a) if pa < pb else (pb, b)
            d = max(pa, pb) - lo
            if d == 1 and lo % W < W - 1:
                out[3 * t + e] = 4 * v
            elif d == W:
                out[3 * t + e] = 4 * v + 1
            elif d == W + 1:
                out[3 * t + e] = 4 * v + 2
            else:
                out[3 * t + e] = 4 * v + 3
    return out


def boundary_edges(F, n: int | None = None, *, table: EdgeTable | None = None) -> np.ndarray:
    """The boundary half-edges of a triangle mesh: those on an edge of one triangle only.

    Parameters
    ----------
    F : array_like, shape (m, 3), int
    n : int, optional
        Number of vertices (default ``F.max() + 1``).
    table : EdgeTable, keyword-only, optional
        :func:`edges` of ``F`` when the caller has it already.

    Returns
    -------
    ndarray, shape (b, 2), int64
        ``(a, b)`` in the winding of their triangle (for counter-clockwise
        triangles the outer loop runs counter-clockwise), in half-edge order.
    """
    F, n = faces_and_count(F, n)
    table = table or edges(F, n)
    h = np.flatnonzero(table.count[table.EMAP] == 1)
    a = F.reshape(-1)[h]
    b = F[:, [1, 2, 0]].reshape(-1)[h]
    return np.stack([a, b], axis=1)


def boundary_loops(F, *, table: EdgeTable | None = None) -> list[np.ndarray]:
    """Every boundary loop of a triangle mesh, longest first.

    The :func:`boundary_edges` chained head to tail. Each boundary half-edge
    is used exactly once, so a vertex where two loops touch (a pinch) is
    visited once per loop. (libigl's ``boundary_loop`` returns only one loop,
    and on real scans often a fragment of the outer one.)

    Parameters
    ----------
    F : array_like, shape (m, 3), int
        Triangles (indices ``0 .. n - 1`` with ``n = F.max() + 1``).
    table : EdgeTable, keyword-only, optional

    Returns
    -------
    list of ndarray, each shape (k_i,), int64
        Vertex ids of each loop, the first vertex not repeated at the end;
        longest first, ties by the lowest first vertex. Empty for a closed
        surface.
    """
    F, n = faces_and_count(F, None)
    if len(F) == 0:
        return []
    ab = boundary_edges(F, n, table=table)
    order = np.argsort(ab[:, 0], kind="stable")
    a, b = ab[order, 0], ab[order, 1]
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


def boundary_loop_lengths(V: np.ndarray, F: np.ndarray, *, table: EdgeTable | None = None) -> np.ndarray:
    """Length of every connected piece of the boundary, longest first.

    Loops that touch at a vertex count as one piece (as in
    :class:`flatscan.core.mesh.checks.MeshReport`'s ``boundary_loops``).

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        Vertex positions, x/y/z metres.
    F : ndarray, shape (m, 3), int
    table : EdgeTable, keyword-only, optional
        :func:`edges` of ``F`` with ``n = len(V)``.

    Returns
    -------
    ndarray, shape (pieces,), float64
        Metres; empty for a closed surface.
    """
    V = np.asarray(V, np.float64)
    table = table or edges(F, len(V))
    one = table.count == 1
    a, b = table.E[one, 0], table.E[one, 1]
    if len(a) == 0:
        return np.zeros(0)
    label, local = _pieces(a, b)
    length = np.linalg.norm(V[a] - V[b], axis=1)
    return np.sort(np.bincount(label[local[:len(a)]], weights=length))[::-1]


def boundary_pieces(F, n: int | None = None, *, table: EdgeTable | None = None) -> int:
    """Number of connected pieces of the boundary (loops touching at a vertex are one); 0 when closed."""
    table = table or edges(F, n)
    one = table.count == 1
    if not one.any():
        return 0
    label, _ = _pieces(table.E[one, 0], table.E[one, 1])
    return int(label.max()) + 1


def _pieces(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Connected-component label of each vertex of the edges ``a - b`` (local ids), and the local ids."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    used, local = np.unique(np.concatenate([a, b]), return_inverse=True)  # only the boundary's vertices
    k = len(used)
    g = coo_matrix((np.ones(len(a)), (local[:len(a)], local[len(a):])), shape=(k, k))
    _, label = connected_components(g, directed=False)
    return label, local


def is_non_orientable(F: np.ndarray, *, table: EdgeTable | None = None) -> bool:
    """True when no choice of winding per triangle makes every manifold edge consistent (a Moebius strip).

    Each triangle is a node in two copies (kept, reversed); two triangles
    sharing an edge in opposite directions link kept-kept and
    reversed-reversed, in the same direction kept-reversed. The surface is
    non-orientable exactly when some triangle's two copies end up connected.
    Edges of more than two triangles are ignored.

    Parameters
    ----------
    F : ndarray, shape (m, 3), int
    table : EdgeTable, keyword-only, optional
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    F = np.asarray(F, np.int64)
    m = len(F)
    table = table or edges(F)
    h1, h2 = table.pairs[:, 0], table.pairs[:, 1]
    tail = F.reshape(-1)
    same = tail[h1] == tail[h2]  # both half-edges run the same way
    if not same.any():  # every shared edge consistent: orientable as wound (every grid mesh)
        return False
    a, b = h1 // 3, h2 // 3
    flip = same.astype(np.int64) * m  # same direction: link to the reversed copy
    rows = np.concatenate([a, a + m])
    cols = np.concatenate([b + flip, (b + m + flip) % (2 * m)])
    g = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(2 * m, 2 * m))
    _, label = connected_components(g, directed=False)
    return bool((label[:m] == label[m:]).any())
