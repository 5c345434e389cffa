"""flatten_chart and restrict_chart on charts with known answers: a plane, a cylinder strip."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.core.atlas.chart import flatten_chart, restrict_chart
from flatscan.core.metrics.distortion import triangle_distortion


def _strip(n: int = 24, m: int = 8, angle: float = 0.0):
    """An ``n x m`` vertex grid on a cylinder of radius 1 over ``angle`` radians (0: the plane), x/y/z metres."""
    u, v = np.meshgrid(np.linspace(0.0, 1.0, n), np.linspace(0.0, 0.4, m), indexing="ij")
    if angle:
        P = np.stack([np.sin(u * angle), 1 - np.cos(u * angle), v], -1)
    else:
        P = np.stack([u, np.zeros_like(u), v], -1)
    idx = np.arange(n * m).reshape(n, m)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return P.reshape(-1, 3), np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def test_a_half_of_a_planar_chart_keeps_its_isometric_map():
    V, F = _strip()
    cm = flatten_chart(V, F, np.arange(len(F)))
    half = np.flatnonzero(V[F].mean(axis=1)[:, 0] < 0.5)
    r = restrict_chart(V, F, cm, half)
    assert r.method == "plane" and r.folded == 0 and r.stress1 is None
    assert r.stretch_l2 == pytest.approx(1.0, abs=1e-12)
    assert np.array_equal(r.vertices, np.unique(F[half]))
    assert np.array_equal(r.vertices[r.local_F], F[half])
    d = triangle_distortion(V[r.vertices], r.local_F, r.ST)
    assert d.sigma1 == pytest.approx(1.0, abs=1e-9) and d.sigma2 == pytest.approx(1.0, abs=1e-9)


def test_a_half_of_a_curved_chart_is_its_parents_map_at_its_own_best_scale():
    V, F = _strip(angle=2.0)
    cm = flatten_chart(V, F, np.arange(len(F)))
    half = np.arange(len(F) // 2)
    r = restrict_chart(V, F, cm, half)
    assert r.folded == 0 and r.method == cm.method
    # the same map up to one scale: the parent's (s, t) of the half's vertices, times a positive factor
    parent = cm.ST[np.searchsorted(cm.vertices, r.vertices)]
    k = np.linalg.lstsq(parent.reshape(-1, 1), r.ST.reshape(-1), rcond=None)[0][0]
    assert k > 0 and np.allclose(r.ST, k * parent, atol=1e-12)
    # a developable strip: both maps close to isometric
    assert 1.0 <= r.stretch_l2 < 1.01 and 1.0 <= cm.stretch_l2 < 1.01


def test_restricting_to_triangles_outside_the_chart_is_an_error():
    V, F = _strip()
    cm = flatten_chart(V, F, np.arange(10))
    with pytest.raises(ValueError, match="faces: not all in the chart cm"):
        restrict_chart(V, F, cm, np.arange(len(F) - 10, len(F)))
