"""Triangulate a range-image grid into a mesh (the paper's (u, v) grid, Section VI).

Each 2x2 cell of valid pixels becomes two triangles split along the shorter
3D diagonal; cells with an invalid corner are dropped; triangles spanning a
depth jump (flying pixels at silhouettes) are dropped; only the largest
edge-connected component is kept, with no pinch vertex
(:func:`flatscan.core.mesh.manifold.keep_manifold_component`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from flatscan.core.mesh.manifold import keep_manifold_component

__all__ = ["GridMesh", "triangulate_grid"]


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
        What :func:`flatscan.core.mesh.manifold.keep_manifold_component`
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
    H, W = mask.shape
    best = np.full((H, W), np.inf)
    for axis in (0, 1):
        a = [slice(None)] * 2
        b = [slice(None)] * 2
        a[axis] = slice(0, -1)
        b[axis] = slice(1, None)
        a, b = tuple(a), tuple(b)
        ok = mask[a] & mask[b]
        d = np.linalg.norm(points[a] - points[b], axis=-1)
        d = np.where(ok, d, np.inf)
        best[a] = np.minimum(best[a], d)
        best[b] = np.minimum(best[b], d)
    best[~np.isfinite(best)] = np.nan
    best[~mask] = np.nan
    padded = np.pad(best, 2, constant_values=np.nan)
    win = np.lib.stride_tricks.sliding_window_view(padded, (5, 5))
    with np.errstate(all="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            med = np.nanmedian(win.reshape(H, W, 25), axis=-1)
    med[~mask] = np.nan
    return med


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
    mask = mask & np.isfinite(points).all(axis=-1)
    H, W = mask.shape
    if footprint is None:
        footprint = grid_footprint(points, mask)
    footprint = np.asarray(footprint, dtype=np.float64)
    if footprint.shape != mask.shape:
        raise ValueError(f"footprint: expected shape {mask.shape}, got {footprint.shape}")

    idx = np.arange(H * W).reshape(H, W)
    # cell corners: a=(r,c) b=(r,c+1) c=(r+1,c) d=(r+1,c+1)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    m = mask.ravel()
    cell_ok = m[a] & m[b] & m[c] & m[d]
    a, b, c, d = a[cell_ok], b[cell_ok], c[cell_ok], d[cell_ok]
    P = points.reshape(-1, 3)
    ad = np.linalg.norm(P[a] - P[d], axis=1)
    bc = np.linalg.norm(P[b] - P[c], axis=1)
    split_ad = ad <= bc
    # Counter-clockwise in (u, v) = (col, row): a(0,0) b(1,0) c(0,1) d(1,1).
    t1 = np.where(split_ad[:, None], np.stack([a, d, c], 1), np.stack([a, b, c], 1))
    t2 = np.where(split_ad[:, None], np.stack([a, b, d], 1), np.stack([b, d, c], 1))
    T = np.concatenate([t1, t2])
    n_before = len(T)

    if np.isfinite(jump_factor) and len(T):
        fp = footprint.ravel()
        rows, cols = T // W, T % W
        keep_tri = np.ones(len(T), bool)
        for i, j in ((0, 1), (1, 2), (2, 0)):
            length = np.linalg.norm(P[T[:, i]] - P[T[:, j]], axis=1)
            grid_len = np.hypot(rows[:, i] - rows[:, j], cols[:, i] - cols[:, j])
            scale = np.fmax(fp[T[:, i]], fp[T[:, j]])
            # A missing footprint (NaN) never cuts.
            with np.errstate(invalid="ignore"):
                bad = length > jump_factor * scale * grid_len
            keep_tri &= ~bad
        T = T[keep_tri]
    cut = n_before - len(T)
    if len(T) == 0:
        raise ValueError("no triangle survives: the mask has no 2x2 block of valid, connected pixels")

    # Connected components through shared triangle vertices.
    used = np.unique(T)
    local = np.full(H * W, -1, np.int64)
    local[used] = np.arange(len(used))
    TL = local[T]
    e = np.concatenate([TL[:, [0, 1]], TL[:, [1, 2]]])
    g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(len(used), len(used)))
    ncomp, labels = connected_components(g, directed=False)
    sizes = np.bincount(labels, minlength=ncomp)
    order = np.argsort(-sizes, kind="stable")

    pixel_vertex = np.full((H, W), -1, np.int64)
    pixel_vertex.ravel()[used] = np.arange(len(used))
    vertex_pixel = np.stack([used // W, used % W], axis=1).astype(np.int64)
    V = P[used].copy()
    mesh = GridMesh(
        V=V,
        F=TL.astype(np.int64),
        vertex_pixel=vertex_pixel,
        pixel_vertex=pixel_vertex,
        component_sizes=tuple(int(s) for s in sizes[order]),
        cut_triangles=int(cut),
    )
    # Components across edges, not vertices: a piece hinged at one pixel collapses when flattened.
    return keep_manifold_component(mesh) if keep == "largest" else mesh
