"""core.mesh.polygons: n-gons into triangles with no zero-area or overlapping triangle, every corner used."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.core.geometry import face_areas
from flatscan.core.mesh.polygons import triangulate_polygons
from tests.sources.mesh.planes import plane_with_octagon


def _signed_z(V, F):
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return 0.5 * np.cross(b - a, c - a)[:, 2]


def _triangles(V, polys):
    C, polygon, redone = triangulate_polygons(V, polys)
    flat = np.concatenate([np.asarray(p) for p in polys])
    return flat[C], polygon, redone


def test_an_octagon_with_collinear_corners_gets_six_proper_triangles():
    V, polys, centre, _ = plane_with_octagon()
    F, polygon, redone = _triangles(V, polys)
    assert redone == 1
    octo = F[polygon == len(polys) - 1]
    assert len(octo) == 6 and set(octo.ravel()) == set(polys[-1])  # every corner used, k - 2 triangles
    assert (_signed_z(V, octo) > 0).all()  # the polygon's (counter-clockwise) winding, none degenerate
    assert np.isclose(_signed_z(V, octo).sum(), 0.02 ** 2)  # the 2 x 2 block of 1 cm quads, covered once
    assert np.isclose(face_areas(V, F).sum(), 0.08 ** 2)


def test_convex_polygons_keep_their_fan():
    V, polys, _, _ = plane_with_octagon()
    F, polygon, redone = _triangles(V, polys[:-1])
    assert redone == 0
    np.testing.assert_array_equal(F[0], [polys[0][0], polys[0][1], polys[0][2]])


@pytest.mark.parametrize("shift", range(6))
def test_a_concave_polygon_is_not_fanned_into_overlaps(shift):
    L = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float)  # an L, area 3
    order = list(np.roll(np.arange(6), shift))
    V = np.c_[L, np.zeros(6)]
    F, _, _ = _triangles(V, [order])
    assert len(F) == 4 and (_signed_z(V, F) > 0).all() and np.isclose(_signed_z(V, F).sum(), 3.0)


def test_a_tilted_polygon_is_projected_to_its_plane_and_keeps_its_winding():
    V, polys, _, _ = plane_with_octagon()
    R = np.array([[1, 0, 0], [0, np.cos(1.1), -np.sin(1.1)], [0, np.sin(1.1), np.cos(1.1)]])
    Vr = V @ R.T + [0.3, -2.0, 5.0]
    F, polygon, redone = _triangles(Vr, polys)
    n = R @ [0, 0, 1]
    a, b, c = (Vr[F[polygon == len(polys) - 1][:, k]] for k in range(3))
    assert redone == 1 and (np.cross(b - a, c - a) @ n > 1e-8).all()


def test_a_polygon_on_a_line_keeps_its_fan():
    V = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]], float)
    F, _, redone = _triangles(V, [[0, 1, 2, 3]])
    assert redone == 0 and len(F) == 2
