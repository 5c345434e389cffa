"""self_overlapping and texel_cover_counts on maps with known overlaps."""

from __future__ import annotations

import numpy as np

from flatscan.core.atlas.overlap import self_overlapping, texel_cover_counts


def _strip(n: int, turn: float):
    """A strip of 2n triangles bent along an arc of ``turn`` radians (radii 1 and 1.5)."""
    a = np.linspace(0, turn, n + 1)
    inner = np.stack([np.cos(a), np.sin(a)], 1)
    ST = np.vstack([inner, 1.5 * inner])
    F = []
    for i in range(n):
        F += [[i, n + 1 + i, i + 1], [i + 1, n + 1 + i, n + 2 + i]]
    F = np.array(F)
    from flatscan.core.geometry import signed_areas

    if signed_areas(ST, F).sum() < 0:
        F = F[:, [0, 2, 1]]
    return ST, F


def test_a_strip_bent_past_a_full_turn_overlaps_itself_one_short_of_it_does_not():
    assert not self_overlapping(*_strip(40, 1.9 * np.pi))
    assert self_overlapping(*_strip(40, 2.2 * np.pi))


def test_two_triangles_sharing_an_edge_cover_each_texel_once_overlapping_ones_twice():
    XY = np.array([[0, 0], [8, 0], [8, 8], [0, 8.0]])
    F = np.array([[0, 1, 2], [0, 2, 3]])
    c = texel_cover_counts(XY, F, (8, 8))
    assert c.max() == 1 and c.sum() == 64 - 8  # the 8 texel centres on the diagonal lie on the shared edge
    F2 = np.array([[0, 1, 2], [0, 1, 2]])
    c2 = texel_cover_counts(XY, F2, (8, 8))
    assert c2.max() == 2 and (c2 == 2).sum() == 28
