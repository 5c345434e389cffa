"""core.surface: the one input of the core, validated at its boundary."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.core.mesh import triangulate_grid
from flatscan.core.surface import Cleaning, Colors, Grid, Surface


def plane(H=4, W=5):
    r, c = np.mgrid[0:H, 0:W].astype(float) * 0.01
    return triangulate_grid(np.stack([c, r, np.ones_like(r)], -1), np.ones((H, W), bool))


def test_a_grid_surface_round_trips_to_its_grid_mesh():
    m = plane()
    s = Surface("p", m.V, m.F, grid=Grid(m.vertex_pixel, m.pixel_vertex),
                cleaning=Cleaning(depth_jump_triangles=3, dropped_component_sizes=(2, 1)))
    assert s.n_vertices == 20 and s.n_triangles == len(m.F) and s.grid.shape == (4, 5)
    g = s.grid_mesh()
    np.testing.assert_array_equal(g.pixel_vertex, m.pixel_vertex)
    assert g.component_sizes == (20, 2, 1) and g.cut_triangles == 3
    assert s.colors.kind == "shading"
    with pytest.raises(ValueError, match=r"^q: the surface has no pixel grid$"):
        Surface("q", m.V, m.F).grid_mesh()


def test_colour_kinds():
    m = plane()
    tex = np.zeros((4, 5, 3))
    assert Colors(texture=tex, vertex_rc=m.vertex_pixel).kind == "texture"
    assert Colors(vertex_rgb=np.ones((20, 3))).kind == "vertex_colors"
    corners = m.vertex_pixel[m.F].astype(float)
    assert Surface("p", m.V, m.F, colors=Colors(texture=tex, corner_rc=corners)).colors.corner_rc.shape == (len(m.F), 3, 2)


def test_validation_names_the_field():
    m = plane()
    tex = np.zeros((4, 5, 3))
    cases = [
        (lambda: Surface("p", m.V[:, :2], m.F), r"^V: expected an array of shape \(n, 3\)"),
        (lambda: Surface("p", m.V, m.F, grid=Grid(m.vertex_pixel[:5], m.pixel_vertex)),
         r"^grid: has 5 vertices, the surface 20$"),
        (lambda: Grid(m.vertex_pixel, m.pixel_vertex[::-1]), r"^pixel_vertex: does not map vertex_pixel back to the vertex ids$"),
        (lambda: Grid(m.vertex_pixel + 10, m.pixel_vertex), r"^vertex_pixel: pixels must lie inside the grid \(4, 5\)$"),
        (lambda: Grid(m.vertex_pixel, m.pixel_vertex, footprint=np.ones((3, 3))),
         r"^footprint: expected shape \(4, 5\), got \(3, 3\)$"),
        (lambda: Colors(texture=tex), r"^vertex_rc, corner_rc: a texture needs exactly one of them$"),
        (lambda: Colors(vertex_rc=m.vertex_pixel), r"^texture: texture positions or a mask are given without a texture$"),
        (lambda: Surface("p", m.V, m.F, colors=Colors(vertex_rgb=np.ones((3, 3)))),
         r"^colors.vertex_rgb: expected 20 rows, got 3$"),
        (lambda: Surface("p", m.V, m.F, orient_to=np.ones((3, 2))), r"^orient_to: expected shape \(20, 2\), got \(3, 2\)$"),
        (lambda: Surface("p", m.V, m.F, start_vertex=20), r"^start_vertex: expected a vertex in \[0, 20\), got 20$"),
    ]
    for call, message in cases:
        with pytest.raises(ValueError, match=message):
            call()
