"""Validation of ``V, F`` triangle-mesh arrays at public boundaries."""

from __future__ import annotations

import numpy as np

__all__ = ["check_mesh"]


def check_mesh(V, F, *, repeated: str = "error") -> tuple[np.ndarray, np.ndarray]:
    """Validate and convert a triangle mesh.

    Parameters
    ----------
    V : array_like, shape (n, 3), real
        Vertex positions.
    F : array_like, shape (m, 3), integer
        Triangles as indices into ``V``.
    repeated : {"error", "allow"}, keyword-only
        Whether a triangle that repeats a vertex index is an error (solvers)
        or allowed (mesh cleaning reports and drops it).

    Returns
    -------
    V : ndarray, shape (n, 3), float64, C-contiguous
    F : ndarray, shape (m, 3), int64, C-contiguous

    Raises
    ------
    ValueError
        Naming ``V`` or ``F`` and the problem.
    """
    V = np.asarray(V)
    if V.ndim != 2 or V.shape[1] != 3:
        raise ValueError(f"V: expected an array of shape (n, 3), got shape {V.shape}")
    if not (np.issubdtype(V.dtype, np.floating) or np.issubdtype(V.dtype, np.integer)):
        raise ValueError(f"V: expected a real-valued array, got dtype {V.dtype}")
    V = np.ascontiguousarray(V, dtype=np.float64)
    if not np.isfinite(V).all():
        raise ValueError(f"V: {int((~np.isfinite(V)).any(axis=1).sum())} vertices have non-finite coordinates")
    F = np.asarray(F)
    if F.ndim != 2 or F.shape[1] != 3:
        raise ValueError(f"F: expected an array of shape (m, 3), got shape {F.shape}")
    if F.shape[0] == 0:
        raise ValueError("F: expected at least one triangle, got 0")
    if not np.issubdtype(F.dtype, np.integer):
        raise ValueError(f"F: expected an integer array, got dtype {F.dtype}")
    F = np.ascontiguousarray(F, dtype=np.int64)
    lo, hi = int(F.min()), int(F.max())
    if lo < 0 or hi >= len(V):
        raise ValueError(f"F: vertex indices must lie in [0, {len(V)}), got min {lo} and max {hi}")
    if repeated == "error":
        rep = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])
        if rep.any():
            t = int(np.flatnonzero(rep)[0])
            raise ValueError(f"F: {int(rep.sum())} triangles repeat a vertex index (first: triangle {t})")
    return V, F
