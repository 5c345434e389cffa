"""SMACOF refinement and Stress-1."""

from __future__ import annotations

import re

import numpy as np
import pytest

from flatscan import synthetic
from flatscan.core.mds import classical_scaling, select_landmarks, smacof, stress1
from tests.core.grid import TILTED


def _cap(grid=(13, 13)):
    S = synthetic.grid_sphere_cap(41, 41, radius=0.3, pitch=0.01, extent=0.8)
    lm = select_landmarks(S.mesh, grid=grid)
    return S.D(lm.vertex, lm.vertex)


def _dist(P):
    return np.linalg.norm(P[:, None] - P[None], axis=-1)


def test_stress1_known_values():
    P = np.random.default_rng(0).normal(size=(20, 2))
    D = _dist(P)
    assert stress1(D, P) == pytest.approx(0.0, abs=1e-14)
    assert stress1(D, 2 * P) == pytest.approx(1.0, rel=1e-12)  # d = 2 delta
    assert stress1(D, 1.1 * P) == pytest.approx(0.1, rel=1e-12)
    # a zero weight on the only perturbed pair removes its error
    Q = P.copy()
    Q[0] += 0.3
    W = np.ones_like(D)
    W[0, :] = W[:, 0] = 0
    assert stress1(D, Q) > 0.01
    assert stress1(D, Q, weights=W) == pytest.approx(0.0, abs=1e-14)


def test_smacof_lowers_stress_on_a_sphere_cap_monotonically():
    D = _cap()
    cs = classical_scaling(D)
    res = smacof(D, cs.X)
    assert res.stress_before == pytest.approx(stress1(D, cs.X), rel=1e-12)
    assert res.stress_after == pytest.approx(stress1(D, res.X), rel=1e-12)
    assert res.stress_after < 0.9 * res.stress_before
    assert res.stress_after > 0  # the cap cannot be flattened isometrically
    assert res.converged and 0 < res.iterations < 300
    assert res.history.shape == (res.iterations + 1,)
    assert (np.diff(res.history) <= 1e-15 * res.history[0]).all()
    np.testing.assert_allclose(res.X.mean(0), 0, atol=1e-12)


def test_smacof_decreases_from_a_poor_start():
    D = _cap()
    X0 = classical_scaling(D).X + np.random.default_rng(1).normal(scale=0.01, size=(len(D), 2))
    res = smacof(D, X0, max_iter=50, tol=0)
    assert res.iterations == 50 and not res.converged
    assert (np.diff(res.history) <= 0).all()
    assert res.history[-1] < 0.5 * res.history[0]


def test_smacof_leaves_an_exact_flattening_alone():
    S = synthetic.grid_plane(21, 21, **TILTED)
    lm = select_landmarks(S.mesh, grid=(6, 6))
    D = S.D(lm.vertex, lm.vertex)
    X0 = classical_scaling(D).X
    res = smacof(D, X0)
    assert res.stress_after <= res.stress_before < 1e-12
    np.testing.assert_allclose(res.X, X0, atol=1e-12)
    assert res.converged


def test_unit_weights_equal_no_weights():
    D = _cap((9, 9))
    X0 = classical_scaling(D).X
    a = smacof(D, X0, max_iter=20, tol=0)
    b = smacof(D, X0, max_iter=20, tol=0, weights=np.ones_like(D))
    np.testing.assert_allclose(a.X, b.X, atol=1e-12)
    np.testing.assert_allclose(a.history, b.history, rtol=1e-10)


def test_weighted_smacof_is_monotone_in_weighted_stress():
    D = _cap((9, 9))
    X0 = classical_scaling(D).X
    W = np.exp(-D / D.mean())  # local pairs count more
    res = smacof(D, X0, max_iter=100, tol=0, weights=W)
    assert res.stress_before == pytest.approx(stress1(D, X0, weights=W), rel=1e-12)
    assert res.stress_after == pytest.approx(stress1(D, res.X, weights=W), rel=1e-12)
    assert (np.diff(res.history) <= 1e-15).all()
    assert res.stress_after < res.stress_before


def test_max_iter_zero_returns_the_start():
    D = _cap((9, 9))
    X0 = classical_scaling(D).X
    res = smacof(D, X0, max_iter=0)
    np.testing.assert_array_equal(res.X, X0)
    assert res.iterations == 0 and not res.converged and res.stress_before == res.stress_after


def test_smacof_validation_messages():
    D = _dist(np.random.default_rng(0).normal(size=(5, 2)))
    X0 = np.zeros((5, 2))
    for v in (-1, 2.5, True):
        with pytest.raises(ValueError, match=re.escape(f"max_iter: expected a non-negative integer, got {v!r}")):
            smacof(D, X0, max_iter=v)
    for v in (-1e-3, np.nan, np.inf):
        with pytest.raises(ValueError, match=re.escape(f"tol: expected a finite number >= 0, got {v!r}")):
            smacof(D, X0, tol=v)
    with pytest.raises(ValueError, match=re.escape("X0: expected shape (5, dim), got (4, 2)")):
        smacof(D, X0[:4])
    with pytest.raises(ValueError, match=re.escape("X0: expected finite values")):
        smacof(D, np.full((5, 2), np.nan))
    with pytest.raises(ValueError, match=re.escape("weights: expected shape (5, 5), got (5, 4)")):
        smacof(D, X0, weights=np.ones((5, 4)))
    with pytest.raises(ValueError, match=re.escape("weights: expected finite non-negative values")):
        smacof(D, X0, weights=-np.ones((5, 5)))
    with pytest.raises(ValueError, match=re.escape("weights: expected at least one positive off-diagonal weight")):
        smacof(D, X0, weights=np.eye(5))
    with pytest.raises(ValueError, match=re.escape("D: expected at least one positive (weighted) distance")):
        smacof(np.zeros((5, 5)), X0)
    with pytest.raises(ValueError, match=re.escape("D: expected a square (k, k) array, got shape (5, 4)")):
        smacof(D[:, :4], X0)
    with pytest.raises(ValueError, match=re.escape("X: expected shape (5, k), got (5,)")):
        stress1(D, X0[:, 0])
