"""core.geometry on triangles with known areas, normals and orientations."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.core.geometry import (
    check_faces, check_flat, check_mesh, collapsed_triangles, face_areas, face_normals, flipped_triangles,
    signed_areas, surface_area, vertex_areas,
)

# A unit square split into two triangles in the z = 2 plane, and a 3-4-5 right triangle standing up.
V = np.array([[0, 0, 2], [1, 0, 2], [1, 1, 2], [0, 1, 2], [0, 0, 0], [3, 0, 0], [0, 0, 4]], float)
F = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6]])


def test_face_areas_and_normals_of_known_triangles():
    np.testing.assert_allclose(face_areas(V, F), [0.5, 0.5, 6.0])
    N = face_normals(V, F)
    np.testing.assert_allclose(N[:2], [[0, 0, 1], [0, 0, 1]])  # right-hand rule, length 2 * area
    np.testing.assert_allclose(N[2], [0, -12, 0])
    assert surface_area(V, F) == pytest.approx(7.0)


def test_vertex_areas_are_a_third_of_their_triangles():
    w = vertex_areas(V, F)
    np.testing.assert_allclose(w, [1 / 3, 1 / 6, 1 / 3, 1 / 6, 2, 2, 2])
    assert w.sum() == pytest.approx(surface_area(V, F))
    # a vertex in no triangle has no area
    assert vertex_areas(np.vstack([V, [[9, 9, 9]]]), F)[-1] == 0.0


def test_signed_areas_flip_with_the_winding_and_the_mirror():
    ST = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    Fq = F[:2]
    np.testing.assert_allclose(signed_areas(ST, Fq), [0.5, 0.5])
    np.testing.assert_allclose(signed_areas(ST, Fq[:, ::-1]), [-0.5, -0.5])
    np.testing.assert_allclose(signed_areas(ST * [1, -1], Fq), [-0.5, -0.5])


def test_flipped_and_collapsed_rules():
    area = np.array([1.0, 2.0, -1.0, 1e-12, -1e-12, 0.0, np.nan])
    np.testing.assert_array_equal(flipped_triangles(area), [False, False, True, False, False, False, False])
    np.testing.assert_array_equal(collapsed_triangles(area), [False, False, False, True, True, True, False])


def test_checks_name_the_parameter():
    Vc, Fc = check_mesh(V.astype(np.float32), F.astype(np.int32))
    assert Vc.dtype == np.float64 and Fc.dtype == np.int64 and Vc.flags.c_contiguous
    cases = [
        (lambda: check_mesh(V[:, :2], F), r"^V: expected an array of shape \(n, 3\), got shape \(7, 2\)$"),
        (lambda: check_mesh(V * np.nan, F), r"^V: 7 vertices have non-finite coordinates$"),
        (lambda: check_mesh(V, F[:0]), r"^F: expected at least one triangle, got 0$"),
        (lambda: check_mesh(V, F * 1.0), r"^F: expected an integer array, got dtype float64$"),
        (lambda: check_mesh(V, F + 1), r"^F: vertex indices must lie in \[0, 7\), got min 1 and max 7$"),
        (lambda: check_mesh(V, [[0, 0, 1]]), r"^F: 1 triangles repeat a vertex index \(first: triangle 0\)$"),
        (lambda: check_mesh(V, F[:2], unreferenced="error"), r"^V: every vertex must be used by a triangle of F"),
        (lambda: check_mesh(V, F, repeated="maybe"), r"^repeated: expected 'error' or 'allow', got 'maybe'$"),
        (lambda: check_faces(F[:, :2], 7), r"^F: expected an array of shape \(m, 3\), got shape \(3, 2\)$"),
        (lambda: check_flat(np.zeros((3, 3))), r"^ST: expected shape \(n, 2\), got \(3, 3\)$"),
        (lambda: check_flat(np.zeros((3, 2)), 4), r"^ST: expected 4 rows \(one per vertex\), got 3$"),
        (lambda: check_flat(np.full((3, 2), np.inf), finite=True), r"^ST: expected finite coordinates$"),
    ]
    for call, message in cases:
        with pytest.raises(ValueError, match=message):
            call()
    assert check_mesh(V, [[0, 0, 1]], repeated="allow")[1].shape == (1, 3)


def test_signed_areas_are_the_numpy_formula_bit_for_bit():
    # the compiled pass against the numpy formula it replaced, on a random mesh with degenerate rows
    from flatscan.core.geometry import signed_areas

    rng = np.random.default_rng(5)
    ST = rng.normal(size=(500, 2)) * 10.0 ** rng.integers(-6, 3, (500, 1))
    F = rng.integers(0, 500, (4000, 3))
    F[:50, 1] = F[:50, 0]  # repeated vertices: zero area
    a, b, c = ST[F[:, 0]], ST[F[:, 1]], ST[F[:, 2]]
    e1, e2 = b - a, c - a
    want = 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    np.testing.assert_array_equal(signed_areas(ST, F), want)
    np.testing.assert_array_equal(signed_areas(ST[:, ::-1], F), -want)  # strided input
    assert signed_areas(ST, np.zeros((0, 3), np.int64)).shape == (0,)


def test_folded_triangles_are_the_flipped_and_the_collapsed_ones():
    from flatscan.core.geometry import collapsed_triangles, flipped_triangles, folded_triangles, signed_areas

    ST = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [2.0, 0.0], [3.0, 0.0]])
    F = np.array([[0, 1, 2], [1, 3, 2], [0, 2, 1], [1, 4, 5], [1, 3, 4]])  # ok, ok, flipped, collapsed, flipped
    area = signed_areas(ST, F)
    want = np.flatnonzero(flipped_triangles(area) | collapsed_triangles(area))
    np.testing.assert_array_equal(folded_triangles(ST, F), want)
    np.testing.assert_array_equal(want, [2, 3, 4])
