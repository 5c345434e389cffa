"""Robust barrier weights: a triangle far larger than the triangles around it gets no pull."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.core.refine.injective import rest_frames
from flatscan.core.refine.weights import OUTLIER_WEIGHT, barrier_weights, outlier_triangles


def grid(n=6):
    """A regular n x n vertex grid of unit squares split into triangles: ``V`` (z = 0), ``F``."""
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
    a = (i * n + j).ravel()
    F = np.vstack([np.column_stack([a, a + n, a + 1]), np.column_stack([a + 1, a + n, a + n + 1])])
    u, v = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float), indexing="ij")
    return np.column_stack([u.ravel(), v.ravel(), np.zeros(n * n)]), F.astype(np.int64)


def test_an_even_grid_has_no_outlier():
    V, F = grid()
    A = rest_frames(V, F)[1]
    assert not outlier_triangles(A, F).any()
    assert (barrier_weights(A, F) == 1.0).all()


def test_a_chord_over_the_grid_is_the_one_outlier():
    # a triangle from two grid corners 5 m apart to a vertex 20 m above their midpoint: 50 m^2, 100 times the
    # 0.5 m^2 of the grid triangles it shares its corners with
    V, F = grid()
    V = np.vstack([V, [[0.0, 2.5, 20.0]]])
    F = np.vstack([F, [[0, 5, len(V) - 1]]])
    A = rest_frames(V, F)[1]
    out = outlier_triangles(A, F)
    assert np.flatnonzero(out).tolist() == [len(F) - 1]
    w = barrier_weights(A, F)
    assert w[-1] == OUTLIER_WEIGHT and (w[:-1] == 1.0).all()
    # the factor it is compared with: 100 times the median is over 99 times it, not over 101 times it
    assert outlier_triangles(A, F, factor=99.0)[-1] and not outlier_triangles(A, F, factor=101.0).any()


def test_a_factor_below_one_is_refused():
    V, F = grid()
    with pytest.raises(ValueError, match=r"factor: expected a number >= 1, got 0.5"):
        outlier_triangles(rest_frames(V, F)[1], F, factor=0.5)


def test_no_factor_weighs_every_triangle_and_a_bad_setting_is_named():
    # injective.outlier_area: null (an atlas chart's triangles): the chord keeps its full weight
    from flatscan.core.refine import refine_injective

    V, F = grid()
    V = np.vstack([V, [[0.0, 2.5, 20.0]]])
    F = np.vstack([F, [[0, 5, len(V) - 1]]])
    assert (barrier_weights(rest_frames(V, F)[1], F, None) == 1.0).all()
    ST0, D, lv = V[:, :2].copy(), np.ones((3, len(V))), np.array([0, 5, 30])
    with pytest.raises(ValueError, match=r"outlier_area: expected a number >= 1 or None, got 0.5"):
        refine_injective(V, F, ST0, D, lv, outlier_area=0.5)



def test_the_cylinder_patch_folds_are_repaired_locally_beside_its_outliers():
    # random_patch(0): 5 folds on the hull, beside chords of no barrier weight; weighing the untangling
    # by those weights too left all 5 (a triangle of no weight is never pushed back to a positive area)
    import dataclasses

    from flatscan.core.flatten import flatten
    from flatscan.core.geometry import folded_triangles
    from flatscan.core.refine.injective import REPAIR_DISTORTION
    from flatscan.core.refine.local import unfold_local
    from flatscan.core.settings import Settings
    from flatscan.core.surface import Surface
    from tests.core.refine.test_developable import random_patch

    V, F, _ = random_patch(0)
    flat = flatten(Surface("patch", V, F), dataclasses.replace(Settings(), refine="none"))
    weight = barrier_weights(rest_frames(V, F)[1], F)
    assert (weight < 1).sum() > 10 and len(folded_triangles(flat.ST, F)) == 5
    out, before, after, freed = unfold_local(V, F, flat.ST, max_distortion=REPAIR_DISTORTION, weight=weight)
    assert (before, after) == (5, 0) and freed > 0 and len(folded_triangles(out, F)) == 0
