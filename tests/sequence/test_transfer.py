"""(s, t) carried from a reference surface to a frame through 3D: closest points, extension, the canvas field."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan import synthetic
from flatscan.sequence import transfer as tr
from flatscan.sequence.register import boundary_vertices, vertex_normals
from flatscan.sequence.transform import RigidST, canvas_centers, frame_to_reference, reference_to_frame


@pytest.fixture(scope="module")
def plane():
    """A 30 x 40 plane of 5 mm pitch in z = 0; its flattening is (x, y) itself."""
    s = synthetic.grid_plane(30, 40, pitch=0.005)
    return s.V, s.F, s.V[:, :2].copy()


def test_closest_points_on_a_plane(plane):
    V, F, ST = plane
    N = vertex_normals(V, F)
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.uniform(0.02, 0.17, 200), rng.uniform(0.02, 0.12, 200), rng.uniform(-0.004, 0.004, 200)])
    NX = np.repeat(N[:1], len(X), 0)
    m = tr.closest_points(X, NX, V, F, max_dist=0.005, boundary=boundary_vertices(F, len(V)))
    assert m.ok.all()
    np.testing.assert_allclose(np.abs(m.distance), np.abs(X[:, 2]), atol=1e-15)
    # the reference's (s, t) at the foot of each point: its (x, y), exactly (barycentric on an affine map)
    np.testing.assert_allclose(tr.transfer_st(m, F, ST), X[:, :2], atol=1e-15)
    # each test refuses: too far, a normal turned away, beyond the reference's edge
    far = tr.closest_points(X + [0, 0, 0.01], NX, V, F, max_dist=0.005)
    turned = tr.closest_points(X, -NX, V, F, max_dist=0.005)
    out = tr.closest_points(X + [0.1, 0.0, 0.0], NX, V, F, max_dist=1.0, boundary=boundary_vertices(F, len(V)))
    assert not far.ok.any() and not turned.ok.any()
    assert not out.ok[X[:, 0] + 0.1 > 0.2].any()
    assert np.isnan(tr.transfer_st(far, F, ST)).all()
    with pytest.raises(ValueError, match="max_dist: expected a positive distance"):
        tr.closest_points(X, NX, V, F, max_dist=0.0)


def test_fit_rigid_st_recovers_a_motion_exactly():
    own = np.random.default_rng(1).uniform(-0.05, 0.05, (30, 2))
    truth = RigidST(23.0, (0.01, -0.02))
    got = tr.fit_rigid_st(own, own @ truth.R.T + truth.shift)
    assert got.angle_deg == pytest.approx(23.0, abs=1e-10)
    np.testing.assert_allclose(got.shift, truth.shift, atol=1e-15)
    with pytest.raises(ValueError, match="at least 3 matched points"):
        tr.fit_rigid_st(own[:2], own[:2])


def test_extend_st_continues_a_rigid_map_exactly(plane):
    """A frame whose own flattening is a rigid motion of the reference's: the half it matches fixes the
    motion, and the other half comes out as the same motion (a zero misfit continues as zero)."""
    V, F, ST = plane
    truth = RigidST(-12.0, (0.003, 0.004))
    own = (ST - truth.shift) @ truth.R  # st_ref = R own + shift
    st = np.where((V[:, 0] < 0.1)[:, None], ST, np.nan)
    full, rigid = tr.extend_st(F, own, st)
    assert rigid.angle_deg == pytest.approx(-12.0, abs=1e-9)
    np.testing.assert_allclose(full, ST, atol=1e-12)


def test_extend_st_is_continuous_where_the_match_ends(plane):
    """A misfit on the matched part (a smooth bend) continues without a jump into the unmatched part."""
    V, F, ST = plane
    bend = np.column_stack([np.zeros(len(V)), 0.002 * np.sin(V[:, 0] / 0.05)])
    st = np.where((V[:, 0] < 0.1)[:, None], ST + bend, np.nan)
    full, _ = tr.extend_st(F, ST, st)
    left, right = np.isclose(V[:, 0], 0.095), np.isclose(V[:, 0], 0.1)  # either side of the match's end
    jump = np.abs(full[right, 1] - full[left, 1]).max()
    assert jump < 1e-4  # 0.1 mm over one 5 mm step; the bend's own slope gives ~0.2 mm per step


def test_residual_on_canvas_round_trips(plane):
    """The canvas field gives back every pixel's own (s, t) (reference_to_frame), and the fixed-point
    inverse (frame_to_reference) every vertex's reference (s, t)."""
    V, F, ST = plane
    truth = RigidST(7.0, (0.002, -0.001))
    own = (ST - truth.shift) @ truth.R + 0.0005 * np.sin(ST / 0.03)  # rigid plus a smooth bend
    bounds, size = (-0.01, -0.01, 0.21, 0.16), (170, 220)  # 1 mm texels
    rigid = tr.fit_rigid_st(own, ST)
    res, cov = tr.residual_on_canvas(F, own, ST, rigid, bounds, size)
    C = canvas_centers(bounds, size)
    got = reference_to_frame(C[cov], rigid, res)
    from scipy.interpolate import LinearNDInterpolator

    own_at = LinearNDInterpolator(ST, own)(C[cov])
    inner = np.isfinite(own_at).all(1)
    assert cov.sum() > 0.95 * 0.195 * 0.145 / 1e-6
    np.testing.assert_allclose(got[inner], own_at[inner], atol=2e-6)  # bilinear on 1 mm texels of a smooth field
    back = frame_to_reference(own, rigid, res)
    err = np.linalg.norm(back - ST, axis=1)
    rim = boundary_vertices(F, len(V))
    assert err[~rim].max() < 2e-6 and err.max() < 1e-4  # on the rim the field is half filled: < 0.1 texel


def test_compose_residuals_of_constant_fields():
    from flatscan.sequence.transform import Residual

    bounds, size = (0.0, 0.0, 0.1, 0.1), (50, 50)
    a = Residual(np.full(size + (2,), 0.001, np.float32), bounds, size)
    b = Residual(np.broadcast_to(np.float32([0.002, -0.003]), size + (2,)).copy(), bounds, size)
    c = tr.compose_residuals(a, b)
    np.testing.assert_allclose(c.d[10:40, 10:40], np.broadcast_to([0.003, -0.002], (30, 30, 2)), atol=1e-7)


def test_closest_points_match_trimesh_on_an_irregular_mesh():
    """A jittered Delaunay sphere cap, points off it on both sides and beyond its rim: the distance and the
    closest point are trimesh's (brute force over every triangle) wherever the closest triangle touches the
    nearest vertex -- all but a few cases (points a fifth of an edge off a sliver), where the one found is
    farther; on a range grid, a query within the match gate of the surface has its closest triangle
    around the nearest vertex."""
    import trimesh.triangles as tt

    cap = synthetic.mesh_sphere_cap(h=0.02)
    V, F = cap.V, cap.F
    rng = np.random.default_rng(3)
    X = V[rng.choice(len(V), 150)] + rng.normal(0, 0.004, (150, 3))
    m = tr.closest_points(X, np.zeros_like(X), V, F, max_dist=1.0, max_angle_deg=180.0)
    foot = np.einsum("nk,nkd->nd", m.bary, V[F[m.triangle]])
    ours = np.linalg.norm(X - foot, axis=1)
    tris = V[F]
    best = np.array([np.linalg.norm(tt.closest_point(tris, np.repeat(x[None], len(F), 0)) - x, axis=1).min()
                     for x in X])
    assert np.all(ours >= best - 1e-12)
    same = np.isclose(ours, best, rtol=0, atol=1e-12)
    print(f"\n{same.sum()} of {len(X)} as trimesh; the others at most {np.max(ours / best) - 1:.2%} farther")
    assert same.mean() > 0.95 and np.all(ours <= 1.5 * best + 1e-9)
    np.testing.assert_allclose(m.bary.sum(1), 1.0, atol=1e-12)
