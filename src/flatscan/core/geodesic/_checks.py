"""Input validation shared by the geodesic solvers."""

from __future__ import annotations

import numpy as np


__all__ = ["check_sources", "check_reachable"]


def check_sources(sources, n: int) -> np.ndarray:
    """Validate source vertex indices; returns a ``(L,) int64`` array."""
    s = np.asarray(sources)
    if s.ndim == 0:
        s = s.reshape(1)
    if s.ndim != 1:
        raise ValueError(f"sources: expected a 1-D array of vertex indices, got shape {s.shape}")
    if s.size == 0:
        raise ValueError("sources: expected at least one source vertex, got 0")
    if not np.issubdtype(s.dtype, np.integer):
        raise ValueError(f"sources: expected integer vertex indices, got dtype {s.dtype}")
    lo, hi = int(s.min()), int(s.max())
    if lo < 0 or hi >= n:
        raise ValueError(f"sources: vertex indices must lie in [0, {n}), got min {lo} and max {hi}")
    return np.ascontiguousarray(s, dtype=np.int64)


def check_reachable(D: np.ndarray, allow_unreachable: bool) -> None:
    """Raise unless every vertex is reachable from every source."""
    if allow_unreachable:
        return
    unreachable = ~np.isfinite(D)
    if unreachable.any():
        n_vert = int(unreachable.any(axis=0).sum())
        n_src = int(unreachable.any(axis=1).sum())
        raise ValueError(
            f"{n_vert} of {D.shape[1]} vertices are unreachable from {n_src} of {D.shape[0]} "
            "sources (the mesh has several components or unreferenced vertices); "
            "pass allow_unreachable=True to get inf there"
        )
