"""Stress majorization (SMACOF) refinement of a landmark flattening.

Beyond the paper: classical scaling (Section IV) minimises the strain
``|| X X' - B ||`` (Eq. 7), not the mismatch of distances itself. SMACOF
(de Leeuw 1977; Borg and Groenen, *Modern Multidimensional Scaling*, ch. 8)
minimises the raw stress ``sum_{i<j} w_ij (d_ij(X) - delta_ij)^2`` by
repeated Guttman transforms ``X <- V+ B(X) X``, each of which cannot increase
the stress. Started from classical scaling it typically lowers Stress-1 on
curved surfaces (sphere cap, face) while changing a developable surface's
already exact flattening not at all.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flatscan.core.mds.classical import check_distances
from flatscan.core.metrics.stress import check_weights, stress1

__all__ = ["SmacofResult", "smacof"]


@dataclass(frozen=True, eq=False)
class SmacofResult:
    """Result of :func:`smacof`.

    Attributes
    ----------
    X : ndarray, shape (k, dim), float64
        Refined flat positions (s, t), same units as the distances.
    stress_before : float
        Stress-1 of the starting positions ``X0``.
    stress_after : float
        Stress-1 of ``X``.
    iterations : int
        Guttman transforms applied.
    converged : bool
        Whether the relative decrease of Stress-1 fell below ``tol`` before
        ``max_iter``.
    history : ndarray, shape (iterations + 1,), float64
        Stress-1 before the first and after every iteration (non-increasing).
    """

    X: np.ndarray
    stress_before: float
    stress_after: float
    iterations: int
    converged: bool
    history: np.ndarray


def _check_positions(X, k: int, name: str) -> np.ndarray:
    X = np.asarray(X, dtype=np.float64)
    if X.ndim != 2 or X.shape[0] != k or X.shape[1] < 1:
        raise ValueError(f"{name}: expected shape ({k}, dim), got {X.shape}")
    if not np.isfinite(X).all():
        raise ValueError(f"{name}: expected finite values")
    return X


def _denominator(S: np.ndarray, W: np.ndarray | None) -> float:
    q = S * S if W is None else W * S * S
    den = 0.5 * float(q.sum())
    if not den > 0:
        raise ValueError("D: expected at least one positive (weighted) distance")
    return den


def smacof(D, X0, *, max_iter: int = 300, tol: float = 1e-6, weights=None) -> SmacofResult:
    """Refine a flattening by stress majorization (Guttman transforms).

    Minimises the raw stress ``sum_{i<j} w_ij (d_ij(X) - delta_ij)^2`` from
    ``X0`` (normally the classical scaling ``ClassicalScaling.X``). Each
    iteration is the Guttman transform ``X <- V+ B(X) X`` with
    ``B_ij = -w_ij delta_ij / d_ij(X)`` (0 where ``d_ij = 0``),
    ``B_ii = -sum_j B_ij``, and ``V = sum w_ij (e_i - e_j)(e_i - e_j)'``
    (``V+ = J / k`` without weights). The stress never increases. It stops
    when the relative decrease of Stress-1 in one iteration is at most
    ``tol``, or after ``max_iter`` iterations.

    The result is centred on the origin and otherwise keeps roughly the
    rotation of ``X0``; apply :func:`flatscan.core.mds.orient` afterwards.

    Parameters
    ----------
    D : array_like, shape (k, k), float64
        Target (geodesic) distances; symmetrised first.
    X0 : array_like, shape (k, dim), float64
        Starting positions.
    max_iter : int, keyword-only
        Maximum number of Guttman transforms (>= 0).
    tol : float, keyword-only
        Relative Stress-1 decrease below which to stop (>= 0).
    weights : array_like, shape (k, k), optional, keyword-only
        Non-negative pair weights; the weight graph must be connected.
        Stress values are then the weighted Stress-1.

    Returns
    -------
    SmacofResult

    Raises
    ------
    ValueError
        If an argument is invalid.
    """
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 0:
        raise ValueError(f"max_iter: expected a non-negative integer, got {max_iter!r}")
    if not (np.isfinite(tol) and tol >= 0):
        raise ValueError(f"tol: expected a finite number >= 0, got {tol!r}")
    S = check_distances(D)
    k = S.shape[0]
    X = _check_positions(X0, k, "X0").copy()
    W = check_weights(weights, k)
    _denominator(S, W)
    Wd = S if W is None else W * S
    if W is None:
        Vp = None
    else:
        V = -W.copy()
        np.fill_diagonal(V, W.sum(axis=1))
        ones = np.full((k, k), 1.0 / k)
        Vp = np.linalg.inv(V + ones) - ones

    from scipy.spatial.distance import pdist, squareform  # ~30 ms to import; the default run has no SMACOF

    s = stress1(S, X, weights=W)
    history = [s]
    converged = False
    it = 0
    while it < max_iter and s > 0:
        d = squareform(pdist(X))
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(d > 0, Wd / d, 0.0)
        Bm = -ratio
        np.fill_diagonal(Bm, 0.0)
        np.fill_diagonal(Bm, -Bm.sum(axis=1))
        X_new = Bm @ X / k if Vp is None else Vp @ (Bm @ X)
        s_new = stress1(S, X_new, weights=W)
        it += 1
        if s_new > s:  # cannot happen in exact arithmetic; guards round-off at convergence
            converged = True
            break
        X, s_prev, s = X_new, s, s_new
        history.append(s)
        if s_prev - s <= tol * s_prev:
            converged = True
            break
    if s == 0:
        converged = True
    return SmacofResult(
        X=X,
        stress_before=history[0],
        stress_after=history[-1],
        iterations=len(history) - 1,
        converged=converged,
        history=np.asarray(history),
    )
