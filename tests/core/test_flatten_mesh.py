"""flatten() on surfaces without a grid (irregular analytic meshes): cylinder isometric, cap with its known distortion."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan import synthetic
from flatscan.core.flatten import flatten
from flatscan.core.settings import Settings
from flatscan.core.surface import Surface
from flatscan.core.geodesic import GeodesicSolver
from flatscan.core.metrics import pair_sample, sample_pairs_stress, stress1_pairs
from flatscan.core.texture import signed_areas


def flatten_general(V, F, *, n_landmarks=625, refine="none", solver=None, start=None, align_to=None):
    """flatten() of a surface without a grid, with the old flatten_general's arguments."""
    surface = Surface("mesh", V, F, orient_to=align_to, start_vertex=start)
    return flatten(surface, Settings(refine=refine), solver, n_landmarks=n_landmarks)


@pytest.fixture(scope="module")
def cylinder():
    surf = synthetic.mesh_cylinder()
    V, F, P = surf.V, surf.F, surf.params
    return V, F, P, GeodesicSolver(V, F)


@pytest.fixture(scope="module")
def cap():
    surf = synthetic.mesh_sphere_cap()
    V, F, P = surf.V, surf.F, surf.params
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
    surf = synthetic.mesh_plane()
    V, F = surf.V, surf.F
    a = flatten_general(V, F, n_landmarks=30)
    b = flatten_general(V, F[:, ::-1], n_landmarks=30)  # the opposite winding
    assert a.positive_fraction == 1.0 and b.positive_fraction == 1.0
    assert (signed_areas(a.ST, F) > 0).all() and (signed_areas(b.ST, F) < 0).all()
    # Same s (along x), t negated: b is a's mirror image.
    np.testing.assert_allclose(b.ST, a.ST * [1, -1], atol=1e-9)


def test_validation():
    surf = synthetic.mesh_plane(h=0.01)
    V, F = surf.V, surf.F
    with pytest.raises(ValueError, match=r"^refine: expected 'none', 'smacof' or 'injective', got 'yes'$"):
        flatten_general(V, F, refine="yes")
    with pytest.raises(ValueError, match=r"^count: expected an integer in \[3, \d+\]"):
        flatten_general(V, F, n_landmarks=10**6)
    with pytest.raises(ValueError, match=r"^F: expected an integer array, got dtype float64"):
        flatten_general(V, F.astype(float))


def test_farthest_point_landmarks_report_each_source():
    surf = synthetic.mesh_plane()
    V, F = surf.V, surf.F
    calls = []
    flat = flatten(Surface("mesh", V, F), Settings(), n_landmarks=12, advance=lambda n, t: calls.append((n, t)))
    assert calls == [(i, 12) for i in range(1, 13)]
    np.testing.assert_array_equal(flat.D, flatten(Surface("mesh", V, F), Settings(), n_landmarks=12).D)
