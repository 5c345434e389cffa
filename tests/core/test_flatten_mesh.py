"""flatten() on surfaces without a grid (irregular analytic meshes): cylinder isometric, cap with its known distortion."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.core.flatten import flatten
from flatscan.core.orient import orient_general
from flatscan.core.settings import Settings
from flatscan.core.surface import Surface
from flatscan.core.geodesic import GeodesicSolver
from flatscan.core.metrics import pair_sample, sample_pairs_stress, stress1_pairs
from flatscan.core.texture import signed_areas
from tests.core.mesh.surfaces import cylinder_patch, plane_patch, sphere_cap


def flatten_general(V, F, *, n_landmarks=625, refine="none", solver=None, start=None, align_to=None):
    """flatten() of a surface without a grid, with the old flatten_general's arguments."""
    surface = Surface("mesh", V, F, orient_to=align_to, start_vertex=start)
    return flatten(surface, Settings(refine=refine), solver, n_landmarks=n_landmarks)


@pytest.fixture(scope="module")
def cylinder():
    V, F, P = cylinder_patch()
    return V, F, P, GeodesicSolver(V, F)


@pytest.fixture(scope="module")
def cap():
    V, F, P = sphere_cap()
    return V, F, P, GeodesicSolver(V, F)


def test_cylinder_patch_flattens_isometrically(cylinder):
    V, F, P, solver = cylinder
    flat = flatten_general(V, F, n_landmarks=100, solver=solver)
    # Stress-1 over vertex pairs against the fast-marching distances (the pipeline's metric) and
    # against the exact ones: the unrolled patch is the (a, y) rectangle, geodesics are straight.
    s_fmm = sample_pairs_stress(lambda src: solver.distances(src), flat.ST, count=20000, n_sources=64).stress
    i, j = pair_sample(len(V), count=20000, seed=1)
    s_exact = stress1_pairs(np.linalg.norm(P[i] - P[j], axis=1), flat.ST, i, j)
    assert s_fmm <= 0.005 and s_exact <= 0.005
    # Up to the centre, the flattening *is* the unrolled rectangle: s along a (x grows with a),
    # not rotated, not mirrored.
    w = np.bincount(F.ravel(), minlength=len(V))
    Pc = P - (w @ P) / w.sum()
    Sc = flat.ST - (w @ flat.ST) / w.sum()
    assert np.abs(Sc - Pc).max() < 0.01 * np.ptp(P[:, 0])
    assert flat.positive_fraction == 1.0
    np.testing.assert_array_equal(flat.X, flat.ST[flat.landmarks.vertex])
    assert flat.scaling.negative_mass < 1e-3


def test_sphere_cap_distortion_as_expected(cap):
    V, F, P, solver = cap
    flat = flatten_general(V, F, n_landmarks=100, solver=solver)
    i, j = pair_sample(len(V), count=20000, seed=0)
    R = 0.1
    delta = R * np.arccos(np.clip(np.einsum("ij,ij->i", V[i], V[j]) / R**2, -1, 1))  # great circles
    s_mds = stress1_pairs(delta, flat.ST, i, j)
    s_aeqd = stress1_pairs(delta, P, i, j)  # the azimuthal equidistant map, a classic flattening
    # A 50-degree cap cannot be flattened isometrically; classical scaling does better than the
    # azimuthal equidistant projection, but not by an order of magnitude.
    assert 0.5 * s_aeqd < s_mds < s_aeqd
    assert 0.01 < s_mds < 0.04
    assert flat.scaling.negative_mass > 1e-3  # non-Euclidean distances show in the spectrum
    assert flat.positive_fraction == 1.0


def test_smacof_lowers_the_landmark_stress_on_the_cap(cap):
    V, F, _, solver = cap
    a = flatten_general(V, F, n_landmarks=60, solver=solver)
    b = flatten_general(V, F, n_landmarks=60, solver=solver, refine="smacof")
    assert b.refined is not None and b.refined.stress_after < b.refined.stress_before
    from flatscan.core.mds import stress1

    assert stress1(b.D_landmarks, b.X) < stress1(a.D_landmarks, a.X)
    assert b.positive_fraction == 1.0


def test_never_mirrored_relative_to_the_faces():
    V, F, P = plane_patch()
    a = flatten_general(V, F, n_landmarks=30)
    b = flatten_general(V, F[:, ::-1], n_landmarks=30)  # the opposite winding
    assert a.positive_fraction == 1.0 and b.positive_fraction == 1.0
    assert (signed_areas(a.ST, F) > 0).all() and (signed_areas(b.ST, F) < 0).all()
    # Same s (along x), t negated: b is a's mirror image.
    np.testing.assert_allclose(b.ST, a.ST * [1, -1], atol=1e-9)


def _area_centre(V, F, P):
    A = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    w = np.zeros(len(V))
    for k in range(3):
        np.add.at(w, F[:, k], A / 3)
    return w @ P / w.sum()


def test_orientation_follows_x_whatever_the_input_rotation():
    V, F, P = plane_patch()
    ST = P @ np.array([[0.6, 0.8], [-0.8, 0.6]]) + [3.0, -2.0]  # rotated and moved
    c, T = orient_general(ST, V, F)
    out = (ST - c) @ T
    np.testing.assert_allclose(T @ T.T, np.eye(2), atol=1e-12)
    expected = P - _area_centre(V, F, P)  # s along x, centred on the area centroid
    np.testing.assert_allclose(out, expected, atol=1e-12)
    # A mirrored input comes back unmirrored.
    c2, T2 = orient_general(ST * [1, -1], V, F)
    np.testing.assert_allclose((ST * [1, -1] - c2) @ T2, expected, atol=1e-12)
    # A patch in the y-z plane (x constant) falls back to y.
    Vyz = np.stack([np.zeros(len(P)), P[:, 0], P[:, 1]], axis=1)
    c3, T3 = orient_general(ST, Vyz, F)
    np.testing.assert_allclose((ST - c3) @ T3, expected, atol=1e-12)
    # align_to: rotated towards reference positions (e.g. texture pixels), never mirrored.
    ref = P @ np.array([[0.0, 1.0], [-1.0, 0.0]])
    c4, T4 = orient_general(ST, V, F, align_to=ref)
    np.testing.assert_allclose((ST - c4) @ T4, ref - _area_centre(V, F, ref), atol=1e-12)
    c5, T5 = orient_general(ST, V, F, align_to=ref * [1, -1])  # a mirrored reference cannot mirror it
    assert np.linalg.det(T5) == pytest.approx(np.linalg.det(T))
    with pytest.raises(ValueError, match=r"align_to: expected shape \(\d+, 2\), got \(3, 2\)"):
        orient_general(ST, V, F, align_to=ref[:3])


def test_validation():
    V, F, _ = plane_patch(h=0.01)
    with pytest.raises(ValueError, match=r"^refine: expected 'none' or 'smacof', got 'yes'$"):
        flatten_general(V, F, refine="yes")
    with pytest.raises(ValueError, match=r"^count: expected an integer in \[3, \d+\]"):
        flatten_general(V, F, n_landmarks=10**6)
    with pytest.raises(ValueError, match=r"^F: expected an integer array, got dtype float64"):
        flatten_general(V, F.astype(float))
