"""Landmark selection on the range-image grid (the paper's sub-grid, Sections IV and VI).

The paper flattens only a sparse set of key vertices: "25 x 25 points were
sampled uniformly on a regular grid in the range-image domain" (Section IV),
and the rest of the surface is interpolated patch by patch between
neighbouring selected vertices (Section VI, Figs. 6-7). Here the sub-grid is
laid over the pixel bounding box of the mesh (the kept component) and every
node is snapped to the nearest mesh vertex; nodes that fall in a hole or
outside the surface go missing, and the interpolation degrades gracefully
around them (:func:`flatscan.core.interpolate.bilinear_st`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Landmarks", "landmarks_on_fine", "landmarks_on_level", "select_landmarks"]

# A node whose nearest vertex is farther than this many sub-grid spacings is missing.
_RADIUS_SPACINGS = 0.5
# ... but never less than this many pixels, so that on a complete grid every node
# finds a vertex (the nearest integer pixel is at most sqrt(2)/2 away).
_RADIUS_MIN_PIXELS = 0.5 * np.sqrt(2.0) + 1e-9
# Candidates looked at per node when its nearest vertex is already taken.
_CANDIDATES = 9


@dataclass(frozen=True, eq=False)
class Landmarks:
    """Mesh vertices chosen as a regular sub-grid of the (u, v) grid.

    Landmark ``a`` (``0 <= a < k``) is the mesh vertex ``vertex[a]``, placed at
    node ``node[a] = (i, j)`` of the ``(gr, gc)`` sub-grid. Landmarks are in
    row-major node order.

    Attributes
    ----------
    vertex : ndarray, shape (k,), int64
        Mesh vertex id of each landmark (distinct).
    node : ndarray, shape (k, 2), int64
        ``(i, j)`` place of each landmark in the sub-grid, ``i`` along rows
        (v), ``j`` along columns (u).
    node_vertex : ndarray, shape (gr, gc), int64
        Landmark vertex id of each node, ``-1`` where the node is missing.
    node_pixel : ndarray, shape (gr, gc, 2), float64
        Nominal ``(row, col)`` pixel position of each node (uniform spacing,
        nodes on both ends of the bounding box), missing nodes included.
    pixel : ndarray, shape (k, 2), int64
        ``(row, col)`` pixel of each landmark's vertex (where it snapped to).
    """

    vertex: np.ndarray
    node: np.ndarray
    node_vertex: np.ndarray
    node_pixel: np.ndarray
    pixel: np.ndarray

    @property
    def grid_shape(self) -> tuple[int, int]:
        """Sub-grid shape ``(gr, gc)``."""
        return self.node_vertex.shape

    @property
    def k(self) -> int:
        """Number of landmarks."""
        return int(self.vertex.shape[0])

    @property
    def uv(self) -> np.ndarray:
        """``(u, v) = (col, row)`` of each landmark's vertex, shape (k, 2), float64."""
        return self.pixel[:, ::-1].astype(np.float64)


def _check_grid(grid) -> tuple[int, int]:
    try:
        gr, gc = (int(g) for g in grid)
        ok = all(float(g) == int(g) for g in grid)
    except (TypeError, ValueError):
        ok = False
    if not ok or gr < 2 or gc < 2:
        raise ValueError(f"grid: expected two integers >= 2 (rows, cols), got {grid!r}")
    return gr, gc


def _greedy_nearest(vpf: np.ndarray, nodes: np.ndarray, radius: float, kq: int) -> np.ndarray:
    """Vertex of every node (-1: missing): pairs by increasing distance, ties by node then vertex id."""
    from scipy.spatial import cKDTree  # the grid fast path does without; ~70 ms to import

    n_nodes = len(nodes)
    dist, cand = cKDTree(vpf).query(nodes, k=kq, distance_upper_bound=radius)
    dist = np.asarray(dist).reshape(n_nodes, kq)
    cand = np.asarray(cand).reshape(n_nodes, kq)
    node_id = np.broadcast_to(np.arange(n_nodes)[:, None], cand.shape)
    ok = np.isfinite(dist)  # cKDTree marks "none within radius" with inf / index n
    d, nd, cv = dist[ok], node_id[ok], cand[ok].astype(np.int64)
    node_vertex = np.full(n_nodes, -1, np.int64)
    order = np.lexsort((cv, nd, d))
    first = np.zeros(n_nodes, bool)
    taken_v: set[int] = set()
    for idx in order:  # at most gr*gc*9 pairs; a cheap greedy matching
        node = int(nd[idx])
        vert = int(cv[idx])
        if first[node] or vert in taken_v:
            continue
        first[node] = True
        taken_v.add(vert)
        node_vertex[node] = vert
    return node_vertex


def _nearest_in_windows(nodes: np.ndarray, pixel_vertex, radius: float, kq: int) -> np.ndarray | None:
    """:func:`_greedy_nearest` read off the pixel grid when no vertex lies within ``radius`` of two nodes.

    Then the greedy matching gives every node its nearest vertex within
    ``radius`` (strictly, as cKDTree's ``distance_upper_bound``), ties by
    vertex id, with the distances cKDTree computes (``sqrt(dr^2 + dc^2)``).
    None (use the tree) without a pixel map, when the windows are large, when
    a vertex lies at the radius to rounding, or when more than ``kq``
    vertices tie for a node's nearest (cKDTree would return only ``kq`` of them).
    """
    if not isinstance(pixel_vertex, np.ndarray) or pixel_vertex.ndim != 2:
        return None
    H, W = pixel_vertex.shape
    side = int(np.floor(2 * radius)) + 2
    if len(nodes) * side * side > 8_000_000:  # a few nodes over a large grid: the tree is cheaper
        return None
    o = np.arange(side)
    rr = np.floor(nodes[:, 0] - radius).astype(np.int64)[:, None] + o  # (N, side)
    cc = np.floor(nodes[:, 1] - radius).astype(np.int64)[:, None] + o
    inside = ((rr >= 0) & (rr < H))[:, :, None] & ((cc >= 0) & (cc < W))[:, None, :]
    v = np.where(inside, pixel_vertex[np.clip(rr, 0, H - 1)[:, :, None], np.clip(cc, 0, W - 1)[:, None, :]], -1)
    dr = (nodes[:, 0, None] - rr)[:, :, None]
    dc = (nodes[:, 1, None] - cc)[:, None, :]
    d2 = dr * dr + dc * dc
    if (np.abs(d2[v >= 0] - radius * radius) <= 1e-9 * radius * radius).any():
        return None
    d = np.where((v >= 0) & (d2 < radius * radius), np.sqrt(d2), np.inf).reshape(len(nodes), -1)
    v = v.reshape(len(nodes), -1)
    dmin = d.min(axis=1)
    tie = d == dmin[:, None]
    if (tie.sum(axis=1)[np.isfinite(dmin)] > kq).any():
        return None
    return np.where(np.isfinite(dmin), np.where(tie, v, np.iinfo(np.int64).max).min(axis=1), -1).astype(np.int64)


def select_landmarks(mesh, *, grid: tuple[int, int] = (25, 25)) -> Landmarks:
    """Choose landmarks as a regular sub-grid snapped to mesh vertices.

    A ``(gr, gc)`` grid of nodes is placed uniformly in (u, v) over the pixel
    bounding box of the mesh's vertices (nodes on both ends of the box, as in
    the paper's 25 x 25 sub-grid, Section IV). Each node is snapped to the
    nearest vertex in pixel distance. A node is *missing* when no free vertex
    lies within ``max(spacing / 2, sqrt(2) / 2)`` pixels, where ``spacing`` is
    the smaller of the row and column spacings of the nodes: the node is in a
    hole or outside the surface.

    Landmarks are distinct. When two nodes would snap to the same vertex
    (only when the sub-grid is about as dense as the pixels), pairs are
    assigned greedily by increasing pixel distance (ties by node, then
    vertex id): the closer node keeps the vertex, the other takes its next
    nearest free vertex within the radius, or goes missing.

    Parameters
    ----------
    mesh : GridMesh
        The triangulated scan; its ``vertex_pixel`` (n, 2) ``(row, col)``
        is used.
    grid : (int, int), keyword-only
        Sub-grid shape ``(gr, gc)``: nodes along rows (v) and along columns
        (u). Both at least 2.

    Returns
    -------
    Landmarks

    Raises
    ------
    ValueError
        If ``grid`` is not two integers >= 2, or fewer than 3 landmarks
        survive.
    """
    gr, gc = _check_grid(grid)
    vp = np.asarray(mesh.vertex_pixel)
    if vp.ndim != 2 or vp.shape[1] != 2 or vp.shape[0] == 0:
        raise ValueError(f"mesh: expected vertex_pixel of shape (n, 2) with n >= 1, got {vp.shape}")
    vpf = vp.astype(np.float64)
    r0, c0 = vpf.min(axis=0)
    r1, c1 = vpf.max(axis=0)
    rows = np.linspace(r0, r1, gr)
    cols = np.linspace(c0, c1, gc)
    node_pixel = np.stack(np.meshgrid(rows, cols, indexing="ij"), axis=-1)  # (gr, gc, 2)
    spacing = min((r1 - r0) / (gr - 1), (c1 - c0) / (gc - 1))
    radius = max(_RADIUS_SPACINGS * spacing, _RADIUS_MIN_PIXELS)

    n_nodes = gr * gc
    kq = min(_CANDIDATES, vpf.shape[0])
    node_vertex = None
    if _RADIUS_SPACINGS * spacing >= _RADIUS_MIN_PIXELS:  # discs of the nodes disjoint: no vertex is shared
        node_vertex = _nearest_in_windows(node_pixel.reshape(-1, 2), getattr(mesh, "pixel_vertex", None), radius, kq)
    if node_vertex is None:
        node_vertex = _greedy_nearest(vpf, node_pixel.reshape(-1, 2), radius, kq)

    present = np.flatnonzero(node_vertex >= 0)
    if present.size < 3:
        raise ValueError(
            f"grid: fewer than 3 landmarks survive ({present.size} of {n_nodes} nodes "
            f"found a vertex within {radius:.3g} pixels)"
        )
    node = np.stack(np.unravel_index(present, (gr, gc)), axis=1).astype(np.int64)
    vertex = node_vertex[present].copy()
    return Landmarks(
        vertex=vertex,
        node=node,
        node_vertex=node_vertex.reshape(gr, gc),
        node_pixel=node_pixel,
        pixel=vp[vertex].astype(np.int64),
    )


def landmarks_on_level(lm: Landmarks, level) -> Landmarks:
    """Full-resolution landmarks moved to the nearest vertex of a coarse level (lattice frame).

    The nodes are those of the full mesh's sub-grid (over its own bounding
    box), so the coarse flattening uses the same nominal landmarks as a
    full-resolution one would; each moves by at most about ``step / sqrt(2)``
    pixels. A node whose nearest coarse vertex is farther than half the node
    spacing, or already taken by an earlier node, goes missing.

    Parameters
    ----------
    lm : Landmarks
        On the full-resolution grid (``(row, col)`` pixels).
    level : CoarseLevel
        :func:`flatscan.core.mesh.decimate.coarse_level` of that grid.

    Returns
    -------
    Landmarks
        Vertex ids of ``level.mesh``; pixels in lattice ``(i, j)`` units.

    Raises
    ------
    ValueError
        When fewer than 3 landmarks survive.
    """
    from scipy.spatial import cKDTree

    gr, gc = lm.grid_shape
    rows, cols = lm.node_pixel[:, 0, 0], lm.node_pixel[0, :, 1]
    spacing = min(np.ptp(rows) / (gr - 1), np.ptp(cols) / (gc - 1))
    radius = max(0.5 * spacing, level.step / np.sqrt(2.0) + 1e-9)
    dist, cv = cKDTree(level.pixel.astype(np.float64)).query(lm.pixel.astype(np.float64))
    ok = dist <= radius
    _, first = np.unique(np.where(ok, cv, -1 - np.arange(len(cv))), return_index=True)
    keep = np.zeros(len(cv), bool)
    keep[first] = True
    keep &= ok
    if keep.sum() < 3:
        raise ValueError(f"grid: fewer than 3 landmarks survive on the coarse level (step {level.step})")
    vertex = cv[keep].astype(np.int64)
    node = lm.node[keep]
    node_vertex = np.full((gr, gc), -1, np.int64)
    node_vertex[node[:, 0], node[:, 1]] = vertex
    origin = np.asarray(level.origin, np.float64)
    return Landmarks(vertex=vertex, node=node, node_vertex=node_vertex,
                     node_pixel=(lm.node_pixel - origin) / level.step, pixel=level.mesh.vertex_pixel[vertex])


def landmarks_on_fine(lm: Landmarks, level) -> Landmarks:
    """Coarse-level landmarks (lattice frame) expressed on the full-resolution mesh (pixels)."""
    nv = np.where(lm.node_vertex >= 0, level.fine_vertex[np.maximum(lm.node_vertex, 0)], -1)
    return Landmarks(vertex=level.fine_vertex[lm.vertex], node=lm.node, node_vertex=nv,
                     node_pixel=level.to_pixels(lm.node_pixel),
                     pixel=np.rint(level.to_pixels(lm.pixel)).astype(np.int64))
