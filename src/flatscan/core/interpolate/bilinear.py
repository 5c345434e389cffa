"""Bilinear (u, v) -> (s, t) interpolation between landmarks (the paper's Section VI).

"We associate each bilinear patch defined between neighboring selected
vertices on the initial parametric plane [...] to a bilinear patch defined by
the corresponding vertices of the flattened surface" (Section VI, Figs. 6-7):
a pixel inside the sub-grid cell with corner landmarks ``P_a..P_d`` gets the
local bilinear coordinates ``(a, b)`` of its place in the (u, v) quad of those
landmarks' pixels, and the same bilinear combination of their flat (s, t)
positions.
"""

from __future__ import annotations

import numpy as np

from flatscan.core.mds.landmarks import Landmarks

__all__ = ["bilinear_st"]

_NEWTON_STEPS = 12
# Newton residual (in pixels, relative to the cell size) accepted as converged.
_NEWTON_RTOL = 1e-9


def _cell_index(x: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """Sub-grid interval of each coordinate, clamped to the border intervals."""
    return np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, nodes.size - 2)


def _affine_maps(P: np.ndarray, Y: np.ndarray, ok: np.ndarray, origin: np.ndarray):
    """Least-squares affine maps ``(row, col) -> Y`` per cell from its present corners.

    P (m, 4, 2) corner pixels, Y (m, 4, d) corner values, ok (m, 4) present,
    origin (m, 2). Returns beta (m, 3, d) with ``y = beta[0] dr + beta[1] dc + beta[2]``
    and a validity mask (m,) (>= 3 present corners, not collinear).
    """
    m, _, d = Y.shape
    w = ok.astype(np.float64)
    L = np.where(ok[..., None], P - origin[:, None, :], 0.0)
    A = np.concatenate([L, np.ones((m, 4, 1))], axis=2) * w[..., None]  # (m, 4, 3)
    Yw = np.where(ok[..., None], Y, 0.0)
    N = np.einsum("mki,mkj->mij", A, A)
    rhs = np.einsum("mki,mkd->mid", A, Yw)
    det = np.linalg.det(N)
    scale = np.einsum("mii->m", N) ** 3 + np.finfo(float).tiny
    valid = (ok.sum(axis=1) >= 3) & (np.abs(det) > 1e-12 * scale)
    beta = np.full((m, 3, d), np.nan)
    if valid.any():
        beta[valid] = np.linalg.solve(N[valid], rhs[valid])
    return beta, valid


def _inverse_bilinear(p, P00, P01, P10, P11, a, b):
    """Newton solve of ``p = P00 + a e1 + b e2 + a b e3`` for (a, b), vectorised."""
    e1 = P01 - P00
    e2 = P10 - P00
    e3 = P11 - P10 - P01 + P00
    size = np.maximum(np.abs(e1).sum(axis=1) + np.abs(e2).sum(axis=1), np.finfo(float).tiny)
    for _ in range(_NEWTON_STEPS):
        F = P00 + a[:, None] * e1 + b[:, None] * e2 + (a * b)[:, None] * e3 - p
        j1 = e1 + b[:, None] * e3
        j2 = e2 + a[:, None] * e3
        det = j1[:, 0] * j2[:, 1] - j1[:, 1] * j2[:, 0]
        det = np.where(np.abs(det) > 1e-12 * size * size, det, np.nan)
        da = (F[:, 0] * j2[:, 1] - F[:, 1] * j2[:, 0]) / det
        db = (j1[:, 0] * F[:, 1] - j1[:, 1] * F[:, 0]) / det
        a = a - da
        b = b - db
    F = P00 + a[:, None] * e1 + b[:, None] * e2 + (a * b)[:, None] * e3 - p
    good = np.isfinite(a) & np.isfinite(b) & (np.abs(F).max(axis=1) <= _NEWTON_RTOL * size)
    return a, b, good


def bilinear_st(pixels, landmarks: Landmarks, X) -> np.ndarray:
    """Flat (s, t) position of pixels by bilinear interpolation between landmarks.

    The paper's Section VI (Figs. 6-7). Each pixel is assigned to the
    sub-grid cell that contains it in the nominal node grid
    (``landmarks.node_pixel``; pixels outside the grid go to the nearest
    border cell). Its bilinear coordinates ``(a, b)`` are found by inverting
    (Newton) the bilinear map of the quad formed by the *actual* pixels of
    the cell's four corner landmarks (``landmarks.pixel``; a snapped vertex
    may sit up to about a pixel off its nominal node), and the result is
    ``(1-a)(1-b) X_00 + a(1-b) X_01 + (1-a) b X_10 + a b X_11``. Any affine
    map of (row, col) is therefore reproduced exactly. Along a cell edge the
    two neighbouring cells agree exactly on the segment between the shared
    landmarks; a pixel between that segment and the nominal cell border is
    extrapolated by its nominal cell (a second-order, sub-pixel seam).

    Missing nodes degrade gracefully:

    * a cell with 3 corner landmarks uses barycentric interpolation on their
      triangle (the affine map through the three), extrapolated over the
      missing corner's part of the cell;
    * a cell with fewer corners (or a degenerate quad, or where Newton does
      not converge) uses the affine map of the nearest cell (cell centres in
      sub-grid index space, ties to the lower index) that has at least 3
      corners -- the least-squares affine map of its corners -- extrapolated;
    * if no cell has 3 corners, the least-squares affine map of all
      landmarks is used.

    Vectorised over pixels (no Python loop over pixels or cells).

    Parameters
    ----------
    pixels : array_like, shape (N, 2), float64
        ``(row, col)`` positions to map (pixel centres at integers; a mesh's
        ``vertex_pixel`` gives all vertices).
    landmarks : Landmarks
        The sub-grid (:func:`flatscan.core.mds.select_landmarks`).
    X : array_like, shape (k, d), float64
        Flat position (s, t) of each landmark, in landmark order.

    Returns
    -------
    ST : ndarray, shape (N, d), float64
        Flat position of each pixel, in the units of ``X``.

    Raises
    ------
    ValueError
        If the shapes disagree, values are not finite, or the landmarks are
        collinear so that no affine map exists.
    """
    if not isinstance(landmarks, Landmarks):
        raise ValueError(f"landmarks: expected a Landmarks, got {type(landmarks).__name__}")
    pixels = np.asarray(pixels, dtype=np.float64)
    if pixels.ndim != 2 or pixels.shape[1] != 2:
        raise ValueError(f"pixels: expected shape (N, 2), got {pixels.shape}")
    if not np.isfinite(pixels).all():
        raise ValueError("pixels: expected finite values")
    X = np.asarray(X, dtype=np.float64)
    k = landmarks.k
    if X.ndim != 2 or X.shape[0] != k:
        raise ValueError(f"X: expected shape ({k}, d), got {X.shape}")
    if not np.isfinite(X).all():
        raise ValueError("X: expected finite values")
    rows = landmarks.node_pixel[:, 0, 0]
    cols = landmarks.node_pixel[0, :, 1]
    CP, CX, CO, maps_beta, maps_origin, donor = _cell_maps(landmarks, X, rows, cols)
    gc = landmarks.grid_shape[1]
    r, c = pixels[:, 0], pixels[:, 1]
    i = _cell_index(r, rows)
    j = _cell_index(c, cols)
    cell = i * (gc - 1) + j
    m = donor[cell]
    dr = r - maps_origin[m, 0]
    dc = c - maps_origin[m, 1]
    ST = maps_beta[m, 0] * dr[:, None] + maps_beta[m, 1] * dc[:, None] + maps_beta[m, 2]
    # Inside cells with four landmarks: the bilinear patch itself.
    full = CO[cell].all(axis=1)
    if full.any():
        sel = np.flatnonzero(full)
        cs = cell[sel]
        P = CP[cs]
        hr = rows[i[sel] + 1] - rows[i[sel]]
        hc = cols[j[sel] + 1] - cols[j[sel]]
        with np.errstate(divide="ignore", invalid="ignore"):
            a0 = np.where(hc > 0, (c[sel] - cols[j[sel]]) / hc, 0.5)
            b0 = np.where(hr > 0, (r[sel] - rows[i[sel]]) / hr, 0.5)
            a, b, good = _inverse_bilinear(pixels[sel], P[:, 0], P[:, 1], P[:, 2], P[:, 3], a0, b0)
        sel, a, b, cs = sel[good], a[good], b[good], cs[good]
        Y = CX[cs]
        ST[sel] = (
            ((1 - a) * (1 - b))[:, None] * Y[:, 0]
            + (a * (1 - b))[:, None] * Y[:, 1]
            + ((1 - a) * b)[:, None] * Y[:, 2]
            + (a * b)[:, None] * Y[:, 3]
        )
    return ST


def _cell_maps(landmarks: Landmarks, X: np.ndarray, rows: np.ndarray, cols: np.ndarray):
    """Per sub-grid cell: corner pixels, corner (s, t), corner presence, and the affine map each cell uses.

    A cell without its own affine map borrows the nearest valid cell's; when no
    cell has one, one global affine map of all landmarks is used (index ncell).
    """
    d = X.shape[1]
    k = landmarks.k
    gr, gc = landmarks.grid_shape
    # Per-node actual pixel and flat position (NaN where missing).
    NP = np.full((gr, gc, 2), np.nan)
    NX = np.full((gr, gc, d), np.nan)
    ni, nj = landmarks.node[:, 0], landmarks.node[:, 1]
    NP[ni, nj] = landmarks.pixel
    NX[ni, nj] = X
    present = landmarks.node_vertex >= 0

    # Cells: corners 00=(i,j) 01=(i,j+1) 10=(i+1,j) 11=(i+1,j+1), flattened row-major.
    def corners(A):
        return np.stack([A[:-1, :-1], A[:-1, 1:], A[1:, :-1], A[1:, 1:]], axis=2).reshape((gr - 1) * (gc - 1), 4, -1)

    CP = corners(NP)
    CX = corners(NX)
    CO = corners(present[..., None])[..., 0]
    ncell = CP.shape[0]
    ci, cj = np.divmod(np.arange(ncell), gc - 1)
    origin = np.stack([rows[ci], cols[cj]], axis=1)
    beta, valid = _affine_maps(CP, CX, CO, origin)

    # Donor map for every cell without its own affine map; index ncell = global map.
    maps_beta = np.concatenate([beta, np.full((1, 3, d), np.nan)])
    maps_origin = np.concatenate([origin, [[rows[0], cols[0]]]])
    donor = np.arange(ncell)
    if valid.any() and not valid.all():
        centres = np.stack([ci, cj], axis=1).astype(np.float64)
        from scipy.spatial import cKDTree  # only for cells without their own map; ~70 ms to import

        tree = cKDTree(centres[valid])
        _, near = tree.query(centres[~valid])
        donor[~valid] = np.flatnonzero(valid)[near]
    elif not valid.any():
        Pk = landmarks.pixel.astype(np.float64) - maps_origin[-1]
        A = np.hstack([Pk, np.ones((k, 1))])
        if np.linalg.matrix_rank(A) < 3:
            raise ValueError("landmarks: collinear landmarks, no affine (u, v) -> (s, t) map exists")
        maps_beta[-1], *_ = np.linalg.lstsq(A, X, rcond=None)
        donor[:] = ncell
    return CP, CX, CO, maps_beta, maps_origin, donor
