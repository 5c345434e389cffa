"""Ragged chart boundaries made short: a boundary triangle moves to the neighbouring chart when that shortens the seam.

Charts grown on the face graph (:mod:`flatscan.core.atlas.segment`) meet
along staircases, and on a mesh of long thin triangles (a UV sphere's
polar fans, a capsule's caps) one chart sends strips a triangle wide deep
into its neighbour. Such a boundary costs twice: the strips flatten into
spikes (an atlas of spikes packs at a quarter of its rectangle), and a
spike that folds or stretches is split off as a chart of its own.

:func:`smooth_charts` moves a triangle ``f`` from its chart ``A`` to a
neighbouring chart ``B`` when the edges ``f`` shares with ``B`` are longer
than those it shares with ``A`` (the total seam length strictly drops, so
the moves end), and only when

* no edge ``f`` shares with ``B`` is sharp (a crease stays a seam);
* ``A`` without ``f`` and ``B`` with ``f`` are still disks: ``f`` is an
  ear of ``A`` (its vertex off the ``A``-edge in no other triangle of
  ``A``) or its two ``A``-edges meet at a vertex inside ``A``; and joins
  ``B`` along one edge whose opposite vertex is not in ``B``, or along two
  whose common vertex it closes (every triangle there then in ``B``).
  A chart of one triangle may be absorbed whole.

Frames: none (the face graph's topology and edge lengths only).
"""

from __future__ import annotations

import numpy as np

from flatscan.core.atlas.graph import FaceGraph

__all__ = ["smooth_charts"]

# A move must shorten the seam by more than this share of the mean edge length (ties do not move).
_MIN_GAIN = 1e-6


def _neighbours(g: FaceGraph, sharp_angle: float):
    """Per triangle and edge slot (:attr:`FaceGraph.edge`): the triangle across it (-1 on the mesh's boundary),
    its length and whether it is sharp; shape (m, 3) each."""
    e = g.edge
    has = e >= 0
    face = np.arange(len(e))[:, None]
    ec = np.maximum(e, 0)
    other = np.where(g.f1[ec] == face, g.f2[ec], g.f1[ec])
    return (np.where(has, other, -1), np.where(has, g.length[ec], 0.0),
            has & (g.bend[ec] > sharp_angle))


def smooth_charts(g: FaceGraph, label: np.ndarray, *, sharp_angle: float, absorb: bool = True,
                  defect: np.ndarray | None = None, max_curvature: float = np.inf,
                  max_rounds: int = 100) -> np.ndarray:
    """Shorten the seams between disk charts by moving boundary triangles (module docstring).

    Parameters
    ----------
    g : FaceGraph
        :func:`flatscan.core.atlas.graph.face_graph` of the surface.
    label : ndarray, shape (m,), int64
        Chart of each triangle, ``0 .. k-1``, every chart a topological disk;
        -1: a triangle of no chart here (it stays, and none moves to it).
        Every move keeps each chart's topology, so a chart that is not a
        disk stays what it was.
    sharp_angle : float, keyword-only
        Radians; an edge bent more is a crease, never moved inside a chart.
    absorb : bool, keyword-only
        Whether a chart of one triangle may join its neighbour (the chart
        count drops); False keeps every chart.
    defect : ndarray, shape (n,), float64, optional, keyword-only
        Signed angle defect of every vertex (0 on the mesh's boundary,
        :func:`flatscan.core.atlas.segment.vertex_defects`); with it, no move
        takes a chart's curvature (the absolute value of the sum over its
        interior vertices) above ``max_curvature`` steradians, or further
        above it.
    max_curvature : float, keyword-only
    max_rounds : int, keyword-only
        Rounds of moves (each round moves triangles with no vertex in common).

    Returns
    -------
    ndarray, shape (m,), int64
        The new labels ``0 .. k'-1`` (``k' <= k``: a chart of one triangle
        may be absorbed; -1 kept), every chart still a disk.
    """
    F = g.F
    label = np.asarray(label, np.int64).copy()
    if len(F) < 2:
        return label
    n = int(F.max()) + 1
    nbr, ln, sh = _neighbours(g, sharp_angle)
    degree = np.bincount(F.ravel(), minlength=n)
    on_mesh_boundary = np.zeros(n, bool)
    r, j = np.nonzero(nbr < 0)
    on_mesh_boundary[F[r, j]] = True
    on_mesh_boundary[F[r, (j + 1) % 3]] = True
    inside = np.repeat(label >= 0, 3)
    keys, cnt = np.unique(np.repeat(label, 3)[inside] * n + F.ravel()[inside], return_counts=True)
    count = dict(zip(keys.tolist(), cnt.tolist()))  # (chart * n + vertex) -> its triangles in the chart
    curv = None
    if defect is not None:  # each chart's curvature: the defects of the vertices all of whose triangles it holds
        kv = keys[(cnt == degree[keys % n]) & ~on_mesh_boundary[keys % n]]
        curv = np.bincount(kv // n, weights=np.asarray(defect)[kv % n], minlength=int(label.max()) + 1).tolist()
    eps = _MIN_GAIN * float(np.mean(g.length)) if len(g.length) else 0.0
    for _ in range(int(max_rounds)):
        L = np.where(nbr >= 0, label[np.maximum(nbr, 0)], -1)
        own = (L == label[:, None])
        own_len = (ln * own).sum(axis=1)
        best_gain = np.zeros(len(F))
        best = np.full(len(F), -1, np.int64)
        for j in range(3):
            B = L[:, j]
            same = L == B[:, None]
            gain = (ln * same).sum(axis=1) - own_len
            ok = (B >= 0) & (label >= 0) & (B != label) & ~(sh & same).any(axis=1) & (gain > best_gain + eps)
            best_gain[ok] = gain[ok]
            best[ok] = B[ok]
        cand = np.flatnonzero(best >= 0)
        if not len(cand):
            break
        cand = cand[np.argsort(-best_gain[cand], kind="stable")]
        touched = np.zeros(n, bool)
        moved = 0
        for f in cand.tolist():
            tri = F[f]
            if touched[tri].any():
                continue
            A, B = int(label[f]), int(best[f])
            if not (_leaves(tri, L[f] == A, A, n, count, degree, on_mesh_boundary, absorb)
                    and _joins(tri, L[f] == B, B, n, count, degree, on_mesh_boundary)):
                continue
            if curv is not None:
                da = -sum(defect[v] for v in tri.tolist() if count[A * n + v] == degree[v] and not on_mesh_boundary[v])
                db = sum(defect[v] for v in tri.tolist()
                         if count.get(B * n + v, 0) + 1 == degree[v] and not on_mesh_boundary[v])
                if any(abs(c + d) > max(max_curvature, abs(c)) for c, d in ((curv[A], da), (curv[B], db))):
                    continue
                curv[A] += da
                curv[B] += db
            label[f] = B
            for v in tri.tolist():
                count[A * n + v] -= 1
                count[B * n + v] = count.get(B * n + v, 0) + 1
            touched[tri] = True
            moved += 1
        if not moved:
            break
    keep = label >= 0
    label[keep] = np.unique(label[keep], return_inverse=True)[1]
    return label


def _apex(tri: np.ndarray, shared: np.ndarray) -> int:
    """The vertex of ``tri`` off its one shared edge (slot ``j``: edge ``tri[j], tri[j+1]``), or the vertex
    common to its two shared edges."""
    j = np.flatnonzero(shared)
    if len(j) == 1:
        return int(tri[(j[0] + 2) % 3])
    return int(tri[j[1]]) if j[1] == j[0] + 1 else int(tri[j[0]])  # edges (j, j+1), (j+1, j+2) meet at j+1


def _leaves(tri, shared, A, n, count, degree, boundary, absorb) -> bool:
    """Whether chart ``A`` stays a disk without the triangle ``tri`` (``shared``: its edge slots into ``A``)."""
    k = int(shared.sum())
    if k == 0:
        return absorb  # a chart of one triangle: absorbed whole
    w = _apex(tri, shared)
    if k == 1:
        return count.get(A * n + w, 0) == 1
    if k == 2:
        return count.get(A * n + w, 0) == degree[w] and not boundary[w]
    return False


def _joins(tri, shared, B, n, count, degree, boundary) -> bool:
    """Whether chart ``B`` stays a disk with the triangle ``tri`` added (``shared``: its edge slots into ``B``)."""
    k = int(shared.sum())
    w = _apex(tri, shared)
    if k == 1:
        return count.get(B * n + w, 0) == 0
    if k == 2:
        return count.get(B * n + w, 0) + 1 == degree[w] and not boundary[w]
    return False
