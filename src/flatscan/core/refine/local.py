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

from dataclasses import dataclass

import numpy as np

from flatscan.core.geometry import folded_triangles, signed_areas
from flatscan.core.mesh.manifold import vertex_rings
from flatscan.core.refine._newton import Hessian, newton
from flatscan.core.refine._solver import Energy, preconditioner, untangle

__all__ = ["Anchor", "distorted_triangles", "unfold_local"]

_POLISH = 50  # bounded projected-Newton steps on the symmetric Dirichlet energy after the untangling
_POLISH_BIG = 10  # the same for a patch over ``polish_limit`` vertices (a global refinement follows)
# Untangling rounds of up to 100 steps to a relative decrease of 1e-6, 50 rounds without fewer folds
# before giving up: folds in a squeezed part of a scene's map needed 1000-2000 steps on a 2-ring patch
_SCHEDULE = {"inner": 100, "inner_tol": 1e-6, "patience": 50}


@dataclass(frozen=True)
class Anchor:
    """The global refinement's stress term, to hold a patch's free vertices where the geodesics put them.

    Attributes
    ----------
    landmark_vertex : ndarray, shape (k,), int64
        Vertex ids of the landmarks (pinned unless inside a patch).
    D : ndarray, shape (k, n), float64
        Their geodesic distances to every vertex, metres.
    weight : float
        The stress's weight ``w`` (``1 / sum D^2``).
    barrier : float
        The barrier's weight per unit surface area (``mu / surface area``).
    """

    landmark_vertex: np.ndarray
    D: np.ndarray
    weight: float
    barrier: float


def _unfold_patch(V, F, ST, free, max_iter, anchor=None, weight=None, polish_limit=None):
    """Untangle the triangles touching ``free`` vertices, the others pinned; new ST or None.

    A patch of more than ``polish_limit`` free vertices is only untangled, not polished.

    Without ``anchor`` the patch's energy is its symmetric Dirichlet energy
    alone; with it, the global refinement's (stress to the landmarks, which
    stay where they are unless freed, plus the barrier): on a free border a
    vertex is then held by its geodesic distances, not only by its triangles.
    ``weight`` (per triangle of ``F``) scales each triangle's area weight.
    """
    from flatscan.core.refine.injective import rest_frames

    tri = np.flatnonzero(free[F].any(axis=1))
    verts, Fp = np.unique(F[tri], return_inverse=True)
    Fp = np.ascontiguousarray(Fp.reshape(-1, 3), dtype=np.int64)
    R, A = rest_frames(V[verts], Fp)
    if not (A > 0).all():
        return None
    # Untangled on the patch's own symmetric Dirichlet energy (with the stress, the untangling gave up
    # more often: the stress pulls toward the folded map), every triangle weighed by its area (one of no
    # weight would never be pushed back to a positive area); polished on the weighted (anchored) energy.
    a, n = A / A.sum(), len(verts)
    plain = Energy(Fp, R, a, np.zeros(0, np.int64), np.zeros((0, n)), 0.0, 1.0, "dirichlet")
    Aw = A if weight is None else A * weight[tri]
    polish, pverts = plain, verts
    if weight is not None:
        polish = Energy(Fp, R, Aw / Aw.sum(), np.zeros(0, np.int64), np.zeros((0, n)), 0.0, 1.0, "dirichlet")
    if anchor is not None:  # the landmarks outside the patch join it as pinned vertices of no triangle
        pverts = np.r_[verts, np.setdiff1d(anchor.landmark_vertex, verts)]
        polish = Energy(Fp, R, anchor.barrier * Aw, _index(pverts, anchor.landmark_vertex),
                        np.ascontiguousarray(anchor.D[:, pverts]), anchor.weight, 1.0, "dirichlet")
    X = np.ascontiguousarray(ST[verts])
    if not (signed_areas(X, Fp) > 0).all():
        X = _untangle_patch(X, Fp, R, a, np.flatnonzero(free[verts]), plain, max_iter)
        if X is None:
            return None
    out = ST.copy()
    out[verts] = X
    steps = _POLISH if polish_limit is None or int(free.sum()) <= polish_limit else _POLISH_BIG
    hess = Hessian(Fp, len(pverts), free=np.flatnonzero(free[pverts]))
    Y, *_ = newton(np.ascontiguousarray(out[pverts]), polish, Fp, steps, 1e-6, hessian=hess)
    out[pverts] = Y
    return out


def _untangle_patch(X, Fp, R, a, free, energy, max_iter):
    """The patch ``X`` untangled with its ``free`` vertices moving (None: not untangled)."""
    lu = preconditioner(Fp, R, a, np.zeros(0, np.int64), len(X), 0.0, free=free)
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
            return Y
    return None


def unfold_local(V: np.ndarray, F: np.ndarray, ST: np.ndarray, *, rings=(2, 4, 8), max_iter: int = 5000,
                 max_distortion: float | None = None, anchor: Anchor | None = None, weight: np.ndarray | None = None,
                 polish_limit: int | None = None):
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
    max_distortion : float, optional, keyword-only
        Also repair the triangles whose symmetric Dirichlet energy
        ``|J|^2 + |J^-1|^2`` (4 for an isometry) exceeds this: the nearly
        collapsed triangles beside the folds of a landmark map. A try on
        them is kept when it folds nothing and lowers the patch's energy.
    anchor : Anchor, optional, keyword-only
        The global refinement's stress term: the patches then minimise the
        global energy (stress + barrier) with the rest pinned, instead of
        their symmetric Dirichlet energy alone.
    weight : ndarray, shape (m,), float64, optional, keyword-only
        Multipliers of the triangles' area weights in the patches' energies
        (:func:`flatscan.core.refine.weights.barrier_weights`); a triangle
        of weight below 1 is not repaired for its distortion (its 3D shape
        is not one the map should have), only for a fold.
    polish_limit : int, optional, keyword-only
        A patch freeing more vertices than this is untangled but not
        polished (for a caller whose global refinement follows: the polish
        of such a patch is a global problem, and patch by patch it is
        factorised every step; a room scene's two patches of 10,771 and
        11,379 of the 29,789 vertices took 11.0 of its 11.8 s of polish).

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
    folded = folded_triangles(ST, F)
    bad = folded
    if max_distortion is not None:
        distorted = distorted_triangles(V, F, ST, max_distortion)
        if weight is not None:
            distorted = distorted[weight[distorted] == 1.0]
        bad = np.union1d(folded, distorted)
    out, moved = ST, np.zeros(len(V), bool)
    if len(bad):
        # Every try stays within max(rings) edges of the folds: work on those triangles only.
        seeds = np.unique(F[bad])
        keep = vertex_rings(F, len(V), seeds, max(int(r) for r in rings))[F].any(axis=1)
        near, wnear = F[keep], None if weight is None else weight[keep]
        # Each cluster of folds is its own patch: one that cannot be untangled (its pinned ring leaves
        # no room) must not keep the others folded, as one patch over all of them did on scenes.
        for seed in _clusters(near, len(V), seeds, int(rings[0])):
            out = _unfold_cluster(V, near, out, seed, rings, max_iter, moved, anchor, wnear, polish_limit)
    return out, len(folded), len(folded_triangles(out, F)), int(moved.sum())


def _index(verts: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """Positions of ``ids`` in ``verts`` (every id is in it)."""
    order = np.argsort(verts, kind="stable")
    return order[np.searchsorted(verts[order], ids)].astype(np.int64)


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


def _unfold_cluster(V, F, ST, seed, rings, max_iter, moved, anchor=None, weight=None, polish_limit=None):
    """``ST`` with one cluster unfolded by the smallest neighbourhood of ``rings`` that clears it.

    A try is kept when it leaves fewer folded triangles among those it could
    change (the ones touching its freed vertices), or none where there were
    none (a distorted cluster: its patch's energy only went down); ``moved``
    marks the vertices of the kept try.
    """
    best, best_free = ST, None
    for r in rings:
        free = vertex_rings(F, len(V), seed, int(r))
        touched = free[F].any(axis=1)
        before = len(folded_triangles(best, F[touched]))
        out = _unfold_patch(V, F, best, free, max_iter, anchor, weight, polish_limit)
        if out is None:
            continue
        left = len(folded_triangles(out, F[touched]))
        if left < before or left == before == 0:  # fewer folds; or, with none, the Newton polish's lower energy
            best, best_free = out, free
        if left == 0:
            break
    if best_free is not None:
        moved |= best_free
    return best


def distorted_triangles(V: np.ndarray, F: np.ndarray, ST: np.ndarray, limit: float) -> np.ndarray:
    """Ids of the positive triangles whose symmetric Dirichlet energy exceeds ``limit``, shape (b,), int64.

    ``|J|^2 + |J^-1|^2`` of the Jacobian ``J`` (surface -> ``(s, t)``), 4 for
    an isometry; ``V`` x/y/z metres, ``ST`` (s, t) metres.
    """
    from flatscan.core.refine.injective import rest_frames

    R = rest_frames(V, F)[0]
    E = np.stack([ST[F[:, 1]] - ST[F[:, 0]], ST[F[:, 2]] - ST[F[:, 0]]], axis=2)
    J = E @ R
    det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        sd = np.einsum("tij,tij->t", J, J) * (1.0 + 1.0 / det ** 2)
    return np.flatnonzero((det > 0) & (sd > limit))
