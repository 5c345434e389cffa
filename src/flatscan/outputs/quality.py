"""Is a flattening to be trusted? A verdict from arrays, and stretch figures flagged when they mean nothing.

The paper's method assumes a disk-like surface that is close to developable
(Sections I, IV). Non-disk inputs -- a full-frame scene, a tube, a Moebius
strip -- still come out as an image, but folded or collapsed. This module
measures the symptoms on the result and turns them into ``ok`` / ``warning``
with the reasons (:func:`assess`), against thresholds that are settings
(:class:`flatscan.core.settings.QualitySettings`):

- the fraction of triangles flipped in ``(s, t)`` (foldovers);
- the fraction of the surface area in *collapsed* triangles, whose flat area
  is below ``collapse_ratio`` of their surface area after the global scale;
- a non-orientable surface (no consistent winding exists);
- several boundary loops with a long inner one (a tube, or objects in a
  scene, rather than a disk with small holes);
- the share of the two kept eigenvalues in the classical-scaling spectrum
  (Section IV: a flat surface has exactly two).

Stretch (Sander's L2 / L-infinity) and the conformal factor are unbounded on collapsed triangles, so a
handful of them dominate the mesh norm (a face scan reading "L2 stretch
3990824443829.8"). :func:`flag_stretch` reports such figures as null with a
note, and the L2 norm over the other triangles.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from flatscan.outputs.metrics import Distortion, Quality

__all__ = ["assess", "boundary_loop_lengths", "collapsed_triangles", "flag_stretch", "is_non_orientable"]


def collapsed_triangles(tri, collapse_ratio: float) -> np.ndarray:
    """Triangles whose flat area is below ``collapse_ratio`` of their surface area, shape (m,), bool.

    Parameters
    ----------
    tri : TriangleDistortion
        From :func:`flatscan.core.metrics.triangle_distortion` (after the
        best global scale); triangles of zero surface area never count.
    collapse_ratio : float
    """
    with np.errstate(invalid="ignore"):
        return tri.valid & (tri.area_ratio < collapse_ratio)


class _Edges:
    """The undirected edges of ``F`` in one linear pass, shared by the checks.

    Each directed edge ``(a, b)`` has the key ``(lo * n + hi) * 2 + (a > b)``; undirected edges
    are listed in key order (by ``lo``, then ``hi``). ``lo, hi, count`` (u,) are the undirected
    edges and their triangle counts; ``same`` (number of two-triangle edges,) whether their two
    triangles run them the same way, ``face_a, face_b`` those two triangles (the one whose key
    sorts first -- stably, by triangle -- in ``face_a``).
    """

    def __init__(self, F: np.ndarray, n: int):
        self.F, self.n = F, max(int(n), 1)
        F = np.ascontiguousarray(F, dtype=np.int64)
        lo, hi, count, same, fa, fb, ok = (_edge_kernel(F, np.int64(self.n), 64) if len(F) < 2**31
                                           else (None,) * 6 + (False,))
        if not ok:  # a vertex with more than 64 edges (a fan): sort all the keys instead
            lo, hi, count, same, fa, fb = _edges_by_sort(F, self.n)
        self.lo, self.hi, self.count, self.same = lo, hi, count, same
        self.face_a, self.face_b = fa, fb

    def shared_faces(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(a, b, same)``: the two triangles of every two-triangle edge, and whether they agree in direction."""
        return self.face_a, self.face_b, self.same


def _edges_by_sort(F: np.ndarray, n: int):
    """:func:`_edge_kernel`'s results by one stable sort of every directed-edge key (any vertex degree)."""
    E0 = F.ravel()
    E1 = F[:, [1, 2, 0]].ravel()
    lo, hi = np.minimum(E0, E1), np.maximum(E0, E1)
    keys = (lo * np.int64(n) + hi) * 2 + (E0 > E1)
    order = np.argsort(keys, kind="stable")
    keys = keys[order]
    und = keys >> 1
    start = np.ones(len(keys), bool)
    start[1:] = und[1:] != und[:-1]
    first = np.flatnonzero(start)
    count = np.diff(np.append(first, len(keys)))
    lo, hi = np.divmod(und[first], np.int64(n))
    s = first[count == 2]
    face = order // 3  # row-major ravel: directed edge 3 f + k belongs to triangle f
    return lo, hi, count, keys[s] == keys[s + 1], face[s], face[s + 1]


@njit(cache=True, nogil=True)
def _edge_kernel(F, n, max_bucket):
    """Undirected edges of ``F`` in key order: a counting sort by ``lo``, then each vertex's few edges.

    Returns ``lo, hi, count, same, face_a, face_b, ok``; ``ok`` False (and
    empty arrays) when a vertex has more than ``max_bucket`` edges. The
    outputs are counted before they are allocated (a megapixel mesh's
    directed-edge-sized outputs would be ~200 MB of mostly unused pages).
    """
    m = F.shape[0]
    start = np.zeros(n + 1, np.int64)
    for f in range(m):
        for k in range(3):
            start[min(F[f, k], F[f, (k + 1) % 3]) + 1] += 1
    e0 = np.zeros(0, np.int64)
    for v in range(n):
        if start[v + 1] > max_bucket:
            return e0, e0, e0, np.zeros(0, np.bool_), e0, e0, False
        start[v + 1] += start[v]
    key = np.empty(3 * m, np.int64)  # hi * 2 + (a > b), bucketed by lo
    face = np.empty(3 * m, np.int32)  # the caller sorts instead past 2**31 triangles
    pos = start[:n].copy()
    for f in range(m):  # in triangle order, so each bucket starts stable
        for k in range(3):
            a, b = F[f, k], F[f, (k + 1) % 3]
            lo = min(a, b)
            key[pos[lo]] = max(a, b) * 2 + (1 if a > b else 0)
            face[pos[lo]] = f
            pos[lo] += 1
    u = 0
    p = 0
    for v in range(n):
        s, t = start[v], start[v + 1]
        for x in range(s + 1, t):  # stable insertion sort of the bucket by key
            kx, fx = key[x], face[x]
            y = x - 1
            while y >= s and key[y] > kx:
                key[y + 1], face[y + 1] = key[y], face[y]
                y -= 1
            key[y + 1], face[y + 1] = kx, fx
        x = s
        while x < t:
            y = x + 1
            while y < t and key[y] >> 1 == key[x] >> 1:
                y += 1
            p += y - x == 2
            u += 1
            x = y
    lo_out = np.empty(u, np.int64)
    hi_out = np.empty(u, np.int64)
    cnt = np.empty(u, np.int64)
    same = np.empty(p, np.bool_)
    fa = np.empty(p, np.int64)
    fb = np.empty(p, np.int64)
    u = 0
    p = 0
    for v in range(n):
        x, t = start[v], start[v + 1]
        while x < t:
            y = x + 1
            while y < t and key[y] >> 1 == key[x] >> 1:
                y += 1
            lo_out[u], hi_out[u], cnt[u] = v, key[x] >> 1, y - x
            if y - x == 2:
                same[p], fa[p], fb[p] = key[x] == key[x + 1], face[x], face[x + 1]
                p += 1
            u += 1
            x = y
    return lo_out, hi_out, cnt, same, fa, fb, True


def boundary_loop_lengths(V: np.ndarray, F: np.ndarray, *, _edges: _Edges | None = None) -> np.ndarray:
    """Length of every boundary loop (chains of edges used by one triangle), longest first.

    Chains that touch at a vertex count as one loop (as in
    :class:`flatscan.core.mesh.checks.MeshReport`).

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        Vertex positions, metres.
    F : ndarray, shape (m, 3), int

    Returns
    -------
    ndarray, shape (loops,), float64
        Metres; empty for a closed surface.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    V = np.asarray(V, np.float64)
    F = np.asarray(F, np.int64)
    e = _edges or _Edges(F, len(V))
    one = e.count == 1
    a, b = e.lo[one], e.hi[one]
    if len(a) == 0:
        return np.zeros(0)
    used, local = np.unique(np.concatenate([a, b]), return_inverse=True)  # only the boundary's vertices
    k = len(used)
    g = coo_matrix((np.ones(len(a)), (local[:len(a)], local[len(a):])), shape=(k, k))
    _, label = connected_components(g, directed=False)
    length = np.linalg.norm(V[a] - V[b], axis=1)
    return np.sort(np.bincount(label[local[:len(a)]], weights=length))[::-1]


def is_non_orientable(F: np.ndarray, *, _edges: _Edges | None = None) -> bool:
    """True when no choice of winding per triangle makes every manifold edge consistent (a Moebius strip).

    Each triangle is a node in two copies (kept, reversed); two triangles
    sharing an edge in opposite directions link kept-kept and
    reversed-reversed, in the same direction kept-reversed. The surface is
    non-orientable exactly when some triangle's two copies end up connected.
    Edges of more than two triangles are ignored.

    Parameters
    ----------
    F : ndarray, shape (m, 3), int
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    F = np.asarray(F, np.int64)
    m = len(F)
    e = _edges or _Edges(F, int(F.max()) + 1 if m else 0)
    if not e.same.any():  # every shared edge consistent: orientable as wound (every grid mesh)
        return False
    a, b, same = e.shared_faces()
    flip = same.astype(np.int64) * m  # same direction: link to the reversed copy
    rows = np.concatenate([a, a + m])
    cols = np.concatenate([b + flip, (b + m + flip) % (2 * m)])
    g = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(2 * m, 2 * m))
    _, label = connected_components(g, directed=False)
    return bool((label[:m] == label[m:]).any())


def flag_stretch(summary: dict, tri, collapse_ratio: float) -> Distortion:
    """The ``distortion`` section: ``summary`` with stretch figures that mean nothing set to null.

    Parameters
    ----------
    summary : dict
        :func:`flatscan.core.metrics.distortion_summary` of the flattening.
    tri : TriangleDistortion
        :func:`flatscan.core.metrics.triangle_distortion` of the same one.
    collapse_ratio : float
        See :func:`collapsed_triangles`.

    Returns
    -------
    Distortion
        ``stretch_l2`` null when it is not finite or when the collapsed
        triangles carry more than half of ``sum A L2^2``; ``stretch_linf``
        null when not finite or attained on a collapsed triangle; ``conformal_mean``
        null when not finite or more than half carried by collapsed triangles;
        ``stretch_note`` says why ("not finite (12 collapsed triangles)",
        "dominated by 12 collapsed triangles"); ``stretch_l2_uncollapsed``
        is the L2 norm over the other triangles.
    """
    ok = tri.valid
    col = collapsed_triangles(tri, collapse_ratio)
    n_col = int(col.sum())
    A = np.where(ok, tri.area_surface, 0.0)
    with np.errstate(invalid="ignore", over="ignore"):
        w = np.where(ok, A * tri.stretch_l2 ** 2, 0.0)
        keep = ok & ~col
        l2_rest = float(np.sqrt(w[keep].sum() / A[keep].sum())) if A[keep].sum() > 0 else None
        total = float(w.sum())
        share = float(w[col].sum()) / total if np.isfinite(total) and total > 0 else 1.0
    d = {k: summary.get(k) for k in ("stretch_l2", "stretch_linf", "area_distortion_mean", "area_distortion_p95",
                                     "angle_distortion_mean_deg", "angle_distortion_p95_deg", "conformal_mean",
                                     "conformal_p95", "foldovers", "scale", "n_triangles", "n_degenerate")}
    note = None
    l2, linf = d["stretch_l2"], d["stretch_linf"]
    if l2 is None or not np.isfinite(l2):
        d["stretch_l2"], note = None, f"not finite ({n_col} collapsed triangles)"
    elif n_col and share > 0.5:
        d["stretch_l2"], note = None, f"dominated by {n_col} collapsed triangles"
    conf = tri.conformal[ok]
    with np.errstate(invalid="ignore", over="ignore"):
        c_total = float(conf.sum())
        c_share = float(conf[col[ok]].sum()) / c_total if np.isfinite(c_total) and c_total > 0 else 1.0
    if d["conformal_mean"] is None or not np.isfinite(d["conformal_mean"]) or (n_col and c_share > 0.5):
        d["conformal_mean"] = None
        note = note or f"dominated by {n_col} collapsed triangles"
    linf_all = np.where(ok, tri.stretch_linf, -np.inf)  # NaN-free: invalid triangles never the largest
    at_col = bool(n_col) and bool(col[int(np.argmax(np.nan_to_num(linf_all, nan=-np.inf, posinf=np.inf)))])
    if linf is None or not np.isfinite(linf) or at_col:
        d["stretch_linf"] = None
        note = note or (f"not finite ({n_col} collapsed triangles)" if linf is None or not np.isfinite(linf)
                        else f"L-inf at one of {n_col} collapsed triangles")
    surface = float(A.sum())
    return Distortion(**d, collapsed_triangles=n_col,
                      collapsed_area_fraction=float(A[col].sum() / surface) if surface > 0 else 0.0,
                      stretch_l2_uncollapsed=l2_rest, stretch_note=note)


def assess(V: np.ndarray, F: np.ndarray, *, foldovers: int, collapsed_area_fraction: float,
           spectrum_share: float | None, settings, extra_reasons=(), dropped_sizes=()) -> Quality:
    """The verdict on a flattening: ``ok``, or ``warning`` with one reason per symptom.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        The flattened surface, metres.
    F : ndarray, shape (m, 3), int
        Its triangles (either winding).
    foldovers : int
        Triangles flipped in ``(s, t)``.
    collapsed_area_fraction : float
        Of the surface area (:attr:`Distortion.collapsed_area_fraction`).
    spectrum_share : float or None
        Of the classical scaling (:class:`flatscan.core.mds.ClassicalScaling`).
    settings : QualitySettings
        The thresholds.
    extra_reasons : sequence of str, keyword-only
        Warnings of earlier stages, listed first: e.g. "refinement could not
        remove N folded triangles: ..." when ``refine: injective`` did not
        reach a fold-free map (a fold is never silent, whatever the
        foldover threshold).
    dropped_sizes : sequence of int, keyword-only
        Vertex counts of the components the clean-up dropped (the surface
        ``V`` is the kept one): more than ``max_dropped_fraction`` of all
        vertices dropped is a warning naming the share.

    Returns
    -------
    Quality
    """
    F = np.asarray(F, np.int64)
    fold = foldovers / max(len(F), 1)
    edges = _Edges(F, len(V))
    loops = boundary_loop_lengths(V, F, _edges=edges)
    inner = float(loops[1] / loops[0]) if len(loops) > 1 and loops[0] > 0 else None
    non_orient = is_non_orientable(F, _edges=edges)
    s = settings
    reasons = [str(r) for r in extra_reasons]
    if fold > s.max_foldover_fraction:
        reasons.append(f"foldovers: {100 * fold:.1f} % of the triangles are flipped "
                       f"(limit {100 * s.max_foldover_fraction:g} %)")
    if collapsed_area_fraction > s.max_collapsed_area_fraction:
        reasons.append(f"collapsed: {100 * collapsed_area_fraction:.2f} % of the surface area has (nearly) zero "
                       f"flat area (limit {100 * s.max_collapsed_area_fraction:g} %)")
    if non_orient:
        reasons.append("non-orientable surface (no consistent winding, e.g. a Moebius strip)")
    if inner is not None and inner > s.max_inner_loop_ratio:
        reasons.append(f"{len(loops)} boundary loops, the longest inner one {100 * inner:.0f} % of the outer "
                       f"(limit {100 * s.max_inner_loop_ratio:g} %): not a disk (a tube, or a scene)")
    dropped = int(sum(dropped_sizes))
    share = dropped / (dropped + len(V)) if dropped else 0.0
    if share > s.max_dropped_fraction:
        reasons.append(f"dropped: {100 * share:.1f} % of the vertices ({dropped} of {dropped + len(V)}) lie in "
                       f"{len(dropped_sizes)} separate piece{'s' if len(dropped_sizes) > 1 else ''} left out of the "
                       f"flattening (limit {100 * s.max_dropped_fraction:g} %); only the largest is flattened")
    if spectrum_share is not None and spectrum_share < s.min_spectrum_share:
        reasons.append(f"spectrum share {spectrum_share:.3f} below {s.min_spectrum_share:g}: the geodesic "
                       "distances are far from those of a flat surface")
    return Quality(verdict="warning" if reasons else "ok", reasons=tuple(reasons), foldover_fraction=fold,
                   collapsed_area_fraction=float(collapsed_area_fraction), non_orientable=non_orient,
                   boundary_loops=int(len(loops)), inner_loop_ratio=inner, spectrum_share=spectrum_share,
                   dropped_fraction=share)
