"""Classical scaling (paper Section IV) and deterministic orientation."""

from __future__ import annotations

import re

import numpy as np
import pytest

from flatscan import synthetic
from flatscan.core.mds import classical_scaling, orient, select_landmarks, stress1
from tests.core.grid import TILTED, rigid_error, signed_areas


def _points(k=40, seed=0):
    return np.random.default_rng(seed).uniform(-1, 1, size=(k, 2)) * [2.0, 1.0]


def _dist(P):
    return np.linalg.norm(P[:, None] - P[None], axis=-1)


def test_euclidean_points_are_recovered_up_to_a_rigid_motion():
    P = _points()
    cs = classical_scaling(_dist(P))
    assert cs.X.shape == (40, 2) and cs.eigenvalues.shape == (2,) and cs.spectrum.shape == (40,)
    assert rigid_error(cs.X, P, allow_mirror=True) < 1e-12
    np.testing.assert_allclose(cs.X.mean(0), 0, atol=1e-14)
    assert cs.share == pytest.approx(1.0, abs=1e-12)
    assert cs.negative_mass < 1e-12
    assert (np.diff(cs.spectrum) <= 0).all()
    np.testing.assert_allclose(cs.eigenvalues, cs.spectrum[:2], rtol=1e-12)
    # the kept eigenvalues are the centred points' principal moments
    Pc = P - P.mean(0)
    np.testing.assert_allclose(cs.eigenvalues, np.linalg.eigvalsh(Pc.T @ Pc)[::-1], rtol=1e-10)


def test_eigenvector_signs_are_deterministic():
    cs = classical_scaling(_dist(_points(seed=1)))
    big = np.argmax(np.abs(cs.X), axis=0)
    assert (cs.X[big, [0, 1]] > 0).all()


def test_asymmetric_input_is_symmetrised():
    P = _points(seed=2)
    D = _dist(P)
    noise = np.triu(np.random.default_rng(5).uniform(0, 1e-3, D.shape), 1)
    cs_a = classical_scaling(D + noise)
    cs_s = classical_scaling(D + 0.5 * (noise + noise.T))
    np.testing.assert_allclose(cs_a.X, cs_s.X, rtol=0, atol=1e-14)
    np.testing.assert_allclose(cs_a.D, cs_a.D.T)


def test_landmark_transform_reproduces_the_landmarks():
    # -1/2 L# (delta_i - mean_delta) = X_i for each landmark's own squared distances
    D = _dist(_points(seed=3)) ** 1.1  # not Euclidean: still exact on the landmarks
    cs = classical_scaling(D)
    X = -0.5 * (cs.pinv @ (cs.D**2 - cs.mean_sq[:, None])).T
    np.testing.assert_allclose(X, cs.X, atol=1e-12)


def test_plane_flattening_is_the_plane_and_oriented():
    S = synthetic.grid_plane(41, 51, **TILTED)
    lm = select_landmarks(S.mesh, grid=(9, 11))
    cs = classical_scaling(S.D(lm.vertex, lm.vertex))
    X = orient(cs.X, lm.uv)
    truth = S.flat[lm.vertex]
    extent = np.ptp(truth, axis=0).max()
    # oriented: no rotation left, just the centroid shift
    assert np.abs(X - (truth - truth.mean(0))).max() <= 1e-12 * extent
    assert cs.share == pytest.approx(1.0, abs=1e-10) and cs.negative_mass < 1e-10


def test_cylinder_unrolls_to_the_rectangle():
    S = synthetic.grid_cylinder(31, 61, radius=0.4, ds=0.01, dt=0.01)
    lm = select_landmarks(S.mesh, grid=(7, 13))
    D = S.D(lm.vertex, lm.vertex)
    cs = classical_scaling(D)
    X = orient(cs.X, lm.uv)
    truth = S.flat[lm.vertex]
    assert np.abs(X - (truth - truth.mean(0))).max() < 1e-12
    np.testing.assert_allclose(np.ptp(X, axis=0), [0.6, 0.3], rtol=1e-12)  # 60 x 30 pixels of 1 cm
    assert cs.share == pytest.approx(1.0, abs=1e-10) and cs.negative_mass < 1e-10
    assert stress1(D, X) < 1e-12
    # the 3D chords are not the unrolled distances: their scaling is not the rectangle
    chords = np.linalg.norm(S.mesh.V[lm.vertex][:, None] - S.mesh.V[lm.vertex][None], axis=-1)
    assert rigid_error(classical_scaling(chords).X, truth) > 1e-3


def test_sphere_cap_is_not_developable():
    S = synthetic.grid_sphere_cap(41, 41, radius=0.3, pitch=0.01, extent=0.8)
    lm = select_landmarks(S.mesh, grid=(15, 15))
    D = S.D(lm.vertex, lm.vertex)
    cs = classical_scaling(D)
    assert 0.9 < cs.share < 0.999
    assert 0.001 < cs.negative_mass < 0.1
    s = stress1(D, cs.X)
    assert 1e-3 < s < 0.05  # small but not zero
    assert cs.share + cs.negative_mass < 1  # other positive eigenvalues hold the rest


def _rot(a):
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


@pytest.mark.parametrize("mirror", [False, True])
@pytest.mark.parametrize("angle", [0.0, 0.7, 2.5, -2.0])
def test_orient_undoes_rotation_reflection_and_shift(angle, mirror):
    # a curved surface: X is not an exact rigid copy of uv
    S = synthetic.grid_sphere_cap(41, 41, radius=0.3, pitch=0.01, extent=0.8)
    lm = select_landmarks(S.mesh, grid=(9, 9))
    X = classical_scaling(S.D(lm.vertex, lm.vertex)).X
    ref = orient(X, lm.uv)
    T = _rot(angle) @ (np.diag([1.0, -1.0]) if mirror else np.eye(2))
    got = orient(X @ T + [3.0, -1.0], lm.uv)
    np.testing.assert_allclose(got, ref, atol=1e-12)
    # no mirror relative to (u, v): the affine Jacobian (u, v) -> (s, t) has det > 0 and s ~ u, t ~ v
    uvc = lm.uv - lm.uv.mean(0)
    A, *_ = np.linalg.lstsq(uvc, got, rcond=None)
    assert np.linalg.det(A) > 0 and A[0, 0] > 0 and A[1, 1] > 0
    assert abs(A[0, 1]) < 1e-3 * A[0, 0] and abs(A[1, 0]) < 1e-3 * A[1, 1]


def test_orient_keeps_triangles_counter_clockwise():
    S = synthetic.grid_plane(21, 21, **TILTED)
    lm = select_landmarks(S.mesh, grid=(21, 21))  # every vertex is a landmark: the mesh's F applies
    order = np.argsort(lm.vertex)
    X = classical_scaling(S.D(lm.vertex, lm.vertex)).X
    for T in (np.eye(2), np.diag([1.0, -1.0]), _rot(1.0) @ np.diag([-1.0, 1.0])):
        ST = orient(X @ T, lm.uv)[order]
        assert (signed_areas(S.mesh.F, ST) > 0).all()


# ---- validation -------------------------------------------------------------------------

def test_classical_validation_messages():
    D = _dist(_points(k=5))
    with pytest.raises(ValueError, match=re.escape("D: expected a square (k, k) array, got shape (5, 4)")):
        classical_scaling(D[:, :4])
    with pytest.raises(ValueError, match=re.escape("D: expected a square (k, k) array, got shape (5,)")):
        classical_scaling(D[0])
    bad = D.copy()
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match=re.escape("D: expected finite distances, got 1 non-finite entries")):
        classical_scaling(bad)
    bad[1, 2] = -0.5
    with pytest.raises(ValueError, match=re.escape("D: expected non-negative distances, got minimum -0.5")):
        classical_scaling(bad)
    for dim in (0, -1, 2.0, True, "2"):
        with pytest.raises(ValueError, match=re.escape(f"dim: expected a positive integer, got {dim!r}")):
            classical_scaling(D, dim=dim)
    with pytest.raises(ValueError, match=re.escape("D: expected more than dim=2 points, got 2")):
        classical_scaling(D[:2, :2])


def test_collinear_landmarks_are_degenerate():
    t = np.linspace(0, 1, 10)
    D = np.abs(t[:, None] - t[None])
    with pytest.raises(ValueError, match=re.escape("D: the distances are degenerate, eigenvalue 2 of B is not clearly positive")):
        classical_scaling(D)
    assert classical_scaling(D, dim=1).X.shape == (10, 1)


def test_orient_validation_messages():
    X = _points(k=6)
    with pytest.raises(ValueError, match=re.escape("X: expected shape (k, 2), got (6, 3)")):
        orient(np.zeros((6, 3)), X)
    with pytest.raises(ValueError, match=re.escape("uv: expected shape (6, 2), got (5, 2)")):
        orient(X, X[:5])
    with pytest.raises(ValueError, match=re.escape("X, uv: expected finite values")):
        orient(X, np.full((6, 2), np.inf))
    line = np.stack([np.arange(6.0), 2 * np.arange(6.0)], 1)
    with pytest.raises(ValueError, match=re.escape("uv: the landmarks are collinear in (u, v) or in X; cannot orient")):
        orient(X, line)
    with pytest.raises(ValueError, match=re.escape("uv: the landmarks are collinear in (u, v) or in X; cannot orient")):
        orient(line, X)
