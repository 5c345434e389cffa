"""The mesh front end: a mesh file becomes a Surface in metres and in the package winding."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flatscan import synthetic
from flatscan.core import MeshFileInfo
from flatscan.core.geometry import signed_areas
from flatscan.sources.mesh import MeshSource, surface_from_mesh_file
from flatscan.sources.mesh.meshfile import MeshFile


def mesh_file(V, F_file, *, UV=None, texture=None, colors=None):
    return MeshFile(path=Path("m.obj"), V=V, F=F_file, polygon=np.arange(len(F_file)), UV=UV,
                    F_uv=None if UV is None else F_file, texture=texture, texture_path=None, colors=colors, notes=())


def test_units_winding_and_maps():
    surf = synthetic.mesh_plane()  # F in the package winding over the plane's (x, y)
    V, F = surf.V, surf.F
    extra = np.vstack([V, [[9.0, 9.0, 9.0]]])  # an unreferenced vertex, dropped by the clean-up
    s = surface_from_mesh_file(mesh_file(extra * 1000, F[:, [0, 2, 1]]), {"units": "mm"}, name="plane")
    assert s.name == "plane" and s.grid is None and s.n_vertices == len(V)
    np.testing.assert_allclose(s.V, V, rtol=1e-12)  # millimetres in, metres out
    # the package winding is the file's reversed: positive (s, t) area for the plane's own (x, y)
    assert (signed_areas(V[:, :2], s.F) > 0).all()
    np.testing.assert_array_equal(s.vertex_file, np.arange(len(V)))  # the unreferenced last one dropped
    np.testing.assert_array_equal(s.V_file, extra[s.vertex_file] * 1000)  # the file's own coordinates
    assert s.cleaning.unreferenced_vertices == 1 and s.colors.kind == "shading"
    assert s.info == MeshFileInfo(file="m.obj", format="obj", vertices=len(V) + 1, triangles=len(F),
                                  polygons=len(F), units_m=0.001, options=s.info.options, resolved_paths={},
                                  clean_report=s.cleaning.details)
    assert s.info.options["units"] == 0.001 and s.info.clean_report["unreferenced_vertices"] == 1


def test_texture_corners_colours_orientation_and_start():
    surf = synthetic.mesh_plane()
    V, F, P = surf.V, surf.F, surf.params
    UV = (P - P.min(0)) / np.ptp(P, 0).max()
    tex = np.zeros((8, 8, 3), np.float32)
    s = surface_from_mesh_file(mesh_file(V, F[:, [0, 2, 1]], UV=UV, texture=tex),
                               {"orientation": "uv", "start_vertex": 3})
    assert s.colors.kind == "texture" and s.colors.corner_rc.shape == (len(s.F), 3, 2)
    assert s.orient_to.shape == (s.n_vertices, 2) and s.start_vertex == 3
    c = surface_from_mesh_file(mesh_file(V, F[:, [0, 2, 1]], colors=np.ones((len(V), 3))))
    assert c.colors.kind == "vertex_colors"


def test_front_end_errors():
    surf = synthetic.mesh_plane()
    V, F = surf.V, surf.F
    with pytest.raises(ValueError, match=r"^orientation: 'uv' needs texture coordinates, and the mesh has none$"):
        surface_from_mesh_file(mesh_file(V, F), {"orientation": "uv"})
    with pytest.raises(ValueError, match=r"^start_vertex: file vertex 99999 is not in the kept component$"):
        surface_from_mesh_file(mesh_file(V, F), {"start_vertex": 99999})
    with pytest.raises(ValueError, match=r"^the kept component has only 3 vertices$"):
        surface_from_mesh_file(mesh_file(np.eye(3), np.array([[0, 1, 2]])))
    assert MeshSource(Path("a.obj"), "a").options.start_vertex is None


def test_reversed_triangles_keep_their_texture_corners(tmp_path):
    """Issue 25 item 6: a triangle the clean-up flips swaps its texture corners with its vertices."""
    from flatscan.sources.mesh.meshfile import read_mesh, uv_to_pixel
    from flatscan.sources.mesh.surface import surface_from_mesh_file
    from tests.sources.mesh.planes import obj_text, plane_grid, triangles, write_texture

    V, quads, UV = plane_grid(8, 8)
    F = [t if k % 3 else [t[0], t[2], t[1]] for k, t in enumerate(triangles(quads))]
    (tmp_path / "p.mtl").write_text("newmtl a\nmap_Kd t.png\n")
    write_texture(tmp_path / "t.png", 16, 16)
    (tmp_path / "p.obj").write_text(obj_text(V, F, UV, head=["mtllib p.mtl", "usemtl a"]))
    surface = surface_from_mesh_file(read_mesh(tmp_path / "p.obj"))
    assert surface.info.clean_report["reoriented_triangles"] == len(F) // 3 + (len(F) % 3 > 0)
    want = uv_to_pixel(UV[surface.vertex_file[surface.F]].reshape(-1, 2), (16, 16)).reshape(-1, 3, 2)
    np.testing.assert_allclose(surface.colors.corner_rc, want)
