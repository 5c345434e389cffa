"""One Stress-1 at two scales: the map's own metres and the best least-squares scale."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import cdist

from flatscan.core.metrics import STRESS_SCALES, sample_pairs_stress, stress1, stress1_pairs

rng = np.random.default_rng(3)
P = rng.uniform(0, 0.1, size=(40, 2))  # metres
D = cdist(P, P)


@pytest.mark.parametrize("c", [0.5, 1.1, 2.0, 3.0])
def test_a_scaled_map_has_metric_stress_c_minus_1_and_best_stress_0(c):
    assert stress1(D, c * P) == pytest.approx(abs(c - 1), rel=1e-12)
    assert stress1(D, c * P, scale="metric") == pytest.approx(abs(c - 1), rel=1e-12)
    assert stress1(D, c * P, scale="best") == pytest.approx(0.0, abs=1e-12)
    i, j = np.triu_indices(len(P), 1)
    assert stress1_pairs(D[i, j], c * P, i, j) == pytest.approx(abs(c - 1), rel=1e-12)
    assert stress1_pairs(D[i, j], c * P, i, j, scale="best") == pytest.approx(0.0, abs=1e-12)


def test_best_scale_never_exceeds_metric_and_is_scale_invariant():
    X = P + rng.normal(0, 0.004, size=P.shape)
    for c in (0.3, 1.0, 7.0):
        best = stress1(D, c * X, scale="best")
        assert best <= stress1(D, c * X) + 1e-15
        assert best == pytest.approx(stress1(D, X, scale="best"), rel=1e-10)


def test_weights_select_pairs_at_both_scales():
    X = 2 * P
    X[0] += 1.0  # one point far off: only its pairs are wrong beyond the scale
    W = np.ones_like(D)
    W[0, :] = W[:, 0] = 0.0
    assert stress1(D, X, weights=W) == pytest.approx(1.0, rel=1e-12)
    assert stress1(D, X, weights=W, scale="best") == pytest.approx(0.0, abs=1e-12)


def test_pair_sample_reports_both_scales():
    ps = sample_pairs_stress(lambda s: D[s], 3 * P, count=300, n_sources=10, seed=1)
    assert ps.stress == pytest.approx(2.0, rel=1e-12) and ps.stress_best == pytest.approx(0.0, abs=1e-12)


def test_scale_validation():
    assert STRESS_SCALES == ("metric", "best")
    with pytest.raises(ValueError, match=r"^scale: expected 'metric' or 'best', got 'least-squares'$"):
        stress1(D, P, scale="least-squares")
    with pytest.raises(ValueError, match=r"^X: expected finite values$"):
        stress1(D, P * np.nan)
