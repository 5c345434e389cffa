"""Grid triangulation: diagonals, depth-jump cuts, holes and components."""

from __future__ import annotations

import re

import numpy as np
import pytest

from flatscan.core.mesh import triangulate_grid
from flatscan.core.mesh.triangulate import grid_footprint


def grid_points(H, W, z, pitch=0.01):
    r, c = np.mgrid[0:H, 0:W].astype(np.float64)
    return np.stack([c * pitch, r * pitch, z + 0 * r], -1)


def signed_uv_area(mesh):
    uv = mesh.vertex_pixel[:, ::-1].astype(float)  # (u, v) = (col, row)
    a = uv[mesh.F[:, 1]] - uv[mesh.F[:, 0]]
    b = uv[mesh.F[:, 2]] - uv[mesh.F[:, 0]]
    return 0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])


def test_full_grid_counts_and_orientation():
    mesh = triangulate_grid(grid_points(6, 7, 1.0), np.ones((6, 7), bool))
    assert mesh.n_vertices == 42 and mesh.n_triangles == 2 * 5 * 6
    np.testing.assert_allclose(signed_uv_area(mesh), 0.5)  # counter-clockwise in (u, v)
    # index maps both ways
    assert (mesh.pixel_vertex[tuple(mesh.vertex_pixel.T)] == np.arange(42)).all()
    np.testing.assert_allclose(mesh.V[mesh.pixel_vertex[2, 3]], [0.03, 0.02, 1.0])


def test_split_along_shorter_3d_diagonal():
    P = grid_points(2, 2, 0.0)
    P[1, 1, 2] = 0.05  # lifting corner d makes a-d longer than b-c
    mesh = triangulate_grid(P, np.ones((2, 2), bool), jump_factor=np.inf)
    a, b, c, d = (mesh.pixel_vertex[i, j] for i, j in ((0, 0), (0, 1), (1, 0), (1, 1)))
    edges = {frozenset(e) for t in mesh.F for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    assert frozenset((b, c)) in edges and frozenset((a, d)) not in edges
    P[1, 1, 2] = -0.05
    P[0, 1, 2] = 0.05
    mesh = triangulate_grid(P, np.ones((2, 2), bool), jump_factor=np.inf)
    edges = {frozenset(e) for t in mesh.F for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    assert frozenset((a, d)) in edges


def test_step_edge_is_cut_by_the_jump_rule():
    P = grid_points(10, 20, 1.0)
    P[:, 10:, 2] = 1.2  # a 20 cm step between columns 9 and 10; pitch 1 cm
    fp = np.full((10, 20), 0.01)
    mesh = triangulate_grid(P, np.ones((10, 20), bool), footprint=fp, keep="all")
    assert mesh.cut_triangles == 2 * 9  # the one column of cells across the step
    assert mesh.component_sizes == (100, 100)
    kept = triangulate_grid(P, np.ones((10, 20), bool), footprint=fp, jump_factor=np.inf)
    assert kept.cut_triangles == 0 and kept.component_sizes == (200,)
    # a gentle slope of 2 footprints per pixel is not cut
    P2 = grid_points(10, 20, 1.0)
    P2[..., 2] += np.arange(20) * 0.02
    assert triangulate_grid(P2, np.ones((10, 20), bool), footprint=fp).cut_triangles == 0


def test_hole_stays_a_hole():
    mask = np.ones((12, 12), bool)
    mask[4:7, 5:8] = False
    mesh = triangulate_grid(grid_points(12, 12, 1.0), mask)
    assert mesh.n_vertices == 144 - 9
    assert (mesh.pixel_vertex[4:7, 5:8] == -1).all()
    # no triangle spans the hole: all edges are grid neighbours (length <= sqrt(2) px)
    uv = mesh.vertex_pixel.astype(float)
    for i, j in ((0, 1), (1, 2), (2, 0)):
        assert (np.linalg.norm(uv[mesh.F[:, i]] - uv[mesh.F[:, j]], axis=1) <= np.sqrt(2) + 1e-9).all()
    # the cells that touch the 3x3 hole are gone: (12-1)^2 cells minus the 4x4 touching it
    assert mesh.n_triangles == 2 * (121 - 16)


def test_largest_component_is_kept_and_others_reported():
    mask = np.zeros((10, 30), bool)
    mask[:, 0:12] = True   # 120 pixels
    mask[2:6, 15:19] = True  # 16 pixels
    mask[0:3, 25:28] = True  # 9 pixels
    mask[8, 29] = True      # isolated pixel: no triangle
    mesh = triangulate_grid(grid_points(10, 30, 1.0), mask)
    assert mesh.component_sizes == (120, 16, 9)
    assert mesh.n_vertices == 120
    assert mesh.vertex_pixel[:, 1].max() == 11
    assert mesh.F.max() == 119


def test_nan_points_are_invalid_even_if_masked_valid():
    P = grid_points(5, 5, 1.0)
    P[2, 2] = np.nan
    mesh = triangulate_grid(P, np.ones((5, 5), bool))
    assert mesh.pixel_vertex[2, 2] == -1 and np.isfinite(mesh.V).all()


def test_grid_footprint_ignores_the_far_side_of_a_jump():
    P = grid_points(8, 8, 1.0, pitch=0.002)
    P[:, 4:, 2] = 2.0
    fp = grid_footprint(P, np.ones((8, 8), bool))
    np.testing.assert_allclose(fp, 0.002)


@pytest.mark.parametrize("kwargs, message", [
    (dict(points=np.zeros((4, 4)), mask=np.ones((4, 4), bool)), "points: expected shape (H, W, 3), got (4, 4)"),
    (dict(points=np.zeros((4, 4, 3)), mask=np.ones((4, 5), bool)), "mask: expected shape (4, 4), got (4, 5)"),
    (dict(points=np.zeros((4, 4, 3)), mask=np.ones((4, 4), bool), jump_factor=0), "jump_factor: expected a positive number, got 0"),
    (dict(points=np.zeros((4, 4, 3)), mask=np.ones((4, 4), bool), keep="biggest"), "keep: expected 'largest' or 'all', got 'biggest'"),
    (dict(points=np.zeros((4, 4, 3)), mask=np.ones((4, 4), bool), footprint=np.ones((3, 3))), "footprint: expected shape (4, 4), got (3, 3)"),
    (dict(points=np.zeros((4, 4, 3)), mask=np.eye(4, dtype=bool)), "no triangle survives: the mask has no 2x2 block of valid, connected pixels"),
])
def test_validation_messages(kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        triangulate_grid(**kwargs)
