"""absorb_small_charts and grown_map: a chart's map grown isometrically over a small neighbour (known answers)."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.core.atlas.absorb import absorb_small_charts, grown_map
from flatscan.core.atlas.chart import flatten_chart
from flatscan.core.atlas.graph import face_graph
from flatscan.core.geometry import signed_areas


def _strip(n: int = 24, m: int = 8, angle: float = 0.0, seed: int | None = None):
    """An ``n x m`` vertex grid on a cylinder of radius 1 over ``angle`` radians (0: the plane), x/y/z metres,
    package winding; ``seed``: the grid's parameters jittered (irregular triangles, still on the cylinder)."""
    u, v = np.meshgrid(np.linspace(0.0, 1.0, n), np.linspace(0.0, 0.4, m), indexing="ij")
    if seed is not None:
        rng = np.random.default_rng(seed)
        u = u + rng.uniform(-0.3, 0.3, u.shape) / n
        v = v + rng.uniform(-0.3, 0.3, v.shape) * 0.4 / m
    P = np.stack([np.sin(u * angle), 1 - np.cos(u * angle), v], -1) if angle else np.stack([u, 0 * u, v], -1)
    idx = np.arange(n * m).reshape(n, m)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return P.reshape(-1, 3), np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def _lengths(P, F):
    return np.linalg.norm(P[F] - P[F[:, [1, 2, 0]]], axis=2)


@pytest.mark.parametrize("angle, seed", [(0.0, None), (2.0, None), (2.0, 3)])
def test_a_map_grown_over_a_developable_neighbour_is_an_isometry(angle, seed):
    # a cylinder strip unrolls exactly: every triangle laid across an edge keeps the surface's edge lengths
    V, F = _strip(angle=angle, seed=seed)
    column = np.tile(np.arange(len(F) // 2) // 7, 2)  # the grid column (0 .. 22) of every triangle
    small = np.flatnonzero(column >= 18)
    big = np.flatnonzero(column < 18)
    cm = flatten_chart(V, F, big)
    g = grown_map(V, F, cm, small)
    assert g is not None and len(g.faces) == len(F) and g.folded == 0
    assert (signed_areas(g.ST, g.local_F) > 0).all()
    new = np.isin(g.faces, small)
    ratio = _lengths(g.ST, g.local_F[new]) / _lengths(V[g.vertices], g.local_F[new])
    if angle == 0:  # the plane's map is exact, and so is every triangle laid beside it
        assert np.ptp(ratio) < 1e-9
    else:  # each triangle laid across an edge keeps its shape (similar; its size the seam edge's in the map)
        assert np.median(np.ptp(ratio, axis=1)) < 1e-9 and g.stretch_l2 < 1.01


def test_faces_that_never_touch_the_chart_are_refused():
    V, F = _strip()
    left = np.flatnonzero(V[F].mean(axis=1)[:, 0] < 0.3)
    right = np.flatnonzero(V[F].mean(axis=1)[:, 0] > 0.7)
    assert grown_map(V, F, flatten_chart(V, F, left), right) is None


def test_a_small_chart_is_taken_by_its_neighbour_when_the_union_passes():
    V, F = _strip()
    c = V[F].mean(axis=1)[:, 0]
    parts = [np.flatnonzero(c < 0.5), np.flatnonzero((c >= 0.5) & (c < 0.55)), np.flatnonzero(c >= 0.55)]
    charts = [flatten_chart(V, F, p) for p in parts]
    g = face_graph(V, F)
    out = absorb_small_charts(V, F, g, charts, max_share=0.1, passes=lambda cm: cm.folded == 0)
    assert len(out) == 2 and sorted(len(cm.faces) for cm in out) == sorted([len(parts[0]), len(parts[1]) + len(parts[2])]) \
        or sorted(len(cm.faces) for cm in out) == sorted([len(parts[0]) + len(parts[1]), len(parts[2])])
    assert sum(len(cm.faces) for cm in out) == len(F)
    for cm in out:
        assert cm.stretch_l2 == pytest.approx(1.0, abs=1e-9)
    # a check that refuses everything keeps every chart; a share below the small chart's offers none
    assert len(absorb_small_charts(V, F, g, charts, max_share=0.1, passes=lambda cm: False)) == 3
    assert len(absorb_small_charts(V, F, g, charts, max_share=1e-3, passes=lambda cm: True)) == 3
