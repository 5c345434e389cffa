"""Mesh checks: every defect is reported with its message, and the disk-like component kept."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from flatscan import synthetic
from flatscan.core.mesh.checks import clean_mesh


@pytest.fixture(scope="module")
def plane():
    surf = synthetic.mesh_plane(width=0.05, height=0.04, h=0.008)
    return surf.V, surf.F


def sphere(n=42, centre=(0.0, 0.0, 0.0)):
    """A closed triangulated sphere (convex hull of Fibonacci points)."""
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    phi = np.pi * (1 + 5**0.5) * k
    P = np.stack([np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z], axis=1)
    F = ConvexHull(P).simplices.astype(np.int64)
    n_out = np.einsum("ij,ij->i", np.cross(P[F[:, 1]] - P[F[:, 0]], P[F[:, 2]] - P[F[:, 0]]), P[F].mean(axis=1))
    F[n_out < 0] = F[n_out < 0][:, [0, 2, 1]]  # consistently outward
    return P + np.asarray(centre), F


def interior_edge(V, F):
    """The edge nearest the middle of the patch (shared by two triangles, away from the boundary)."""
    e = np.unique(np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1), axis=0)
    mid = (V[e[:, 0]] + V[e[:, 1]]) / 2
    return e[np.argmin(np.linalg.norm(mid - V.mean(axis=0), axis=1))]


def test_a_clean_disk_passes_unchanged(plane):
    V, F = plane
    c = clean_mesh(V, F)
    np.testing.assert_array_equal(c.V, V)
    np.testing.assert_array_equal(c.F, F)
    np.testing.assert_array_equal(c.vertex_old, np.arange(len(V)))
    np.testing.assert_array_equal(c.face_old, np.arange(len(F)))
    r = c.report
    assert r.messages == ()
    assert (r.boundary_loops, r.euler_characteristic, r.genus, r.component_sizes) == (1, 1, 0, (len(V),))
    assert r.inconsistent_edges == 0 and r.nonmanifold_vertices == 0


def test_unreferenced_vertices_dropped_with_maps(plane):
    V, F = plane
    n = len(V)
    V2 = np.vstack([[[1.0, 1.0, 1.0]], V, [[2.0, 2.0, 2.0]]])  # one before, one after
    c = clean_mesh(V2, F + 1)
    assert c.report.messages == ("2 unreferenced vertices dropped",)
    assert c.report.unreferenced_vertices == 2
    np.testing.assert_array_equal(c.vertex_old, np.arange(1, n + 1))
    assert c.vertex_new[0] == -1 and c.vertex_new[-1] == -1
    np.testing.assert_array_equal(c.V, V)
    np.testing.assert_array_equal(c.F, F)


def test_degenerate_triangles_dropped(plane):
    V, F = plane
    n = len(V)
    line = np.array([[0.1, 0.0, 0.0], [0.2, 0.0, 0.0], [0.3, 0.0, 0.0]])  # collinear: zero area
    V2 = np.vstack([V, line])
    F2 = np.vstack([F[:5], [[0, 0, 1]], F[5:], [[n, n + 1, n + 2]]])
    c = clean_mesh(V2, F2)
    assert c.report.messages == ("3 unreferenced vertices dropped",
                                 "2 degenerate triangles dropped (1 repeat a vertex, 1 have zero area)")
    np.testing.assert_array_equal(c.F, F)
    np.testing.assert_array_equal(c.face_old, np.r_[0:5, 6:len(F) + 1])
    np.testing.assert_array_equal(c.vertex_old[c.F], F2[c.face_old])


def test_duplicate_triangles_dropped(plane):
    V, F = plane
    F2 = np.vstack([F, F[3][::-1], F[7]])
    c = clean_mesh(V, F2)
    assert c.report.messages == ("2 duplicate triangles dropped",)
    np.testing.assert_array_equal(c.F, F)


def test_nonmanifold_edge_is_an_error_or_removed(plane):
    V, F = plane
    a, b = interior_edge(V, F)
    fin = (V[a] + V[b]) / 2 + [0.0, 0.0, 0.01]
    V2 = np.vstack([V, fin])
    F2 = np.vstack([F, [[a, b, len(V)]]])
    with pytest.raises(ValueError, match=(
            rf"^F: 1 non-manifold edges \(shared by more than 2 triangles\), first between vertices {a} and {b}; "
            r"pass nonmanifold='remove' to drop the triangles on them$")):
        clean_mesh(V2, F2)
    c = clean_mesh(V2, F2, nonmanifold="remove")
    assert c.report.messages == ("3 triangles on 1 non-manifold edges removed",
                                 "2 boundary loops (a disk with 1 holes)")
    assert (c.report.nonmanifold_edges, c.report.nonmanifold_triangles) == (1, 3)
    assert len(c.F) == len(F) - 2
    assert c.vertex_new[len(V)] == -1  # the fin's tip is gone with its triangle


def test_several_components_keep_the_largest(plane):
    V, F = plane
    surf = synthetic.mesh_plane(width=0.02, height=0.02, h=0.008, seed=1)
    small_V, small_F = surf.V, surf.F
    n, k = len(V), len(small_V)
    V2 = np.vstack([small_V + [1.0, 0.0, 0.0], V])
    F2 = np.vstack([small_F, F + k])
    c = clean_mesh(V2, F2)
    assert c.report.messages == (
        f"2 components: kept the largest with a boundary, {n} of {n + k} vertices; dropped component sizes [{k}]",)
    assert c.report.component_sizes == (n, k)
    np.testing.assert_array_equal(c.vertex_old, np.arange(k, k + n))
    np.testing.assert_array_equal(c.face_old, np.arange(len(small_F), len(F2)))
    np.testing.assert_array_equal(c.F, F)


def test_closed_surface_is_rejected_unless_cut():
    V, F = sphere()
    with pytest.raises(ValueError, match=(
            r"^F: the mesh is a closed surface \(no boundary edge; Euler characteristic 2\); it cannot be "
            r"flattened without a cut: pass cut_plane=\(normal, offset\) to cut it open$")):
        clean_mesh(V, F)
    c = clean_mesh(V, F, cut_plane=([0.0, 0.0, 2.0], 0.0))  # keep the upper half; normal need not be unit
    removed = int((V[F].mean(axis=1)[:, 2] < 0).sum())
    assert c.report.messages == (f"{removed} triangles removed by the cut plane",)
    assert (c.report.boundary_loops, c.report.euler_characteristic) == (1, 1)
    assert (c.V[:, 2] > -0.5).all()


def test_closed_components_are_skipped_for_a_smaller_open_one(plane):
    V, F = plane
    S, SF = sphere(60, centre=(5.0, 0.0, 0.0))
    assert len(S) > len(V)
    c = clean_mesh(np.vstack([S, V]), np.vstack([SF, F + len(S)]))
    assert c.report.messages == (
        f"2 components: kept the largest with a boundary (the largest, 60 vertices, is closed), "
        f"{len(V)} of {60 + len(V)} vertices; dropped component sizes [60]",)
    np.testing.assert_array_equal(c.F, F)
    S2, SF2 = sphere(30, centre=(0.0, 5.0, 0.0))
    with pytest.raises(ValueError, match=r"^F: all 2 components are closed surfaces \(no boundary edge; "
                                         r"Euler characteristic 4\)"):
        clean_mesh(np.vstack([S, S2]), np.vstack([SF, SF2 + len(S)]))


def test_holes_inconsistent_winding_and_bow_ties_are_reported_or_resolved(plane):
    V, F = plane
    centre = V.mean(axis=0)
    tri_c = V[F].mean(axis=1)
    hole = np.linalg.norm(tri_c - centre, axis=1) < 0.006
    c = clean_mesh(V, F[~hole])
    assert c.report.messages == ("2 boundary loops (a disk with 1 holes)",)
    assert (c.report.euler_characteristic, c.report.genus) == (0, 0)

    F2 = F.copy()
    inner = np.flatnonzero(np.linalg.norm(tri_c - centre, axis=1) < 0.01)[0]
    F2[inner] = F2[inner, [0, 2, 1]]
    c = clean_mesh(V, F2)
    assert c.report.messages == ("3 edges with inconsistent triangle orientation",
                                 "1 reversed triangles flipped to one consistent winding")
    np.testing.assert_array_equal(c.F, F)  # repaired (issue 25)

    bow = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], float)
    c = clean_mesh(bow, np.array([[0, 1, 2], [0, 3, 4]]))
    assert c.report.messages == (
        "2 components: kept the largest with a boundary, 3 of 5 vertices; dropped component sizes [3]",
        "1 non-manifold vertices (triangle fans touching at one vertex) resolved: 1 hinged pieces (1 triangles) "
        "and 0 triangles of smaller fans dropped")
    assert (c.report.nonmanifold_vertices_resolved, c.report.hinged_pieces, c.report.hinged_triangles) == (1, 1, 1)
    assert c.report.nonmanifold_vertices == 0 and (c.face_old == [0]).all()


def test_validation(plane):
    V, F = plane
    with pytest.raises(ValueError, match=r"^nonmanifold: expected 'error' or 'remove', got 'keep'$"):
        clean_mesh(V, F, nonmanifold="keep")
    with pytest.raises(ValueError, match=r"^cut_plane: expected \(normal \(3,\), offset\), got 3$"):
        clean_mesh(V, F, cut_plane=3)
    with pytest.raises(ValueError, match=r"^cut_plane: expected a finite non-zero normal"):
        clean_mesh(V, F, cut_plane=([0, 0, 0], 1.0))
    with pytest.raises(ValueError, match=r"^cut_plane: every triangle lies on the removed side"):
        clean_mesh(V, F, cut_plane=([0, 0, 1], 1.0))
    with pytest.raises(ValueError, match=r"^V: expected an array of shape \(n, 3\), got shape \(3,\)"):
        clean_mesh(V[0], F)
    with pytest.raises(ValueError, match=r"^F: vertex indices must lie in \[0, \d+\), got min \d+ and max \d+$"):
        clean_mesh(V, F + len(V) // 2)
    with pytest.raises(ValueError, match=r"^F: expected an integer array, got dtype float64$"):
        clean_mesh(V, F.astype(float))
    with pytest.raises(ValueError, match=r"^F: no non-degenerate triangle"):
        clean_mesh(V, np.array([[0, 0, 1], [2, 2, 2]]))
    with pytest.raises(ValueError, match=r"^V: 1 vertices have non-finite coordinates$"):
        clean_mesh(np.vstack([V, [[np.nan, 0, 0]]]), F)
