"""Greedy merging of neighbouring charts while each stays a disk under a curvature budget.

See :mod:`flatscan.core.atlas.segment` (step 2). The pair whose shared seam
is the largest share of the smaller chart's perimeter is merged first (the
seams get short, small charts are absorbed first); a merge is refused when
the union would not be a disk, would swallow a crease, or would hold more
than ``max_curvature`` steradians at its interior vertices (the absolute
value of the sum of their angle defects).
"""

from __future__ import annotations

import heapq

import numpy as np

from flatscan.core.atlas.graph import FaceGraph

__all__ = ["merge_charts"]

# A chart of at most this many triangles may join a neighbour across a crease (a sliver a crease cut off).
_TINY = 4


class _Charts:
    """Mutable book-keeping of the merge (private to :func:`merge_charts`; never returned)."""

    def __init__(self, V, F, g: FaceGraph, label, defect, sharp_angle):
        n = int(F.max()) + 1
        k = int(label.max()) + 1
        self.F, self.label, self.defect = F, label.copy(), defect
        order = np.argsort(F.ravel(), kind="stable")
        vf_ptr = np.searchsorted(F.ravel()[order], np.arange(n + 1))
        vf = order // 3
        self.degree = np.diff(vf_ptr).tolist()  # triangles at each vertex
        self.defect_list = defect.tolist()
        self.faces = [list(x) for x in np.split(np.argsort(label, kind="stable"),
                                               np.cumsum(np.bincount(label, minlength=k))[:-1])]
        # per chart: vertex -> its triangles in the chart (a vertex is interior when they are all of them)
        pairs, cnt = np.unique(np.repeat(label, 3) * n + F.ravel(), return_counts=True)
        self.verts = [dict() for _ in range(k)]
        for key, c in zip(pairs.tolist(), cnt.tolist()):
            self.verts[key // n][key % n] = c
        lo = np.minimum.reduceat(label[vf], vf_ptr[:-1]) if len(vf) else np.zeros(0, np.int64)
        hi = np.maximum.reduceat(label[vf], vf_ptr[:-1]) if len(vf) else np.zeros(0, np.int64)
        inner = lo == hi
        self.curv = np.bincount(lo[inner], weights=defect[inner], minlength=k).tolist()
        diff = label[g.f1] != label[g.f2]
        sharp = g.bend > sharp_angle
        self.nb = [dict() for _ in range(k)]
        for a, b, ln, sh in zip(label[g.f1[diff]].tolist(), label[g.f2[diff]].tolist(),
                                g.length[diff].tolist(), sharp[diff].tolist()):
            for x, y in ((a, b), (b, a)):
                e = self.nb[x].setdefault(y, [0.0, 0.0, 0])
                e[0] += ln
                e[1] += ln if sh else 0.0
                e[2] += 1
        # perimeter: seams plus the mesh's own boundary edges
        per = np.zeros(k)
        np.add.at(per, label[g.f1[diff]], g.length[diff])
        np.add.at(per, label[g.f2[diff]], g.length[diff])
        self.per = (per + self._mesh_boundary(V, F, label, k)).tolist()
        self.version = [0] * k
        self.alive = [True] * k

    @staticmethod
    def _mesh_boundary(V, F, label, k):
        n = int(F.max()) + 1
        a = F.reshape(-1)
        b = F[:, [1, 2, 0]].reshape(-1)
        key = np.minimum(a, b) * n + np.maximum(a, b)
        _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
        one = np.flatnonzero(cnt[inv] == 1)
        ln = np.linalg.norm(V[a[one]] - V[b[one]], axis=1)
        return np.bincount(np.repeat(label, 3)[one], weights=ln, minlength=k)

    def score(self, a, b):
        seam = self.nb[a][b][0]
        return seam / max(min(self.per[a], self.per[b]), 1e-300)

    def union_curvature(self, a, b) -> float | None:
        """Curvature of ``a`` with ``b`` at its interior vertices, or None when the union is no disk."""
        va, vb = self.verts[a], self.verts[b]
        if len(va) > len(vb):
            va, vb = vb, va
        shared = [v for v in va if v in vb]
        if len(shared) - self.nb[a][b][2] != 1:  # chi(A u B) = 1 + 1 - chi(A n B): a disk needs chi(A n B) = 1
            return None
        deg, dfc = self.degree, self.defect_list
        extra = sum(dfc[v] for v in shared if va[v] + vb[v] == deg[v])  # made interior by the merge
        return self.curv[a] + self.curv[b] + extra

    def merge(self, a, b, curv):
        """Merge the smaller of ``a``, ``b`` into the larger; returns the one kept."""
        if len(self.faces[a]) < len(self.faces[b]):
            a, b = b, a
        seam = self.nb[a][b][0]
        self.label[self.faces[b]] = a
        self.faces[a].extend(self.faces[b])
        va = self.verts[a]
        for v, c in self.verts[b].items():
            va[v] = va.get(v, 0) + c
        self.curv[a] = curv
        self.per[a] = self.per[a] + self.per[b] - 2 * seam
        del self.nb[a][b]
        for d, e in self.nb[b].items():
            if d == a:
                continue
            mine = self.nb[a].setdefault(d, [0.0, 0.0, 0])
            for i in range(3):
                mine[i] += e[i]
            self.nb[d].pop(b)
            self.nb[d][a] = mine
        self.nb[b] = {}
        self.faces[b], self.verts[b] = [], {}
        self.alive[b] = False
        self.version[a] += 1
        return a


def merge_charts(V: np.ndarray, F: np.ndarray, g: FaceGraph, label: np.ndarray, defect: np.ndarray, *, max_curvature: float,
                 sharp_angle: float) -> np.ndarray:
    """Merge neighbouring disk charts (module docstring); the new labels, ``0 .. k'-1`` per triangle.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
    F : ndarray, shape (m, 3), int64
    g : FaceGraph
    label : ndarray, shape (m,), int64
        Charts ``0 .. k-1``, each a topological disk.
    defect : ndarray, shape (n,), float64
        Angle defect of every vertex (0 on the mesh's boundary); a chart's
        curvature is the absolute value of the sum over its interior vertices.
    max_curvature : float, keyword-only
        Steradians.
    sharp_angle : float, keyword-only
        Radians.
    """
    c = _Charts(np.asarray(V, np.float64), np.asarray(F, np.int64), g, np.asarray(label, np.int64), np.asarray(defect, np.float64), sharp_angle)
    heap = []

    def push(a):
        for b in c.nb[a]:
            heapq.heappush(heap, (-c.score(a, b), a, b, c.version[a], c.version[b]))

    for a in range(len(c.nb)):
        push(a)
    while heap:
        _, a, b, va, vb = heapq.heappop(heap)
        if not (c.alive[a] and c.alive[b]) or c.version[a] != va or c.version[b] != vb or b not in c.nb[a]:
            continue
        seam, sharp, _ = c.nb[a][b]
        if sharp > 0.5 * seam and min(len(c.faces[a]), len(c.faces[b])) > _TINY:
            continue
        curv = c.union_curvature(a, b)
        if curv is None or abs(curv) > max_curvature:
            continue
        push(c.merge(a, b, curv))
    return np.unique(c.label, return_inverse=True)[1].astype(np.int64)
