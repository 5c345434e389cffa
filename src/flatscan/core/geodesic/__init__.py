"""Stage 3: geodesic distances on the triangulated scan (paper Section II).

:class:`GeodesicSolver` is the fast marching method on triangulated domains
(Kimmel-Sethian), compiled with numba and parallel over sources;
:func:`dijkstra_distances` is the edge-graph baseline whose metrication error
the paper's Fig. 1 illustrates.
"""

from flatscan.core.geodesic.dijkstra import dijkstra_distances
from flatscan.core.geodesic.solver import GeodesicSolver, geodesic_distances

__all__ = ["GeodesicSolver", "dijkstra_distances", "geodesic_distances"]
