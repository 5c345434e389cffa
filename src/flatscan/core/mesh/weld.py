"""Welding coincident boundary vertices of separate pieces: an unwelded seam joined again.

Exporters often write a surface as pieces that meet along a seam with their
vertices duplicated there (a UV or material split, a scan stitched from
patches): the pieces share positions but no vertex, so the clean-up would see
several components and keep only the largest (half a plane, one of two
tiles). :func:`weld_boundary` merges boundary vertices of *different*
edge-connected components that lie at the same position (within a tolerance
relative to the mesh size), the repair trimesh's ``merge_vertices`` or
MeshLab's *Merge Close Vertices* make, restricted to where it is safe:

* only boundary vertices of different components: a seam inside one piece (a
  cylinder cut open along a line, whose two sides coincide) is a cut the user
  may want and is left alone, as are coincident interior vertices;
* the weld is made only if it joins pieces without creating an edge shared by
  more than two triangles and without closing a piece (two identical disks
  stacked would otherwise become a closed, flat pillow); else nothing is
  welded and the message says why.

Frames: ``V`` in the caller's units; ``F`` keeps its winding; vertex indices
are kept (a welded vertex is replaced by the lowest index of its group, the
others become unreferenced).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from flatscan.core.mesh.manifold import _edge_components

__all__ = ["Weld", "weld_boundary", "WELD_RTOL"]

#: Positions closer than this fraction of the bounding-box diagonal coincide.
WELD_RTOL = 1e-9


@dataclass(frozen=True, eq=False)
class Weld:
    """What :func:`weld_boundary` did.

    Attributes
    ----------
    F : ndarray, shape (m', 3), int64
        The triangles with welded vertices replaced by their group's lowest
        index (triangles left with a repeated vertex dropped).
    keep : ndarray, shape (m,), bool
        Which input triangles are in ``F``.
    welded : int
        Vertices merged into another (0 when nothing was welded).
    message : str or None
        What was welded, or why coincident vertices were not.
    """

    F: np.ndarray
    keep: np.ndarray
    welded: int
    message: str | None


def _edge_counts(F: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Undirected edge id of every half-edge (m*3,) and how many triangles use each edge."""
    e = np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    key = e[:, 0] * n + e[:, 1]
    _, eid, count = np.unique(key, return_inverse=True, return_counts=True)
    return eid, count


def _closed_components(F: np.ndarray, n: int) -> int:
    """Edge-connected components (any winding) with no boundary edge."""
    nc, label = _edge_components(F, n, consistent=False)
    eid, count = _edge_counts(F, n)
    open_ = np.zeros(nc, bool)
    open_[label[np.flatnonzero(count[eid] == 1) // 3]] = True
    return int(nc - open_.sum())


def weld_boundary(V: np.ndarray, F: np.ndarray, *, rtol: float = WELD_RTOL) -> Weld:
    """Merge coincident boundary vertices of different edge-connected components.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        Vertex positions (any length unit).
    F : ndarray, shape (m, 3), int64
        Triangles, none degenerate.
    rtol : float, keyword-only
        Coincidence tolerance as a fraction of the bounding-box diagonal of
        the used vertices.

    Returns
    -------
    Weld
    """
    n, m = len(V), len(F)
    unchanged = Weld(F=F, keep=np.ones(m, bool), welded=0, message=None)
    if m < 2:
        return unchanged
    nc, label = _edge_components(F, n, consistent=False)
    if nc < 2:
        return unchanged
    eid, count = _edge_counts(F, n)
    half = np.flatnonzero(count[eid] == 1)
    bverts = np.unique(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)[half])
    if len(bverts) < 2:
        return unchanged
    comp = np.full(n, -1, np.int64)
    comp[F.ravel()] = np.repeat(label, 3)  # a boundary vertex's component (a vertex is in one: edge-joined)
    used = np.unique(F)
    tol = rtol * float(np.linalg.norm(np.ptp(V[used], axis=0)))
    pairs = cKDTree(V[bverts]).query_pairs(max(tol, np.finfo(float).tiny), output_type="ndarray")
    if len(pairs):
        pairs = pairs[comp[bverts[pairs[:, 0]]] != comp[bverts[pairs[:, 1]]]]
    if not len(pairs):
        return unchanged
    a, b = bverts[pairs[:, 0]], bverts[pairs[:, 1]]
    G = coo_matrix((np.ones(len(a), np.int8), (a, b)), shape=(n, n))
    _, group = connected_components(G, directed=False)
    rep = np.full(group.max() + 1, n, np.int64)
    np.minimum.at(rep, group, np.arange(n))
    to = rep[group]
    F2 = to[F]
    keep = (F2[:, 0] != F2[:, 1]) & (F2[:, 1] != F2[:, 2]) & (F2[:, 2] != F2[:, 0])
    F2 = F2[keep]
    welded = int(np.count_nonzero(to[used] != used))
    nm_before = int(np.count_nonzero(count > 2))
    nm_after = int(np.count_nonzero(_edge_counts(F2, n)[1] > 2))
    if nm_after > nm_before:
        return Weld(F=F, keep=np.ones(m, bool), welded=0, message=(
            f"{welded} coincident boundary vertices of separate pieces not welded: welding would give "
            f"{nm_after - nm_before} edges shared by more than two triangles"))
    if _closed_components(F2, n) > _closed_components(F, n):
        return Weld(F=F, keep=np.ones(m, bool), welded=0, message=(
            f"{welded} coincident boundary vertices of separate pieces not welded: welding would close a "
            "surface (pieces lying on top of each other)"))
    nc2, _ = _edge_components(F2, n, consistent=False)
    dropped = m - len(F2)
    return Weld(F=F2, keep=keep, welded=welded, message=(
        f"{welded} coincident boundary vertices welded, joining {nc} pieces into {nc2}"
        + (f" ({dropped} triangles collapsed by the weld dropped)" if dropped else "")))
