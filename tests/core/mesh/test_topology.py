"""Tests of flatscan.core.mesh.topology: the one edge table and what is read from it, on meshes with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.core.mesh import triangulate_grid
from flatscan.core.mesh.topology import (boundary_edges, boundary_loop_lengths, boundary_loops, boundary_pieces, edges,
                                         grid_edge_map, is_non_orientable)
from tests.outputs.test_quality import annulus, band, grid_plane

TETRAHEDRON = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]])


def _edges_reference(F, n):
    """The undirected edges by Python dicts: {(lo, hi): [half-edge, ...]} in half-edge order."""
    out = {}
    for f, tri in enumerate(F.tolist()):
        for k in range(3):
            a, b = tri[k], tri[(k + 1) % 3]
            out.setdefault((min(a, b), max(a, b)), []).append(3 * f + k)
    return out


@pytest.mark.parametrize("case", ["random", "fan", "tetrahedron"])
def test_the_edge_table_matches_a_reference_count(case):
    rng = np.random.default_rng(3)
    if case == "random":  # repeated, inconsistent and non-manifold edges of every kind
        n, F = 40, rng.integers(0, 40, size=(400, 3))
    elif case == "fan":  # a hub vertex with 100 triangles: a bucket sorted by mergesort, not insertion
        n = 102
        F = np.array([[0, k, k + 1] for k in range(1, 101)] + [[1, 101, 2]])
    else:
        n, F = 4, TETRAHEDRON
    t = edges(F, n)
    ref = _edges_reference(F, n)
    keys = sorted(ref)
    assert t.E.tolist() == [list(k) for k in keys] and t.n == n
    assert t.count.tolist() == [len(ref[k]) for k in keys]
    emap = np.empty(3 * len(F), np.int64)
    for u, k in enumerate(keys):
        emap[ref[k]] = u
    np.testing.assert_array_equal(t.EMAP, emap)
    assert t.pairs.tolist() == [ref[k] for k in keys if len(ref[k]) == 2]
    if case == "tetrahedron":  # closed: 6 edges of 2 triangles, chi = 4 - 6 + 4 = 2
        assert len(t.E) == 6 and (t.count == 2).all()
        assert boundary_edges(F).shape == (0, 2) and boundary_loops(F) == [] and boundary_pieces(F) == 0


def test_boundary_of_a_grid_is_one_counter_clockwise_loop_of_its_perimeter():
    V, F = grid_plane(12, 0.01)
    be = boundary_edges(F)
    assert len(be) == 4 * 11
    loops = boundary_loops(F)
    assert len(loops) == 1 and len(loops[0]) == 4 * 11
    P = V[loops[0], :2]
    area = 0.5 * np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1])
    assert area == pytest.approx(0.11 ** 2)  # positive: counter-clockwise, the whole square
    assert boundary_loop_lengths(V, F)[0] == pytest.approx(4 * 11 * 0.01) and boundary_pieces(F) == 1


def test_boundary_loops_of_an_annulus_are_its_two_polygons():
    V, F = annulus(0.3, 1.0, n=48)
    polygon = lambda r: 48 * 2 * r * np.sin(np.pi / 48)  # noqa: E731
    np.testing.assert_allclose(boundary_loop_lengths(V, F), [polygon(1.0), polygon(0.3)], rtol=1e-12)
    loops = boundary_loops(F)  # 48 vertices each: the tie goes to the lowest first vertex, the inner ring's
    assert [len(lp) for lp in loops] == [48, 48] and boundary_pieces(F) == 2
    np.testing.assert_allclose([np.linalg.norm(V[lp], axis=1) for lp in loops], [[0.3] * 48, [1.0] * 48])


def test_a_bow_tie_boundary_is_walked_through_its_pinch_once_per_side_and_is_one_piece():
    # two triangles sharing vertex 0 only: every boundary half-edge once, vertex 0 twice
    F = np.array([[0, 1, 2], [0, 3, 4]])
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], float)
    (loop,) = boundary_loops(F)
    assert sorted(loop.tolist()) == [0, 0, 1, 2, 3, 4]
    assert boundary_pieces(F) == 1
    assert boundary_loop_lengths(V, F) == pytest.approx([4 + 2 * np.sqrt(2)])


def test_orientability():
    assert is_non_orientable(band(24, twist=True)[1])
    assert not is_non_orientable(band(24)[1])
    V, F = grid_plane()
    G = F.copy()
    G[::3] = G[::3, [0, 2, 1]]  # orientable, but wound inconsistently: not a Moebius strip
    assert not is_non_orientable(F) and not is_non_orientable(G)


def test_the_grid_edge_map_groups_half_edges_as_the_table_does():
    rng = np.random.default_rng(5)
    H, W = 30, 40
    r, c = np.mgrid[0:H, 0:W]
    P = np.stack([c * 1e-3, r * 1e-3, 0.5 + 1e-3 * np.sin(c / 5.0)], -1)
    mask = rng.random((H, W)) > 0.15  # holes, diagonal contacts and pinches
    g = triangulate_grid(P, mask, keep="all")
    ids = grid_edge_map(g.F, g.vertex_pixel, W)
    t = edges(g.F, g.n_vertices)
    assert ids.min() >= 0 and ids.max() < 4 * g.n_vertices
    # the same partition of the half-edges: one grid id per table edge and back
    pairs = np.unique(np.stack([ids, t.EMAP.astype(np.int64)], 1), axis=0)
    assert len(pairs) == len(np.unique(ids)) == len(t.E)


def test_bad_input_is_named():
    with pytest.raises(ValueError, match=r"^F: expected an array of shape \(m, 3\), got shape \(4,\)$"):
        edges(np.arange(4))
    with pytest.raises(ValueError, match="^F: expected an integer array, got dtype float64$"):
        edges(TETRAHEDRON * 1.0)
    with pytest.raises(ValueError, match=r"^F: vertex indices must lie in \[0, 3\), got min 0 and max 3$"):
        edges(TETRAHEDRON, 3)
    with pytest.raises(ValueError, match="^n: expected a non-negative integer, got -1$"):
        edges(TETRAHEDRON, -1)
