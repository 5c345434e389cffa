"""One switch between the geodesic methods: :func:`make_solver` (paper Section II).

Every stage that needs geodesic distances (landmark flattening, farthest-point
landmarks, the vertex-pair Stress-1, ``flatscan compare``) asks for a solver
by ``settings.geodesic.method`` here and calls its ``distances``; no stage
tests the method name itself.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.sparse.csgraph import dijkstra

from flatscan.core.geodesic._checks import check_reachable, check_sources
from flatscan.core.geometry import check_mesh
from flatscan.core.geodesic.dijkstra import edge_graph
from flatscan.core.geodesic.solver import GeodesicSolver

__all__ = ["GEODESIC_METHODS", "SOURCE_CHUNK", "DijkstraSolver", "distances_in_chunks", "make_solver"]

#: Method names accepted by :func:`make_solver` (``settings.geodesic.method``).
GEODESIC_METHODS = ("fmm", "dijkstra")


class DijkstraSolver:
    """Shortest edge-path distances behind the :class:`GeodesicSolver` interface.

    The edge graph is built once; each :meth:`distances` call runs scipy's
    Dijkstra from the sources. Its metrication error is what the paper's
    Fig. 1 illustrates (the baseline to fast marching).

    Parameters
    ----------
    V : array_like, shape (n, 3), float
        Vertex positions, x/y/z metres.
    F : array_like, shape (m, 3), int
        Triangles (orientation irrelevant).

    Raises
    ------
    ValueError
        As :class:`GeodesicSolver`.
    """

    def __init__(self, V, F):
        V, F = check_mesh(V, F)
        self._n = int(V.shape[0])
        self._m = int(F.shape[0])
        self._graph = edge_graph(V, F)

    @property
    def n_vertices(self) -> int:
        """Number of vertices ``n``."""
        return self._n

    @property
    def n_triangles(self) -> int:
        """Number of triangles ``m``."""
        return self._m

    def distances(self, sources, *, allow_unreachable: bool = False, workers: int | None = None) -> np.ndarray:
        """Edge-graph distances from each source to every vertex.

        Parameters
        ----------
        sources : array_like of int, shape (L,)
            Source vertex indices (a scalar is one source).
        allow_unreachable : bool, keyword-only
            Return ``inf`` for unreachable vertices instead of raising.
        workers : int, optional, keyword-only
            Accepted for the interface; scipy's Dijkstra runs on one thread.

        Returns
        -------
        D : ndarray, shape (L, n), float64
            Metres (the unit of ``V``), ``inf`` where unreachable.
        """
        src = check_sources(sources, self._n)
        D = dijkstra(self._graph, directed=False, indices=src)
        D = np.ascontiguousarray(D, dtype=np.float64).reshape(len(src), self._n)
        check_reachable(D, allow_unreachable)
        return D


def make_solver(method: str, V, F) -> GeodesicSolver | DijkstraSolver:
    """A geodesic solver built on ``(V, F)`` for ``method``.

    Parameters
    ----------
    method : {"fmm", "dijkstra"}
        Fast marching on the triangles (:class:`GeodesicSolver`, Kimmel and
        Sethian; the paper's Section II) or shortest paths on the edge graph
        (:class:`DijkstraSolver`).
    V : array_like, shape (n, 3), float
        x/y/z metres.
    F : array_like, shape (m, 3), int

    Returns
    -------
    GeodesicSolver or DijkstraSolver
        Both have ``n_vertices``, ``n_triangles`` and
        ``distances(sources, *, allow_unreachable=False, workers=None) -> (L, n)``.

    Raises
    ------
    ValueError
        On an unknown ``method`` or an invalid mesh.

    Examples
    --------
    >>> import numpy as np
    >>> V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    >>> make_solver("dijkstra", V, [[0, 1, 2]]).distances([0]).round(3).tolist()
    [[0.0, 1.0, 1.0]]
    """
    if method == "fmm":
        return GeodesicSolver(V, F)
    if method == "dijkstra":
        return DijkstraSolver(V, F)
    raise ValueError(f"method: expected one of {', '.join(map(repr, GEODESIC_METHODS))}, got {method!r}")


# Sources per solver call when the caller follows the geodesic stage (each row is independent,
# so chunking changes no distance; 64 keeps every thread of a call busy).
SOURCE_CHUNK = 64


def distances_in_chunks(solver, sources: np.ndarray, advance: Callable[[int, int], None] | None = None,
                        *, chunk: int = SOURCE_CHUNK) -> np.ndarray:
    """(L, n) distances from ``sources``, asked in chunks of ``chunk`` when ``advance`` is given.

    ``advance(done, L)`` is called after each chunk, from this thread, with
    the number of sources solved so far (the last call has ``done == L``).
    Every row is computed independently, so the result is the same as one
    ``solver.distances(sources)`` call.
    """
    sources = np.asarray(sources)
    if advance is None:
        return solver.distances(sources)
    L = len(sources)
    parts = []
    for a in range(0, L, chunk):
        parts.append(solver.distances(sources[a:a + chunk]))
        advance(min(a + chunk, L), L)
    return np.concatenate(parts, axis=0) if parts else solver.distances(sources)
