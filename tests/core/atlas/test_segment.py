"""segment_charts: creases are seams, every chart a disk, the curvature budget bounds what a chart holds."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.core.atlas.segment import chart_euler, segment_charts, split_chart, vertex_defects
from flatscan.core.atlas.graph import face_graph
from tests.core.atlas import shapes


def test_a_cube_is_cut_along_its_twelve_edges_into_its_six_faces():
    V, F = shapes.cube()
    label = segment_charts(V, F)
    assert label.max() + 1 == 6
    normals = face_graph(V, F).normal
    for c in range(6):
        n = normals[label == c]
        assert np.allclose(n, n[0])  # one face of the cube each
    assert np.all(chart_euler(F, label, len(V)) == 1)


def test_angle_defects_of_a_closed_surface_sum_to_its_total_curvature():
    V, F = shapes.sphere()
    assert vertex_defects(V, F).sum() == pytest.approx(4 * np.pi, rel=1e-9)  # Gauss-Bonnet, all positive
    V, F = shapes.torus()
    d = vertex_defects(V, F, signed=True)
    assert d.sum() == pytest.approx(0.0, abs=1e-9) and d.min() < 0 < d.max()  # genus 1: saddles inside
    assert vertex_defects(V, F).sum() > 1.0
    V, F = shapes.cube()
    d = vertex_defects(V, F)
    assert np.sort(d)[-8:] == pytest.approx(np.full(8, np.pi / 2))  # the corners
    assert d[np.argsort(d)[:-8]] == pytest.approx(0, abs=1e-12)


@pytest.mark.parametrize("budget", [1.0, 4.0])
def test_sphere_charts_are_disks_each_within_the_curvature_budget(budget):
    V, F = shapes.sphere()
    label = segment_charts(V, F, max_curvature=budget)
    assert np.all(chart_euler(F, label, len(V)) == 1)
    d = vertex_defects(V, F, signed=True)
    k = label.max() + 1
    assert k >= 2  # a closed surface is never one disk
    for c in range(k):  # curvature at the vertices all of whose triangles are in the chart
        inner = np.ones(len(V), bool)
        np.logical_and.at(inner, F.ravel(), np.repeat(label == c, 3))
        assert abs(d[inner].sum()) <= budget + 1e-9


def test_the_torus_genus_one_is_cut_into_disks():
    V, F = shapes.torus()
    assert shapes.euler(V, F) == 0
    label = segment_charts(V, F)
    assert label.max() + 1 >= 2
    assert np.all(chart_euler(F, label, len(V)) == 1)
    assert np.array_equal(np.unique(label), np.arange(label.max() + 1))


def test_split_chart_makes_two_connected_halves():
    V, F = shapes.sphere(2)
    g = face_graph(V, F)
    faces = np.arange(len(F))
    half = split_chart(g, faces)
    assert set(np.unique(half)) == {0, 1}
    assert 0.3 < half.mean() < 0.7


@pytest.mark.parametrize("kw, msg", [({"max_curvature": -1.0}, "max_curvature"), ({"sharp_angle": 0.0}, "sharp_angle"),
                                     ({"faces_per_seed": 0}, "faces_per_seed")])
def test_bad_options_are_refused_naming_them(kw, msg):
    V, F = shapes.cube(1)
    with pytest.raises(ValueError, match=msg):
        segment_charts(V, F, **kw)


def test_a_triangle_a_crease_cut_off_joins_its_neighbour_but_a_cube_face_does_not():
    n, h = 4, 0.25
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    V = np.stack([i.ravel() * h, j.ravel() * h, np.zeros(i.size)], axis=1)
    q = (i[:-1, :-1] * (n + 1) + j[:-1, :-1]).ravel()
    F = np.concatenate([np.stack([q, q + n + 1, q + n + 2], 1), np.stack([q, q + n + 2, q + 1], 1)])
    corner = n * (n + 1)  # vertex (n, 0): only the triangle [q, q + n + 1, q + n + 2] of the last square has it
    assert np.sum(np.any(F == corner, axis=1)) == 1
    V[corner] = [V[corner - n - 1, 0], 0.0, h]  # folded up by 90 degrees along the triangle's inner edge
    assert face_graph(V, F).bend.max() == pytest.approx(np.pi / 2)
    assert segment_charts(V, F).max() == 0  # one chart: the flap joined
    V, F = shapes.cube(1)  # eight triangles a face: never merged across the cube's edges
    assert segment_charts(V, F).max() + 1 == 6


def test_the_typical_length_is_the_area_weighted_median_of_the_longest_edges():
    from flatscan.core.atlas.segment import _typical_length

    # a 10 x 10 grid of unit squares, each cut into two right triangles: the longest interior edge is the
    # diagonal, sqrt(2), except along the border where a triangle's legs are its only interior edges
    x, y = np.meshgrid(np.arange(11.0), np.arange(11.0), indexing="ij")
    V = np.stack([x.ravel(), y.ravel(), np.zeros(121)], 1)
    i = np.arange(11 * 11).reshape(11, 11)
    a, b, c, d = i[:-1, :-1].ravel(), i[1:, :-1].ravel(), i[1:, 1:].ravel(), i[:-1, 1:].ravel()
    F = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    g = face_graph(V, F)
    assert _typical_length(g, np.arange(len(F))) == pytest.approx(np.sqrt(2.0))


def test_a_capsules_long_side_triangles_are_not_cut_into_strips():
    import trimesh

    from flatscan.core import Surface
    from flatscan.core.atlas.build import build_atlas

    m = trimesh.creation.capsule(height=1.5, radius=0.5, count=[48, 48])
    V, F = np.asarray(m.vertices), np.asarray(m.faces)[:, [0, 2, 1]]
    side = np.abs(V[F][:, :, 2]).max(axis=1) <= 0.75 + 1e-9  # the 96 triangles 1.5 m long, 0.065 m wide
    assert side.sum() == 96
    at = build_atlas(Surface("capsule", V, F))
    # seeds spaced by the triangle count alone (a fifth of a side triangle's length apart) grew regions
    # that took the side's triangles one by one into the caps' charts: 5 charts of fans of spikes, 39 % of
    # their rectangle; seeds half a typical (side) triangle apart: the side in a few wide pieces
    assert at.n_charts <= 6 and at.utilization > 0.6
