"""Farthest-point landmarks cover an irregular mesh evenly and deterministically."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan import synthetic
from flatscan.core.geodesic import GeodesicSolver
from flatscan.core.mds.fps import farthest_points


@pytest.fixture(scope="module")
def cap():
    surf = synthetic.mesh_sphere_cap(h=0.006)
    V, F = surf.V, surf.F
    return V, F, GeodesicSolver(V, F)


def _spacing(fp):
    L = 0.5 * (fp.D[:, fp.vertex] + fp.D[:, fp.vertex].T)
    np.fill_diagonal(L, np.inf)
    return L.min(axis=1)


def test_landmarks_cover_the_surface_evenly(cap):
    V, F, solver = cap
    fp = farthest_points(V, F, count=60, solver=solver)
    gap = _spacing(fp)  # geodesic distance from each landmark to its nearest landmark
    assert gap.max() <= 2.0 * gap.mean()
    # The farthest-point guarantee: every vertex is within the covering radius of a landmark,
    # and no two landmarks are closer than it.
    nearest = fp.D.min(axis=0)
    assert nearest.max() == pytest.approx(fp.radius[-1], rel=1e-12)
    assert fp.radius[-1] <= gap.min() * (1 + 1e-9)
    assert np.all(np.diff(fp.radius) <= 1e-15)
    # Optimal cover: k hexagons of circumradius r tile the area A when k (3 sqrt(3) / 2) r^2 = A;
    # farthest-point sampling is within a factor 2 of the optimal k-centre radius.
    area = 2 * np.pi * 0.1**2 * (1 - np.cos(np.radians(50)))
    r_opt = np.sqrt(2 * area / (3 * np.sqrt(3) * 60))
    assert r_opt < fp.radius[-1] < 2.0 * r_opt


def test_distances_are_the_solver_rows_and_nearest_is_consistent(cap):
    V, F, solver = cap
    fp = farthest_points(V, F, count=12, solver=solver)
    np.testing.assert_array_equal(fp.D, solver.distances(fp.vertex, workers=1))
    np.testing.assert_array_equal(fp.nearest, fp.D.argmin(axis=0))
    assert len(np.unique(fp.vertex)) == 12


def test_first_landmark_is_on_the_boundary_and_farthest_from_the_centre(cap):
    V, F, solver = cap
    fp = farthest_points(V, F, count=3, solver=solver)
    centre = V.mean(axis=0)
    assert fp.start == int(np.argmin(np.linalg.norm(V - centre, axis=1)))
    # On a cap around +z, the farthest vertex from the pole is on the rim (50 degrees).
    assert np.degrees(np.arccos(V[fp.vertex[0], 2] / 0.1)) == pytest.approx(50.0, abs=0.5)
    fp2 = farthest_points(V, F, count=3, solver=solver, start=int(fp.vertex[0]))
    assert fp2.start == fp.vertex[0]
    assert fp2.vertex[0] != fp.vertex[0]


def test_independent_of_the_vertex_order():
    surf = synthetic.mesh_cylinder(h=0.008)
    V, F = surf.V, surf.F
    a = farthest_points(V, F, count=20)
    perm = np.random.default_rng(3).permutation(len(V))
    inv = np.argsort(perm)
    b = farthest_points(V[perm], inv[F], count=20)
    np.testing.assert_array_equal(perm[b.vertex], a.vertex)
    np.testing.assert_allclose(b.radius, a.radius, rtol=1e-12)


def test_validation():
    surf = synthetic.mesh_cylinder(h=0.01)
    V, F = surf.V, surf.F
    n = len(V)
    with pytest.raises(ValueError, match=rf"count: expected an integer in \[3, {n}\] \(the number of vertices\), got 2"):
        farthest_points(V, F, count=2)
    with pytest.raises(ValueError, match=rf"count: expected an integer in \[3, {n}\]"):
        farthest_points(V, F, count=n + 1)
    with pytest.raises(ValueError, match=rf"start: expected a vertex index in \[0, {n}\), got -1"):
        farthest_points(V, F, count=3, start=-1)
    with pytest.raises(ValueError, match=r"V: expected an array of shape \(n, 3\)"):
        farthest_points(V[:, :2], F, count=3)
    V2 = np.vstack([V, [[9.0, 9.0, 9.0]]])  # an unreferenced vertex is unreachable
    with pytest.raises(ValueError, match="unreachable"):
        farthest_points(V2, F, count=3)
