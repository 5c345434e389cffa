"""Stage 2: meshes -- grid triangulation, decimated geodesic levels, clean-up and checks.

* :func:`triangulate_grid` -- a range-image grid into triangles (cut at depth jumps,
  largest edge-connected component kept, no pinch vertex), a :class:`GridMesh` with
  pixel <-> vertex maps;
* :mod:`flatscan.core.mesh.topology` -- the one edge table of a mesh (``edges``) and
  what is read from it: boundary edges, boundary loops and their lengths,
  orientability (every check of both inputs and the quality verdict);
* :mod:`flatscan.core.mesh.manifold` -- edge-connected components, pinch vertices
  split or their smaller fans dropped (both inputs);
* :func:`coarse_level` -- every k-th pixel of a large capture, for the geodesics;
* :mod:`flatscan.sources.range.cleanup` -- depth clean-up filters on the grid;
* :func:`clean_mesh` -- checks and cleaning of general triangle meshes.
"""

from flatscan.core.mesh.checks import CleanMesh, MeshReport, clean_mesh
from flatscan.core.mesh.decimate import CoarseLevel, coarse_level, coarse_step
from flatscan.core.mesh.triangulate import GridMesh, triangulate_grid

__all__ = ["CleanMesh", "CoarseLevel", "GridMesh", "MeshReport", "clean_mesh", "coarse_level", "coarse_step",
           "triangulate_grid"]
