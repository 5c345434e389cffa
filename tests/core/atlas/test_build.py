"""build_atlas on closed surfaces with known answers: cube, capped cylinder, sphere, torus."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.core import Settings, Surface
from flatscan.core.atlas.build import build_atlas, chart_bound
from flatscan.core.atlas.overlap import texel_cover_counts
from flatscan.core.geometry import face_areas, signed_areas
from flatscan.core.metrics.distortion import triangle_distortion
from tests.core.atlas import shapes


def _check_atlas(V, F, at):
    """Facts every atlas must have: one copy of every triangle, none flipped, no texel twice, all area kept."""
    assert np.array_equal(at.vertex[at.F], F)  # the surface's triangles, same order and winding
    sa = signed_areas(at.ST, at.F)
    assert (sa > 0).all()
    cover = texel_cover_counts(at.ST / at.pixel, at.F, at.size)
    assert cover.max() == 1
    h, w = at.size
    assert at.ST.min() >= 0 and (at.ST[:, 0].max() <= w * at.pixel) and (at.ST[:, 1].max() <= h * at.pixel)
    assert 0 < at.utilization <= 1


def test_a_cube_is_six_exactly_flat_charts_with_l2_one():
    V, F = shapes.cube()
    at = build_atlas(Surface("cube", V, F))
    assert at.n_charts == 6
    assert {c.method for c in at.charts} == {"plane"}
    _check_atlas(V, F, at)
    d = triangle_distortion(V[at.vertex], at.F, at.ST)
    assert d.sigma1 == pytest.approx(1.0, abs=1e-9) and d.sigma2 == pytest.approx(1.0, abs=1e-9)  # isometric
    assert all(c.stretch_l2 == pytest.approx(1.0, abs=1e-12) for c in at.charts)


def test_packing_moves_charts_rigidly_at_one_texel_density():
    V, F = shapes.cube()
    at = build_atlas(Surface("cube", V, F))
    for c, cm in enumerate(at.charts):
        ours = at.F[at.chart == c]
        e_chart = np.linalg.norm(cm.ST[cm.local_F[:, 1]] - cm.ST[cm.local_F[:, 0]], axis=1)
        e_atlas = np.linalg.norm(at.ST[ours[:, 1]] - at.ST[ours[:, 0]], axis=1)
        assert e_atlas == pytest.approx(e_chart, rel=1e-9)
        e3 = np.linalg.norm(V[F[at.chart == c][:, 1]] - V[F[at.chart == c][:, 0]], axis=1)
        assert e_atlas == pytest.approx(e3, rel=1e-9)  # the cube's own edge lengths, metres


def test_a_capped_cylinder_has_flat_caps_and_an_unrolled_side():
    V, F = shapes.capped_cylinder()
    at = build_atlas(Surface("cyl", V, F))
    _check_atlas(V, F, at)
    assert at.n_charts <= 4
    caps = [c for c in at.charts if c.method == "plane"]
    assert len(caps) >= 2 and all(c.stretch_l2 == pytest.approx(1.0, abs=1e-12) for c in caps)
    A = face_areas(V, F)
    d = triangle_distortion(V[at.vertex], at.F, at.ST)
    l2 = np.sqrt(np.sum(A * d.stretch_l2 ** 2) / A.sum())
    assert l2 < 1.002  # the side is developable


def test_a_sphere_atlas_has_its_l2_within_the_bound():
    V, F = shapes.sphere()
    s = Settings()
    at = build_atlas(Surface("sphere", V, F), s)
    _check_atlas(V, F, at)
    assert at.n_charts >= 2
    A = face_areas(V, F)
    for c in at.charts:  # each within the bound of its share of the area
        assert c.stretch_l2 <= chart_bound(s.atlas.max_stretch, A[c.faces].sum() / A.sum())
    assert all(c.folded == 0 and c.method == "flatten" for c in at.charts)
    d = triangle_distortion(V[at.vertex], at.F, at.ST)
    A = face_areas(V, F)
    assert np.sqrt(np.sum(A * d.stretch_l2 ** 2) / A.sum()) <= s.atlas.max_stretch


def test_a_torus_of_genus_one_gets_a_fold_free_atlas():
    V, F = shapes.torus()
    at = build_atlas(Surface("torus", V, F))
    _check_atlas(V, F, at)
    assert at.n_charts >= 2


def test_a_charts_bound_is_the_surfaces_for_a_tenth_of_it_and_looser_as_its_share_of_the_area_falls():
    for share in (1.0, 0.1):
        assert chart_bound(1.003, share) == pytest.approx(1.003)
    for share in (0.05, 0.001):  # excess L2**2 - 1 times sqrt(0.1 / share): its part of the whole's sqrt(share / 10)
        b = chart_bound(1.003, share)
        assert (b ** 2 - 1) * share == pytest.approx((1.003 ** 2 - 1) * np.sqrt(share * 0.1))
    assert chart_bound(1.003, 0.001) > chart_bound(1.003, 0.05) > 1.003
    assert chart_bound(1.0, 0.001) == 1.0
