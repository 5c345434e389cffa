"""Bilinear (u, v) -> (s, t) patches between landmarks (paper Section VI) and their degradation."""

from __future__ import annotations

import re

import numpy as np
import pytest

from flatscan import synthetic
from flatscan.core.interpolate import bilinear_st
from flatscan.core.mds import Landmarks, classical_scaling, orient, select_landmarks
from tests.core.grid import TILTED, rigid_error, signed_areas


def _rect_hole_plane():
    """41 x 61 plane, 5 x 7 sub-grid (spacing 10 px) with a hole removing nodes (1..2, 3..4)."""
    mask = np.ones((41, 61), bool)
    mask[4:27, 24:47] = False
    S = synthetic.grid_plane(41, 61, mask=mask, **TILTED)
    lm = select_landmarks(S.mesh, grid=(5, 7))
    return S, lm


def _corner_counts(lm):
    p = (lm.node_vertex >= 0).astype(int)
    return p[:-1, :-1] + p[:-1, 1:] + p[1:, :-1] + p[1:, 1:]


def _affine(P):
    A = np.array([[0.3, -1.2], [0.7, 0.4]])
    return P @ A + [5.0, -2.0]


def test_hole_fixture_has_every_kind_of_cell():
    _, lm = _rect_hole_plane()
    missing = np.argwhere(lm.node_vertex < 0).tolist()
    assert missing == [[1, 3], [1, 4], [2, 3], [2, 4]]
    counts = _corner_counts(lm)
    assert {0, 2, 3, 4} <= set(np.unique(counts).tolist())


def test_affine_map_is_reproduced_exactly_with_missing_nodes():
    S, lm = _rect_hole_plane()
    X = _affine(lm.pixel.astype(float))
    rng = np.random.default_rng(0)
    pix = np.concatenate([
        S.mesh.vertex_pixel.astype(float),
        rng.uniform([-10, -10], [50, 70], size=(500, 2)),  # inside, in the hole and outside the box
    ])
    ST = bilinear_st(pix, lm, X)
    assert ST.shape == (len(pix), 2) and ST.dtype == np.float64
    np.testing.assert_allclose(ST, _affine(pix), rtol=0, atol=1e-11)


def test_affine_map_with_snapped_off_node_landmarks():
    S = synthetic.grid_plane(41, 57, **TILTED)
    lm = select_landmarks(S.mesh, grid=(25, 25))  # spacings 40/24, 56/24: landmarks off their nodes
    nominal = lm.node_pixel[lm.node[:, 0], lm.node[:, 1]]
    assert np.abs(lm.pixel - nominal).max() > 0.3
    X = _affine(lm.pixel.astype(float))
    pix = np.random.default_rng(1).uniform([0, 0], [40, 56], size=(2000, 2))
    np.testing.assert_allclose(bilinear_st(pix, lm, X), _affine(pix), rtol=0, atol=1e-11)


def test_landmarks_map_onto_their_flat_positions():
    S = synthetic.grid_plane(41, 57, **TILTED)
    lm = select_landmarks(S.mesh, grid=(25, 25))
    X = np.random.default_rng(2).normal(size=(lm.k, 2))  # any positions, not an affine map
    np.testing.assert_allclose(bilinear_st(lm.pixel, lm, X), X, rtol=0, atol=1e-12)


def test_bilinear_inside_a_cell():
    S = synthetic.grid_plane(11, 11, **TILTED)
    lm = select_landmarks(S.mesh, grid=(2, 2))  # one cell, corners (0,0) (0,10) (10,0) (10,10)
    X = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [3.0, 2.0]])  # row-major: 00, 01, 10, 11
    ST = bilinear_st(np.array([[5.0, 5.0], [0.0, 5.0], [2.0, 8.0]]), lm, X)
    # a = col / 10, b = row / 10: (1-a)(1-b) X00 + a(1-b) X01 + (1-a) b X10 + a b X11
    np.testing.assert_allclose(ST, [[1.0, 0.75], [0.5, 0.0], [0.8 * 0.8 + 0.8 * 0.2 * 3, 0.2 * 0.2 + 0.8 * 0.2 * 2]])


@pytest.mark.parametrize("grid", [(25, 25), (5, 6)])
def test_plane_flattening_is_the_plane(grid):
    S = synthetic.grid_plane(41, 51, **TILTED)
    lm = select_landmarks(S.mesh, grid=grid)
    cs = classical_scaling(S.D(lm.vertex, lm.vertex))
    X = orient(cs.X, lm.uv)
    ST = bilinear_st(S.mesh.vertex_pixel, lm, X)
    extent = np.ptp(S.flat, axis=0).max()
    assert rigid_error(ST, S.flat) <= 1e-3 * extent  # the brief's bound
    assert rigid_error(ST, S.flat) <= 1e-12 * extent  # and in fact exact
    assert (signed_areas(S.mesh.F, ST) > 0).all()


def test_plane_with_missing_nodes_is_still_the_plane():
    S, lm = _rect_hole_plane()
    X = orient(classical_scaling(S.D(lm.vertex, lm.vertex)).X, lm.uv)
    ST = bilinear_st(S.mesh.vertex_pixel, lm, X)
    assert np.isfinite(ST).all()
    assert rigid_error(ST, S.flat) <= 1e-12 * np.ptp(S.flat, axis=0).max()


def test_cylinder_unrolls():
    S = synthetic.grid_cylinder(31, 61, radius=0.4, ds=0.01, dt=0.01)
    lm = select_landmarks(S.mesh, grid=(7, 13))
    X = orient(classical_scaling(S.D(lm.vertex, lm.vertex)).X, lm.uv)
    ST = bilinear_st(S.mesh.vertex_pixel, lm, X)
    assert rigid_error(ST, S.flat) < 1e-12


def test_curved_map_degrades_gracefully_next_to_missing_nodes():
    S, lm = _rect_hole_plane()
    alpha = 0.002  # per pixel: a quadratic warp, so interpolation is no longer exact

    def f(P):
        r, c = P[:, 0], P[:, 1]
        return np.stack([c + alpha * c**2, r + alpha * r * c], axis=1)

    X = f(lm.pixel.astype(float))
    pix = S.mesh.vertex_pixel.astype(float)
    err = np.linalg.norm(bilinear_st(pix, lm, X) - f(pix), axis=1)
    assert np.isfinite(err).all()
    h = 10.0
    counts = _corner_counts(lm)
    i = np.clip((pix[:, 0] // h).astype(int), 0, 3)
    j = np.clip((pix[:, 1] // h).astype(int), 0, 5)
    full = counts[i, j] == 4
    # t is bilinear in (row, col), hence exact; s = c + alpha c^2 misses by alpha (h/2)^2 mid-cell
    assert err[full].max() <= alpha * (h / 2) ** 2 + 1e-9
    # degraded cells: affine maps extrapolated over at most about two spacings
    assert err[~full].max() <= alpha * (2 * h) ** 2
    assert err[~full].max() > err[full].max()  # the degradation is real, and bounded


def _manual_landmarks(present, pixel_of_node):
    gr, gc = present.shape
    node = np.argwhere(present).astype(np.int64)
    node_pixel = np.stack(np.meshgrid(np.linspace(0, 10 * (gr - 1), gr), np.linspace(0, 10 * (gc - 1), gc),
                                      indexing="ij"), -1)
    node_vertex = np.full((gr, gc), -1, np.int64)
    node_vertex[present] = np.arange(len(node))
    pixel = np.array([pixel_of_node(i, j) for i, j in node], dtype=np.int64)
    return Landmarks(vertex=np.arange(len(node), dtype=np.int64), node=node, node_vertex=node_vertex,
                     node_pixel=node_pixel, pixel=pixel)


def test_no_cell_with_three_corners_uses_the_global_affine_map():
    present = np.array([[True, False, True], [False, True, False]])  # every cell has 2 corners
    lm = _manual_landmarks(present, lambda i, j: (10 * i, 10 * j))
    X = _affine(lm.pixel.astype(float))
    pix = np.array([[0.0, 0.0], [5.0, 5.0], [10.0, 20.0], [-3.0, 25.0]])
    np.testing.assert_allclose(bilinear_st(pix, lm, X), _affine(pix), atol=1e-12)


def test_three_corner_cell_is_barycentric():
    present = np.array([[True, True], [True, False]])
    lm = _manual_landmarks(present, lambda i, j: (10 * i, 10 * j))
    X = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 3.0]])
    ST = bilinear_st(np.array([[2.0, 3.0], [10.0, 10.0]]), lm, X)
    np.testing.assert_allclose(ST, [[0.6, 0.6], [2.0, 3.0]])  # (row, col) -> (0.2 col, 0.3 row)


def test_bilinear_validation_messages():
    S = synthetic.grid_plane(11, 11, **TILTED)
    lm = select_landmarks(S.mesh, grid=(2, 2))
    X = np.zeros((4, 2))
    with pytest.raises(ValueError, match=re.escape("landmarks: expected a Landmarks, got dict")):
        bilinear_st(np.zeros((1, 2)), {}, X)
    with pytest.raises(ValueError, match=re.escape("pixels: expected shape (N, 2), got (3,)")):
        bilinear_st(np.zeros(3), lm, X)
    with pytest.raises(ValueError, match=re.escape("pixels: expected finite values")):
        bilinear_st(np.full((2, 2), np.nan), lm, X)
    with pytest.raises(ValueError, match=re.escape("X: expected shape (4, d), got (3, 2)")):
        bilinear_st(np.zeros((1, 2)), lm, X[:3])
    with pytest.raises(ValueError, match=re.escape("X: expected finite values")):
        bilinear_st(np.zeros((1, 2)), lm, np.full((4, 2), np.inf))
    line = _manual_landmarks(np.array([[True, False, True], [False, False, True]]),
                             lambda i, j: (0, 10 * j + i))  # all on row 0
    with pytest.raises(ValueError, match=re.escape("landmarks: collinear landmarks, no affine (u, v) -> (s, t) map exists")):
        bilinear_st(np.zeros((1, 2)), line, np.zeros((3, 2)))
    assert bilinear_st(np.zeros((0, 2)), lm, X).shape == (0, 2)
