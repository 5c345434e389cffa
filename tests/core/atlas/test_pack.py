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


def test_charts_keep_their_size_and_orientation_and_get_gutters():
    ST, F, chart = _squares(5)
    pk = pack_charts(ST, F, chart, texels_per_metre=200.0, gutter=4)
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
                                     ({"gutter": 1.5}, "gutter")])
def test_bad_options_are_refused_naming_them(kw, msg):
    ST, F, chart = _squares(2)
    args = {"texels_per_metre": 100.0, "gutter": 2, **kw}
    with pytest.raises(ValueError, match=msg):
        pack_charts(ST, F, chart, **args)
