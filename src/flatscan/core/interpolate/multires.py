"""(u, v) -> (s, t) at full resolution from a flattening of a coarser level.

On the multi-resolution path (:mod:`flatscan.core.mesh.decimate`) the geodesics
and the landmark flattening run on a lattice of every ``step``-th pixel.
Every full-resolution pixel then takes its (s, t) from the coarse solution
the way the paper fills in between landmarks (Section VI: each patch of the
parametric (u, v) plane is mapped onto the corresponding flattened patch),
with the coarse triangles as the patches: a pixel inside a coarse triangle
in (u, v) gets the barycentric combination of its corners' (s, t); a pixel
covered by no coarse triangle (a lattice cell with a missing corner, the
last ``step - 1`` rows or columns at the border, a part of the surface lost
by the decimation) gets the affine extrapolation of the nearest coarse
triangle (by centroid in (u, v)), which is continuous with it.

For the landmark MDS interpolation this is the same as placing the pixel
from its interpolated distances: the landmark-MDS placement is affine in the
squared distances, so barycentric weights applied to the corners' squared
landmark distances give exactly the barycentric combination of their (s, t).
No ``(L, n)`` distance matrix at full resolution is ever formed.

The extrapolation can throw a border pixel far out when its nearest coarse
triangle is a distorted sliver, and neighbours extrapolated from different
triangles then fold. :func:`fill_outside` re-places the pixels covered by no
coarse triangle by a least-squares (Poisson) fit of their mesh edges to the
affine maps of the nearest inside triangles, the inside pixels fixed: one
continuous, smooth extension instead of many independent ones.
"""

from __future__ import annotations

import numpy as np

from flatscan.core.interpolate._kernels import combine, locate
from flatscan.core.mesh.decimate import CoarseLevel
from flatscan.core.mesh.manifold import vertex_rings

__all__ = ["fill_outside", "upsample_st"]

# Barycentric tolerance: pixels on a coarse edge (to rounding) count as inside.
_EPS = 1e-9


def _barycentric(q: np.ndarray, A: np.ndarray, B: np.ndarray, C: np.ndarray) -> np.ndarray:
    """Barycentric coordinates (N, 3) of points q (N, 2) in triangles (A, B, C) (N, 2 each)."""
    e1, e2, p = B - A, C - A, q - A
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        l1 = (p[:, 0] * e2[:, 1] - p[:, 1] * e2[:, 0]) / det
        l2 = (e1[:, 0] * p[:, 1] - e1[:, 1] * p[:, 0]) / det
    return np.stack([1.0 - l1 - l2, l1, l2], axis=1)


def _finite(a: np.ndarray) -> bool:
    """Every value finite: min and max propagate NaN and catch the infinities (no boolean temporary)."""
    return a.size == 0 or bool(np.isfinite(a.min()) and np.isfinite(a.max()))


def _cell_triangles(ij: np.ndarray, F: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """``(ncell, 2)`` triangle ids of each lattice cell (its top-left node), -1 where absent."""
    Hc, Wc = shape
    ncell = max(Hc - 1, 1) * max(Wc - 1, 1)
    corner = ij[F].min(axis=1)  # (m, 2): the cell of a grid triangle is its smallest (i, j)
    key = corner[:, 0] * max(Wc - 1, 1) + corner[:, 1]
    order = np.argsort(key, kind="stable")
    ks = key[order]
    start = np.ones(len(ks), bool)
    start[1:] = ks[1:] != ks[:-1]
    rank = np.arange(len(ks)) - np.maximum.accumulate(np.where(start, np.arange(len(ks)), 0))
    table = np.full((ncell, 2), -1, np.int64)
    ok = rank < 2  # a grid cell holds at most two triangles
    table[ks[ok], rank[ok]] = order[ok]
    return table


def upsample_st(pixels, level: CoarseLevel, ST, *, return_inside: bool = False):
    """(s, t) of full-resolution pixels from the flattening of a coarse level.

    Parameters
    ----------
    pixels : array_like, shape (N, 2), float64
        Full-resolution ``(row, col)`` positions (e.g. ``mesh.vertex_pixel``
        of the full mesh), pixel centres at integers.
    level : CoarseLevel
        The coarse level (:func:`flatscan.core.mesh.decimate.coarse_level`).
    ST : array_like, shape (nc, d), float64
        Flat position of every coarse vertex, (s, t) metres.
    return_inside : bool, keyword-only
        Also return which pixels lie in a coarse triangle (the others are
        extrapolated from the nearest one).

    Returns
    -------
    ST_full : ndarray, shape (N, d), float64
        Barycentric in the coarse triangle containing the pixel in (u, v);
        affine extrapolation of the nearest coarse triangle elsewhere. A
        pixel on a coarse vertex gets that vertex's row of ``ST`` exactly.
    inside : ndarray, shape (N,), bool
        Only with ``return_inside``.

    Raises
    ------
    ValueError
        If the shapes disagree or values are not finite.
    """
    if not isinstance(level, CoarseLevel):
        raise ValueError(f"level: expected a CoarseLevel, got {type(level).__name__}")
    pixels = np.ascontiguousarray(pixels, dtype=np.float64)
    if pixels.ndim != 2 or pixels.shape[1] != 2:
        raise ValueError(f"pixels: expected shape (N, 2), got {pixels.shape}")
    if not _finite(pixels):
        raise ValueError("pixels: expected finite values")
    cm = level.mesh
    ST = np.ascontiguousarray(ST, dtype=np.float64)
    if ST.ndim != 2 or ST.shape[0] != cm.n_vertices:
        raise ValueError(f"ST: expected shape ({cm.n_vertices}, d), got {ST.shape}")
    if not _finite(ST):
        raise ValueError("ST: expected finite values")

    ij = cm.vertex_pixel.astype(np.float64)
    F = cm.F
    Hc, Wc = cm.shape
    origin = np.asarray(level.origin, np.float64)
    table = _cell_triangles(cm.vertex_pixel, F, (Hc, Wc))

    N = len(pixels)
    tri = np.empty(N, np.int64)
    lam = np.empty((N, 3))  # every row is written: by locate inside, by the extrapolation outside
    locate(pixels, origin[0], origin[1], float(level.step), ij, np.ascontiguousarray(F), table, Hc, Wc, _EPS, tri, lam)
    inside = tri >= 0
    out_ = np.flatnonzero(~inside)
    if out_.size:
        q = (pixels[out_] - origin) / level.step  # lattice (i, j)
        centroid = ij[F].mean(axis=1)
        from scipy.spatial import cKDTree  # only for vertices outside the level; ~70 ms to import

        _, near = cKDTree(centroid).query(q)
        f = F[near]
        tri[out_] = near
        lam[out_] = _barycentric(q, ij[f[:, 0]], ij[f[:, 1]], ij[f[:, 2]])
    res = np.empty((N, ST.shape[1]))
    combine(np.ascontiguousarray(F), tri, lam, ST, res)
    return (res, inside) if return_inside else res


def _edges_near(F: np.ndarray, free: np.ndarray) -> np.ndarray:
    """``(e, 2)`` unique edges (i < j) of the triangles of ``F`` with a ``free`` vertex, with a free end."""
    T = F[free[F].any(axis=1)]
    e = np.sort(np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]]), axis=1)
    key = np.unique(e[:, 0] * np.int64(len(free)) + e[:, 1])
    e = np.stack([key // len(free), key % len(free)], axis=1)
    return e[free[e].any(axis=1)]


def fill_outside(pixels, F, ST, inside, *, rings: int = 3):
    """(s, t) of the pixels outside every coarse triangle, by a Poisson fit to the nearest inside affine maps.

    Every mesh edge ``(i, j)`` with an outside end gets the target
    ``J (p_j - p_i)``, ``J`` the (2, 2) Jacobian d(s, t)/d(row, col) of the
    inside triangle (all three vertices inside) whose centroid is nearest to
    the edge's midpoint in pixels (inside a coarse triangle the map is
    affine, so this is that coarse triangle's Jacobian); the outside
    positions minimise the summed squared misfit of their edges with the
    inside positions fixed (a sparse Laplacian solve; a tiny pull,
    1e-6 per vertex, to the given positions fixes pieces that touch no
    inside vertex). An affine map comes back exactly (to rounding), and
    the result moves with the map: ``fill_outside(ST A + c) = fill_outside(ST) A + c``.

    Parameters
    ----------
    pixels : array_like, shape (n, 2), float64
        ``(row, col)`` of every vertex.
    F : array_like, shape (m, 3), int64
        Triangles.
    ST : array_like, shape (n, 2), float64
        The upsampled map, ``(s, t)`` metres.
    inside : array_like, shape (n,), bool
        The vertices inside a coarse triangle (:func:`upsample_st` with
        ``return_inside``); they keep their ``ST`` rows exactly.
    rings : int, keyword-only
        The inside triangles searched are those within this many edges of an
        outside vertex.

    Returns
    -------
    ndarray, shape (n, 2), float64
        A copy of ``ST`` with the outside rows replaced (``ST`` itself when
        every vertex is inside or no triangle is).

    Raises
    ------
    ValueError
        If the shapes disagree.
    """
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    pixels, ST = np.asarray(pixels, np.float64), np.asarray(ST, np.float64)
    F, inside = np.asarray(F, np.int64), np.asarray(inside, bool)
    n = len(ST)
    if pixels.shape != (n, 2) or ST.shape != (n, 2) or inside.shape != (n,) or F.ndim != 2 or F.shape[1] != 3:
        raise ValueError(f"pixels, ST, inside: expected shapes (n, 2), (n, 2), (n,) and F (m, 3), got "
                         f"{pixels.shape}, {ST.shape}, {inside.shape}, {F.shape}")
    free = ~inside
    near = vertex_rings(F, n, free, rings)  # the inside triangles near them: their Jacobians are the targets
    T = F[near[F].any(axis=1) & inside[F].all(axis=1)]
    if not free.any() or len(T) == 0:
        return ST
    E = np.stack([pixels[T[:, 1]] - pixels[T[:, 0]], pixels[T[:, 2]] - pixels[T[:, 0]]], axis=2)
    X = np.stack([ST[T[:, 1]] - ST[T[:, 0]], ST[T[:, 2]] - ST[T[:, 0]]], axis=2)
    J = X @ np.linalg.inv(E)  # (t, 2, 2): d(s, t) / d(row, col); grid triangles are never degenerate in pixels
    from scipy.spatial import cKDTree  # only for maps that fold; ~70 ms to import

    e = _edges_near(F, free)
    _, tri = cKDTree(pixels[T].mean(axis=1)).query(pixels[e].mean(axis=1))
    g = np.einsum("eab,eb->ea", J[tri], pixels[e[:, 1]] - pixels[e[:, 0]])  # target ST[j] - ST[i]
    i, j = e[:, 0], e[:, 1]
    one = np.ones(len(e))
    L = sp.coo_matrix((np.r_[one, one, -one, -one], (np.r_[i, j, i, j], np.r_[i, j, j, i])), shape=(n, n)).tocsr()
    b = np.zeros((n, 2))
    np.add.at(b, i, -g)
    np.add.at(b, j, g)
    fv, pv = np.flatnonzero(free), np.flatnonzero(inside)
    Lf = L[fv]
    lam = 1e-6
    A = (Lf[:, fv] + lam * sp.identity(len(fv))).tocsc()
    rhs = b[fv] - Lf[:, pv] @ ST[pv] + lam * ST[fv]
    out = ST.copy()
    out[fv] = splu(A, permc_spec="COLAMD").solve(np.ascontiguousarray(rhs))
    return out
