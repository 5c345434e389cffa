"""Edge-graph Dijkstra baseline (paper Section II, Fig. 1).

The surface is taken as a graph whose edges are the triangle edges weighted by
their Euclidean length, and shortest paths are found by
:func:`scipy.sparse.csgraph.dijkstra`. Paths are restricted to mesh edges, so
the distances suffer the metrication error of the paper's Fig. 1 and do not
converge to the geodesic distance as the mesh is refined (about 8 % too long
on a right-triangle grid, on average over directions). Kept as the
speed and accuracy baseline of the fast marching solver.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from flatscan.core.geodesic._checks import check_reachable, check_sources
from flatscan.core.geometry import check_mesh
from flatscan.core.mesh.topology import edges

__all__ = ["dijkstra_distances", "edge_graph"]


def edge_graph(V, F):
    """Sparse symmetric matrix of triangle-edge lengths.

    Parameters
    ----------
    V : array_like, shape (n, 3), float
        Vertex positions, x/y/z in metres.
    F : array_like, shape (m, 3), int
        Triangles.

    Returns
    -------
    scipy.sparse.csr_matrix, shape (n, n), float64
        ``G[i, j]`` is the length of edge ``ij`` (each edge stored once per
        direction).
    """
    V, F = check_mesh(V, F)
    n = V.shape[0]
    e = edges(F, n).E
    w = np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1)
    i = np.concatenate([e[:, 0], e[:, 1]])
    j = np.concatenate([e[:, 1], e[:, 0]])
    return coo_matrix((np.concatenate([w, w]), (i, j)), shape=(n, n)).tocsr()


def dijkstra_distances(V, F, sources, *, allow_unreachable: bool = False) -> np.ndarray:
    """Shortest edge-path distances from each source to every vertex.

    Parameters
    ----------
    V : array_like, shape (n, 3), float
        Vertex positions, x/y/z in metres.
    F : array_like, shape (m, 3), int
        Triangles.
    sources : array_like of int, shape (L,)
        Source vertex indices.
    allow_unreachable : bool, keyword-only
        Return ``inf`` for unreachable vertices instead of raising.

    Returns
    -------
    D : ndarray, shape (L, n), float64
        Edge-graph distances in the unit of ``V``, ``inf`` where unreachable.

    Raises
    ------
    ValueError
        On invalid ``V``, ``F`` or ``sources`` (same messages as
        :class:`~flatscan.core.geodesic.GeodesicSolver`), or when a vertex is
        unreachable and ``allow_unreachable`` is False.
    """
    V, F = check_mesh(V, F)
    src = check_sources(sources, V.shape[0])
    G = edge_graph(V, F)
    D = dijkstra(G, directed=False, indices=src)
    D = np.ascontiguousarray(D, dtype=np.float64).reshape(len(src), V.shape[0])
    check_reachable(D, allow_unreachable)
    return D
