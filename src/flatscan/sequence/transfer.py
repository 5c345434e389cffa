"""One flattening for every frame: each frame's vertices get their (s, t) from the reference's, through 3D.

After :mod:`flatscan.sequence.register` has carried a frame's surface into
the reference's camera frame, every frame vertex looks for the closest point
of the reference surface (:func:`closest_points`). Where one passes a
distance and a normal test, and does not lie on the reference's boundary
edge, the vertex takes the reference's (s, t) there, interpolated
barycentrically: the same surface point has the same (s, t) in every frame,
to the accuracy of the registration (:func:`transfer_st`).

The parts of a frame the reference does not see keep the shape of the
frame's own flattening: its own (s, t) are brought over by the 2D rigid
motion that best fits the matched vertices, plus a correction that equals
the matched vertices' misfit and continues it harmonically (the mesh's
graph Laplacian) across the unmatched ones, so the two kinds meet without
a seam (:func:`extend_st`).

:func:`residual_on_canvas` writes the result as the sequence's motion of
the flat plane (:mod:`flatscan.sequence.transform`): a
:class:`~flatscan.sequence.transform.RigidST` and a dense
:class:`~flatscan.sequence.transform.Residual` on the reference canvas with
``st_own = rigid^-1(st_ref + d(st_ref))``, the form every output of a frame
is rewritten through (:func:`flatscan.sequence.rewrite.rewrite_frame`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flatscan.sequence.transform import Residual, RigidST

__all__ = ["Match", "closest_points", "transfer_st", "fit_rigid_st", "extend_st", "residual_on_canvas",
           "compose_residuals"]


@dataclass(frozen=True, eq=False)
class Match:
    """Closest points of query points on a triangle mesh (:func:`closest_points`).

    Attributes
    ----------
    triangle : ndarray, shape (n,), int64
        The triangle holding the closest point.
    bary : ndarray, shape (n, 3), float64
        Its barycentric weights on that triangle's corners.
    distance : ndarray, shape (n,), float64
        Signed distance along the triangle's unit normal, metres (point minus closest point).
    ok : ndarray, shape (n,), bool
        Passed the distance, normal and boundary tests.
    """

    triangle: np.ndarray
    bary: np.ndarray
    distance: np.ndarray
    ok: np.ndarray


def _vertex_faces(F: np.ndarray, n: int) -> np.ndarray:
    """(n, k) triangles at each vertex, padded with -1 (k = the largest valence)."""
    flat = F.ravel()
    order = np.argsort(flat, kind="stable")
    counts = np.bincount(flat, minlength=n)
    k = int(counts.max()) if len(counts) else 0
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    out = np.full((n, max(k, 1)), -1, np.int64)
    rank = np.arange(len(flat)) - np.repeat(start, counts)
    out[flat[order], rank] = order // 3
    return out


def closest_points(X: np.ndarray, NX: np.ndarray, V: np.ndarray, F: np.ndarray, *, max_dist: float,
                   max_angle_deg: float = 45.0, boundary: np.ndarray | None = None, tree=None) -> Match:
    """Closest points of ``X`` on the mesh ``(V, F)``, tested (see :class:`Match`).

    The candidates are the triangles around the nearest vertex (a KD-tree,
    SciPy). Where the foot of the perpendicular on a candidate's plane falls
    inside it, that is the closest point; elsewhere the closest point lies on
    a candidate's edge (each edge's segment projection, clamped to its ends).
    Written out here rather than taken from trimesh
    (:func:`trimesh.triangles.closest_point` does the same), whose import
    brings in its whole package: 2 to 7 s on this machine, more than the
    whole transfer.

    Parameters
    ----------
    X, NX : ndarray, shape (n, 3), float64
        Query points (x/y/z metres, the mesh's frame) and their unit normals.
    V, F : ndarray, shapes (m, 3) float64 and (f, 3) int64
        The mesh.
    max_dist : float, keyword-only
        Largest distance of a match, metres.
    max_angle_deg : float, keyword-only
        Largest angle between a query normal and the matched triangle's.
    boundary : ndarray, shape (m,), bool, optional, keyword-only
        Mesh vertices on its boundary: a match whose nearest vertex is one is
        refused (beyond the mesh's edge every point's closest point is on it).
    """
    from scipy.spatial import cKDTree

    from flatscan.core.geometry import face_normals

    if not max_dist > 0:
        raise ValueError(f"max_dist: expected a positive distance, got {max_dist!r}")
    X, NX = np.asarray(X, np.float64), np.asarray(NX, np.float64)
    tree = cKDTree(V) if tree is None else tree
    _, nv = tree.query(X)
    cand = _vertex_faces(F, len(V))[nv]  # (n, k): the triangles around the nearest vertex
    n, k = cand.shape
    # First the foot of the perpendicular on each candidate's plane: where it falls inside the
    # triangle, it is the closest point of that triangle (the common case, done in numpy).
    c = np.maximum(cand, 0)
    A, B, C = V[F[c, 0]], V[F[c, 1]], V[F[c, 2]]  # (n, k, 3)
    e0, e1, w = B - A, C - A, X[:, None, :] - A
    d00, d01, d11 = (e0 * e0).sum(-1), (e0 * e1).sum(-1), (e1 * e1).sum(-1)
    d20, d21 = (w * e0).sum(-1), (w * e1).sum(-1)
    den = d00 * d11 - d01 * d01
    with np.errstate(divide="ignore", invalid="ignore"):
        b1 = (d11 * d20 - d01 * d21) / den
        b2 = (d00 * d21 - d01 * d20) / den
    b0 = 1.0 - b1 - b2
    inside = (cand >= 0) & (den > 0) & (b0 >= -1e-9) & (b1 >= -1e-9) & (b2 >= -1e-9)
    foot = A + b1[..., None] * e0 + b2[..., None] * e1
    dist = np.where(inside, np.linalg.norm(X[:, None, :] - foot, axis=-1), np.inf)
    best = np.argmin(dist, axis=1)
    rows = np.arange(n)
    tri = cand[rows, best]
    closest = foot[rows, best]
    bary = np.stack([b0[rows, best], b1[rows, best], b2[rows, best]], 1)
    d_best = dist[rows, best]
    # The rest (the foot outside every candidate: near an edge, a crease or the boundary): the closest
    # point then lies on a candidate's edge -- each edge's segment projection, clamped to its ends.
    rest = np.flatnonzero(~np.isfinite(d_best))
    if len(rest):
        P = X[rest][:, None, None, :]  # (r, 1, 1, 3)
        corner = np.stack([A[rest], B[rest], C[rest]], 2)  # (r, k, 3 corners, 3)
        a, b = corner, np.roll(corner, -1, axis=2)  # edges AB, BC, CA
        ab = b - a
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.clip(((P - a) * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
        u = np.nan_to_num(u)
        q = a + u[..., None] * ab
        dd = np.linalg.norm(P - q, axis=-1)  # (r, k, 3)
        dd[cand[rest] < 0] = np.inf
        flat = dd.reshape(len(rest), -1).argmin(1)
        kk, ee = np.divmod(flat, 3)
        r_ = np.arange(len(rest))
        tri[rest] = cand[rest, kk]
        closest[rest] = q[r_, kk, ee]
        d_best[rest] = dd[r_, kk, ee]
        bb = np.zeros((len(rest), 3))
        bb[r_, ee] = 1.0 - u[r_, kk, ee]
        bb[r_, (ee + 1) % 3] = u[r_, kk, ee]
        bary[rest] = bb
    fn = face_normals(V, F[tri])
    fn /= np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-300)
    signed = ((X - closest) * fn).sum(1)
    ok = (d_best <= max_dist) & ((NX * fn).sum(1) >= math.cos(math.radians(max_angle_deg)))
    if boundary is not None:
        ok &= ~np.asarray(boundary, bool)[nv]
    return Match(triangle=tri, bary=bary, distance=signed, ok=ok)


def transfer_st(match: Match, F_ref: np.ndarray, ST_ref: np.ndarray) -> np.ndarray:
    """The reference's (s, t) at each matched point, shape (n, 2) metres; NaN where ``match.ok`` is False."""
    st = np.einsum("nk,nkd->nd", match.bary, np.asarray(ST_ref, np.float64)[F_ref[match.triangle]])
    st[~match.ok] = np.nan
    st[~np.isfinite(st).all(1)] = np.nan
    return st


def fit_rigid_st(own: np.ndarray, ref: np.ndarray) -> RigidST:
    """The 2D rigid motion (no scale, no reflection) that best carries ``own`` (n, 2) onto ``ref`` (least squares)."""
    own, ref = np.asarray(own, np.float64), np.asarray(ref, np.float64)
    if len(own) < 3:
        raise ValueError(f"own, ref: expected at least 3 matched points, got {len(own)}")
    co, cr = own.mean(0), ref.mean(0)
    H = (own - co).T @ (ref - cr)
    a = math.atan2(H[0, 1] - H[1, 0], H[0, 0] + H[1, 1])
    R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    shift = cr - R @ co
    return RigidST(math.degrees(a), (float(shift[0]), float(shift[1])))


def extend_st(F: np.ndarray, own_st: np.ndarray, st: np.ndarray, *, smooth: float = 0.0) -> tuple[np.ndarray, RigidST]:
    """Every vertex's reference (s, t): the matched ones' as given, the others' continued (module docstring).

    With ``e`` the misfit ``st - rigid(own_st)`` on the matched vertices, the
    correction ``c`` minimises ``sum_matched |c - e|^2 + smooth sum_edges
    |c_i - c_j|^2`` (one sparse solve, SciPy's SuperLU): with ``smooth = 0``
    the matched vertices keep their (s, t) exactly and the others get the
    harmonic continuation; a positive ``smooth`` also evens out the matched
    ones' noise (the difference of two metric flattenings of one surface is
    smooth; a range camera's depth noise, moving a closest point along a
    sloped surface, is not) over about ``sqrt(smooth)`` rings.

    Parameters
    ----------
    F : ndarray, shape (m, 3), int64
        The frame's triangles.
    own_st : ndarray, shape (n, 2), float64
        The frame's own flattening, metres (NaN where it has none).
    st : ndarray, shape (n, 2), float64
        The transferred reference (s, t) (NaN where unmatched).
    smooth : float, keyword-only
        The weight of the smoothness term (>= 0).

    Returns
    -------
    (st_all, rigid)
        ``st_all`` (n, 2) with every vertex that has an own (s, t) filled;
        ``rigid`` the own -> reference fit on the matched vertices.
    """
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    if not smooth >= 0:
        raise ValueError(f"smooth: expected a weight >= 0, got {smooth!r}")
    n = len(own_st)
    have = np.isfinite(own_st).all(1)
    known = have & np.isfinite(st).all(1)
    rigid = fit_rigid_st(own_st[known], st[known])
    base = np.where(have[:, None], own_st @ rigid.R.T + np.asarray(rigid.shift), np.nan)
    out = st.copy()
    if smooth == 0 and not (have & ~known).any():
        return out, rigid
    e = np.zeros((n, 2))
    e[known] = st[known] - base[known]
    i = np.concatenate([F[:, 0], F[:, 1], F[:, 2], F[:, 1], F[:, 2], F[:, 0]])
    j = np.concatenate([F[:, 1], F[:, 2], F[:, 0], F[:, 0], F[:, 1], F[:, 2]])
    A = sp.coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)).tocsr()
    A.data[:] = 1.0
    L = sp.diags(np.asarray(A.sum(1)).ravel()) - A
    if smooth == 0:  # the matched fixed, the others harmonic
        unknown, fixed = np.flatnonzero(have & ~known), np.flatnonzero(known)
        M = (L[unknown][:, unknown] + 1e-8 * sp.identity(len(unknown))).tocsc()
        rhs = -(L[unknown][:, fixed] @ e[fixed])
        out[unknown] = base[unknown] + splu(M).solve(rhs)
        return out, rigid
    idx = np.flatnonzero(have)
    M = (sp.diags(known[idx].astype(np.float64) + 1e-8) + smooth * L[idx][:, idx]).tocsc()
    c = splu(M).solve(e[idx] * known[idx, None])
    out[idx] = base[idx] + c
    return out, rigid


def residual_on_canvas(F: np.ndarray, own_st: np.ndarray, ref_st: np.ndarray, rigid: RigidST, bounds,
                       size) -> tuple[Residual, np.ndarray]:
    """The motion ``own -> ref`` of a frame as ``rigid`` plus a dense residual on the reference canvas.

    The frame's mesh is drawn at its reference (s, t) with its own (s, t) as
    the attribute (:func:`flatscan.core.texture.raster.rasterize`), so each
    canvas pixel ``c`` it covers knows ``own(c)``; there ``d(c) = rigid(own(c))
    - c`` and :func:`~flatscan.sequence.transform.reference_to_frame` gives
    back ``own(c)``. Beyond the frame's coverage ``d`` continues by a
    normalised Gaussian fill (so that the fixed-point inverse
    :func:`~flatscan.sequence.transform.frame_to_reference` is defined at the
    frame's edge).

    Returns
    -------
    (Residual, covered)
        ``covered`` (h, w) bool: the canvas pixels the frame's mesh covers.
    """
    import cv2

    from flatscan.core.texture.raster import pixel_centers, rasterize

    ok = np.isfinite(own_st).all(1) & np.isfinite(ref_st).all(1)
    Fk = F[ok[F].all(1)]
    st = np.where(ok[:, None], ref_st, 0.0)
    r = rasterize(st, Fk, np.where(ok[:, None], own_st, 0.0), bounds=tuple(bounds), size=tuple(size))
    C = pixel_centers(bounds, size)
    cov = r.coverage
    d = np.zeros(tuple(size) + (2,), np.float64)
    d[cov] = r.values[cov] @ rigid.R.T + np.asarray(rigid.shift) - C[cov]
    m = cov.astype(np.float32)
    sigma = 3.0
    den = cv2.GaussianBlur(m, (0, 0), sigma)
    for k in range(2):
        num = cv2.GaussianBlur((d[..., k] * m).astype(np.float32), (0, 0), sigma)
        fill = np.where(den > 1e-4, num / np.maximum(den, 1e-4), 0.0)
        d[..., k] = np.where(cov, d[..., k], fill)
    return Residual(d=d.astype(np.float32), bounds=tuple(bounds), size=tuple(size)), cov


def compose_residuals(first: Residual, then: Residual) -> Residual:
    """The residual of ``then`` applied after ``first`` (both on one canvas): ``d(c) = d1(c) + d2(c + d1(c))``.

    With ``st_own = rigid^-1(z + d2(z))`` (``then``, e.g. the 3D transfer) and
    ``z = c + d1(c)`` (``first``, e.g. a 2D flow on the aligned textures).
    """
    from flatscan.sequence.transform import canvas_centers

    C = canvas_centers(first.bounds, first.size)
    z = C + first.d.astype(np.float64)
    return Residual(d=(first.d + then.at(z)).astype(np.float32), bounds=first.bounds, size=first.size)
