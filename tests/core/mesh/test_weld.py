"""core.mesh.weld: coincident boundary vertices of separate pieces are welded, where that is safe."""

from __future__ import annotations

import numpy as np

from flatscan.core.mesh import clean_mesh
from flatscan.core.mesh.weld import weld_boundary
from tests.sources.mesh.planes import plane_grid, seamed_plane, triangles


def test_an_unwelded_seam_is_welded_and_the_whole_plane_kept():
    V, F = seamed_plane(20, 20, seam=10)
    assert len(V) == 420
    c = clean_mesh(V, np.array(F))
    assert c.report.kept_vertices == 400 and c.report.component_sizes == (400,)
    assert c.report.welded_vertices == 20 and c.report.unreferenced_vertices == 0
    assert "20 coincident boundary vertices welded, joining 2 pieces into 1" in c.report.messages
    assert c.report.boundary_loops == 1 and c.report.euler_characteristic == 1  # a disk again
    # the kept vertices map back to file vertices at the same positions
    np.testing.assert_array_equal(V[c.vertex_old], c.V)


def test_a_seam_within_one_piece_is_a_cut_and_left_alone():
    """A cylinder cut open along a line (both sides coincide, one piece) stays open."""
    rows, cols = 8, 24
    a = np.linspace(0, 2 * np.pi, cols)  # the last column coincides with the first
    y = np.arange(rows) * 0.1
    A, Y = np.meshgrid(a, y)
    V = np.stack([np.cos(A).ravel(), Y.ravel(), np.sin(A).ravel()], axis=1)
    V[:, 0][np.isclose(A.ravel(), 2 * np.pi)] = 1.0
    V[:, 2][np.isclose(A.ravel(), 2 * np.pi)] = 0.0
    _, quads, _ = plane_grid(rows, cols)
    F = np.array(triangles(quads))
    w = weld_boundary(V, F)
    assert w.welded == 0 and w.message is None and w.F is F


def test_two_equal_disks_are_not_welded_into_a_pillow():
    V, quads, _ = plane_grid(10, 10)
    F = np.array(triangles(quads))
    w = weld_boundary(np.vstack([V, V]), np.vstack([F, F + len(V)]))
    assert w.welded == 0 and w.message.startswith("36 coincident boundary vertices of separate pieces not welded")


def test_pieces_apart_are_not_welded():
    V, quads, _ = plane_grid(6, 6)
    F = np.array(triangles(quads))
    w = weld_boundary(np.vstack([V, V + [1.0, 0, 0]]), np.vstack([F, F + len(V)]))
    assert w.welded == 0 and w.message is None
