"""Mesh files (OBJ, PLY) as a flattening input: reading, and the mesh front end to a ``Surface``."""

from flatscan.sources.mesh.surface import MeshInput, MeshSource, read_mesh_source, surface_from_mesh_file

__all__ = ["MeshInput", "MeshSource", "read_mesh_source", "surface_from_mesh_file"]
