"""Local unfolding of a few folded triangles with the rest of the map pinned.

On the multi-resolution path the map refined on the coarse level is upsampled
to full resolution (:func:`flatscan.core.interpolate.multires.upsample_st`):
inside a coarse triangle it is affine, so a fine triangle there keeps the
coarse triangle's positive orientation, but the vertices covered by no coarse
triangle (within ``step - 1`` pixels of the border and of holes) are
extrapolated from their nearest coarse triangle each, and neighbours
extrapolated from different triangles can fold. (A fine triangle inside two
coarse triangles, where a coarse cell is split along the other diagonal than
the fine cells on it, is not affine but stays positive unless the two coarse
Jacobians differ wildly; on a 1280 x 1024 face none folded, all the folds were
outside; on the room scenes of ``configs/real.yaml`` 2-16 % of the folds were
of this kind.) :func:`unfold_local` takes the folds cluster by cluster, frees
the vertices within a few edge rings of a cluster, pins every other vertex, and removes the folds by the untangling minimiser of the
injective refinement (:func:`flatscan.core.refine._solver.untangle`, then a
few bounded L-BFGS steps) on the symmetric Dirichlet energy of the freed
triangles alone (no stress term: no full-resolution distances exist there).
Pinned vertices never move, so the map elsewhere is untouched.

Two things the global refinement does not meet: the regularisation ``eps``
starts at the patch's own median ``|det J|`` (a scene's map can be squeezed
a thousandfold near its border, where ``eps = 1`` spent every round far
above the folds' scale), and when the bounded untangling (no positive
triangle ever flips) gives up, an unbounded one is tried: a fold wrapped
around the free mesh border can need a triangle to pass through zero area.
On those room scenes the global refinement's schedule (bounded, ``eps = 1``,
20-step rounds, three without progress) left 145-438 folds each; this one,
from the start :func:`flatscan.core.refine.stage.injective_map` gives it (the
vertices outside the level re-placed by
:func:`flatscan.core.interpolate.multires.fill_outside`), leaves none.
"""

from __future__ import annotations

import numpy as np

from flatscan.core.geometry import folded_triangles, signed_areas
from flatscan.core.mesh.manifold import vertex_rings
from flatscan.core.refine._solver import Energy, lbfgs, preconditioner, untangle

__all__ = ["unfold_local"]

_POLISH = 50  # bounded L-BFGS steps on the symmetric Dirichlet energy after the untangling
# Untangling rounds of up to 100 steps to a relative decrease of 1e-6, 50 rounds without fewer folds
# before giving up: folds in a squeezed part of a scene's map needed 1000-2000 steps on a 2-ring patch
_SCHEDULE = {"inner": 100, "inner_tol": 1e-6, "patience": 50}


def _unfold_patch(V, F, ST, free, max_iter):
    """Untangle the triangles touching ``free`` vertices, the others pinned; new ST or None."""
    from flatscan.core.refine.injective import rest_frames

    tri = np.flatnonzero(free[F].any(axis=1))
    verts, Fp = np.unique(F[tri], return_inverse=True)
    Fp = np.ascontiguousarray(Fp.reshape(-1, 3), dtype=np.int64)
    R, A = rest_frames(V[verts], Fp)
    if not (A > 0).all():
        return None
    a = A / A.sum()
    lv, D = np.zeros(0, np.int64), np.zeros((0, len(verts)))
    energy = Energy(Fp, R, a, lv, D, 0.0, 1.0, "dirichlet")
    lu = preconditioner(Fp, R, a, lv, len(verts), 0.0, free=np.flatnonzero(free[verts]))
    X = np.ascontiguousarray(ST[verts])
    # eps starts at the patch's own det J scale: where the map is squeezed (det J ~ 1e-3, a scene's
    # distorted border) eps = 1 spent its rounds far above the folds' scale and gave up
    det = np.abs(2.0 * signed_areas(X, Fp) * np.linalg.det(R))
    med = float(np.median(det))
    eps = med if med > 0 else 1.0
    # Bounded first (no positive triangle flips, so no vertex is thrown across the free border); a fold
    # wrapped around the free border can need triangles to pass through zero area: unbounded then.
    for bounded in (True, False):
        Y, _ = untangle(X, energy, lu, Fp, R, max_iter, bounded=bounded, eps=eps, **_SCHEDULE)
        if Y is not None:
            break
    if Y is None:
        return None
    Y, *_ = lbfgs(Y, energy, lu, Fp, _POLISH, 1e-4, bounded=True)
    out = ST.copy()
    out[verts] = Y
    return out


def unfold_local(V: np.ndarray, F: np.ndarray, ST: np.ndarray, *, rings=(2, 4, 8), max_iter: int = 5000):
    """Remove the folded triangles of a map by moving only the vertices near them.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        x/y/z metres.
    F : ndarray, shape (m, 3), int64
        Triangles in the package winding.
    ST : ndarray, shape (n, 2), float64
        The map, ``(s, t)`` metres.
    rings : sequence of int, keyword-only
        Neighbourhoods tried in turn for each cluster of folds (the folded
        triangles whose ``rings[0]``-neighbourhoods touch): the vertices
        within this many edges of the cluster are freed; the first try that
        leaves no fold is kept, else the one that leaves fewest.
    max_iter : int, keyword-only
        Untangling steps per try (each of the bounded and the unbounded
        untangling).

    Returns
    -------
    ST : ndarray, shape (n, 2), float64
        The map with fewer folds (never more; ``ST`` itself when no try helped).
    folds_before, folds_after : int
        Flipped or collapsed triangles of the given map and of the result.
    freed : int
        Vertices freed by the kept tries (0 when nothing changed).
    """
    F = np.asarray(F, np.int64)
    bad = folded_triangles(ST, F)
    out, moved = ST, np.zeros(len(V), bool)
    if len(bad):
        # Every try stays within max(rings) edges of the folds: work on those triangles only.
        seeds = np.unique(F[bad])
        near = F[vertex_rings(F, len(V), seeds, max(int(r) for r in rings))[F].any(axis=1)]
        # Each cluster of folds is its own patch: one that cannot be untangled (its pinned ring leaves
        # no room) must not keep the others folded, as one patch over all of them did on scenes.
        for seed in _clusters(near, len(V), seeds, int(rings[0])):
            out = _unfold_cluster(V, near, out, seed, rings, max_iter, moved)
    return out, len(bad), len(folded_triangles(out, F)), int(moved.sum())


def _clusters(F: np.ndarray, n: int, seeds: np.ndarray, rings: int) -> list[np.ndarray]:
    """The folded triangles' vertices ``seeds``, grouped by the connected pieces of their ``rings``-neighbourhood."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    near = vertex_rings(F, n, seeds, rings)
    T = F[near[F].all(axis=1)]
    i, j = np.r_[T[:, 0], T[:, 1], T[:, 2]], np.r_[T[:, 1], T[:, 2], T[:, 0]]
    _, label = connected_components(coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)), directed=False)
    order = np.argsort(label[seeds], kind="stable")
    return np.split(seeds[order], np.flatnonzero(np.diff(label[seeds][order])) + 1)


def _unfold_cluster(V, F, ST, seed, rings, max_iter, moved):
    """``ST`` with one cluster unfolded by the smallest neighbourhood of ``rings`` that clears it.

    A try is kept when it leaves fewer folded triangles among those it could
    change (the ones touching its freed vertices); ``moved`` marks the
    vertices of the kept try.
    """
    best, best_free = ST, None
    for r in rings:
        free = vertex_rings(F, len(V), seed, int(r))
        touched = free[F].any(axis=1)
        before = len(folded_triangles(best, F[touched]))
        out = _unfold_patch(V, F, best, free, max_iter)
        if out is None:
            continue
        left = len(folded_triangles(out, F[touched]))
        if left < before:
            best, best_free = out, free
        if left == 0:
            break
    if best_free is not None:
        moved |= best_free
    return best
