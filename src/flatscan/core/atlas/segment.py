"""Charts of a surface: regions grown from seeds along geodesics, then merged while each stays a flat-able disk.

The segmentation works on the face graph (:func:`flatscan.core.atlas.graph.face_graph`):

1. **grow**: seeds spread evenly over the surface (one per cell of a voxel
   grid, about ``faces_per_seed`` triangles each, and cells at least half
   a typical triangle wide: the area-weighted median of the longest edges,
   so that a mesh of long thin triangles is not seeded a sliver apart) grow by a multi-source
   Dijkstra over the face graph whose edge weights are the centroid
   distances scaled up by the bend between the two triangles, so the
   regions meet along creases and silhouettes (high curvature) rather than
   across them; a sharp edge (bend above ``sharp_angle``) is not crossed at
   all (a crease piece no seed reaches is a region of its own);
2. **merge**: neighbouring charts are merged greedily, the pair whose shared
   seam is the largest share of the smaller chart's perimeter first (so
   seams get short), while the union stays a topological disk (Euler
   characteristic 1), does not swallow a crease (at most half of the shared
   seam sharp) and holds at most ``max_curvature`` steradians of Gaussian
   curvature at its interior vertices (the absolute value of the sum of
   their angle defects, :func:`vertex_defects`): by Gauss-Bonnet a chart
   without curvature is developable and flattens isometrically, and the
   distortion a flattening needs grows with the curvature it holds. The
   sum is signed so that a scan's noise (bumps and dents, each with a large
   defect of either sign) cancels out instead of filling the budget; a chart
   whose curvature cancels but whose map is distorted (a dome beside a
   saddle) is caught when it is flattened.

The result is a label per triangle; whether each chart's flattening is
fold-free and under the distortion bound is checked when it is flattened
(:mod:`flatscan.core.atlas.build`), which splits a chart that is not
(:func:`split_chart`).

Frames: ``V`` x/y/z metres; ``F`` (m, 3) int64.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

from flatscan.core.atlas.graph import FaceGraph, face_graph
from flatscan.core.atlas.merge import merge_charts
from flatscan.core.atlas.smooth import smooth_charts

__all__ = ["segment_charts", "split_chart", "chart_euler", "vertex_defects"]

# Weight of the bend (radians) in the growth metric.
_BEND_WEIGHT = 4.0
# Seeds are at least this many typical triangle lengths apart (_typical_length): on a mesh whose area is mostly
# in long thin triangles (a capsule's or a cylinder's side) seeds a few triangles apart grew regions a sliver wide.
_SLIVER_SPACING = 0.5


def vertex_defects(V: np.ndarray, F: np.ndarray, *, signed: bool = False) -> np.ndarray:
    """Angle defect ``2 pi - sum of angles`` of each vertex (its absolute value unless ``signed``), 0 on the
    mesh's boundary (and at a vertex of no triangle); shape (n,), steradians (integrated Gaussian curvature)."""
    n = len(V)
    P = V[F]
    ang = np.empty((len(F), 3))
    for c in range(3):
        u = P[:, (c + 1) % 3] - P[:, c]
        w = P[:, (c + 2) % 3] - P[:, c]
        ang[:, c] = np.arctan2(np.linalg.norm(np.cross(u, w), axis=1), np.einsum("ij,ij->i", u, w))
    total = np.bincount(F.ravel(), weights=ang.ravel(), minlength=n)
    a = F.reshape(-1)
    b = F[:, [1, 2, 0]].reshape(-1)
    key = np.minimum(a, b) * n + np.maximum(a, b)
    _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
    bnd = np.zeros(n, bool)
    one = cnt[inv] == 1
    bnd[a[one]] = True
    bnd[b[one]] = True
    bnd[np.bincount(F.ravel(), minlength=n) == 0] = True  # a vertex of no triangle holds no curvature either
    d = 2 * np.pi - total
    return np.where(bnd, 0.0, d if signed else np.abs(d))


def chart_euler(F: np.ndarray, label: np.ndarray, n: int) -> np.ndarray:
    """Euler characteristic ``V - E + F`` of every chart (``label`` 0 .. k-1 per triangle), shape (k,)."""
    k = int(label.max()) + 1 if len(label) else 0
    lab = np.asarray(label, np.int64)
    nf = np.bincount(lab, minlength=k)
    nv = np.bincount(np.unique(lab[:, None] * n + F).astype(np.int64) // n, minlength=k)
    a = F.reshape(-1)
    b = F[:, [1, 2, 0]].reshape(-1)
    ekey = (np.minimum(a, b) * n + np.maximum(a, b))
    le = np.repeat(lab, 3)
    pairs = np.unique(np.stack([le, ekey], axis=1), axis=0)
    ne = np.bincount(pairs[:, 0], minlength=k)
    return nv - ne + nf


def _weights(g: FaceGraph, sharp_angle: float) -> np.ndarray:
    d = np.linalg.norm(g.centroid[g.f1] - g.centroid[g.f2], axis=1)
    w = d * (1.0 + _BEND_WEIGHT * g.bend)
    w[g.bend > sharp_angle] = np.inf  # a crease: the regions meet there, never grow across it
    return np.maximum(w, 1e-300)


def _grow(g: FaceGraph, faces: np.ndarray, seeds: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Label (index into ``seeds``) of each of ``faces`` by a multi-source Dijkstra on their sub-graph."""
    m = g.n_faces
    local = np.full(m, -1, np.int64)
    local[faces] = np.arange(len(faces))
    keep = (local[g.f1] >= 0) & (local[g.f2] >= 0) & np.isfinite(w)
    i, j = local[g.f1[keep]], local[g.f2[keep]]
    G = coo_matrix((np.r_[w[keep], w[keep]], (np.r_[i, j], np.r_[j, i])), shape=(len(faces),) * 2).tocsr()
    _, _, src = dijkstra(G, directed=False, indices=local[seeds], min_only=True, return_predecessors=True)
    lab = np.full(len(faces), -1, np.int64)
    order = np.full(len(faces), -1, np.int64)
    order[local[seeds]] = np.arange(len(seeds))
    ok = src >= 0
    lab[ok] = order[src[ok]]
    if (~ok).any():  # faces no seed reaches (a separate piece of the sub-graph): their own component labels
        _, comp = connected_components(G, directed=False)
        extra = np.unique(comp[~ok], return_inverse=True)[1]
        lab[~ok] = len(seeds) + extra
    return lab


def _typical_length(g: FaceGraph, faces: np.ndarray) -> float:
    """The area-weighted median of the triangles' longest interior edges, metres (0 without interior edges)."""
    e = g.edge[faces]
    longest = np.where(e >= 0, g.length[np.maximum(e, 0)], 0.0).max(axis=1)
    order = np.argsort(longest)
    cum = np.cumsum(g.area[faces][order])
    if not len(cum) or cum[-1] <= 0:
        return 0.0
    return float(longest[order][np.searchsorted(cum, 0.5 * cum[-1])])


def _voxel_seeds(g: FaceGraph, faces: np.ndarray, count: int) -> np.ndarray:
    """About ``count`` faces spread over ``faces``: the one nearest each occupied voxel's centre."""
    C = g.centroid[faces]
    lo, hi = C.min(axis=0), C.max(axis=0)
    ext = np.maximum(hi - lo, 1e-12)
    area = float(g.area[faces].sum())
    h = max(np.sqrt(area / max(count, 1)), _SLIVER_SPACING * _typical_length(g, faces), 1e-12 * float(ext.max()))
    cell = np.floor((C - lo) / h).astype(np.int64)
    key = (cell[:, 0] * (cell[:, 1].max() + 1) + cell[:, 1]) * (cell[:, 2].max() + 1) + cell[:, 2]
    d = np.linalg.norm(C - (lo + (cell + 0.5) * h), axis=1)
    order = np.lexsort((d, key))
    first = order[np.r_[True, key[order][1:] != key[order][:-1]]]
    return faces[np.sort(first)]


def segment_charts(V: np.ndarray, F: np.ndarray, *, max_curvature: float = 0.5, sharp_angle: float = np.radians(60),
                   faces_per_seed: int = 24, graph: FaceGraph | None = None) -> np.ndarray:
    """A chart label for every triangle (module docstring).

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        x/y/z metres.
    F : ndarray, shape (m, 3), int64
        One edge-connected, edge-manifold surface (closed or with boundary).
    max_curvature : float, keyword-only
        Most absolute Gaussian curvature (steradians) a merged chart may
        hold at its interior vertices.
    sharp_angle : float, keyword-only
        Radians; edges whose triangles' normals differ more are creases.
    faces_per_seed : int, keyword-only
        Triangles per grown region before the merging.
    graph : FaceGraph, optional, keyword-only
        :func:`face_graph` of ``(V, F)``, when already computed.

    Returns
    -------
    ndarray, shape (m,), int64
        Chart of each triangle, ``0 .. k-1``; every chart a topological disk.

    Raises
    ------
    ValueError
        When ``max_curvature``, ``sharp_angle`` or ``faces_per_seed`` is out
        of range.
    """
    if not max_curvature >= 0:
        raise ValueError(f"max_curvature: expected a number >= 0, got {max_curvature!r}")
    if not 0 < sharp_angle <= np.pi:
        raise ValueError(f"sharp_angle: expected radians in (0, pi], got {sharp_angle!r}")
    if int(faces_per_seed) < 1:
        raise ValueError(f"faces_per_seed: expected an integer >= 1, got {faces_per_seed!r}")
    V = np.asarray(V, np.float64)
    F = np.asarray(F, np.int64)
    g = graph if graph is not None else face_graph(V, F)
    w = _weights(g, sharp_angle)
    allf = np.arange(len(F))
    seeds = _voxel_seeds(g, allf, max(1, len(F) // int(faces_per_seed)))
    label = _grow(g, allf, seeds, w)
    label = _disks(V, F, g, label, w)
    defect = vertex_defects(V, F, signed=True)
    label = merge_charts(V, F, g, label, defect, max_curvature=max_curvature, sharp_angle=sharp_angle)
    return smooth_charts(g, label, sharp_angle=sharp_angle, defect=defect, max_curvature=max_curvature)


def _disks(V, F, g, label, w) -> np.ndarray:
    """Split every grown region that is not a disk (a band round a handle, a region with a hole) until all are."""
    label = np.unique(label, return_inverse=True)[1]
    for _ in range(64):
        chi = chart_euler(F, label, len(V))
        bad = np.flatnonzero(chi != 1)
        if not len(bad):
            return label
        nxt = int(label.max()) + 1
        for c in bad:
            faces = np.flatnonzero(label == c)
            sub = split_chart(g, faces, w)
            label[faces[sub == 1]] = nxt
            nxt += 1
        label = np.unique(label, return_inverse=True)[1]
    raise ValueError("F: could not cut the surface into disks (a non-manifold or non-orientable mesh?)")


def split_chart(g: FaceGraph, faces: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
    """Split ``faces`` in two: 0 or 1 per face, grown from two far-apart faces of the chart.

    The two seeds are the face farthest from the chart's first face and the
    face farthest from that one (by the centroid distance); each face goes
    to the seed it is nearer along the face graph (``w``: edge weights,
    default the centroid distances). A chart of one face stays whole (all 0).
    """
    faces = np.asarray(faces, np.int64)
    if len(faces) < 2:
        return np.zeros(len(faces), np.int64)
    if w is None:
        w = np.maximum(np.linalg.norm(g.centroid[g.f1] - g.centroid[g.f2], axis=1), 1e-300)
    C = g.centroid[faces]
    s0 = int(np.argmax(np.linalg.norm(C - C[0], axis=1)))
    s1 = int(np.argmax(np.linalg.norm(C - C[s0], axis=1)))
    if s1 == s0:
        s1 = (s0 + 1) % len(faces)
    lab = np.full(g.n_faces, -1, np.int64)
    lab[faces] = np.minimum(_grow(g, faces, faces[[s0, s1]], w), 1)
    return smooth_charts(g, lab, sharp_angle=np.pi, absorb=False)[faces]
