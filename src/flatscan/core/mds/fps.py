"""Landmarks of a general mesh by farthest-point sampling of geodesic distance.

A range image has a (u, v) grid, and the paper takes its landmarks on a
regular sub-grid (Sections IV and VI, :func:`flatscan.core.mds.select_landmarks`).
A general mesh (the paper's Section VI and Fig. 12) has no grid: landmarks
are chosen on the surface itself. Farthest-point sampling (Gonzalez 1985;
Eldar et al., "The farthest point strategy for progressive image sampling",
1997) picks each new landmark as the vertex farthest -- in geodesic distance
along the surface -- from all landmarks so far. The landmarks then spread
evenly over the surface whatever its triangulation: after ``k`` landmarks
every vertex lies within the covering radius ``r_k`` of one of them, and no
two landmarks are closer than ``r_k`` (a 2-approximation of the optimal
``k``-centre cover).

Each step is one single-source fast marching solve, and its row is exactly
the landmark's distance map that classical scaling and landmark MDS need
afterwards, so the sampling costs no extra geodesic work.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FarthestPoints", "farthest_points"]


@dataclass(frozen=True, eq=False)
class FarthestPoints:
    """Landmarks chosen by farthest-point sampling.

    Attributes
    ----------
    vertex : ndarray, shape (k,), int64
        Landmark vertex ids in the order they were chosen.
    D : ndarray, shape (k, n), float64
        Geodesic distance from each landmark to every vertex (units of ``V``).
    radius : ndarray, shape (k,), float64
        Covering radius after each landmark was added:
        ``radius[i] = max_v min_{j <= i} D[j, v]`` (non-increasing).
    start : int
        Vertex the sampling started from (see :func:`farthest_points`).
    nearest : ndarray, shape (n,), int64
        Index (into ``vertex``) of the landmark nearest to each vertex.
    """

    vertex: np.ndarray
    D: np.ndarray
    radius: np.ndarray
    start: int
    nearest: np.ndarray

    @property
    def k(self) -> int:
        return int(len(self.vertex))


def _start_vertex(V: np.ndarray, used: np.ndarray) -> int:
    """The used vertex nearest (in 3D) to the centroid of the used vertices; lowest index on ties."""
    c = V[used].mean(axis=0)
    d = np.linalg.norm(V - c, axis=1)
    d[~used] = np.inf
    return int(np.argmin(d))


def farthest_points(V, F, *, count: int = 625, start: int | None = None, solver=None,
                    advance=None) -> FarthestPoints:
    """Choose ``count`` landmarks by geodesic farthest-point sampling.

    The first landmark is the vertex geodesically farthest from ``start``
    (so it lies on the boundary of a disk and does not depend on the vertex
    order); every next one is the vertex farthest from all landmarks so far.
    Ties go to the lowest vertex index. The result is deterministic.

    Parameters
    ----------
    V : array_like, shape (n, 3), float64
        Vertex positions, x/y/z (metres in the pipeline).
    F : array_like, shape (m, 3), int64
        Triangles of one connected component (every vertex reachable).
    count : int, keyword-only
        Number of landmarks, ``3 <= count <= n`` (default 625, the paper's
        25 x 25 landmarks of a range image).
    start : int, optional, keyword-only
        Vertex to start from; by default the vertex nearest to the centroid
        of the vertices used by ``F``.
    solver : object with ``distances(sources, *, workers=...)``, optional
        A :class:`flatscan.core.geodesic.GeodesicSolver` already built on
        ``(V, F)``; one is built when omitted.
    advance : callable, optional, keyword-only
        Called as ``advance(i, count)`` after the distances of the ``i``-th
        landmark are known (``i = 1 .. count``), from the calling thread.

    Returns
    -------
    FarthestPoints

    Raises
    ------
    ValueError
        If ``count`` or ``start`` is invalid, or some vertex is unreachable
        (several components or unreferenced vertices; see
        :func:`flatscan.core.mesh.checks.clean_mesh`).
    """
    V = np.asarray(V, dtype=np.float64)
    if V.ndim != 2 or V.shape[1] != 3:
        raise ValueError(f"V: expected an array of shape (n, 3), got shape {V.shape}")
    n = len(V)
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or not 3 <= count <= n:
        raise ValueError(f"count: expected an integer in [3, {n}] (the number of vertices), got {count!r}")
    if solver is None:
        from flatscan.core.geodesic import GeodesicSolver

        solver = GeodesicSolver(V, F)
    used = np.zeros(n, bool)
    used[np.asarray(F).ravel()] = True
    if start is None:
        start = _start_vertex(V, used)
    elif isinstance(start, bool) or not isinstance(start, (int, np.integer)) or not 0 <= start < n:
        raise ValueError(f"start: expected a vertex index in [0, {n}), got {start!r}")
    d0 = _row(solver, int(start))
    if not np.isfinite(d0).all():
        raise ValueError(f"{int((~np.isfinite(d0)).sum())} of {n} vertices are unreachable from the start vertex "
                         "(the mesh has several components or unreferenced vertices; clean it first)")
    count = int(count)
    vertex = np.empty(count, np.int64)
    D = np.empty((count, n), np.float64)
    radius = np.empty(count, np.float64)
    nearest = np.zeros(n, np.int64)
    vertex[0] = int(np.argmax(d0))
    D[0] = _row(solver, int(vertex[0]))
    if advance is not None:
        advance(1, count)
    mind = D[0].copy()
    radius[0] = mind.max()
    for i in range(1, count):
        v = int(np.argmax(mind))
        vertex[i] = v
        D[i] = _row(solver, v)
        closer = D[i] < mind
        nearest[closer] = i
        np.minimum(mind, D[i], out=mind)
        mind[v] = 0.0  # exact, whatever the solver's round-off at its source
        radius[i] = mind.max()
        if advance is not None:
            advance(i + 1, count)
    return FarthestPoints(vertex=vertex, D=D, radius=radius, start=int(start), nearest=nearest)


def _row(solver, v: int) -> np.ndarray:
    return np.asarray(solver.distances(np.array([v]), workers=1), dtype=np.float64)[0]
