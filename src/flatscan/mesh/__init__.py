"""Stage 2: triangulation of the range-image grid and mesh cleaning."""

from flatscan.mesh.triangulate import GridMesh, triangulate_grid

__all__ = ["GridMesh", "triangulate_grid"]
