"""smooth_charts: a strip one triangle wide goes back to its neighbour, creases stay seams, charts stay disks."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.core.atlas.graph import face_graph
from flatscan.core.atlas.segment import chart_euler, segment_charts
from flatscan.core.atlas.smooth import smooth_charts
from tests.core.atlas import shapes


def _grid(n: int = 8, h: float = 0.1):
    """An n x n grid of squares of side h in the plane z = 0, each cut into two triangles; the label of each
    triangle by the column of its square."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    V = np.stack([i.ravel() * h, j.ravel() * h, np.zeros(i.size)], axis=1)
    q = (i[:-1, :-1] * (n + 1) + j[:-1, :-1]).ravel()
    F = np.concatenate([np.stack([q, q + n + 1, q + n + 2], 1), np.stack([q, q + n + 2, q + 1], 1)])
    column = np.r_[i[:-1, :-1].ravel(), i[:-1, :-1].ravel()]
    row = np.r_[j[:-1, :-1].ravel(), j[:-1, :-1].ravel()]
    return V, F, column, row


def _seam(g, label) -> float:
    return float(g.length[label[g.f1] != label[g.f2]].sum())


def _ragged(n, column, row):
    straight = (column >= n // 2).astype(np.int64)
    ragged = straight.copy()
    ragged[(row == 3) & (column >= n // 2) & (column < n // 2 + 3)] = 0  # chart 0 reaches three squares into 1
    return straight, ragged


def test_a_strip_one_square_wide_goes_back_and_the_seam_gets_short():
    n, h = 8, 0.1
    V, F, column, row = _grid(n, h)
    g = face_graph(V, F)
    straight, ragged = _ragged(n, column, row)
    assert _seam(g, ragged) == pytest.approx(n * h + 6 * h)
    out = smooth_charts(g, ragged, sharp_angle=np.radians(60))
    assert np.all(out[column > n // 2] == 1)  # the strip is gone ...
    assert _seam(g, out) < n * h + 2 * h  # ... but for a corner the greedy moves cannot undo (two squares' worth)
    assert np.all(chart_euler(F, out, len(V)) == 1)
    assert np.array_equal(smooth_charts(g, straight, sharp_angle=np.radians(60)), straight)  # nothing shorter


def test_a_crease_stays_a_seam_and_the_folded_strip_goes_back_exactly():
    n, h = 8, 0.1
    V, F, column, row = _grid(n, h)
    right = V[:, 0] > n // 2 * h + 1e-9
    V[right, 2] = V[right, 0] - n // 2 * h  # folded up by 90 degrees along x = n/2 * h
    V[right, 0] = n // 2 * h
    g = face_graph(V, F)
    straight, ragged = _ragged(n, column, row)
    out = smooth_charts(g, ragged, sharp_angle=np.radians(60))
    assert np.array_equal(out, straight)  # no triangle joined a chart across the fold
    assert _seam(g, out) == pytest.approx(n * h)
    loose = smooth_charts(g, ragged, sharp_angle=np.pi)  # the fold no crease: the flat grid's corner is left
    assert not np.array_equal(loose, straight) and _seam(g, loose) < n * h + 2 * h


def test_a_cube_keeps_its_six_faces():
    V, F = shapes.cube()
    g = face_graph(V, F)
    label = segment_charts(V, F)
    assert np.array_equal(smooth_charts(g, label, sharp_angle=np.radians(60)), label)


def test_every_chart_stays_a_disk_on_a_torus_and_a_jittered_sphere():
    rng = np.random.default_rng(3)
    for V, F in (shapes.torus(), shapes.sphere()):
        V = V + rng.normal(scale=0.01, size=V.shape)
        g = face_graph(V, F)
        label = segment_charts(V, F, max_curvature=1.0)
        out = smooth_charts(g, label, sharp_angle=np.pi)  # no crease at all: moves segment_charts refused
        assert np.all(chart_euler(F, out, len(V)) == 1)
        assert _seam(g, out) <= _seam(g, label) + 1e-12


def test_a_one_triangle_chart_is_absorbed_only_when_allowed_and_outside_triangles_stay():
    n = 6
    V, F, column, row = _grid(n)
    g = face_graph(V, F)
    label = (column >= n // 2).astype(np.int64)
    lone = np.flatnonzero((column == n // 2) & (row == 2))[1]  # the triangle of the square with an edge on the seam
    label[lone] = 2
    assert smooth_charts(g, label, sharp_angle=np.pi).max() == 1  # absorbed
    kept = smooth_charts(g, label, sharp_angle=np.pi, absorb=False)
    assert kept.max() == 2 and kept[lone] == 2
    outside = label.copy()
    outside[column == 0] = -1  # not a chart here: never moved, never moved to
    out = smooth_charts(g, outside, sharp_angle=np.pi)
    assert np.all(out[column == 0] == -1) and np.all(out[column != 0] >= 0)
