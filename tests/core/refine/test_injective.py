"""Tests of flatscan.core.refine.refine_injective: fold-free, lower stress, bounded steps, exactness, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.core.flatten import flatten
from flatscan.core.geometry import signed_areas
from flatscan.core.mesh import triangulate_grid
from flatscan.core.refine import refine_injective
from flatscan.core.metrics import stress1_pairs
from flatscan.core.settings import LandmarkSettings, Settings
from tests.core.grid import grid_surface


def ear_and_hole(H=36, W=36, h=0.01):
    """A gentle bump with a hole, and an ear-like flap: a steep fin rising toward the right edge."""
    r, c = np.mgrid[0:H, 0:W].astype(float)
    x, y = c * h, r * h
    z = 0.05 * np.exp(-((x - 0.17) ** 2 + (y - 0.17) ** 2) / 0.02)
    z += 80 * np.clip(x - 0.28, 0, None) ** 2 * np.exp(-(((y - 0.17) / 0.08) ** 2))
    mask = np.hypot(x - 0.12, y - 0.2) > 0.04
    return triangulate_grid(np.stack([x, y, 0.8 + z], -1), mask)


def cylinder(H=25, W=30, R=0.1, half_angle=np.radians(60)):
    th = np.linspace(-half_angle, half_angle, W)
    y = np.arange(H) * (R * 2 * half_angle / (W - 1))
    TH, Y = np.meshgrid(th, y)
    return triangulate_grid(np.stack([R * np.sin(TH), Y, 0.5 - R * np.cos(TH)], -1), np.ones((H, W), bool))


def landmark_flattening(mesh, grid=6):
    # the paper's landmark map (refine: none), the refinement's input
    return flatten(grid_surface(mesh), Settings(landmarks=LandmarkSettings(grid=(grid, grid)), refine="none"))


def all_pairs_stress(flat, ST):
    """Stress-1 over every landmark -> vertex pair of the flattening's own distances."""
    k, n = flat.D.shape
    i = np.repeat(flat.landmarks.vertex, n)
    j = np.tile(np.arange(n), k)
    keep = i != j
    return stress1_pairs(flat.D.ravel()[keep], ST, i[keep], j[keep])


@pytest.fixture(scope="module")
def ear():
    mesh = ear_and_hole()
    return mesh, landmark_flattening(mesh)


def test_folded_landmark_map_comes_out_fold_free_with_lower_stress(ear):
    mesh, flat = ear
    assert (signed_areas(flat.ST, mesh.F) < 0).sum() > 0  # plain landmark MDS folds here
    r = refine_injective(mesh.V, mesh.F, flat.ST, flat.D, flat.landmarks.vertex)
    assert r.fold_free and r.converged and r.start == "repaired"  # local first: the folds repaired, the rest pinned
    assert signed_areas(r.ST, mesh.F).min() > 0
    assert all_pairs_stress(flat, r.ST) < all_pairs_stress(flat, flat.ST)
    assert r.stress_final < r.stress_initial
    assert np.all(np.diff(r.energy) < 0)  # every accepted step lowers the energy


def test_every_iterate_keeps_every_area_positive(ear):
    # From a Tutte start the map moves far; the step bound must hold at every iterate.
    mesh, flat = ear
    r = refine_injective(mesh.V, mesh.F, flat.ST, flat.D, flat.landmarks.vertex, init="tutte", max_iter=60)
    assert r.start == "tutte" and r.untangle_iterations == 0
    assert len(r.min_area) == r.iterations + 1 >= 10
    assert (r.min_area > 0).all()
    assert r.energy[-1] < 0.05 * r.energy[0]
    assert r.converged and r.iterations < 40  # projected Newton: tens of steps, not hundreds


def test_cylinder_stays_exact():
    mesh = cylinder()
    flat = landmark_flattening(mesh)
    r = refine_injective(mesh.V, mesh.F, flat.ST, flat.D, flat.landmarks.vertex)
    assert r.start == "given" and r.fold_free
    assert all_pairs_stress(flat, r.ST) <= 1e-6
    assert np.abs(r.ST - flat.ST).max() <= 1e-6 * np.ptp(flat.ST)


def test_same_seed_same_output(ear):
    mesh, flat = ear
    args = (mesh.V, mesh.F, flat.ST, flat.D, flat.landmarks.vertex)
    a = refine_injective(*args, max_landmarks=10, seed=3)
    b = refine_injective(*args, max_landmarks=10, seed=3)
    assert np.array_equal(a.ST, b.ST) and np.array_equal(a.energy, b.energy)


def test_no_fold_free_start_is_reported_not_folded():
    # An octahedron is closed: no locally injective flat map exists.
    V = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    F = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    ST0 = V[:, :2] + 0.01 * np.arange(12).reshape(6, 2)
    D = np.linalg.norm(V[[0, 2, 4]][:, None] - V[None], axis=2)
    r = refine_injective(V, F, ST0, D, np.array([0, 2, 4]), max_iter=10)
    assert not r.fold_free and r.start == "none"
    assert "no fold-free start" in r.reason and "closed" in r.reason
    assert np.array_equal(r.ST, ST0)


def test_validation(ear):
    mesh, flat = ear
    V, F, ST, D, lv = mesh.V, mesh.F, flat.ST, flat.D, flat.landmarks.vertex
    n = len(V)
    with pytest.raises(ValueError, match=rf"ST0: expected finite values of shape \({n}, 2\)"):
        refine_injective(V, F, ST[1:], D, lv)
    with pytest.raises(ValueError, match=rf"D: expected shape \(k, {n}\) with k >= 3"):
        refine_injective(V, F, ST, D[:, 1:], lv)
    with pytest.raises(ValueError, match="landmark_vertex: expected an integer array of shape"):
        refine_injective(V, F, ST, D, lv[1:])
    with pytest.raises(ValueError, match="mu: expected a positive number, got 0"):
        refine_injective(V, F, ST, D, lv, mu=0)
    with pytest.raises(ValueError, match="init: expected 'auto', 'untangle' or 'tutte', got 'mds'"):
        refine_injective(V, F, ST, D, lv, init="mds")
    with pytest.raises(ValueError, match="barrier: expected 'dirichlet' or 'sander', got 'arap'"):
        refine_injective(V, F, ST, D, lv, barrier="arap")
    with pytest.raises(ValueError, match="max_landmarks: expected an integer >= 3, got 2"):
        refine_injective(V, F, ST, D, lv, max_landmarks=2)
