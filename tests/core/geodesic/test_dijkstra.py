"""Tests of the edge-graph Dijkstra baseline."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.core.geodesic import GeodesicSolver, dijkstra_distances
from flatscan.core.mesh import triangulate_grid


def plane(H=15, W=20, h=0.02):
    v, u = np.mgrid[0:H, 0:W].astype(float)
    P = np.stack([h * u, h * v, np.zeros_like(u)], -1)
    m = triangulate_grid(P, np.ones((H, W), bool), jump_factor=np.inf)
    return m.V, m.F, m.pixel_vertex


def test_dijkstra_is_exact_along_grid_axes_and_never_below_fmm():
    V, F, pv = plane()
    src = np.array([pv[7, 9], pv[0, 0]])
    Dd = dijkstra_distances(V, F, src)
    D = GeodesicSolver(V, F).distances(src)
    assert Dd.shape == D.shape == (2, V.shape[0])
    # along the row and the column of the source the edge path is straight
    np.testing.assert_allclose(Dd[0, pv[7]], 0.02 * np.abs(np.arange(20) - 9), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(Dd[0, pv[:, 9]], 0.02 * np.abs(np.arange(15) - 7), rtol=1e-12, atol=1e-15)
    # edge paths are never shorter than the (here exact) fast-marching distance
    assert (Dd >= D - 1e-12).all()
    # ... and off the axes and diagonals they are longer (metrication)
    assert Dd[0, pv[9, 10]] == pytest.approx(0.02 * (1 + np.sqrt(2)))
    assert D[0, pv[9, 10]] == pytest.approx(0.02 * np.sqrt(5))


def test_dijkstra_unreachable_and_validation():
    V, F, _ = plane(3, 3)
    V = np.vstack([V, [[1.0, 1.0, 1.0]]])
    D = dijkstra_distances(V, F, [0], allow_unreachable=True)
    assert np.isinf(D[0, 9]) and np.isfinite(D[0, :9]).all()
    with pytest.raises(ValueError, match=r"^1 of 10 vertices are unreachable from 1 of 1 sources"):
        dijkstra_distances(V, F, [0])
    with pytest.raises(ValueError, match=r"^sources: vertex indices must lie in \[0, 10\), got min 0 and max 10$"):
        dijkstra_distances(V, F, [0, 10])
