"""Mesh files (OBJ, PLY) as a flattening input: reading, and the mesh front end to a ``Surface``."""

from flatscan.sources.mesh.surface import MeshSource, surface_from_mesh_file

__all__ = ["MeshSource", "surface_from_mesh_file"]
