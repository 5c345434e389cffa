"""Landmark sub-grid: placement, snapping, holes, distinctness, validation."""

from __future__ import annotations

import re

import numpy as np
import pytest

from flatscan import synthetic
from flatscan.core.mds import Landmarks, select_landmarks
from flatscan.core.mesh import triangulate_grid
from tests.core.grid import TILTED, disk_mask


def _check_consistent(lm: Landmarks, mesh):
    gr, gc = lm.grid_shape
    assert lm.vertex.dtype == np.int64 and lm.node.dtype == np.int64
    assert lm.node_vertex.dtype == np.int64 and lm.node_pixel.dtype == np.float64
    assert lm.node_pixel.shape == (gr, gc, 2) and lm.pixel.shape == (lm.k, 2)
    assert len(np.unique(lm.vertex)) == lm.k  # all distinct
    np.testing.assert_array_equal(lm.node_vertex[lm.node[:, 0], lm.node[:, 1]], lm.vertex)
    assert (lm.node_vertex >= 0).sum() == lm.k
    np.testing.assert_array_equal(lm.pixel, mesh.vertex_pixel[lm.vertex])
    # row-major node order
    flat = lm.node[:, 0] * gc + lm.node[:, 1]
    assert (np.diff(flat) > 0).all()


def test_full_grid_nodes_on_both_ends_of_the_box():
    S = synthetic.grid_plane(41, 61, **TILTED)
    lm = select_landmarks(S.mesh, grid=(5, 7))
    _check_consistent(lm, S.mesh)
    assert lm.grid_shape == (5, 7) and lm.k == 35
    np.testing.assert_array_equal(lm.node_pixel[:, 0, 0], [0, 10, 20, 30, 40])
    np.testing.assert_array_equal(lm.node_pixel[0, :, 1], [0, 10, 20, 30, 40, 50, 60])
    # spacing 10 px: every node sits exactly on a pixel
    np.testing.assert_array_equal(lm.pixel, lm.node_pixel[lm.node[:, 0], lm.node[:, 1]])
    np.testing.assert_array_equal(lm.uv, lm.pixel[:, ::-1])


def test_box_is_the_kept_components_bounding_box():
    mask = np.zeros((40, 50), bool)
    mask[5:31, 12:45] = True
    mask[0:3, 0:3] = True  # a small second component, dropped by the triangulation
    S = synthetic.grid_plane(40, 50, mask=mask, **TILTED)
    lm = select_landmarks(S.mesh, grid=(3, 3))
    np.testing.assert_array_equal(lm.node_pixel[:, 0, 0], [5, 17.5, 30])
    np.testing.assert_array_equal(lm.node_pixel[0, :, 1], [12, 28, 44])
    assert lm.k == 9


def test_non_integer_spacing_snaps_to_the_nearest_vertex():
    S = synthetic.grid_plane(41, 57, **TILTED)  # spacings 40/24 and 56/24 px: never an exact half-pixel tie
    lm = select_landmarks(S.mesh, grid=(25, 25))
    _check_consistent(lm, S.mesh)
    assert lm.k == 625
    nominal = lm.node_pixel[lm.node[:, 0], lm.node[:, 1]]
    np.testing.assert_array_equal(lm.pixel, np.rint(nominal))  # the nearest pixel


def test_hole_makes_nodes_missing():
    H, W = 41, 61
    S = synthetic.grid_plane(H, W, mask=disk_mask(H, W, (20, 30), 7.5), **TILTED)
    lm = select_landmarks(S.mesh, grid=(5, 7))
    _check_consistent(lm, S.mesh)
    # the centre node (20, 30) is in the hole; its nearest vertex is 8 px away > 5 = half a spacing
    assert lm.node_vertex[2, 3] == -1
    assert lm.k == 34
    nominal = lm.node_pixel[lm.node[:, 0], lm.node[:, 1]]
    assert np.linalg.norm(lm.pixel - nominal, axis=1).max() <= 5.0


def test_node_near_a_small_hole_snaps_to_the_hole_border():
    H, W = 41, 61
    S = synthetic.grid_plane(H, W, mask=disk_mask(H, W, (20, 30), 3.5), **TILTED)
    lm = select_landmarks(S.mesh, grid=(5, 7))
    _check_consistent(lm, S.mesh)
    v = lm.node_vertex[2, 3]
    assert v >= 0
    assert np.hypot(*(S.mesh.vertex_pixel[v] - [20, 30])) == pytest.approx(np.sqrt(13))  # nearest pixel outside r = 3.5: offset (2, 3)


def test_outside_the_surface_nodes_are_missing():
    H, W = 41, 41
    r, c = np.mgrid[0:H, 0:W]
    S = synthetic.grid_plane(H, W, mask=(r - 20) ** 2 + (c - 20) ** 2 <= 20**2, **TILTED)
    lm = select_landmarks(S.mesh, grid=(5, 5))
    _check_consistent(lm, S.mesh)
    # the four corners of the box are 8.3 px from the disk, farther than half a spacing (5 px)
    for i, j in ((0, 0), (0, 4), (4, 0), (4, 4)):
        assert lm.node_vertex[i, j] == -1
    assert lm.node_vertex[0, 2] >= 0 and lm.node_vertex[2, 2] >= 0
    assert lm.k == 21


def test_denser_than_pixels_stays_distinct():
    S = synthetic.grid_plane(6, 6, **TILTED)
    lm = select_landmarks(S.mesh, grid=(12, 12))
    _check_consistent(lm, S.mesh)
    assert 3 <= lm.k <= 36
    nominal = lm.node_pixel[lm.node[:, 0], lm.node[:, 1]]
    assert np.linalg.norm(lm.pixel - nominal, axis=1).max() <= np.sqrt(0.5) + 1e-9


@pytest.mark.parametrize("grid", [(1, 25), (25, 1), (2,), (2, 3, 4), ("a", 3), (2.5, 3), 5])
def test_grid_validation(grid):
    S = synthetic.grid_plane(10, 10, **TILTED)
    with pytest.raises(ValueError, match=re.escape(f"grid: expected two integers >= 2 (rows, cols), got {grid!r}")):
        select_landmarks(S.mesh, grid=grid)


def test_fewer_than_three_landmarks():
    r, c = np.mgrid[0:30, 0:30]
    mask = np.abs(r - c) <= 2  # a diagonal band: only the (0,0) and (29,29) corners exist
    points = np.stack([c * 0.01, r * 0.01, 0 * r + 1.0], -1).astype(float)
    mesh = triangulate_grid(points, mask, jump_factor=np.inf)
    with pytest.raises(ValueError, match=re.escape("grid: fewer than 3 landmarks survive (2 of 4 nodes")):
        select_landmarks(mesh, grid=(2, 2))


@pytest.mark.parametrize("seed", range(6))
def test_the_pixel_window_search_picks_the_tree_search_landmarks(seed, monkeypatch):
    # holes, ragged borders and node grids whose nodes sit on integer, half and quarter pixels
    from flatscan.core.mds import landmarks as L
    from flatscan.core.mesh import triangulate_grid

    rng = np.random.default_rng(seed)
    H, W = rng.integers(30, 90, 2)
    r, c = np.mgrid[0:H, 0:W].astype(float)
    mask = rng.random((H, W)) < rng.uniform(0.5, 0.95)
    mask &= (r - H / 2) ** 2 / (H / 2) ** 2 + (c - W / 2) ** 2 / (W / 2) ** 2 < rng.uniform(0.6, 1.2)
    mesh = triangulate_grid(np.stack([c, r, np.ones_like(r)], -1), mask, keep="all", jump_factor=np.inf)
    for grid in ((5, 5), (9, 7), (int(rng.integers(3, 12)), int(rng.integers(3, 12))), (H // 2, W // 3)):
        got = select_landmarks(mesh, grid=grid)
        monkeypatch.setattr(L, "_nearest_in_windows", lambda *a: None)  # the tree and the greedy matching
        want = select_landmarks(mesh, grid=grid)
        monkeypatch.undo()
        np.testing.assert_array_equal(got.node_vertex, want.node_vertex)
        np.testing.assert_array_equal(got.vertex, want.vertex)
