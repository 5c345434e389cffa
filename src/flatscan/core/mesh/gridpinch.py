"""Pinch vertices and edge-connected pieces of a grid mesh in linear passes (no sort).

The grid version of :func:`flatscan.core.mesh.manifold.resolve_pinches` with
``pinch="drop"``, used by :func:`keep_manifold_component`:
on a 1280x1024 capture the general version sorts 8 million half-edges several
times (tens of seconds); here edges get ids from their pixels
(:func:`flatscan.core.mesh.topology.grid_edge_map`), and one
compiled pass over the triangles (:func:`_edge_pass`) counts the triangles on
every edge, joins the triangles across interior edges (union-find) and counts
the boundary edges at every vertex (0.05 s on a 1280x1024 capture; the numpy
passes it replaces took 0.3 s, tests/core/mesh/test_gridpinch.py keeps them as
the reference).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numba import njit

from flatscan.core.mesh.topology import grid_edge_map

__all__ = ["grid_resolve", "keep_manifold_component"]


@njit(cache=True, nogil=True)
def _edge_pass(F, emap, n, K, alive):
    """Edge-connected components and pinch vertices of the live triangles of a grid mesh.

    ``emap`` is the edge id in ``[0, K)`` of every half-edge
    (:func:`~flatscan.core.mesh.topology.grid_edge_map`), so no sort is
    needed to group the half-edges. Two live triangles are joined when they
    are the only two on an edge. A vertex has several fans exactly when it
    has 4 or more boundary edges (edges of one live triangle): the triangles
    at a vertex form paths and at most one closed fan (a closed fan takes all
    8 neighbours on a grid), and each path ends in two boundary edges.

    Returns ``(label, n_labels, pinch)``: ``label`` (m,) int64 the component
    of every live triangle, numbered in the order of their lowest triangle,
    -1 for the others; ``pinch`` the sorted vertex ids with several fans.
    """
    m = F.shape[0]
    cnt = np.zeros(K, np.uint8)
    first = np.empty(K, np.int32)  # first live triangle on an edge; read only where cnt > 0
    for t in range(m):
        if not alive[t]:
            continue
        for e in range(3):
            k = emap[3 * t + e]
            if cnt[k] == 0:
                first[k] = t
            if cnt[k] < 255:
                cnt[k] += 1
    parent = np.arange(m)
    bnd = np.zeros(n, np.int32)
    for t in range(m):
        if not alive[t]:
            continue
        for e in range(3):
            k = emap[3 * t + e]
            if cnt[k] == 1:
                bnd[F[t, e]] += 1
                bnd[F[t, (e + 1) % 3]] += 1
            elif cnt[k] == 2 and first[k] != t:
                # union by the lower root (path halving)
                a = t
                while parent[a] != a:
                    parent[a] = parent[parent[a]]
                    a = parent[a]
                b = first[k]
                while parent[b] != b:
                    parent[b] = parent[parent[b]]
                    b = parent[b]
                if a < b:
                    parent[b] = a
                elif b < a:
                    parent[a] = b
    label = np.full(m, -1, np.int64)
    n_labels = 0
    for t in range(m):
        if not alive[t]:
            continue
        r = t
        while parent[r] != r:
            r = parent[r]
        if r == t:
            label[t] = n_labels
            n_labels += 1
        else:
            label[t] = label[r]  # the root is the component's lowest triangle, labelled already
    n_pinch = 0
    for v in range(n):
        if bnd[v] >= 4:
            n_pinch += 1
    pinch = np.empty(n_pinch, np.int64)
    j = 0
    for v in range(n):
        if bnd[v] >= 4:
            pinch[j] = v
            j += 1
    return label, n_labels, pinch


def _tris_at(F: np.ndarray, verts: np.ndarray, n: int) -> dict:
    """The triangles (increasing ids) at each of a few vertices ``verts`` (of ``n``), by vertex."""
    hit = np.zeros(n, bool)
    hit[verts] = True
    t, q = np.nonzero(hit[F])  # row-major: increasing triangle ids
    v = F[t, q]
    order = np.argsort(v, kind="stable")
    v, t = v[order], t[order]
    cut = np.flatnonzero(np.diff(v)) + 1
    return {int(g[0]): tt for g, tt in zip(np.split(v, cut), np.split(t, cut)) if len(g)}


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

    Linear passes over the triangles; the same triangles are kept (tests/core/mesh/test_manifold.py).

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
    Fc = np.ascontiguousarray(F)
    emap = grid_edge_map(Fc, mesh.vertex_pixel, mesh.shape[1])
    alive = np.ones(m, bool)
    label0, n0, pinch0 = _edge_pass(Fc, emap, n, 4 * n, alive)
    if n0 <= 1 and len(pinch0) == 0:
        return None
    # Vertex counts of the first-pass components: one label per vertex, plus the extra ones of pinches.
    vl = np.full(n, -1, np.int64)
    vl[F.reshape(-1)] = np.repeat(label0, 3)
    sizes = np.bincount(vl, minlength=n0)
    pinch_labels = {v: set(label0[tris].tolist()) for v, tris in _tris_at(F, pinch0, n).items()}
    for v, labs in pinch_labels.items():
        for lab in labs - {int(vl[v])}:
            sizes[lab] += 1
    fan_dropped = 0
    label = label0  # every triangle is alive in the first pass
    while True:
        tri_count = np.bincount(label[alive])
        best = int(label[np.flatnonzero(alive & (label >= 0) & (tri_count[np.maximum(label, 0)] == tri_count.max()))[0]])
        alive &= label == best
        pinches = _edge_pass(Fc, emap, n, 4 * n, alive)[2]
        if len(pinches) == 0:
            break
        drop = []  # the fans of every pinch vertex first, then the drops (as resolve_pinches does)
        for v, tris in _tris_at(F, pinches, n).items():
            fans = sorted(_local_fans(F, v, tris[alive[tris]]), key=lambda f: (-len(f), min(f)))
            drop += [t for f in fans[1:] for t in f]
        drop = np.unique(np.asarray(drop, np.int64))
        alive[drop] = False
        fan_dropped += len(drop)
        label = _edge_pass(Fc, emap, n, 4 * n, alive)[0]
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
