"""The boundary barrier: a free boundary kept from running over itself, a curled start uncurled locally."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import Delaunay

from flatscan.core.geometry import folded_triangles
from flatscan.core.mesh.topology import boundary_edges
from flatscan.core.refine import refine_injective
from flatscan.core.refine.boundary import BoundaryBarrier, crossing_edges, separate_boundary
from flatscan.core.refine.overlap import boundary_overlaps


def strip(nu=40, nv=3, h=0.01):
    """A flat strip of ``nu x nv`` vertices ``h`` apart (x/y/z metres, z = 0), counter-clockwise triangles."""
    u, v = np.meshgrid(np.arange(nu) * h, np.arange(nv) * h, indexing="ij")
    V = np.stack([u.ravel(), v.ravel(), np.zeros(u.size)], axis=1)
    idx = np.arange(nu * nv).reshape(nu, nv)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return V, np.r_[np.c_[a, b, c], np.c_[a, c, d]].astype(np.int64)


def curled(V, u0, r=0.01):
    """The strip's map with its end past ``x = u0`` wound around a circle of radius ``r`` above its top edge.

    Orientation-preserving (every triangle keeps a positive area), and past one turn the wound end runs
    over the strip: fold-free, not injective.
    """
    w = V[:, 1].max()
    X = V[:, :2].copy()
    far = V[:, 0] > u0
    rm = r + 0.5 * w
    theta = (V[far, 0] - u0) / rm
    rad = r + w - V[far, 1]
    X[far] = np.c_[u0 + rad * np.sin(theta), w + r - rad * np.cos(theta)]
    return X


def plane_data(V, step=7):
    """Landmarks every ``step`` vertices and their exact (planar) distances to all vertices."""
    lv = np.arange(0, len(V), step)
    D = np.linalg.norm(V[lv][:, None, :2] - V[None, :, :2], axis=2)
    return D, lv


def test_a_pair_term_is_the_smith_schaefer_barrier():
    # a vertex at distance d above the middle of another triangle's edge: lam (eps / d - 1)^2, eps half the
    # shortest of the edge (1) and the vertex's own boundary edges (hypot(0.1, 0.2))
    F = np.array([[0, 2, 1], [3, 4, 5]])
    X0 = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, -0.5], [0.5, 0.3], [0.6, 0.5], [0.4, 0.5]])
    bar = BoundaryBarrier(F, X0, 2.0, fraction=0.5)
    eps = 0.5 * np.hypot(0.1, 0.2)
    X = X0.copy()
    X[3, 1] = 0.05
    assert bar.energy(X) == pytest.approx(2.0 * (eps / 0.05 - 1.0) ** 2)
    X[3, 1] = eps * 1.01
    assert bar.energy(X) == 0.0  # out of reach
    X[3, 1] = 0.0
    assert bar.energy(X) == np.inf  # contact


def test_the_barrier_gradient_matches_finite_differences():
    V, F = strip(12, 3)
    X = curled(V, 0.06, r=0.004)
    bar = BoundaryBarrier(F, V[:, :2], 1e-3, fraction=1.5)  # a wide reach: many pairs active
    assert len(bar.near_pairs(X)) > 0
    G = np.zeros_like(X)
    e = bar.energy(X, G)
    assert np.isfinite(e) and e > 0
    rng = np.random.default_rng(0)
    P = rng.standard_normal(X.shape)
    step = 1e-7
    numeric = (bar.energy(X + step * P) - bar.energy(X - step * P)) / (2 * step)
    assert numeric == pytest.approx(float((G * P).sum()), rel=1e-4)


def test_the_step_bound_stops_where_a_vertex_reaches_an_edge():
    F = np.array([[0, 2, 1], [3, 5, 4]])
    X = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, -0.5], [0.5, 2.0], [0.4, 3.0], [0.6, 3.0]])
    bar = BoundaryBarrier(F, X, 1.0)
    D = np.zeros_like(X)
    D[3] = [0.0, -4.0]  # reaches the edge (0, 1) at t = 0.5
    assert bar.max_step(X, D, 1.0) == pytest.approx(0.5)
    D[[0, 1]] = [0.0, 4.0]  # the edge comes to meet it: t = 0.25
    assert bar.max_step(X, D, 1.0) == pytest.approx(0.25)
    D[:] = 0.0
    D[3] = [5.0, 0.0]  # sideways: never
    assert bar.max_step(X, D, 1.0) == 1.0
    D[3] = [0.0, -4.0]
    D[3, 0] = 2.0  # passes beside the edge's end (x = 1.5 at y = 0): no contact
    assert bar.max_step(X, D, 1.0) == 1.0


def test_a_curled_strip_is_uncurled_locally():
    V, F = strip()
    X = curled(V, 0.24)  # 0.15 m wound on a mean radius of 0.02 m: 1.19 turns
    assert len(folded_triangles(X, F)) == 0 and boundary_overlaps(X, F) > 0
    Y, before, after = separate_boundary(V, F, X)
    assert before == boundary_overlaps(X, F) and after == 0 == boundary_overlaps(Y, F)
    assert len(folded_triangles(Y, F)) == 0
    moved = np.abs(Y - X).max(axis=1) > 0
    assert moved.any() and V[moved, 0].min() > 0.05  # the strip's start, far from the curl, is where it was
    E = boundary_edges(F)
    assert len(crossing_edges(Y, E)) == 0


def test_the_refinement_of_a_curled_strip_ends_injective_at_the_plane():
    V, F = strip()
    X = curled(V, 0.24)  # 0.15 m wound on a mean radius of 0.02 m: 1.19 turns
    D, lv = plane_data(V)
    assert refine_injective(V, F, X, D, lv).boundary_overlaps > 0  # the guard alone keeps the curl
    r = refine_injective(V, F, X, D, lv, boundary="barrier")
    assert r.fold_free and r.converged and r.boundary_overlaps == 0 == boundary_overlaps(r.ST, F)
    assert len(folded_triangles(r.ST, F)) == 0
    assert r.stress_final < 1e-3  # back at the strip's exact map (its Stress-1 0)


@pytest.mark.parametrize("seed", [0, 1])
def test_an_irregular_plane_stays_at_its_exact_map(seed):
    # random points with slivers on the hull: the barrier is out of reach everywhere, the map does not move
    rng = np.random.default_rng(seed)
    P = rng.uniform(0.0, 0.1, (800, 2))
    F = Delaunay(P).simplices.astype(np.int64)
    a, b, c = P[F[:, 0]], P[F[:, 1]], P[F[:, 2]]
    neg = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0] < 0
    F[neg] = F[neg][:, [0, 2, 1]]
    V = np.c_[P, np.zeros(len(P))]
    assert BoundaryBarrier(F, P, 1.0).energy(P) == 0.0
    D, lv = plane_data(V, 13)
    r = refine_injective(V, F, P.copy(), D, lv, outlier_area=None, boundary="barrier")
    assert r.fold_free and r.boundary_overlaps == 0
    assert np.abs(r.ST - P).max() < 1e-6 * 0.1
    # the barrier's Newton run itself (what a start that crossed gets) leaves the exact map where it is
    from flatscan.core.refine._newton import Hessian, newton
    from flatscan.core.refine._solver import Energy
    from flatscan.core.refine.boundary import BarrierEnergy
    from flatscan.core.refine.injective import rest_frames

    R, A = rest_frames(V, F)
    energy = Energy(F, R, A / A.sum(), lv, D, 1.0 / float(np.sum(D * D)), 0.4, "sander")
    energy.area_scale = 1.0 / A.sum()
    bar = BoundaryBarrier(F, P, 0.4 / len(F))
    Y, *_ = newton(P.copy(), BarrierEnergy(energy, bar), F, 20, 1e-9,
                   hessian=Hessian(F, len(P), extra=bar.pattern_triangles()))
    assert np.abs(Y - P).max() < 1e-6 * 0.1


def test_boundary_is_validated():
    V, F = strip(5, 3)
    D, lv = plane_data(V, 4)
    with pytest.raises(ValueError, match="boundary: expected 'guard' or 'barrier', got 'scaffold'"):
        refine_injective(V, F, V[:, :2].copy(), D, lv, boundary="scaffold")
