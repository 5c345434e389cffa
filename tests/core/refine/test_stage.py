"""Tests of flatscan.core.refine.stage: the manifold part refined, the rest reported, the frame kept."""

from __future__ import annotations

import numpy as np

from flatscan.core.flatten import flatten
from flatscan.core.geometry import signed_areas
from flatscan.core.refine.stage import align_points_rigid, refine_surface
from flatscan.core.settings import LandmarkSettings, Settings
from tests.core.grid import grid_surface
from tests.core.refine.test_injective import ear_and_hole


def test_align_points_rigid_undoes_a_rotation_and_a_shift_but_never_mirrors():
    rng = np.random.default_rng(1)
    Y = rng.normal(size=(30, 2))
    c, s = np.cos(0.7), np.sin(0.7)
    X = Y @ np.array([[c, -s], [s, c]]) + [3.0, -2.0]
    assert np.abs(align_points_rigid(X, Y) - Y).max() < 1e-12
    mirrored = Y * [-1, 1]
    Z = align_points_rigid(mirrored, Y)
    A = np.linalg.lstsq(mirrored - mirrored.mean(0), Z - Z.mean(0), rcond=None)[0]
    assert np.allclose(A @ A.T, np.eye(2)) and np.linalg.det(A) > 0  # a rotation: the mirror is not undone


def test_a_tutte_start_keeps_the_maps_frame():
    mesh = ear_and_hole()
    flat = flatten(grid_surface(mesh), Settings(landmarks=LandmarkSettings(grid=(6, 6)), refine="none"))
    r = refine_surface(mesh.V, mesh.F, flat.ST, flat.D, flat.landmark_vertex, init="tutte")
    assert r.start == "tutte" and r.fold_free
    # the refined map lies where the interpolated one was: centroid and principal direction kept
    assert np.linalg.norm(r.ST.mean(0) - flat.ST.mean(0)) < 0.02 * np.ptp(flat.ST)
    J = np.linalg.lstsq(flat.ST - flat.ST.mean(0), r.ST - r.ST.mean(0), rcond=None)[0]
    assert J[0, 0] > 0.9 and J[1, 1] > 0.9


def _square(x0, n, pitch=0.01):
    """An n x n vertex patch of the plane z = 1 from (x0, x0), counter-clockwise triangles."""
    r, c = np.mgrid[0:n, 0:n]
    V = np.stack([(x0 + c.ravel()) * pitch, (x0 + r.ravel()) * pitch, np.ones(n * n)], 1)
    i = (r[:-1, :-1] * n + c[:-1, :-1]).ravel()
    F = np.concatenate([np.stack([i, i + 1, i + n + 1], 1), np.stack([i, i + n + 1, i + n], 1)])
    return V, F


def test_a_hinged_piece_is_left_out_and_named():
    # Two squares of the plane sharing one corner vertex: the small one is hinged to the large one.
    Va, Fa = _square(0, 8)
    Vb, Fb = _square(7, 4)
    corner = 63  # (7, 7) of the large square is vertex 0 of the small one
    remap = np.r_[corner, 64 + np.arange(15)]
    V = np.vstack([Va, Vb[1:]])
    F = np.vstack([Fa, remap[Fb]])
    ST0 = V[:, :2] * 1.1 + [0.3, 0.0] * V[:, 1:2]  # a fold-free but sheared map
    lv = np.array([0, 7, 56, 27])
    D = np.linalg.norm(V[lv][:, None] - V[None], axis=2)  # the plane: geodesic = Euclidean
    res = refine_surface(V, F, ST0, D, lv)
    assert res.reason.endswith("; 18 triangles outside the surface's manifold part (pieces hinged at single "
                               "vertices, or not edge-connected) were not refined")
    assert np.array_equal(res.ST[64:], ST0[64:])  # the hinged piece's own vertices stay
    assert res.fold_free and (signed_areas(res.ST, F) > 0).all()
    # the large square is refined toward the isometry: lower stress, less shear
    assert res.stress_final < 0.5 * res.stress_initial

    def aniso(X):
        J = np.linalg.lstsq(Va[:, :2] - Va[:, :2].mean(0), X[:64] - X[:64].mean(0), rcond=None)[0]
        sv = np.linalg.svd(J, compute_uv=False)
        return sv[0] / sv[1]

    assert aniso(res.ST) - 1 < 0.5 * (aniso(ST0) - 1)


def test_a_refinement_that_cannot_run_is_reported_not_raised():
    mesh = ear_and_hole()
    flat = flatten(grid_surface(mesh), Settings(landmarks=LandmarkSettings(grid=(6, 6)), refine="none"))
    V = mesh.V.copy()
    t = mesh.F[0]
    V[t[1]] = V[t[0]]  # a zero-area surface triangle
    r = refine_surface(V, mesh.F, flat.ST, flat.D, flat.landmark_vertex)
    assert not r.fold_free and r.start == "none" and r.reason.startswith("not run: V: ")
    assert r.ST is flat.ST


def test_a_surface_above_injective_max_vertices_is_not_refined_and_says_so():
    import dataclasses

    from flatscan.core.settings import InjectiveSettings

    mesh = ear_and_hole()
    base = Settings(landmarks=LandmarkSettings(grid=(6, 6)), refine="none")
    plain = flatten(grid_surface(mesh), base)
    capped = dataclasses.replace(base, refine="injective", injective=InjectiveSettings(max_vertices=mesh.n_vertices - 1))
    flat = flatten(grid_surface(mesh), capped)
    np.testing.assert_array_equal(flat.ST, plain.ST)  # the paper's map, untouched
    assert not flat.refinement.fold_free
    assert flat.refinement.reason == (
        f"not run: the surface has {mesh.n_vertices} vertices, more than injective.max_vertices "
        f"{mesh.n_vertices - 1} (raise it, or set it to null, to refine; refine: none for the paper's map)")
    free = dataclasses.replace(capped, injective=InjectiveSettings(max_vertices=None))
    assert flatten(grid_surface(mesh), free).refinement.fold_free
