"""core.mesh.winding: reversed triangles of an orientable mesh flipped back; a Moebius strip left alone."""

from __future__ import annotations

import numpy as np

from flatscan.core.mesh import clean_mesh
from flatscan.core.mesh.winding import orient_consistently
from tests.sources.mesh.planes import plane_grid, triangles


def _plane_every_third_reversed(rows=20, cols=20):
    V, quads, _ = plane_grid(rows, cols)
    F = np.array(triangles(quads))
    rev = np.arange(len(F)) % 3 == 0
    Fr = F.copy()
    Fr[rev] = Fr[rev][:, [0, 2, 1]]
    return V, F, Fr, rev


def test_every_third_triangle_reversed_is_flipped_back():
    V, F, Fr, rev = _plane_every_third_reversed()
    out, flipped, ok = orient_consistently(Fr, len(V))
    assert ok and flipped.sum() == rev.sum() and (flipped == rev).all()
    np.testing.assert_array_equal(out, F)  # the majority's winding: the file's own


def test_the_clean_up_counts_then_repairs():
    V, F, Fr, rev = _plane_every_third_reversed()
    c = clean_mesh(V, Fr)
    assert c.report.inconsistent_edges > 0 and c.report.reoriented_triangles == int(rev.sum())
    assert f"{int(rev.sum())} reversed triangles flipped to one consistent winding" in c.report.messages
    np.testing.assert_array_equal(c.F, F)
    assert (c.flipped == rev).all()


def test_a_consistent_mesh_is_returned_as_it_is():
    V, F, _, _ = _plane_every_third_reversed()
    out, flipped, ok = orient_consistently(F, len(V))
    assert ok and out is F and not flipped.any()


def test_a_moebius_strip_is_not_orientable_and_left_alone():
    k = 12
    t = np.linspace(0, 2 * np.pi, k, endpoint=False)
    ring = lambda s: np.stack([(1 + s * np.cos(t / 2)) * np.cos(t), (1 + s * np.cos(t / 2)) * np.sin(t),
                               s * np.sin(t / 2)], axis=1)
    V = np.vstack([ring(-0.3), ring(0.3)])
    F = []
    for i in range(k):
        j = (i + 1) % k
        a, b, c, d = i, j, k + j, k + i
        if j == 0:  # the half twist: the strip's two edges swap
            c, d = j, k + i
            b = k + j
        F += [[a, b, c], [a, c, d]]
    F = np.array(F)
    out, flipped, ok = orient_consistently(F, len(V))
    assert not ok and out is F and not flipped.any()
