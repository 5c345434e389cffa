"""Triangulate a range-image grid into a mesh (the paper's (u, v) grid, Section VI).

Each 2x2 cell of valid pixels becomes two triangles split along the shorter
3D diagonal; cells with an invalid corner are dropped; triangles spanning a
depth jump (flying pixels at silhouettes) are dropped; only the largest
edge-connected component is kept, with no pinch vertex
(:func:`flatscan.core.mesh.gridpinch.keep_manifold_component`).

The cells, the depth-jump rule, the components (union-find) and the pixel
footprint estimate run in compiled kernels (numba), a few passes over the
grid: a 1280x1024 capture triangulates in about 0.1 s with the triangle
arrays as the only large temporaries (the numpy version took 2-7 s and
389 MB, its footprint estimate 19 s and 1.2 GB). The results are those of the
numpy version, bit for bit (the tests keep it as the reference). The
edge-connected component and its pinch vertices are found afterwards, in
one compiled pass over the triangles (:mod:`flatscan.core.mesh.gridpinch`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from flatscan.core.mesh.gridpinch import keep_manifold_component

__all__ = ["GridMesh", "triangulate_grid"]


# Grid length of a diagonal edge, as np.hypot gives it (the jump rule's factor).
_SQRT2 = float(np.hypot(1.0, 1.0))


@njit(cache=True, nogil=True)
def _dist(P, i, j):
    # the operation order of np.linalg.norm(P[i] - P[j]): ((dx^2 + dy^2) + dz^2)
    dx = P[i, 0] - P[j, 0]
    dy = P[i, 1] - P[j, 1]
    dz = P[i, 2] - P[j, 2]
    return np.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, nogil=True)
def _cut(P, fp, i, j, length, jump, grid_len):
    """Depth-jump rule for edge (i, j) of the given length: longer than
    jump * max footprint * grid length; a missing footprint (NaN) never cuts
    (``np.fmax`` picks the other one)."""
    fi = fp[i]
    fj = fp[j]
    if np.isnan(fi):
        scale = fj
    elif np.isnan(fj):
        scale = fi
    else:
        scale = max(fi, fj)
    return length > jump * scale * grid_len


@njit(cache=True, nogil=True)
def _grid_triangles(P, mask, fp, H, W, jump, use_jump, sqrt2):
    """Two triangles per valid 2x2 cell, cut triangles dropped.

    Returns ``(T, n_before)``: ``T`` (k, 3) int64 pixel indices in the order
    first triangles of all valid cells (row-major), then second triangles;
    ``n_before`` the count before the depth-jump rule. A pixel is valid when
    ``mask`` is set and its point is finite.
    """
    n = H * W
    m = np.empty(n, np.bool_)
    for i in range(n):
        m[i] = mask[i] and np.isfinite(P[i, 0]) and np.isfinite(P[i, 1]) and np.isfinite(P[i, 2])
    ncell = 0
    for r in range(H - 1):
        for c in range(W - 1):
            a = r * W + c
            if m[a] and m[a + 1] and m[a + W] and m[a + W + 1]:
                ncell += 1
    T = np.empty((2 * ncell, 3), np.int64)
    T2 = np.empty((ncell, 3), np.int64)  # second triangles, appended after the first ones
    k1 = 0
    k2 = 0
    for r in range(H - 1):
        for c in range(W - 1):
            a = r * W + c
            b = a + 1
            cc = a + W
            d = a + W + 1
            if not (m[a] and m[b] and m[cc] and m[d]):
                continue
            ad = _dist(P, a, d)
            bc = _dist(P, b, cc)
            # Counter-clockwise in (u, v) = (col, row): a(0,0) b(1,0) c(0,1) d(1,1).
            if ad <= bc:
                i1, j1, l1, i2, j2, l2 = a, d, cc, a, b, d
                diag = ad
            else:
                i1, j1, l1, i2, j2, l2 = a, b, cc, b, d, cc
                diag = bc
            keep1 = True
            keep2 = True
            if use_jump:
                cut_ab = _cut(P, fp, a, b, _dist(P, a, b), jump, 1.0)
                cut_cd = _cut(P, fp, cc, d, _dist(P, cc, d), jump, 1.0)
                cut_ac = _cut(P, fp, a, cc, _dist(P, a, cc), jump, 1.0)
                cut_bd = _cut(P, fp, b, d, _dist(P, b, d), jump, 1.0)
                if ad <= bc:
                    cut_diag = _cut(P, fp, a, d, diag, jump, sqrt2)
                    keep1 = not (cut_diag or cut_cd or cut_ac)  # a d c
                    keep2 = not (cut_ab or cut_bd or cut_diag)  # a b d
                else:
                    cut_diag = _cut(P, fp, b, cc, diag, jump, sqrt2)
                    keep1 = not (cut_ab or cut_diag or cut_ac)  # a b c
                    keep2 = not (cut_bd or cut_cd or cut_diag)  # b d c
            if keep1:
                T[k1, 0], T[k1, 1], T[k1, 2] = i1, j1, l1
                k1 += 1
            if keep2:
                T2[k2, 0], T2[k2, 1], T2[k2, 2] = i2, j2, l2
                k2 += 1
    for t in range(k2):
        for q in range(3):
            T[k1 + t, q] = T2[t, q]
    return T[:k1 + k2], 2 * ncell


@njit(cache=True, nogil=True)
def _find(parent, v):
    while parent[v] != v:
        parent[v] = parent[parent[v]]
        v = parent[v]
    return v


@njit(cache=True, nogil=True)
def _components(T, npix, union):
    """Vertices of ``T`` and their connected components through shared triangles.

    Returns ``used`` (the pixels used by ``T``, sorted), ``local`` (each
    pixel's rank in ``used``, -1 if unused), ``labels`` (component of each
    used vertex, numbered in the order of their lowest vertex, as scipy's
    ``connected_components`` numbers them) and ``sizes`` (vertices per label).
    Without ``union`` every vertex gets label 0 (one size): the caller
    finds the pieces across edges instead.
    """
    local = np.full(npix, -1, np.int64)
    for t in range(T.shape[0]):
        for q in range(3):
            local[T[t, q]] = 0
    n = 0
    for i in range(npix):
        if local[i] == 0:
            local[i] = n
            n += 1
    used = np.empty(n, np.int64)
    for i in range(npix):
        if local[i] >= 0:
            used[local[i]] = i
    if not union:
        return used, local, np.zeros(n, np.int64), np.full(1, n, np.int64)
    # union-find, the root of a set is its lowest vertex
    parent = np.arange(n)
    for t in range(T.shape[0]):
        r0 = _find(parent, local[T[t, 0]])
        for q in range(1, 3):
            rq = _find(parent, local[T[t, q]])
            if rq != r0:
                if rq < r0:
                    parent[r0] = rq
                    r0 = rq
                else:
                    parent[rq] = r0
    root_label = np.full(n, -1, np.int64)
    labels = np.empty(n, np.int64)
    ncomp = 0
    for v in range(n):
        root = _find(parent, v)
        if root_label[root] < 0:
            root_label[root] = ncomp
            ncomp += 1
        labels[v] = root_label[root]
    sizes = np.zeros(ncomp, np.int64)
    for v in range(n):
        sizes[labels[v]] += 1
    return used, local, labels, sizes


@njit(cache=True, nogil=True)
def _final_faces(T, local, labels, keep):
    """Triangles of component ``keep`` (every one if -1) in its own vertex
    numbering (kept vertices in pixel order), triangle order preserved."""
    n = labels.shape[0]
    remap = np.full(n, -1, np.int64)
    k = 0
    for v in range(n):
        if keep < 0 or labels[v] == keep:
            remap[v] = k
            k += 1
    cnt = 0
    for t in range(T.shape[0]):
        if remap[local[T[t, 0]]] >= 0:
            cnt += 1
    F = np.empty((cnt, 3), np.int64)
    k = 0
    for t in range(T.shape[0]):
        if remap[local[T[t, 0]]] >= 0:
            for q in range(3):
                F[k, q] = remap[local[T[t, q]]]
            k += 1
    return F

@njit(cache=True, nogil=True)
def _nan_min(a, b):
    # np.minimum: NaN propagates
    if np.isnan(a) or np.isnan(b):
        return np.nan
    return min(a, b)


@njit(cache=True, nogil=True)
def _footprint_kernel(points, mask):
    """:func:`grid_footprint` (the shortest valid 4-neighbour distance, then a
    5x5 NaN-ignoring median), with the arithmetic of its numpy version: the
    median of an even count is the mean of the two middle values."""
    H, W = mask.shape
    best = np.full((H, W), np.inf)
    for r in range(H):
        for c in range(W):
            for dr, dc in ((1, 0), (0, 1)):
                r2 = r + dr
                c2 = c + dc
                if r2 >= H or c2 >= W or not (mask[r, c] and mask[r2, c2]):
                    continue
                dx = points[r, c, 0] - points[r2, c2, 0]
                dy = points[r, c, 1] - points[r2, c2, 1]
                dz = points[r, c, 2] - points[r2, c2, 2]
                d = np.sqrt(dx * dx + dy * dy + dz * dz)
                best[r, c] = _nan_min(best[r, c], d)
                best[r2, c2] = _nan_min(best[r2, c2], d)
    for r in range(H):
        for c in range(W):
            if not (mask[r, c] and np.isfinite(best[r, c])):
                best[r, c] = np.nan
    med = np.full((H, W), np.nan)
    win = np.empty(25)
    for r in range(H):
        for c in range(W):
            if not mask[r, c]:
                continue
            k = 0
            for i in range(max(r - 2, 0), min(r + 3, H)):
                for j in range(max(c - 2, 0), min(c + 3, W)):
                    v = best[i, j]
                    if not np.isnan(v):
                        # insertion sort as the values arrive
                        q = k
                        while q > 0 and win[q - 1] > v:
                            win[q] = win[q - 1]
                            q -= 1
                        win[q] = v
                        k += 1
            if k > 0:
                h = k // 2
                lo = h if k % 2 == 1 else h - 1
                med[r, c] = (win[lo] + win[h]) / 2.0
    return med


@dataclass(frozen=True, eq=False)
class GridMesh:
    """A triangle mesh built on a range-image grid.

    Attributes
    ----------
    V : ndarray, shape (n, 3), float64
        Vertex positions, x/y/z in metres (scanner frame).
    F : ndarray, shape (m, 3), int64
        Triangles as vertex indices, counter-clockwise in the (u, v) plane
        where ``u = col`` and ``v = row`` (so a flattening that keeps the
        (u, v) orientation has positive signed area for every triangle).
    vertex_pixel : ndarray, shape (n, 2), int64
        ``(row, col)`` pixel of each vertex.
    pixel_vertex : ndarray, shape (H, W), int64
        Vertex index of each pixel, ``-1`` where the pixel is not a vertex.
    component_sizes : tuple of int
        Vertex counts of all edge-connected components before only the
        largest was kept, largest first (with ``keep="all"``: of the
        components through shared vertices).
    cut_triangles : int
        Triangles dropped by the depth-jump rule.
    nonmanifold_vertices, hinged_pieces, hinged_triangles, fan_triangles : int
        What :func:`flatscan.core.mesh.gridpinch.keep_manifold_component`
        resolved: pinch vertices found, pieces touching the kept one at a
        vertex only (and their triangles) dropped, triangles of the smaller
        fans at a pinch vertex dropped.
    """

    V: np.ndarray
    F: np.ndarray
    vertex_pixel: np.ndarray
    pixel_vertex: np.ndarray
    component_sizes: tuple[int, ...]
    cut_triangles: int
    nonmanifold_vertices: int = 0
    hinged_pieces: int = 0
    hinged_triangles: int = 0
    fan_triangles: int = 0

    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape ``(H, W)``."""
        return self.pixel_vertex.shape

    @property
    def n_vertices(self) -> int:
        return int(self.V.shape[0])

    @property
    def n_triangles(self) -> int:
        return int(self.F.shape[0])


def grid_footprint(points: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Estimate the surface footprint of each pixel from a point grid.

    Used when the capture has no camera model (point grids). The footprint of
    a pixel is the shortest 3D distance to a valid 4-neighbour, smoothed by a
    5x5 median so that a silhouette pixel borrows its surface neighbours'.

    Parameters
    ----------
    points : ndarray, shape (H, W, 3), float64
        x/y/z in metres, any value where ``mask`` is False.
    mask : ndarray, shape (H, W), bool
        Valid pixels.

    Returns
    -------
    ndarray, shape (H, W), float64
        Metres per pixel, NaN where no estimate exists.
    """
    points = np.asarray(points, dtype=np.float64)
    mask = np.asarray(mask, dtype=bool)
    return _footprint_kernel(points, mask)


def triangulate_grid(
    points: np.ndarray,
    mask: np.ndarray,
    *,
    footprint: np.ndarray | None = None,
    jump_factor: float = 5.0,
    keep: str = "largest",
) -> GridMesh:
    """Triangulate a grid of 3D points.

    Parameters
    ----------
    points : ndarray, shape (H, W, 3), float64
        x/y/z in metres for each ``(row, col)`` pixel; ignored where ``mask``
        is False.
    mask : ndarray, shape (H, W), bool
        Valid pixels.
    footprint : ndarray, shape (H, W), float64, optional
        Surface footprint of a pixel in metres (``z / f`` for a pinhole
        camera, the pitch for an orthographic grid). Estimated from the
        points by :func:`grid_footprint` when omitted.
    jump_factor : float, keyword-only
        ``k`` of the depth-jump rule: a triangle is dropped when one of its
        edges is longer than ``k`` times the larger footprint of its two end
        pixels, times the edge's grid length (1 along rows/columns, sqrt(2)
        along a diagonal). ``inf`` disables the rule.
    keep : {"largest", "all"}, keyword-only
        Keep only the largest edge-connected component, pinch vertices
        resolved (default), or every triangle.

    Returns
    -------
    GridMesh

    Raises
    ------
    ValueError
        If the shapes disagree, ``jump_factor`` is not positive, or no
        triangle survives.
    """
    points = np.asarray(points, dtype=np.float64)
    mask = np.asarray(mask, dtype=bool)
    if points.ndim != 3 or points.shape[2] != 3:
        raise ValueError(f"points: expected shape (H, W, 3), got {points.shape}")
    if mask.shape != points.shape[:2]:
        raise ValueError(f"mask: expected shape {points.shape[:2]}, got {mask.shape}")
    if not (jump_factor > 0):
        raise ValueError(f"jump_factor: expected a positive number, got {jump_factor!r}")
    if keep not in ("largest", "all"):
        raise ValueError(f"keep: expected 'largest' or 'all', got {keep!r}")
    H, W = mask.shape
    if footprint is None:
        footprint = grid_footprint(points, mask & np.isfinite(points).all(axis=-1))
    footprint = np.asarray(footprint, dtype=np.float64)
    if footprint.shape != mask.shape:
        raise ValueError(f"footprint: expected shape {mask.shape}, got {footprint.shape}")

    P = points.reshape(-1, 3)
    use_jump = bool(np.isfinite(jump_factor))
    T, n_before = _grid_triangles(P, np.ascontiguousarray(mask).ravel(), np.ascontiguousarray(footprint).ravel(), H, W,
                                  float(jump_factor), use_jump, _SQRT2)
    cut = n_before - len(T)
    if len(T) == 0 and n_before:
        raise ValueError(
            f"no triangle survives the depth-jump cut: each of the {n_before} triangles of valid pixels has an edge "
            f"longer than {jump_factor:g} pixel footprints (mesh.jump_factor); pixels much longer one way than "
            "the other (a camera with fx and fy far apart) or a wrong footprint make every edge a jump: check the "
            "camera, or raise mesh.jump_factor")
    if len(T) == 0:
        raise ValueError("no triangle survives: the mask has no 2x2 block of valid, connected pixels")

    # Connected components through shared triangle vertices; labels in the
    # order of their lowest vertex, as scipy's connected_components numbers them.
    # (With keep="largest" the pieces are found across edges afterwards: no union-find here.)
    used, local, labels, sizes = _components(T, H * W, keep == "all")
    order = np.argsort(-sizes, kind="stable")
    # Every piece: the largest one is chosen across edges, not vertices, at the end.
    F = _final_faces(T, local, labels, -1)
    del T, local

    pixel_vertex = np.full((H, W), -1, np.int64)
    pixel_vertex.ravel()[used] = np.arange(len(used))
    vertex_pixel = np.stack([used // W, used % W], axis=1).astype(np.int64)
    V = P[used]
    mesh = GridMesh(
        V=V,
        F=F,
        vertex_pixel=vertex_pixel,
        pixel_vertex=pixel_vertex,
        component_sizes=tuple(int(s) for s in sizes[order]),
        cut_triangles=int(cut),
    )
    # Components across edges, not vertices: a piece hinged at one pixel collapses when flattened.
    return keep_manifold_component(mesh) if keep == "largest" else mesh
