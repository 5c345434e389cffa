"""Landmark MDS: every vertex from its own geodesic distances to the landmarks."""

from __future__ import annotations

import re

import numpy as np
import pytest

from flatscan import synthetic
from flatscan.core.interpolate import landmark_st
from flatscan.core.mds import classical_scaling, orient, select_landmarks, smacof
from tests.core.grid import TILTED, rigid_error, signed_areas


def _flatten(S, grid):
    lm = select_landmarks(S.mesh, grid=grid)
    D_all = S.D(lm.vertex)
    cs = classical_scaling(D_all[:, lm.vertex])
    return lm, D_all, cs


@pytest.mark.parametrize("grid", [(25, 25), (5, 5)])
def test_plane_flattening_is_the_plane(grid):
    S = synthetic.grid_plane(41, 51, **TILTED)
    lm, D_all, cs = _flatten(S, grid)
    ST = landmark_st(D_all, cs, X=orient(cs.X, lm.uv))
    extent = np.ptp(S.flat, axis=0).max()
    assert rigid_error(ST, S.flat) <= 1e-3 * extent  # the brief's bound
    assert rigid_error(ST, S.flat) <= 1e-12 * extent  # and in fact exact
    # oriented: the plane itself, shifted so the landmarks' centroid is the origin
    truth = S.flat - S.flat[lm.vertex].mean(0)
    assert np.abs(ST - truth).max() <= 1e-12 * extent
    assert (signed_areas(S.mesh.F, ST) > 0).all()


def test_plane_with_a_hole():
    from tests.core.grid import disk_mask

    S = synthetic.grid_plane(41, 51, mask=disk_mask(41, 51, (20, 20), 7), **TILTED)
    lm, D_all, cs = _flatten(S, (5, 6))
    assert (lm.node_vertex == -1).any()
    ST = landmark_st(D_all, cs, X=orient(cs.X, lm.uv))
    assert rigid_error(ST, S.flat) <= 1e-12 * np.ptp(S.flat, axis=0).max()


def test_cylinder_unrolls():
    S = synthetic.grid_cylinder(31, 61, radius=0.4, ds=0.01, dt=0.01)
    lm, D_all, cs = _flatten(S, (7, 13))
    ST = landmark_st(D_all, cs, X=orient(cs.X, lm.uv))
    assert rigid_error(ST, S.flat) < 1e-12
    np.testing.assert_allclose(np.ptp(ST, axis=0), [0.6, 0.3], rtol=1e-12)


def test_landmarks_land_on_the_classical_positions():
    S = synthetic.grid_sphere_cap(41, 41, radius=0.3, pitch=0.01, extent=0.8)
    lm, D_all, cs = _flatten(S, (11, 11))
    ST = landmark_st(D_all, cs)
    np.testing.assert_allclose(ST[lm.vertex], cs.X, atol=1e-13)


def test_landmarks_land_on_oriented_and_refined_positions():
    S = synthetic.grid_sphere_cap(41, 41, radius=0.3, pitch=0.01, extent=0.8)
    lm, D_all, cs = _flatten(S, (11, 11))
    X_or = orient(cs.X, lm.uv)
    ST_or = landmark_st(D_all, cs, X=X_or)
    np.testing.assert_allclose(ST_or[lm.vertex], X_or, atol=1e-13)
    # orientation is a rigid motion: every vertex moves rigidly with the landmarks
    ST_cs = landmark_st(D_all, cs)
    assert rigid_error(ST_cs, ST_or, allow_mirror=True) < 1e-13

    X_sm = orient(smacof(cs.D, cs.X).X, lm.uv)
    ST_sm = landmark_st(D_all, cs, X=X_sm)
    np.testing.assert_allclose(ST_sm[lm.vertex], X_sm, atol=1e-12)
    # the correction is smooth and small: vertices move about as much as the landmarks did
    moved_lm = np.linalg.norm(X_sm - X_or, axis=1).max()
    moved = np.linalg.norm(ST_sm - ST_or, axis=1).max()
    assert 0 < moved <= 1.5 * moved_lm
    assert (signed_areas(S.mesh.F, ST_sm) > 0).all()


def test_vertex_option_makes_asymmetric_distances_land_exactly():
    S = synthetic.grid_sphere_cap(41, 41, radius=0.3, pitch=0.01, extent=0.8)
    lm, D_all, _ = _flatten(S, (9, 9))
    noisy = D_all * (1 + np.random.default_rng(0).uniform(0, 1e-4, D_all.shape))
    cs = classical_scaling(noisy[:, lm.vertex])
    off = np.abs(landmark_st(noisy, cs)[lm.vertex] - cs.X).max()
    assert off > 1e-8  # without: the landmarks' own columns are the unsymmetrised ones
    ST = landmark_st(noisy, cs, vertex=lm.vertex)
    np.testing.assert_allclose(ST[lm.vertex], cs.X, atol=1e-13)
    other = np.setdiff1d(np.arange(S.mesh.n_vertices), lm.vertex)  # non-landmarks are untouched
    np.testing.assert_allclose(ST[other], landmark_st(noisy, cs)[other], atol=1e-15)


def test_landmark_validation_messages():
    P = np.random.default_rng(0).normal(size=(6, 2))
    D = np.linalg.norm(P[:, None] - P[None], axis=-1)
    cs = classical_scaling(D)
    with pytest.raises(ValueError, match=re.escape("cs: expected a ClassicalScaling, got ndarray")):
        landmark_st(D, D)
    with pytest.raises(ValueError, match=re.escape("D_all: expected shape (6, n), got (5, 6)")):
        landmark_st(D[:5], cs)
    bad = D.copy()
    bad[0, 1] = np.inf
    with pytest.raises(ValueError, match=re.escape("D_all: expected finite distances (is every vertex reachable?)")):
        landmark_st(bad, cs)
    for v in (np.nan, -np.inf):
        bad[0, 1] = v
        with pytest.raises(ValueError, match=re.escape("D_all: expected finite distances")):
            landmark_st(bad, cs)
    bad[0, 1] = -1
    with pytest.raises(ValueError, match=re.escape("D_all: expected non-negative distances")):
        landmark_st(bad, cs)
    with pytest.raises(ValueError, match=re.escape("X: expected shape (6, 2), got (6, 3)")):
        landmark_st(D, cs, X=np.zeros((6, 3)))
    with pytest.raises(ValueError, match=re.escape("X: expected finite values")):
        landmark_st(D, cs, X=np.full((6, 2), np.nan))
    with pytest.raises(ValueError, match=re.escape("vertex: expected an integer array of shape (6,), got float64 (6,)")):
        landmark_st(D, cs, vertex=np.zeros(6))
    with pytest.raises(ValueError, match=re.escape("vertex: expected ids in [0, 6), got range [1, 6]")):
        landmark_st(D, cs, vertex=np.arange(1, 7))


@pytest.mark.parametrize("n", [5, 8192, 18722])
def test_classical_positions_are_the_blockwise_formula_bit_for_bit(n):
    # the reused block buffer against fresh D**2 blocks of 8192 columns, the products on one BLAS thread
    from threadpoolctl import threadpool_limits

    from flatscan.core.interpolate.landmark import _classical_positions

    rng = np.random.default_rng(n)
    P = rng.normal(size=(40, 2))
    cs = classical_scaling(np.linalg.norm(P[:, None] - P[None], axis=-1))
    D = rng.random((40, n))
    want = np.empty((n, 2))
    with threadpool_limits(limits=1, user_api="blas"):
        offset = cs.pinv @ cs.mean_sq
        for a in range(0, n, 8192):
            want[a:a + 8192] = (-0.5 * (cs.pinv @ D[:, a:a + 8192] ** 2 - offset[:, None])).T
    np.testing.assert_array_equal(_classical_positions(D, cs), want)
