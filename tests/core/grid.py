"""Grid meshes as core surfaces, for the tests of the core's flattening."""

from __future__ import annotations

from flatscan.core.mesh import GridMesh
from flatscan.core.surface import Cleaning, Grid, Surface


def grid_surface(mesh: GridMesh, *, footprint=None, name: str = "grid") -> Surface:
    """A :class:`Surface` with the pixel grid of a :class:`GridMesh` (no colours)."""
    return Surface(name, mesh.V, mesh.F, grid=Grid(mesh.vertex_pixel, mesh.pixel_vertex, footprint=footprint),
                   cleaning=Cleaning(depth_jump_triangles=mesh.cut_triangles,
                                     dropped_component_sizes=tuple(mesh.component_sizes[1:])))
