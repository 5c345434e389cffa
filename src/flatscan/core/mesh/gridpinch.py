"""Pinch vertices and edge-connected pieces of a grid mesh in linear passes (no sort in the common case).

The grid version of :func:`flatscan.core.mesh.manifold.resolve_pinches` with
``pinch="drop"``, used by :func:`keep_manifold_component`:
on a 1280x1024 capture the general version sorts 8 million half-edges several
times (tens of seconds); here edges get dense ids from their pixels.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

__all__ = ["grid_resolve", "keep_manifold_component"]


def _grid_edge_keys(mesh) -> np.ndarray:
    """Dense id of the edge under each half-edge (3 m,) of a grid mesh: ``4 * pixel + direction``.

    An edge of a grid triangle joins a pixel to its right, lower, lower-right
    or lower-left neighbour, so no sort is needed to group the half-edges.
    """
    W = mesh.shape[1]
    pix = mesh.vertex_pixel[:, 0] * W + mesh.vertex_pixel[:, 1]
    P = pix[mesh.F]
    a, b = P.reshape(-1), P[:, [1, 2, 0]].reshape(-1)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    d = hi - lo
    return 4 * lo + np.where((d == 1) & (lo % W < W - 1), 0, np.where(d == W, 1, np.where(d == W + 1, 2, 3)))


def _grid_components(key: np.ndarray, alive: np.ndarray, K: int) -> np.ndarray:
    """Edge-connected component of every live triangle (-1 for the others), in linear passes."""
    m = len(alive)
    h = np.flatnonzero(np.repeat(alive, 3))
    cnt = np.bincount(key[h], minlength=K)
    two = h[cnt[key[h]] == 2]
    first = np.full(K, -1, np.int64)
    first[key[two[::-1]]] = two[::-1]  # with repeated indices the last write wins: the first half-edge
    A = coo_matrix((np.ones(len(two), np.int8), (two // 3, first[key[two]] // 3)), shape=(m, m))
    _, label = connected_components(A, directed=False)
    return np.where(alive, label, -1)


def _grid_pinch_vertices(F: np.ndarray, key: np.ndarray, alive: np.ndarray, K: int, n: int) -> np.ndarray:
    """Vertices with several fans among the live triangles of a grid mesh.

    The triangles at a vertex form paths and at most one closed fan (a
    closed fan takes all 8 neighbours on a grid); each path ends in two
    boundary edges, so a vertex has several fans exactly when it has 4 or
    more boundary edges.
    """
    h = np.flatnonzero(np.repeat(alive, 3))
    cnt = np.bincount(key[h], minlength=K)
    bnd = h[cnt[key[h]] == 1]
    a = F.reshape(-1)
    b = F[:, [1, 2, 0]].reshape(-1)
    return np.flatnonzero(np.bincount(a[bnd], minlength=n) + np.bincount(b[bnd], minlength=n) >= 4)


def _local_fans(F: np.ndarray, v: int, tris: np.ndarray) -> list[list[int]]:
    """Fans of the triangles ``tris`` around vertex ``v``: joined when they share an edge through ``v``."""
    fans: list[list[int]] = []
    for t in tris:
        others = set(F[t]) - {v}
        hit = [f for f in fans if any(len(others & (set(F[u]) - {v})) for u in f)]
        merged = [int(t)] + [u for f in hit for u in f]
        fans = [f for f in fans if f not in hit] + [merged]
    return fans


def grid_resolve(mesh):
    """:func:`flatscan.core.mesh.manifold.resolve_pinches` with ``pinch="drop"`` for a grid mesh.

    Linear passes over the triangles (plus one sort when there is a pinch or
    a second piece); the same triangles are kept (tests/core/mesh/test_manifold.py).

    Parameters
    ----------
    mesh : GridMesh
        Every piece of a grid triangulation (consistent winding, at most two
        triangles on an edge).

    Returns
    -------
    dict or None
        None when the mesh is one edge-connected piece without pinch;
        otherwise ``alive`` (m,) bool, the kept triangles, and the counts
        ``component_sizes``, ``nonmanifold_vertices``, ``hinged_pieces``,
        ``hinged_triangles``, ``fan_triangles`` of
        :class:`flatscan.core.mesh.GridMesh`.
    """
    F, n, m = mesh.F, mesh.n_vertices, mesh.n_triangles
    K = 4 * mesh.shape[0] * mesh.shape[1]
    key = _grid_edge_keys(mesh)
    alive = np.ones(m, bool)
    label0 = _grid_components(key, alive, K)
    pinch0 = _grid_pinch_vertices(F, key, alive, K, n)
    if label0.max() == 0 and len(pinch0) == 0:
        return None
    corner_order = np.argsort(F.reshape(-1), kind="stable")  # triangles at a vertex: corners sorted by vertex
    start = np.searchsorted(F.reshape(-1)[corner_order], np.arange(n + 1))
    at = lambda v: corner_order[start[v]:start[v + 1]] // 3  # noqa: E731
    # Vertex counts of the first-pass components: one label per vertex, plus the extra ones of pinches.
    vl = np.full(n, -1, np.int64)
    vl[F.reshape(-1)] = np.repeat(label0, 3)
    sizes = np.bincount(vl, minlength=label0.max() + 1)
    pinch_labels = {int(v): set(label0[at(v)].tolist()) for v in pinch0}
    for v, labs in pinch_labels.items():
        for lab in labs - {int(vl[v])}:
            sizes[lab] += 1
    fan_dropped = 0
    label = label0  # every triangle is alive in the first pass
    while True:
        tri_count = np.bincount(label[alive])
        best = int(label[np.flatnonzero(alive & (label >= 0) & (tri_count[np.maximum(label, 0)] == tri_count.max()))[0]])
        alive &= label == best
        pinches = _grid_pinch_vertices(F, key, alive, K, n)
        if len(pinches) == 0:
            break
        drop = []  # the fans of every pinch vertex first, then the drops (as resolve_pinches does)
        for v in pinches:
            tris = at(v)
            fans = sorted(_local_fans(F, int(v), tris[alive[tris]]), key=lambda f: (-len(f), min(f)))
            drop += [t for f in fans[1:] for t in f]
        drop = np.unique(np.asarray(drop, np.int64))
        alive[drop] = False
        fan_dropped += len(drop)
        label = _grid_components(key, alive, K)
    kept0 = int(label0[np.flatnonzero(alive)[0]])
    hinged = set()
    for labs in pinch_labels.values():
        if kept0 in labs:
            hinged |= labs - {kept0}
    tri0 = np.bincount(label0)
    order = np.argsort(-sizes, kind="stable")
    return dict(alive=alive, component_sizes=tuple(int(c) for c in sizes[order]),
                nonmanifold_vertices=int(len(pinch0)), hinged_pieces=len(hinged),
                hinged_triangles=int(sum(tri0[h] for h in hinged)), fan_triangles=fan_dropped)


def keep_manifold_component(mesh):
    """The largest edge-connected manifold piece of a grid mesh, its pixel maps kept consistent.

    Pieces of a range-image triangulation that touch the rest at one pixel
    only (diagonal pixels, a bow tie) are one piece for a vertex test but
    collapse to a point in a flattening (issue 13 item 3). The largest
    edge-connected component is kept and the smaller fans at a pinch vertex
    dropped (``pinch="drop"``: a pixel stays one vertex, so
    ``pixel_vertex`` remains a map), repeated until none is left.

    Parameters
    ----------
    mesh : flatscan.core.mesh.GridMesh
        Counter-clockwise in ``(u, v)``, as :func:`flatscan.core.mesh.triangulate_grid`
        builds it (its winding is consistent, no edge has more than two triangles).

    Returns
    -------
    GridMesh
        Kept vertices in the input's order (raster order of their pixels);
        ``component_sizes`` the vertex counts of the edge-connected
        components, largest first; ``nonmanifold_vertices``,
        ``hinged_pieces``, ``hinged_triangles`` and ``fan_triangles`` what
        was resolved. The input itself when it is already one manifold
        piece.
    """
    r = grid_resolve(mesh)
    if r is None:  # one piece through edges, no pinch
        return replace(mesh, component_sizes=(mesh.n_vertices,)) if len(mesh.component_sizes) != 1 else mesh
    alive = r.pop("alive")
    Fk = mesh.F[alive]
    used = np.zeros(mesh.n_vertices, bool)
    used[Fk.reshape(-1)] = True
    vo = np.flatnonzero(used)
    new = np.cumsum(used) - 1
    H, W = mesh.shape
    pixel_vertex = np.full((H, W), -1, np.int64)
    vp = mesh.vertex_pixel[vo]
    pixel_vertex[vp[:, 0], vp[:, 1]] = np.arange(len(vo))
    return replace(mesh, V=mesh.V[vo], F=new[Fk], vertex_pixel=vp, pixel_vertex=pixel_vertex, **r)
