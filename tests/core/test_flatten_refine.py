"""flatten()'s stage 4: ``refine: injective`` (the default) on grid surfaces, ``refine: none`` untouched."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flatscan.config.settings import settings_from
from flatscan.core.flatten import flatten, refine_map
from flatscan.core.geometry import collapsed_triangles, flipped_triangles, signed_areas
from flatscan.core.metrics import stress1_pairs
from flatscan.core.settings import Settings
from tests.core.grid import grid_surface
from tests.core.refine.test_injective import cylinder, ear_and_hole

# Only the landmark grid differs from the defaults (a 36 x 36 mesh): refine is the default's.
DEFAULT6 = settings_from({"landmarks": {"grid": [6, 6]}})
NONE6 = dataclasses.replace(DEFAULT6, refine="none")


def folded(ST, F) -> int:
    a = signed_areas(ST, F)
    return int((flipped_triangles(a) | collapsed_triangles(a)).sum())


def landmark_stress(flat, ST) -> float:
    """Stress-1 (metric scale) over every landmark -> vertex pair of the flattening's own distances."""
    k, n = flat.D.shape
    i, j = np.repeat(flat.landmark_vertex, n), np.tile(np.arange(n), k)
    keep = i != j
    return stress1_pairs(flat.D.ravel()[keep], flat.ST if ST is None else ST, i[keep], j[keep])


@pytest.fixture(scope="module")
def ear():
    s = grid_surface(ear_and_hole())
    return s, flatten(s, NONE6), flatten(s, DEFAULT6)


def test_injective_is_the_default():
    assert Settings().refine == "injective" and DEFAULT6.refine == "injective"


def test_default_is_fold_free_where_landmark_mds_folds(ear):
    s, none, default = ear
    assert flipped_triangles(signed_areas(none.ST, s.F)).sum() > 0  # the paper's map folds at the flap
    assert folded(default.ST, s.F) == 0 and signed_areas(default.ST, s.F).min() > 0
    r = default.refinement
    assert r.fold_free and r.start == "repaired" and r.stress_final < r.stress_initial
    assert default.positive_fraction == 1.0 and "refine" in default.seconds
    assert np.array_equal(default.X, default.ST[default.landmark_vertex])


def test_refine_none_is_the_interpolated_map_the_refinement_starts_from(ear):
    s, none, default = ear
    assert none.refinement is None and "refine" not in none.seconds
    # stage 4 applied to the `none` flattening is exactly the default's map: `none` is stages 1-3 untouched
    again = refine_map(s, none, DEFAULT6)
    assert np.array_equal(again.ST, default.ST)


def test_default_is_deterministic(ear):
    s, _, default = ear
    assert np.array_equal(flatten(s, DEFAULT6).ST, default.ST)


def test_cylinder_stays_exact_with_the_default():
    s = grid_surface(cylinder())
    none, default = flatten(s, NONE6), flatten(s, DEFAULT6)
    assert default.refinement.start == "given" and default.refinement.fold_free
    assert landmark_stress(none, default.ST) <= 1e-6
    assert np.abs(default.ST - none.ST).max() <= 1e-6 * np.ptp(none.ST)


def test_multi_resolution_result_is_fold_free_at_full_resolution():
    s = grid_surface(ear_and_hole())
    lvl = settings_from({"landmarks": {"grid": [6, 6]}, "geodesic": {"max_vertices": 400}})
    none = flatten(s, dataclasses.replace(lvl, refine="none"))
    flat = flatten(s, lvl)
    assert flat.level is not None and flat.ST.shape == (s.n_vertices, 2)
    assert flipped_triangles(signed_areas(none.ST, s.F)).sum() > 0  # upsampled from the level, it folds
    assert flat.refinement.fold_free and folded(flat.ST, s.F) == 0
    assert 3 <= flat.refinement.landmarks <= 36


def test_injective_options_reach_the_refinement(ear):
    s, none, _ = ear
    few = dataclasses.replace(DEFAULT6, injective=dataclasses.replace(DEFAULT6.injective, max_iter=5,
                                                                      max_landmarks=10))
    r = refine_map(s, none, few).refinement
    assert r.iterations <= 5 and r.landmarks == 10


def test_injective_settings_are_parsed_with_their_bounds():
    s = settings_from({"refine": "injective", "injective": {"mu": 0.2, "max_landmarks": 32}})
    assert s.injective.mu == 0.2 and s.injective.max_landmarks == 32 and s.injective.max_iter == 300
    with pytest.raises(ValueError, match="refine"):
        settings_from({"refine": "arap"})
    with pytest.raises(ValueError, match="max_landmarks"):
        settings_from({"injective": {"max_landmarks": 2}})
