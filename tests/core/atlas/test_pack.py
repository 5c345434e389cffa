"""pack_charts: xatlas's placement, each chart kept as it is (rotated, never mirrored), gutters kept."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.core.atlas.overlap import texel_cover_counts
from flatscan.core.atlas.pack import pack_charts
from flatscan.core.geometry import signed_areas


def _squares(k: int, side: float = 0.1):
    """k unit squares of side ``side`` metres, all at the origin (overlapping before packing)."""
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]]) * side
    ST = np.vstack([sq] * k)
    F = np.vstack([np.array([[0, 1, 2], [0, 2, 3]]) + 4 * i for i in range(k)])
    return ST, F, np.repeat(np.arange(k), 2)


@pytest.mark.parametrize("tries", [1, 8])
def test_charts_keep_their_size_and_orientation_and_get_gutters(tries):
    ST, F, chart = _squares(5)
    pk = pack_charts(ST, F, chart, texels_per_metre=200.0, gutter=4, tries=tries)
    XY = pk.XY
    assert (signed_areas(XY, F) > 0).all()
    for c in range(5):
        P = XY[4 * c:4 * c + 4]
        assert np.linalg.norm(P[1] - P[0]) == pytest.approx(20.0) and np.linalg.norm(P[3] - P[0]) == pytest.approx(20.0)
    cover = texel_cover_counts(XY, F, pk.size)
    assert cover.max() == 1
    lo = np.array([XY[4 * c:4 * c + 4].min(axis=0) for c in range(5)])
    hi = np.array([XY[4 * c:4 * c + 4].max(axis=0) for c in range(5)])
    for i in range(5):
        for j in range(i + 1, 5):
            gap = np.maximum(lo[j] - hi[i], lo[i] - hi[j]).max()
            assert gap >= 4 - 1e-9  # at least the gutter between any two charts' boxes
    assert 0 < pk.utilization <= 1 and pk.utilization == pytest.approx(5 * 400 / np.prod(pk.size))


@pytest.mark.parametrize("kw, msg", [({"texels_per_metre": 0.0}, "texels_per_metre"), ({"gutter": -1}, "gutter"),
                                     ({"gutter": 1.5}, "gutter"), ({"tries": 0}, "tries")])
def test_bad_options_are_refused_naming_them(kw, msg):
    ST, F, chart = _squares(2)
    args = {"texels_per_metre": 100.0, "gutter": 2, **kw}
    with pytest.raises(ValueError, match=msg):
        pack_charts(ST, F, chart, **args)


def test_more_tries_never_pack_worse_and_turn_charts_without_mirroring():
    rng = np.random.default_rng(0)
    ST, F, chart = [], [], []
    for c in range(9):  # rectangles of assorted sides, and each a right triangle's worth of orientation check
        w, h = rng.uniform(0.05, 0.3, 2)
        ST.append(np.array([[0, 0], [w, 0], [w, h], [0, h]]))
        F.append(np.array([[0, 1, 2], [0, 2, 3]]) + 4 * c)
        chart += [c, c]
    ST, F, chart = np.vstack(ST), np.vstack(F), np.array(chart)
    one = pack_charts(ST, F, chart, texels_per_metre=200.0, gutter=2)
    many = pack_charts(ST, F, chart, texels_per_metre=200.0, gutter=2, tries=12)
    assert many.utilization >= one.utilization
    assert (signed_areas(many.XY, F) > 0).all()
    assert texel_cover_counts(many.XY, F, many.size).max() == 1
    d0 = np.linalg.norm(ST[F[:, 1]] - ST[F[:, 0]], axis=1) * 200.0
    assert np.linalg.norm(many.XY[F[:, 1]] - many.XY[F[:, 0]], axis=1) == pytest.approx(d0)
