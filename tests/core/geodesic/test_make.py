"""make_solver: fast marching and Dijkstra behind the same interface."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.core.geodesic import DijkstraSolver, GeodesicSolver, dijkstra_distances, make_solver
from flatscan.core.mesh import triangulate_grid


def plane(N=12, pitch=0.01):
    r, c = np.mgrid[0:N, 0:N].astype(float) * pitch
    return triangulate_grid(np.stack([c, r, np.zeros_like(r)], -1), np.ones((N, N), bool))


@pytest.mark.parametrize("method, cls", [("fmm", GeodesicSolver), ("dijkstra", DijkstraSolver)])
def test_both_methods_answer_the_same_calls(method, cls):
    m = plane()
    s = make_solver(method, m.V, m.F)
    assert isinstance(s, cls) and s.n_vertices == m.n_vertices and s.n_triangles == m.n_triangles
    D = s.distances([0, 5])
    assert D.shape == (2, m.n_vertices) and D[0, 0] == 0.0 and D[1, 5] == 0.0
    # along the first grid row both are exact: distance = pitch * column (fast marching up to the
    # float32 rounding of its stored stencil geometry, 2**-24 relative)
    np.testing.assert_allclose(D[0, :12], 0.01 * np.arange(12), rtol=1e-7 if method == "fmm" else 1e-12)
    assert s.distances(3).shape == (1, m.n_vertices)  # a scalar is one source
    # off the grid directions: fast marching is exact on a plane, Dijkstra's edge paths are longer
    far = m.pixel_vertex[11, 5]
    straight = 0.01 * np.hypot(11, 5)
    if method == "fmm":
        assert D[0, far] == pytest.approx(straight, rel=1e-7)
    else:
        np.testing.assert_array_equal(D, dijkstra_distances(m.V, m.F, [0, 5]))
        assert D[0, far] > 1.01 * straight


@pytest.mark.parametrize("method", ["fmm", "dijkstra"])
def test_unreachable_vertices_raise_or_give_inf(method):
    m = plane(6)
    V = np.vstack([m.V, [[5.0, 5.0, 5.0]]])  # a vertex in no triangle
    s = make_solver(method, V, m.F)
    with pytest.raises(ValueError, match=r"^1 of 37 vertices are unreachable from 1 of 1 sources"):
        s.distances([0])
    assert np.isinf(s.distances([0], allow_unreachable=True)[0, -1])


def test_make_solver_validates():
    m = plane(4)
    with pytest.raises(ValueError, match=r"^method: expected one of 'fmm', 'dijkstra', got 'astar'$"):
        make_solver("astar", m.V, m.F)
    with pytest.raises(ValueError, match=r"^sources: vertex indices must lie in \[0, 16\), got min 0 and max 16$"):
        make_solver("dijkstra", m.V, m.F).distances([0, 16])


@pytest.mark.parametrize("method", ["fmm", "dijkstra"])
def test_distances_in_chunks_are_the_one_call_distances(method):
    from flatscan.core.geodesic import distances_in_chunks

    m = plane(N=10)
    solver = make_solver(method, m.V, m.F)
    src = np.arange(0, 100, 7)
    seen = []
    D = distances_in_chunks(solver, src, lambda n, total: seen.append((n, total)), chunk=4)
    np.testing.assert_array_equal(D, solver.distances(src))
    assert seen == [(4, 15), (8, 15), (12, 15), (15, 15)]
    np.testing.assert_array_equal(distances_in_chunks(solver, src), D)  # no callback: one call
