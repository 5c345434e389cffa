"""Stage 3: geodesic distances on the triangulated scan (paper Section II).

:class:`GeodesicSolver` is the fast marching method on triangulated domains
(Kimmel-Sethian), compiled with numba and parallel over sources;
:func:`dijkstra_distances` / :class:`DijkstraSolver` is the edge-graph baseline
whose metrication error the paper's Fig. 1 illustrates. :func:`make_solver`
picks one by ``settings.geodesic.method``; both answer ``distances(sources)``.
"""

from flatscan.core.geodesic.dijkstra import dijkstra_distances
from flatscan.core.geodesic.make import (GEODESIC_METHODS, SOURCE_CHUNK, DijkstraSolver, distances_in_chunks,
                                         make_solver)
from flatscan.core.geodesic.solver import GeodesicSolver, geodesic_distances

__all__ = ["GEODESIC_METHODS", "SOURCE_CHUNK", "DijkstraSolver", "GeodesicSolver", "dijkstra_distances",
           "distances_in_chunks", "geodesic_distances", "make_solver"]
