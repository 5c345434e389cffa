"""Mesh files (OBJ, PLY) as a flattening input."""
