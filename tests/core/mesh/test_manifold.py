"""Tests of flatscan.core.mesh.manifold: edge-connected components, pinch vertices, boundary loops."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.core.mesh.manifold import manifold_mesh
from flatscan.core.mesh.topology import boundary_loops


def grid_faces(H, W, keep=None, offset=0):
    """Two counter-clockwise triangles per cell of an H x W vertex grid (cells where keep[r, c])."""
    F = []
    for r in range(H - 1):
        for c in range(W - 1):
            if keep is not None and not keep[r, c]:
                continue
            a, b, d, e = r * W + c, r * W + c + 1, (r + 1) * W + c, (r + 1) * W + c + 1
            F += [[a, b, e], [a, e, d]]
    return np.asarray(F, np.int64) + offset


def fans_per_vertex(F):
    """Vertices whose triangles are not one fan (recomputed independently by walking the fans)."""
    bad = []
    for v in np.unique(F):
        tris = [set(t) for t in F if v in t]
        group = [tris.pop()]
        grew = True
        while grew:
            grew = False
            for t in list(tris):
                if any(len(t & g) == 2 for g in group):
                    group.append(t)
                    tris.remove(t)
                    grew = True
        if tris:
            bad.append(int(v))
    return bad


def check_maps(F_in, mm):
    assert (mm.vertex_old[mm.F] == F_in[mm.face_old]).all()  # every kept corner maps back
    kept = mm.vertex_new >= 0
    assert (mm.vertex_old[mm.vertex_new[kept]] == np.flatnonzero(kept)).all()


def test_two_squares_meeting_at_a_corner_keep_one_square():
    # 3x3 vertices each; the second square's vertex 0 is the first one's vertex 8 (corner to corner).
    A = grid_faces(3, 3)
    B = grid_faces(3, 3, offset=8)
    F = np.vstack([A, B])
    for pinch in ("split", "drop"):
        mm = manifold_mesh(F, 17, pinch=pinch)
        assert mm.n_components == 2 and len(mm.F) == 8 and mm.n_vertices == 9
        assert (mm.face_old == np.arange(8)).all()  # tie: the component with the lowest triangle
        assert mm.dropped_triangles == 8 and mm.split_vertices == 0
        check_maps(F, mm)
        assert (mm.vertex_new[9:] == -1).all()


def test_four_flaps_hinged_to_the_corners_of_a_square_are_dropped():
    # A 4x4-vertex square (18 triangles) and four 3x3-vertex flaps (8 triangles each) that touch it
    # only at its corners: one component through shared vertices, five through shared edges.
    sq = grid_faces(4, 4)
    corners = [0, 3, 12, 15]
    F = [sq]
    n = 16
    for cv in corners:
        ids = np.r_[cv, n + np.arange(8)]  # flap vertex 0 is the hinge
        F.append(ids[grid_faces(3, 3)])
        n += 8
    F = np.vstack(F)
    mm = manifold_mesh(F, n)
    assert mm.n_components == 5
    assert len(mm.F) == 18 and (mm.face_old == np.arange(18)).all()
    assert mm.n_vertices == 16 and (mm.vertex_old == np.arange(16)).all()
    loops = boundary_loops(mm.F)
    assert len(loops) == 1 and len(loops[0]) == 12
    check_maps(F, mm)


def ring_with_a_pinch():
    """3x3 cells, centre and corner cell (0, 0) removed: cells (0, 1) and (1, 0) touch at vertex 5 only."""
    keep = np.ones((3, 3), bool)
    keep[1, 1] = keep[0, 0] = False
    return grid_faces(4, 4, keep)


def test_a_pinch_inside_one_component_is_split():
    F = ring_with_a_pinch()
    assert fans_per_vertex(F) == [5]
    mm = manifold_mesh(F, 16, pinch="split")
    assert mm.n_components == 1 and mm.split_vertices == 1
    assert len(mm.F) == len(F) and mm.n_vertices == 16 - 1 + 1  # vertex 0 unused, vertex 5 doubled
    assert list(mm.vertex_old).count(5) == 2
    assert fans_per_vertex(mm.F) == []
    check_maps(F, mm)
    assert len(boundary_loops(mm.F)) == 1  # the outer boundary and the hole join through the split


def test_a_pinch_inside_one_component_drops_its_smaller_fan():
    F = ring_with_a_pinch()
    mm = manifold_mesh(F, 16, pinch="drop")
    assert mm.split_vertices == 0 and mm.dropped_fan_triangles >= 1
    assert len(np.unique(mm.vertex_old)) == mm.n_vertices
    assert fans_per_vertex(mm.F) == []
    check_maps(F, mm)


def test_bad_triangles_are_dropped():
    F = grid_faces(3, 3)
    extra = np.array([[0, 0, 1], F[0][[1, 2, 0]], [0, 1, 9], [0, 1, 10]])  # repeat, duplicate, 2 on edge 0-1
    mm = manifold_mesh(np.vstack([F, extra]), 11)
    # edge 0-1 now has 4 triangles: all of them go, the rest is one component
    assert len(mm.F) == len(F) - 1 and 0 not in mm.face_old


def test_boundary_loops_longest_first_and_oriented():
    keep = np.ones((4, 4), bool)
    keep[1:3, 1:3] = False  # a 2x2-cell hole in a 4x4-cell square
    F = grid_faces(5, 5, keep)
    loops = boundary_loops(F)
    assert [len(lp) for lp in loops] == [16, 8]
    P = np.stack(np.divmod(np.arange(25), 5), 1)[:, ::-1].astype(float)  # (x, y) = (col, row)
    area = lambda lp: 0.5 * np.sum(P[lp, 0] * np.roll(P[lp, 1], -1) - np.roll(P[lp, 0], -1) * P[lp, 1])  # noqa: E731
    # triangles are counter-clockwise in (x, y): the outer loop too, the hole the other way
    assert area(loops[0]) == pytest.approx(16.0) and area(loops[1]) == pytest.approx(-4.0)
    assert set(loops[1]) == {6, 7, 8, 11, 13, 16, 17, 18}
    assert boundary_loops(np.array([[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]])) == []


def test_validation():
    with pytest.raises(ValueError, match=r"F: expected an array of shape \(m, 3\), got shape \(4,\)"):
        manifold_mesh(np.arange(4), 4)
    with pytest.raises(ValueError, match="F: expected an integer array, got dtype float64"):
        manifold_mesh(np.zeros((1, 3)), 4)
    with pytest.raises(ValueError, match=r"F: vertex indices must lie in \[0, 3\), got min 0 and max 3"):
        manifold_mesh(np.array([[0, 1, 3]]), 3)
    with pytest.raises(ValueError, match="n: expected a non-negative integer, got -1"):
        manifold_mesh(np.array([[0, 1, 2]]), -1)
    with pytest.raises(ValueError, match="pinch: expected 'split' or 'drop', got 'merge'"):
        manifold_mesh(np.array([[0, 1, 2]]), 3, pinch="merge")
    with pytest.raises(ValueError, match="F: no valid triangle"):
        manifold_mesh(np.array([[0, 0, 1]]), 3)


def test_the_grid_resolution_agrees_with_the_general_one():
    # random masks full of hinges and pinches: the linear-pass grid version keeps what manifold_mesh keeps
    from flatscan.core.mesh import triangulate_grid

    rng = np.random.default_rng(7)
    for _ in range(30):
        mask = rng.random((14, 17)) < 0.8
        r, c = np.mgrid[0:14, 0:17].astype(float)
        P = np.stack([c, r, np.ones_like(r)], -1)
        every = triangulate_grid(P, mask, keep="all", jump_factor=np.inf)
        mesh = triangulate_grid(P, mask, jump_factor=np.inf)
        mm = manifold_mesh(every.F, every.n_vertices, pinch="drop")
        kept = {tuple(sorted(map(tuple, every.vertex_pixel[t]))) for t in every.F[mm.face_old]}
        got = {tuple(sorted(map(tuple, mesh.vertex_pixel[t]))) for t in mesh.F}
        assert got == kept
        assert (mesh.nonmanifold_vertices, mesh.hinged_pieces, mesh.hinged_triangles, mesh.fan_triangles) == (
            mm.nonmanifold_vertices, mm.hinged_pieces, mm.hinged_triangles, mm.dropped_fan_triangles)
        assert mesh.component_sizes == mm.component_sizes
        assert fans_per_vertex(mesh.F) == []
        np.testing.assert_array_equal(mesh.pixel_vertex[tuple(mesh.vertex_pixel.T)], np.arange(mesh.n_vertices))
