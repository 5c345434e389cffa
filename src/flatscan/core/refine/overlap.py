"""Global injectivity of a flat map: boundary edges that cross in ``(s, t)``.

A fold-free (locally injective) map of a disk is injective exactly when its
boundary does not run over itself: a free boundary that crosses itself draws
two parts of the surface on the same texels with no fold to show it.
:func:`boundary_overlaps` counts the pairs of boundary edges that meet
without sharing a vertex (shapely's STRtree over the edges as segments).
When the refinement's minimum has one and its start had none, the
minimisation runs again with a line search that refuses every step adding
one (:func:`flatscan.core.refine._newton.newton`, ``admissible``), which
keeps every iterate globally injective. (Refusing steps from the first
iteration on stopped a Tutte start far from the minimum, where the circle's
boundary met itself on the way to the surface's outline: a boundary barrier,
Smith and Schaefer 2015, would deflect those steps instead.)
"""

from __future__ import annotations

import numpy as np

__all__ = ["boundary_overlaps", "crossing_edges"]


def crossing_edges(ST: np.ndarray, E: np.ndarray) -> np.ndarray:
    """Pairs of boundary edges (rows of ``E``, shape (b, 2), int64) that touch or cross in ``ST`` ((s, t) metres)
    without sharing a vertex, shape (k, 2), int64 (shapely's STRtree over the edges as segments)."""
    import shapely

    if len(E) < 2:
        return np.zeros((0, 2), np.int64)
    seg = shapely.linestrings(np.stack([ST[E[:, 0]], ST[E[:, 1]]], axis=1))
    a, b = shapely.STRtree(seg).query(seg, predicate="intersects")
    keep = a < b
    a, b = a[keep], b[keep]
    shared = (E[a, 0] == E[b, 0]) | (E[a, 0] == E[b, 1]) | (E[a, 1] == E[b, 0]) | (E[a, 1] == E[b, 1])
    return np.stack([a[~shared], b[~shared]], axis=1).astype(np.int64)


def boundary_overlaps(ST: np.ndarray, F: np.ndarray, edges: np.ndarray | None = None) -> int:
    """Pairs of boundary edges of ``F`` that touch or cross in ``ST`` without sharing a vertex.

    Parameters
    ----------
    ST : ndarray, shape (n, 2), float64
        The map, ``(s, t)`` metres.
    F : ndarray, shape (m, 3), int64
        Triangles in the package winding.
    edges : ndarray, shape (b, 2), int64, optional
        ``core.mesh.topology.boundary_edges(F)``, when the caller already has it.

    Returns
    -------
    int
        0 for a boundary that is a set of disjoint simple loops (with a
        fold-free map: a globally injective one).
    """
    from flatscan.core.mesh.topology import boundary_edges

    return len(crossing_edges(ST, boundary_edges(F) if edges is None else edges))
