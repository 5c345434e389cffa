"""Kruskal's Stress-1 of a flattening against geodesic distances (the paper's Fig. 5, in one number).

Two scales, reported side by side everywhere (``metrics.json``, ``compare.csv``):

* ``metric`` -- the flat map as it is, in its own metres: what the flat
  texture shows, and what classical scaling of geodesic distances aims at
  (Section IV);
* ``best`` -- after the least-squares scale of the flat distances, so only
  the shape counts (fair to maps of arbitrary scale).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

__all__ = ["PairStress", "STRESS_SCALES", "check_weights", "pair_sample", "sample_pairs_stress", "stress1",
           "stress1_pairs"]


#: Scales Stress-1 is measured at: the map's own metres, or after the least-squares scale.
STRESS_SCALES = ("metric", "best")


def _check_scale(scale: str) -> str:
    if scale not in STRESS_SCALES:
        raise ValueError(f"scale: expected 'metric' or 'best', got {scale!r}")
    return scale


def _stress(delta: np.ndarray, d: np.ndarray, scale: str, w: np.ndarray | None = None) -> float:
    """Stress-1 of flat distances ``d`` against reference ``delta`` (pair weights ``w``)."""
    w = np.ones_like(delta) if w is None else w
    den = float(np.sum(w * delta**2))
    if not den > 0:
        raise ValueError("delta: all reference distances are zero")
    if scale == "best":
        dd = float(np.sum(w * d * d))
        k = float(np.sum(w * d * delta)) / dd if dd > 0 else 0.0
        d = k * d
    return float(np.sqrt(np.sum(w * (d - delta) ** 2) / den))


def check_weights(weights, k: int) -> np.ndarray | None:
    """Validate ``(k, k)`` pair weights; returns them symmetrised with a zero diagonal (or None)."""
    if weights is None:
        return None
    W = np.asarray(weights, dtype=np.float64)
    if W.shape != (k, k):
        raise ValueError(f"weights: expected shape ({k}, {k}), got {W.shape}")
    if not np.isfinite(W).all() or (W < 0).any():
        raise ValueError("weights: expected finite non-negative values")
    W = 0.5 * (W + W.T)
    np.fill_diagonal(W, 0.0)
    if not (W > 0).any():
        raise ValueError("weights: expected at least one positive off-diagonal weight")
    return W


def stress1(D: np.ndarray, X: np.ndarray, *, weights=None, scale: str = "metric") -> float:
    """Kruskal's Stress-1 of a configuration against reference distances.

    ``sqrt(sum_{i<j} w_ij (c d_ij - delta_ij)^2 / sum_{i<j} w_ij delta_ij^2)``
    with ``delta`` the reference (geodesic) distances, ``d`` the Euclidean
    distances between rows of ``X`` and ``w = 1`` without weights. 0 for a
    perfect embedding. The one Stress-1 of the package: the pipeline's
    ``metrics.json``, ``flatscan compare`` and SMACOF (Borg and Groenen ch. 8)
    all measure with it.

    Parameters
    ----------
    D : ndarray, shape (L, L), float64
        Reference distances, e.g. geodesic distances between landmarks in
        metres; symmetrised as ``(D + D.T) / 2`` (fast marching is not
        exactly symmetric).
    X : ndarray, shape (L, k), float64
        Configuration, e.g. the landmarks' ``(s, t)`` in metres.
    weights : array_like, shape (L, L), optional, keyword-only
        Non-negative pair weights (symmetrised).
    scale : {"metric", "best"}, keyword-only
        ``"metric"`` (default): ``c = 1``, the map as it is, in its own
        metres -- what a texture of the flat map shows. ``"best"``: ``c`` the
        least-squares factor ``sum w d delta / sum w d^2``, so only the shape
        counts (for maps of arbitrary scale, e.g. a unit disk).

    Returns
    -------
    float

    Raises
    ------
    ValueError
        Naming the parameter: shapes, non-finite distances, zero distances.
    """
    _check_scale(scale)
    D = np.asarray(D, dtype=np.float64)
    if D.ndim != 2 or D.shape[0] != D.shape[1]:
        raise ValueError(f"D: expected a square (L, L) matrix, got shape {D.shape}")
    X = np.asarray(X, dtype=np.float64)
    if X.ndim != 2 or X.shape[0] != D.shape[0]:
        raise ValueError(f"X: expected shape ({D.shape[0]}, k), got {X.shape}")
    if D.shape[0] < 2:
        raise ValueError(f"D: expected at least 2 points, got {D.shape[0]}")
    if not np.isfinite(D).all():
        raise ValueError("D: contains non-finite distances")
    if not np.isfinite(X).all():
        raise ValueError("X: expected finite values")
    W = check_weights(weights, D.shape[0])
    i, j = np.triu_indices(D.shape[0], 1)
    delta = 0.5 * (D[i, j] + D[j, i])
    d = np.linalg.norm(X[i] - X[j], axis=1)
    return _stress(delta, d, scale, None if W is None else W[i, j])


def pair_sample(n: int, *, count: int, seed: int = 0, n_sources: int | None = None,
                candidates: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A fixed random sample of distinct vertex pairs.

    Parameters
    ----------
    n : int
        Number of vertices (>= 2).
    count : int, keyword-only
        Number of pairs wanted (>= 1).
    seed : int, keyword-only
        Seed of :func:`numpy.random.default_rng`; the same arguments always
        give the same pairs.
    n_sources : int, optional, keyword-only
        Draw the first vertex of every pair from only this many distinct
        random vertices, so the geodesic distances of all pairs need just
        ``n_sources`` single-source solves (``np.unique(i)``).
    candidates : ndarray, shape (k,), int64, optional, keyword-only
        With ``n_sources``: draw the sources from these distinct vertex ids
        only (e.g. the landmarks, whose distance rows exist already), at
        most ``k`` of them; the second vertex of a pair is still any vertex.

    Returns
    -------
    i, j : ndarray, shape (p,), int64
        ``i != j``, no pair repeated (as an unordered pair). ``p = count``,
        or all pairs when fewer exist. Without ``n_sources`` pairs have
        ``i < j``; with it ``i`` is always a source, and a pair of two
        sources drawn both ways is kept once (so ``p`` may fall slightly
        short of ``count``).
    """
    n, count = _check_int(n, "n", 2), _check_int(count, "count", 1)
    rng = np.random.default_rng(seed)
    if n_sources is None:
        total = n * (n - 1) // 2
        if count >= total:
            i, j = np.triu_indices(n, 1)
            return i.astype(np.int64), j.astype(np.int64)
        k = np.sort(rng.choice(total, size=count, replace=False)).astype(np.int64)
        # Pair number k -> (i, j), i < j, ordered by j then i: k = j (j - 1) / 2 + i.
        j = np.floor((1.0 + np.sqrt(1.0 + 8.0 * k)) / 2.0).astype(np.int64)
        j -= (j * (j - 1) // 2) > k
        j += ((j + 1) * j // 2) <= k
        i = k - j * (j - 1) // 2
        return i, j
    n_sources = _check_int(n_sources, "n_sources", 1)
    if candidates is None:
        n_sources = min(n_sources, n)
        src = np.sort(rng.choice(n, size=n_sources, replace=False)).astype(np.int64)
    else:
        pool = np.unique(np.asarray(candidates, dtype=np.int64))
        if pool.size == 0 or pool[0] < 0 or pool[-1] >= n:
            raise ValueError(f"candidates: expected at least one vertex id in [0, {n})")
        n_sources = min(n_sources, len(pool))
        src = np.sort(rng.choice(pool, size=n_sources, replace=False)).astype(np.int64)
    # Pairs (src[a], v) with v != src[a]; numbered a * (n - 1) + b.
    total = n_sources * (n - 1)
    if count >= total:
        k = np.arange(total, dtype=np.int64)
    else:
        k = np.sort(rng.choice(total, size=count, replace=False)).astype(np.int64)
    a, b = k // (n - 1), k % (n - 1)
    i = src[a]
    j = b + (b >= i)
    # Both (x, y) and (y, x) can occur when x and y are both sources: keep one.
    key = np.minimum(i, j) * n + np.maximum(i, j)
    _, first = np.unique(key, return_index=True)
    first = np.sort(first)
    return i[first], j[first]


def _from_known(known, n: int, count: int, n_sources: int, seed: int):
    """Pairs whose sources are among ``known``'s vertices, and those sources' rows of ``known``."""
    vertices, rows = known
    vertices = np.asarray(vertices, dtype=np.int64)
    rows = np.asarray(rows, dtype=np.float64)
    if vertices.ndim != 1 or rows.shape != (len(vertices), n):
        raise ValueError(f"known: expected vertices (k,) and rows (k, {n}), got shapes {vertices.shape} "
                         f"and {rows.shape}")
    i, j = pair_sample(n, count=count, seed=seed, n_sources=n_sources, candidates=vertices)
    src, row = np.unique(i, return_inverse=True)
    first = np.full(n, -1, np.int64)
    first[vertices[::-1]] = np.arange(len(vertices))[::-1]  # the first row of each vertex
    return i, j, src, row, rows[first[src]]


def _check_int(x, name: str, lo: int) -> int:
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or x < lo:
        raise ValueError(f"{name}: expected an integer >= {lo}, got {x!r}")
    return int(x)


def stress1_pairs(delta: np.ndarray, ST: np.ndarray, i: np.ndarray, j: np.ndarray, *, scale: str = "metric") -> float:
    """Stress-1 over given vertex pairs.

    Parameters
    ----------
    delta : ndarray, shape (p,), float64
        Reference (geodesic) distance of each pair, metres.
    ST : ndarray, shape (n, k), float64
        Flat positions.
    i, j : ndarray, shape (p,), int64
        The pairs, e.g. from :func:`pair_sample`.
    scale : {"metric", "best"}, keyword-only
        As in :func:`stress1`.

    Returns
    -------
    float
        ``sqrt(sum (c |ST[i] - ST[j]| - delta)^2 / sum delta^2)``.
    """
    _check_scale(scale)
    delta = np.asarray(delta, dtype=np.float64)
    ST = np.asarray(ST, dtype=np.float64)
    i, j = np.asarray(i), np.asarray(j)
    if delta.ndim != 1 or len(delta) == 0:
        raise ValueError(f"delta: expected shape (p,) with p >= 1, got {delta.shape}")
    if ST.ndim != 2:
        raise ValueError(f"ST: expected shape (n, k), got {ST.shape}")
    for name, idx in (("i", i), ("j", j)):
        if idx.shape != delta.shape:
            raise ValueError(f"{name}: expected shape {delta.shape}, got {idx.shape}")
        if not np.issubdtype(idx.dtype, np.integer):
            raise ValueError(f"{name}: expected an integer array, got dtype {idx.dtype}")
        if idx.min() < 0 or idx.max() >= len(ST):
            raise ValueError(f"{name}: indices must lie in [0, {len(ST)}), got [{idx.min()}, {idx.max()}]")
    if not np.isfinite(delta).all():
        raise ValueError("delta: contains non-finite distances")
    d = np.linalg.norm(ST[i] - ST[j], axis=1)
    return _stress(delta, d, scale)


@dataclass(frozen=True, eq=False)
class PairStress:
    """Stress-1 over a random sample of vertex pairs, with the sample.

    Attributes
    ----------
    stress : float
        Stress-1 at the metric scale (the map's own metres, see :func:`stress1_pairs`).
    stress_best : float
        Stress-1 after the least-squares scale of the flat distances.
    i, j : ndarray, shape (p,), int64
        The pairs.
    delta : ndarray, shape (p,), float64
        Their geodesic distances, metres.
    d : ndarray, shape (p,), float64
        Their flat distances ``|ST[i] - ST[j]|`` (not rescaled), metres; with
        ``delta``, the data of the paper's Fig. 5.
    dropped : int
        Sampled pairs left out because their geodesic distance was not
        finite (vertices unreachable from each other).
    """

    stress: float
    stress_best: float
    i: np.ndarray
    j: np.ndarray
    delta: np.ndarray
    d: np.ndarray
    dropped: int = 0


def sample_pairs_stress(
    distances_from: Callable[[np.ndarray], np.ndarray],
    ST: np.ndarray,
    *,
    count: int = 10_000,
    n_sources: int = 32,
    seed: int = 0,
    known: tuple[np.ndarray, np.ndarray] | None = None,
) -> PairStress:
    """Stress-1 of the flattening over a fixed random sample of all vertex pairs.

    Pairs come from :func:`pair_sample` with ``n_sources`` source vertices,
    so ``distances_from`` is called once with those sources. With
    ``known`` the sources are drawn from the vertices whose distance rows
    are given (the landmarks: their rows are the flattening's own geodesics),
    so no geodesic is computed here at all; the sample stays fixed by
    ``seed``. Pairs whose distance comes back infinite or NaN (unreachable)
    are left out and counted in ``PairStress.dropped``.

    Parameters
    ----------
    distances_from : callable
        ``distances_from(sources (k,) int64) -> (k, n) float64``: geodesic
        distances in metres from each source to every vertex (e.g. a fast
        marching solver built once on the mesh).
    ST : ndarray, shape (n, 2), float64
        Flat positions, metres.
    count, n_sources, seed : int, keyword-only
        As in :func:`pair_sample`.
    known : (vertices, rows), optional, keyword-only
        ``vertices`` (k,) int64 and ``rows`` (k, n) float64, the geodesic
        distances from each of those vertices to every vertex (e.g.
        ``Flattening.D`` and the landmark vertices); the sources are drawn
        among ``vertices`` (``pair_sample(candidates=vertices)``) and their
        rows are read from ``rows`` instead of calling ``distances_from``.

    Returns
    -------
    PairStress
    """
    ST = np.asarray(ST, dtype=np.float64)
    if ST.ndim != 2 or ST.shape[1] != 2:
        raise ValueError(f"ST: expected shape (n, 2), got {ST.shape}")
    if known is None:
        i, j = pair_sample(len(ST), count=count, seed=seed, n_sources=n_sources)
        src, row = np.unique(i, return_inverse=True)
        D = np.asarray(distances_from(src), dtype=np.float64)
    else:
        i, j, src, row, D = _from_known(known, len(ST), count, n_sources, seed)
    if D.shape != (len(src), len(ST)):
        raise ValueError(f"distances_from: expected a ({len(src)}, {len(ST)}) array, got shape {D.shape}")
    delta = D[row, j]
    keep = np.isfinite(delta)
    if not keep.any():
        raise ValueError("distances_from: no sampled pair has a finite distance")
    i, j, delta = i[keep], j[keep], delta[keep]
    s = stress1_pairs(delta, ST, i, j)
    d = np.linalg.norm(ST[i] - ST[j], axis=1)
    return PairStress(stress=s, stress_best=_stress(delta, d, "best"), i=i, j=j, delta=delta, d=d, dropped=int((~keep).sum()))
