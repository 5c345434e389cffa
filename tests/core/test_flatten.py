"""flatten() on grid surfaces: the paper end to end on analytic surfaces with known flattenings."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.interpolate import LinearNDInterpolator

from flatscan.config.settings import settings_from
from flatscan.core.mesh import triangulate_grid
from flatscan.core.flatten import flatten
from flatscan.core.metrics import stress1
from tests.core.grid import grid_surface

SMALL = settings_from({"landmarks": {"grid": [9, 9]}, "metrics": {"pair_samples": 2000}})


def rigid_fit_error(A, B):
    """Max distance after the best rigid motion (no reflection) taking A onto B."""
    a, b = A - A.mean(0), B - B.mean(0)
    U, _, Wt = np.linalg.svd(a.T @ b)
    R = U @ Wt
    if np.linalg.det(R) < 0:
        U[:, -1] *= -1
        R = U @ Wt
    return np.linalg.norm(a @ R - b, axis=1).max()


def plane_mesh(H=41, W=51, pitch=0.002):
    r, c = np.mgrid[0:H, 0:W].astype(float)
    # a tilted plane: z = 1 + 0.3 x + 0.2 y (developable, flat metric)
    x, y = c * pitch, r * pitch
    P = np.stack([x, y, 1 + 0.3 * x + 0.2 * y], -1)
    return triangulate_grid(P, np.ones((H, W), bool))


def cylinder_points(H=60, W=60, R=0.1, half_angle=np.radians(60)):
    th = np.linspace(-half_angle, half_angle, W)
    y = np.arange(H) * (R * 2 * half_angle / (W - 1))
    TH, Y = np.meshgrid(th, y)
    P = np.stack([R * np.sin(TH), Y, 0.5 - R * np.cos(TH)], -1)
    return P, np.stack([R * TH, Y], -1)


@pytest.mark.parametrize("interpolation", ["landmark", "bilinear"])
def test_plane_flattens_to_itself_up_to_rigid_motion(interpolation):
    mesh = plane_mesh()
    flat = flatten(grid_surface(mesh), dataclasses.replace(SMALL, interpolation=interpolation))
    # the plane's intrinsic coordinates: unroll the tilt
    V = mesh.V
    e1 = np.array([1, 0, 0.3]) / np.linalg.norm([1, 0, 0.3])
    e2 = np.array([0, 1, 0.2]) - (np.array([0, 1, 0.2]) @ e1) * e1
    e2 /= np.linalg.norm(e2)
    truth = np.stack([V @ e1, V @ e2], 1)
    extent = np.ptp(truth, axis=0).max()
    assert rigid_fit_error(flat.ST, truth) <= 1e-3 * extent
    # orientation: s along u (columns), t along v (rows), not mirrored
    J = np.linalg.lstsq(np.c_[mesh.vertex_pixel[:, ::-1], np.ones(mesh.n_vertices)], flat.ST, rcond=None)[0][:2]
    assert J[0, 0] > 0 and J[1, 1] > 0 and np.linalg.det(J) > 0


def test_cylinder_unrolls_isometrically():
    P, truth = cylinder_points()
    mesh = triangulate_grid(P, np.ones(P.shape[:2], bool))
    flat = flatten(grid_surface(mesh), SMALL)
    assert stress1(flat.D_landmarks, flat.X) <= 0.005
    extent = np.ptp(truth, axis=0).max()
    T = truth.reshape(-1, 2)[mesh.pixel_vertex.ravel() >= 0]
    assert rigid_fit_error(flat.ST, T) <= 5e-3 * extent
    # chessboard squares of 10 mm in (s, t) mapped back onto the surface keep 10 mm sides
    to3d = LinearNDInterpolator(flat.ST, mesh.V)
    L = 0.01
    lo, hi = flat.ST.min(0), flat.ST.max(0)
    a = np.arange(np.ceil(lo[0] / L) + 1, np.floor(hi[0] / L) - 1) * L
    b = np.arange(np.ceil(lo[1] / L) + 1, np.floor(hi[1] / L) - 1) * L
    A, B = np.meshgrid(a, b)
    C = to3d(np.stack([A, B], -1))
    assert np.isfinite(C).all() and C.shape[0] >= 5 and C.shape[1] >= 5
    sides = np.concatenate([np.linalg.norm(np.diff(C, axis=0), axis=-1).ravel(),
                            np.linalg.norm(np.diff(C, axis=1), axis=-1).ravel()])
    assert np.abs(sides / L - 1).max() <= 0.02


def test_sinsin_landmark_interpolation_no_worse_than_bilinear():
    N = 61
    c = np.linspace(0, 0.2, N)
    X, Y = np.meshgrid(c, c)
    Z = 0.5 - 0.02 * np.sin(2 * np.pi * X / 0.1) * np.sin(2 * np.pi * Y / 0.1)
    mesh = triangulate_grid(np.stack([X, Y, Z], -1), np.ones((N, N), bool))
    from flatscan.core.geodesic import GeodesicSolver
    from flatscan.core.metrics import pair_sample, stress1_pairs

    solver = GeodesicSolver(mesh.V, mesh.F)
    i, j = pair_sample(mesh.n_vertices, count=3000, seed=1, n_sources=30)
    src, row = np.unique(i, return_inverse=True)
    delta = solver.distances(src)[row, j]
    out = {}
    for method in ("landmark", "bilinear"):
        flat = flatten(grid_surface(mesh), dataclasses.replace(SMALL, interpolation=method), solver=solver)
        out[method] = stress1_pairs(delta, flat.ST, i, j)
    assert out["landmark"] <= out["bilinear"]
    assert out["landmark"] < 0.1  # a curved surface: distorted, but near the diagonal


def test_smacof_refinement_lowers_landmark_stress():
    N = 41
    c = np.linspace(-1, 1, N)
    X, Y = np.meshgrid(c, c)
    Z = 1.5 - np.sqrt(np.clip(4 - X ** 2 - Y ** 2, 0, None))  # sphere cap, R = 2
    mesh = triangulate_grid(np.stack([X, Y, Z], -1) * 0.05, np.ones((N, N), bool))
    plain = flatten(grid_surface(mesh), SMALL)
    ref = flatten(grid_surface(mesh), dataclasses.replace(SMALL, refine="smacof"))
    assert ref.refined is not None
    assert ref.refined.stress_after < ref.refined.stress_before
    assert stress1(ref.D_landmarks, ref.X) < stress1(plain.D_landmarks, plain.X)




def test_grid_and_mesh_surfaces_of_one_cylinder_both_unroll_it_exactly():
    # The same analytic cylinder as a grid surface (sub-grid landmarks, orient) and as a mesh surface
    # without grid (farthest points, orient_general): both give the unrolling (R theta, y) up to a
    # rigid motion, never mirrored, with s along u / along x.
    from flatscan.core.surface import Surface

    P, truth = cylinder_points()
    mesh = triangulate_grid(P, np.ones(P.shape[:2], bool))
    T = truth.reshape(-1, 2)[mesh.pixel_vertex.ravel() >= 0]
    extent = np.ptp(T, axis=0).max()
    grid = flatten(grid_surface(mesh), SMALL)
    points = flatten(Surface("cylinder", mesh.V, mesh.F), SMALL, n_landmarks=81)
    assert grid.orientation.rule == "grid" and points.orientation.rule == "x"
    assert grid.interpolation == "landmark" and grid.landmark_pixel is not None and points.landmark_pixel is None
    for flat in (grid, points):
        assert flat.ST.shape == (mesh.n_vertices, 2) and flat.positive_fraction == 1.0
        assert rigid_fit_error(flat.ST, T) <= 5e-3 * extent
        # the rigid map is a rotation (truth's frame is (u, v)-aligned), so s grows with u = theta
        J = np.linalg.lstsq(np.c_[T, np.ones(len(T))], flat.ST, rcond=None)[0][:2]
        assert np.linalg.det(J) > 0 and J[0, 0] > 0.99
        # the Orientation maps the MDS frame onto the final (s, t)
        raw = flat.scaling.X if flat.refined is None else flat.refined.X
        np.testing.assert_allclose((raw - flat.centre) @ flat.transform, flat.X, atol=1e-8 * extent)
    # the two unrollings agree with each other vertex by vertex
    assert np.abs(grid.ST - points.ST).max() <= 1e-2 * extent


def test_flatten_validates():
    from flatscan.core.surface import Surface

    mesh = plane_mesh(6, 7)
    with pytest.raises(TypeError, match=r"^surface: expected a Surface, got GridMesh$"):
        flatten(mesh, SMALL)
    with pytest.raises(ValueError, match=r"^refine: expected 'none', 'smacof' or 'injective', got 'yes'$"):
        flatten(grid_surface(mesh), dataclasses.replace(SMALL, refine="yes"))
    with pytest.raises(ValueError, match=r"^level: a coarse level needs a surface with a pixel grid$"):
        flatten(Surface("m", mesh.V, mesh.F), SMALL, level=object())


def test_the_geodesic_stage_reports_its_sources_and_chunking_changes_nothing():
    # 9 x 9 = 81 landmarks: two chunks of 64 sources; the callback sees 64 then 81
    surface = grid_surface(plane_mesh(H=25, W=31))
    calls = []
    plain = flatten(surface, SMALL, level=None)
    followed = flatten(surface, SMALL, level=None, advance=lambda n, total: calls.append((n, total)))
    assert calls == [(64, 81), (81, 81)]
    np.testing.assert_array_equal(followed.D, plain.D)
    np.testing.assert_array_equal(followed.ST, plain.ST)
