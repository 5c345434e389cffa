"""Geodesic distances by fast marching on triangulated domains (paper Section II).

The paper computes geodesic distances on the scanned surface with the fast
marching method on triangulated domains of Kimmel and Sethian [15] ("Computing
geodesic paths on manifolds", PNAS 95, 1998): a Dijkstra-like sweep in
increasing distance ``T`` whose update step, instead of ``T(A) + |AC|`` along
one edge, uses two accepted vertices ``A``, ``B`` of a triangle ``ABC`` and
the triangle's geometry (Section II, Fig. 2).

Variant implemented
-------------------
*Update: virtual point source instead of a plane wave.* The classical update
fits a plane with unit gradient through ``(A, T_A)`` and ``(B, T_B)``; it is
first-order accurate, and on the paper's ``sin(x) sin(y)`` surface it is off
by about 0.4 % on average. Here the triangle is laid in its plane with ``C``
at the origin and the wave is modelled as coming from a *virtual source* ``S``:
the intersection of the circles ``|S - A| = T_A`` and ``|S - B| = T_B`` on the
far side of edge ``AB`` from ``C``. When the segment ``S -> C`` crosses the
edge ``AB`` (the characteristic enters through the triangle) the update is
``T_C = |S - C|``; otherwise it falls back to the edge updates
``T_A + |AC|`` and ``T_B + |BC|`` (the geodesic then bends around ``A`` or
``B``, which is exactly what shortest paths on a polyhedron do at boundary and
saddle vertices). Because the wavefront from a point source is a circle in any
unfolding, this update is exact on developable patches (plane, cylinder,
cone) whenever ``T_A`` and ``T_B`` are, and on curved surfaces its error is
second order in the edge length; it costs a couple of square roots more than
the quadratic and no memory: ``S`` is re-derived from ``(T_A, T_B)`` in each
update, so a worker needs only O(n) scratch. The update is kept monotone: it
is accepted only when ``T_C >= max(T_A, T_B)``.

*Obtuse triangles* (Kimmel & Sethian, Section "obtuse angles"): the two-point
update at an obtuse corner ``C`` may be reached by the wave before ``A`` or
``B``, which breaks the causality the sweep relies on. At build time every
obtuse corner is split: neighbouring triangles are unfolded into the plane of
``ABC`` across the edge facing ``C`` until an unfolded vertex ``R`` lies in the
*acute section* of ``C`` (the directions at less than 90 degrees from both
``CA`` and ``CB``); ``C`` is then updated from the two virtual triangles
``(C, A, R)`` and ``(C, R, B)``, both with an acute angle at ``C``, plus the
virtual edge ``T_R + |RC|``. A corner whose unfolding runs into the boundary
keeps its obtuse stencil (and the monotonicity test guards it).

*Sweep.* A 4-ary min-heap with decrease-key in numba arrays (a node is the
distance's float64 bits and the vertex, compared as integers); the stencils
are stored as a CSR list keyed by support vertex (two triangles sharing the
edge ``XC`` packed per entry), so accepting a vertex ``X`` visits exactly the
updates in which ``X`` takes part. Each entry is one 40-byte record (target,
support vertices and geometry together; the geometry stored in float32 and
computed in float64, so distances are exact on developable patches up to
about 1e-7 relative), and a vertex's records are prefetched into L2 whenever
it gets a tentative value, long before it is accepted, and into L1 when it
becomes the heap's root: on meshes larger than the caches the sweep was
otherwise bound by the latency of fetching them (per-source time grew 1.5-3x
faster than ``n log n`` from 10,000 to 160,000 vertices; with the prefetch it
grows as ``n log n``). On 40,000 vertices a source costs about 2.8 ms of one
core, 0.42-0.46x scipy's edge-graph Dijkstra (``benchmarks/geodesics.py``). Sources run in parallel on a ``ThreadPoolExecutor`` over
chunks of sources calling the ``nogil`` kernel, each worker holding O(n)
scratch, reading the per-mesh tables shared read-only, and writing its
distance maps straight into its rows of the ``(L, n)`` output; a numba
``prange`` variant measured the same on 2 cores, and the pool balances
better when other processes share the machine.

*Limitation.* Behind a boundary or hole corner ``P`` the true wave is
``T_P + |x - P|``, a circle about ``P`` with an offset, which a zero-offset
virtual source cannot represent; there the update degrades to about
first-order accuracy (0.4 % at 10 edges behind the corner of a square hole in
the tests), still far below the edge-graph error.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from flatscan.core._threads import compute_threads
from flatscan.core.geodesic import _fmm
from flatscan.core.geodesic._checks import check_reachable, check_sources
from flatscan.core.geometry import check_mesh

__all__ = ["GeodesicSolver", "geodesic_distances"]


def _opposite_triangles(F: np.ndarray, n: int) -> np.ndarray:
    """``opp[t, k]``: triangle across the edge of ``t`` opposite corner ``k``, or -1.

    On a non-manifold edge the triangles sharing it are paired cyclically.
    """
    m = F.shape[0]
    i = np.roll(F, -1, axis=1)  # corner k -> vertex k+1
    j = np.roll(F, -2, axis=1)  # corner k -> vertex k+2
    key = (np.minimum(i, j) * n + np.maximum(i, j)).ravel()
    order = np.argsort(key, kind="stable")
    ks = key[order]
    start = np.ones(len(ks), bool)
    start[1:] = ks[1:] != ks[:-1]
    group_start = np.maximum.accumulate(np.where(start, np.arange(len(ks)), 0))
    last = np.ones(len(ks), bool)
    last[:-1] = start[1:]
    nxt = np.where(last, group_start, np.arange(len(ks)) + 1)
    partner = order[nxt] // 3  # triangle of the next slot in the group
    opp_sorted = np.where(nxt == np.arange(len(ks)), -1, partner)
    opp = np.empty(3 * m, np.int64)
    opp[order] = opp_sorted
    return opp.reshape(m, 3)


class GeodesicSolver:
    """Fast-marching geodesic distances on one triangle mesh.

    Built once per mesh: triangle geometry, the obtuse-corner unfolding and the
    vertex -> stencil adjacency are precomputed, so that
    :meth:`distances` costs one O(n log n) sweep per source.

    Parameters
    ----------
    V : array_like, shape (n, 3), float
        Vertex positions, x/y/z in metres (any consistent length unit; the
        distances come out in it).
    F : array_like, shape (m, 3), int
        Triangles as vertex indices (orientation is irrelevant). Vertices not
        referenced by any triangle are allowed and are unreachable.

    Raises
    ------
    ValueError
        If ``V`` or ``F`` has the wrong shape or dtype, ``V`` is not finite,
        ``F`` indexes outside ``V``, or a triangle repeats a vertex.

    Notes
    -----
    See the module docstring for the update rule (virtual point source,
    exact on developable patches) and the Kimmel-Sethian treatment of obtuse
    angles. The first call of the compiled kernels in a fresh environment
    compiles them (a few seconds) and caches them on disk.

    Examples
    --------
    On a flat grid fast marching is exact along the grid lines:

    >>> import numpy as np
    >>> from flatscan import GeodesicSolver
    >>> from flatscan.core.mesh import triangulate_grid
    >>> r, c = np.mgrid[0:5, 0:5] * 0.01
    >>> m = triangulate_grid(np.stack([c, r, np.ones_like(r)], -1), np.ones((5, 5), bool))
    >>> D = GeodesicSolver(m.V, m.F).distances([0])
    >>> D.shape, round(float(D[0, m.pixel_vertex[0, 4]]), 6)
    ((1, 25), 0.04)
    """

    def __init__(self, V, F):
        V, F = check_mesh(V, F)
        n = V.shape[0]
        opp = _opposite_triangles(F, n)
        sc, sa, sb, sg, n_obtuse, n_split = _fmm.build_stencils(V, F, opp, _fmm.MAX_UNFOLD)
        self._indptr, self._rec = _fmm.build_records(sc, sa, sb, sg, n, _fmm.REC_WORDS)
        self._n = n
        self._m = F.shape[0]
        self._n_obtuse = int(n_obtuse)
        self._n_split = int(n_split)

    @property
    def tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(indptr, rec, reci)``: the read-only per-mesh tables of :func:`flatscan.core.geodesic._fmm.march_rows`.

        Shared by all threads (nothing per source is stored in them).
        """
        return self._indptr, self._rec, self._rec.view(np.int32)

    @property
    def n_vertices(self) -> int:
        """Number of vertices ``n``."""
        return self._n

    @property
    def n_triangles(self) -> int:
        """Number of triangles ``m``."""
        return self._m

    @property
    def n_obtuse(self) -> int:
        """Obtuse triangle corners found at build time."""
        return self._n_obtuse

    @property
    def n_split(self) -> int:
        """Obtuse corners split by unfolding (the rest met the boundary)."""
        return self._n_split

    def distances(self, sources, *, allow_unreachable: bool = False, workers: int | None = None) -> np.ndarray:
        """Geodesic distances from each source vertex to every vertex.

        Parameters
        ----------
        sources : array_like of int, shape (L,)
            Source vertex indices (a scalar is one source).
        allow_unreachable : bool, keyword-only
            Return ``inf`` for vertices that cannot be reached instead of
            raising.
        workers : int, optional, keyword-only
            Threads to run sources on; default: the available cores, capped by
            ``NUMBA_NUM_THREADS`` when set (see :func:`flatscan.core._threads.compute_threads`).

        Returns
        -------
        D : ndarray, shape (L, n), float64
            ``D[i, j]`` is the distance from ``sources[i]`` to vertex ``j``
            along the surface, in the unit of ``V``; ``inf`` if unreachable.

        Raises
        ------
        ValueError
            If ``sources`` is not a 1-D integer array of indices in
            ``[0, n)``, ``workers`` is not a positive integer, or (unless
            ``allow_unreachable``) some vertex is unreachable.
        """
        src = check_sources(sources, self._n)
        if workers is None:
            workers = compute_threads()
        if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
            raise ValueError(f"workers: expected a positive integer, got {workers!r}")
        D = np.empty((len(src), self._n), np.float64)
        reached = np.empty(len(src), np.int64)
        self._march(src, D, reached, int(workers))
        if (reached < self._n).any():  # the full check only when some vertex was not reached
            check_reachable(D, allow_unreachable)
        return D

    def _march(self, src: np.ndarray, D: np.ndarray, reached: np.ndarray, workers: int) -> None:
        args = self.tables
        L = len(src)
        n_chunks = min(L, 4 * workers) if workers > 1 else 1
        if n_chunks <= 1:
            _fmm.march_rows(src, D, reached, 0, L, *args)
            return
        bounds = [(L * j // n_chunks, L * (j + 1) // n_chunks) for j in range(n_chunks)]
        with ThreadPoolExecutor(max_workers=workers) as pool:
            futures = [pool.submit(_fmm.march_rows, src, D, reached, lo, hi, *args) for lo, hi in bounds]
            for f in futures:
                f.result()


def geodesic_distances(V, F, sources, **kw) -> np.ndarray:
    """One-off fast-marching distances: ``GeodesicSolver(V, F).distances(sources, **kw)``.

    Parameters
    ----------
    V : array_like, shape (n, 3), float
        Vertex positions, x/y/z in metres.
    F : array_like, shape (m, 3), int
        Triangles.
    sources : array_like of int, shape (L,)
        Source vertex indices.
    **kw
        Keyword options of :meth:`GeodesicSolver.distances`
        (``allow_unreachable``, ``workers``).

    Returns
    -------
    D : ndarray, shape (L, n), float64
    """
    return GeodesicSolver(V, F).distances(sources, **kw)
