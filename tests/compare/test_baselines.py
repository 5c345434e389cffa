"""Tests of flatscan.compare.baselines: known answers on a plane and a cylinder, orientation, validation."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.compare.baselines import fit_to_surface, flatten_arap, flatten_lscm, flatten_tutte
from flatscan.core.mesh import triangulate_grid
from flatscan.core.metrics import distortion_summary
from flatscan.core.texture import signed_areas


def plane_mesh(H=21, W=31, pitch=0.002):
    """A tilted plane z = 1 + 0.3 x + 0.2 y on a regular grid (flat metric)."""
    r, c = np.mgrid[0:H, 0:W].astype(float)
    x, y = c * pitch, r * pitch
    return triangulate_grid(np.stack([x, y, 1 + 0.3 * x + 0.2 * y], -1), np.ones((H, W), bool))


def cylinder_mesh(H=25, W=30, R=0.1, half_angle=np.radians(60)):
    th = np.linspace(-half_angle, half_angle, W)
    y = np.arange(H) * (R * 2 * half_angle / (W - 1))
    TH, Y = np.meshgrid(th, y)
    return triangulate_grid(np.stack([R * np.sin(TH), Y, 0.5 - R * np.cos(TH)], -1), np.ones((H, W), bool))


def uv_of(mesh):
    return mesh.vertex_pixel[:, ::-1].astype(np.float64)


def jacobian_uv(mesh, ST):
    """Least-squares affine Jacobian of (u, v) -> (s, t), rows = (u, v)."""
    A = np.c_[uv_of(mesh), np.ones(mesh.n_vertices)]
    return np.linalg.lstsq(A, ST, rcond=None)[0][:2]


FLATTENERS = {
    "tutte-circle": lambda V, F, **kw: flatten_tutte(V, F, boundary="circle", **kw),
    "tutte-convex": lambda V, F, **kw: flatten_tutte(V, F, boundary="convex", **kw),
    "tutte-convex-uniform": lambda V, F, **kw: flatten_tutte(V, F, boundary="convex", weights="uniform", **kw),
    "lscm": flatten_lscm,
    "arap": flatten_arap,
}


@pytest.mark.parametrize("name", list(FLATTENERS))
def test_baselines_are_oriented_like_flatscan_and_not_mirrored(name):
    mesh = cylinder_mesh()
    ST = FLATTENERS[name](mesh.V, mesh.F, uv=uv_of(mesh))
    assert ST.shape == (mesh.n_vertices, 2) and ST.dtype == np.float64
    J = jacobian_uv(mesh, ST)
    # s runs along u (columns), t along v (rows), no mirror
    assert J[0, 0] > 0 and J[1, 1] > 0 and np.linalg.det(J) > 0
    assert abs(J[0, 1]) < 0.2 * J[0, 0] and abs(J[1, 0]) < 0.2 * J[1, 1]
    assert (signed_areas(ST, mesh.F) > 0).all()
    # the best global scale: flat area = surface area
    assert distortion_summary(mesh.V, mesh.F, ST)["scale"] == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("name", list(FLATTENERS))
def test_baselines_without_uv_are_not_mirrored_for_either_winding(name):
    mesh = cylinder_mesh(12, 14)
    for F in (mesh.F, mesh.F[:, ::-1]):
        ST = FLATTENERS[name](mesh.V, F)
        assert signed_areas(ST, F).sum() > 0
        assert np.allclose(ST.mean(axis=0), 0.0, atol=1e-12)


def test_convex_boundary_on_a_plane_is_an_isometry():
    # The boundary of a planar grid is its rectangle: the convex hull's corners keep their places and the
    # other boundary vertices are spread by arc length, i.e. land where they are; a harmonic map with
    # that boundary reproduces the plane.
    mesh = plane_mesh()
    for weights in ("cotan", "uniform"):
        d = distortion_summary(mesh.V, mesh.F, flatten_tutte(mesh.V, mesh.F, boundary="convex", weights=weights))
        assert d["stretch_l2"] == pytest.approx(1.0, abs=1e-9)
        assert d["area_distortion_mean"] < 1e-9 and d["angle_distortion_mean_deg"] < 1e-6


def test_circle_boundary_distorts_a_rectangle():
    mesh = plane_mesh()
    d = distortion_summary(mesh.V, mesh.F, flatten_tutte(mesh.V, mesh.F, boundary="circle"))
    assert d["area_distortion_mean"] > 0.1 and d["angle_distortion_mean_deg"] > 5


@pytest.mark.parametrize("flatten", [flatten_lscm, flatten_arap])
def test_lscm_and_arap_unroll_the_cylinder(flatten):
    mesh = cylinder_mesh()
    d = distortion_summary(mesh.V, mesh.F, flatten(mesh.V, mesh.F, uv=uv_of(mesh)))
    assert d["stretch_l2"] == pytest.approx(1.0, abs=1e-4)
    assert d["area_distortion_mean"] < 1e-4 and d["angle_distortion_mean_deg"] < 1e-2


def test_fit_to_surface_scales_unmirrors_and_orients():
    mesh = plane_mesh(11, 13)
    truth = flatten_tutte(mesh.V, mesh.F, boundary="convex", uv=uv_of(mesh))
    theta = 0.7
    R = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    mirrored = (truth @ R) * [-3.0, 3.0] + [5.0, -2.0]
    out = fit_to_surface(mesh.V, mesh.F, mirrored, uv=uv_of(mesh))
    assert np.allclose(out, truth - truth.mean(axis=0), atol=1e-12)


def test_validation():
    mesh = plane_mesh(5, 6)
    V, F = mesh.V, mesh.F
    with pytest.raises(ValueError, match=r"V: expected an array of shape \(n, 3\), got shape \(30, 2\)"):
        flatten_lscm(V[:, :2], F)
    with pytest.raises(ValueError, match="V: 1 vertices have non-finite coordinates"):
        flatten_lscm(np.where(np.arange(len(V))[:, None] == 3, np.nan, V), F)
    with pytest.raises(ValueError, match="F: expected at least one triangle, got 0"):
        flatten_lscm(V, F[:0])
    with pytest.raises(ValueError, match="F: expected an integer array, got dtype float64"):
        flatten_lscm(V, F.astype(float))
    with pytest.raises(ValueError, match=r"F: vertex indices must lie in \[0, 30\), got min 0 and max 30"):
        flatten_lscm(V, np.vstack([F, [[0, 1, 30]]]))
    with pytest.raises(ValueError, match="V: every vertex must be used by a triangle of F"):
        flatten_lscm(np.vstack([V, [[0, 0, 0]]]), F)
    with pytest.raises(ValueError, match="boundary: expected 'circle' or 'convex', got 'square'"):
        flatten_tutte(V, F, boundary="square")
    with pytest.raises(ValueError, match="weights: expected 'cotan' or 'uniform', got 'mean'"):
        flatten_tutte(V, F, weights="mean")
    with pytest.raises(ValueError, match="iterations: expected an integer >= 1, got 0"):
        flatten_arap(V, F, iterations=0)
    with pytest.raises(ValueError, match=r"uv: expected shape \(30, 2\), got \(29, 2\)"):
        flatten_lscm(V, F, uv=uv_of(mesh)[1:])
    with pytest.raises(ValueError, match=r"ST: expected shape \(30, 2\), got \(30, 3\)"):
        fit_to_surface(V, F, V)
    with pytest.raises(ValueError, match="ST: expected finite coordinates"):
        fit_to_surface(V, F, np.full((30, 2), np.inf))
    with pytest.raises(ValueError, match="ST: the parameterisation has zero total area"):
        fit_to_surface(V, F, np.zeros((30, 2)))
    # a closed surface (tetrahedron) has no boundary loop
    Vt = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    Ft = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    with pytest.raises(ValueError, match="F: the mesh has no boundary loop"):
        flatten_tutte(Vt, Ft)
