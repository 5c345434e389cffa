"""Triangle-mesh geometry every stage shares: V/F checks, areas, orientation of flat triangles.

One copy of the rules that used to be re-derived per stage (the mesh clean-up,
the solvers, the texture stage, the metrics, the baselines, the comparison):

* :func:`check_mesh` -- validation of ``V (n, 3)`` / ``F (m, 3)`` at a public
  boundary; :func:`check_faces` and :func:`check_flat` for ``F`` and ``ST`` alone;
* :func:`face_areas`, :func:`face_normals` (:func:`cross_rows`), :func:`vertex_areas`,
  :func:`surface_area` -- 3D areas, square metres;
* :func:`signed_areas` -- signed ``(s, t)`` area of every triangle;
  :func:`flipped_triangles` and :func:`collapsed_triangles` -- the foldover
  and the zero-area rules applied to them.

Frames and winding
------------------
``V`` is x/y/z metres. ``ST`` is ``(s, t)`` metres in the flat plane, drawn
with ``t`` down (image rows). The package's triangles are counter-clockwise
in that picture -- for a grid mesh, counter-clockwise in ``(u, v) = (col, row)``
-- so a faithful flattening has positive signed area (paper Section VI: the
flattened triangles are scan-converted in that frame).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "check_faces",
    "check_flat",
    "check_mesh",
    "collapsed_triangles",
    "cross_rows",
    "face_areas",
    "face_normals",
    "flipped_triangles",
    "folded_triangles",
    "signed_areas",
    "surface_area",
    "vertex_areas",
]

# A triangle counts as flipped when its signed area is below -_FLIP_RTOL times the median
# |area|, and as collapsed when |area| is at most _FLIP_RTOL times it: a triangle squeezed
# onto a line (Tutte's straight boundary) is collapsed, not folded.
_FLIP_RTOL = 1e-9


def check_faces(F, n: int, *, allow_empty: bool = False) -> np.ndarray:
    """Validate triangle indices into ``n`` vertices.

    Parameters
    ----------
    F : array_like, shape (m, 3), integer
        Triangles as vertex indices.
    n : int
        Number of vertices.
    allow_empty : bool, keyword-only
        Accept ``m = 0``.

    Returns
    -------
    ndarray, shape (m, 3), int64, C-contiguous

    Raises
    ------
    ValueError
        Naming ``F`` and the problem.
    """
    F = np.asarray(F)
    if F.ndim != 2 or F.shape[1] != 3:
        raise ValueError(f"F: expected an array of shape (m, 3), got shape {F.shape}")
    if F.shape[0] == 0 and not allow_empty:
        raise ValueError("F: expected at least one triangle, got 0")
    if F.size and not np.issubdtype(F.dtype, np.integer):
        raise ValueError(f"F: expected an integer array, got dtype {F.dtype}")
    F = np.ascontiguousarray(F, dtype=np.int64)
    if F.size:
        lo, hi = int(F.min()), int(F.max())
        if lo < 0 or hi >= n:
            raise ValueError(f"F: vertex indices must lie in [0, {n}), got min {lo} and max {hi}")
    return F


def check_mesh(V, F, *, repeated: str = "error", unreferenced: str = "allow") -> tuple[np.ndarray, np.ndarray]:
    """Validate and convert a triangle mesh.

    Parameters
    ----------
    V : array_like, shape (n, 3), real
        Vertex positions, x/y/z (metres in the pipeline); finite.
    F : array_like, shape (m, 3), integer
        Triangles as indices into ``V`` (``m >= 1``).
    repeated : {"error", "allow"}, keyword-only
        Whether a triangle that repeats a vertex index is an error (solvers)
        or allowed (mesh cleaning reports and drops it; metrics give it NaN).
    unreferenced : {"allow", "error"}, keyword-only
        Whether a vertex used by no triangle is an error (the libigl
        baselines need every vertex in ``F``).

    Returns
    -------
    V : ndarray, shape (n, 3), float64, C-contiguous
    F : ndarray, shape (m, 3), int64, C-contiguous

    Raises
    ------
    ValueError
        Naming ``V`` or ``F`` and the problem.
    """
    if repeated not in ("error", "allow"):
        raise ValueError(f"repeated: expected 'error' or 'allow', got {repeated!r}")
    if unreferenced not in ("error", "allow"):
        raise ValueError(f"unreferenced: expected 'error' or 'allow', got {unreferenced!r}")
    V = np.asarray(V)
    if V.ndim != 2 or V.shape[1] != 3:
        raise ValueError(f"V: expected an array of shape (n, 3), got shape {V.shape}")
    if not (np.issubdtype(V.dtype, np.floating) or np.issubdtype(V.dtype, np.integer)):
        raise ValueError(f"V: expected a real-valued array, got dtype {V.dtype}")
    V = np.ascontiguousarray(V, dtype=np.float64)
    if not np.isfinite(V).all():
        raise ValueError(f"V: {int((~np.isfinite(V)).any(axis=1).sum())} vertices have non-finite coordinates")
    F = check_faces(F, len(V))
    if repeated == "error":
        rep = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])
        if rep.any():
            t = int(np.flatnonzero(rep)[0])
            raise ValueError(f"F: {int(rep.sum())} triangles repeat a vertex index (first: triangle {t})")
    if unreferenced == "error" and np.count_nonzero(np.bincount(F.ravel(), minlength=len(V))) != len(V):
        raise ValueError("V: every vertex must be used by a triangle of F (remove unreferenced vertices)")
    return V, F


def check_flat(ST, n: int | None = None, *, name: str = "ST", finite: bool = False) -> np.ndarray:
    """Validate flat positions.

    Parameters
    ----------
    ST : array_like, shape (n, 2), float
        ``(s, t)`` metres (or any unit).
    n : int, optional
        Expected number of rows (one per vertex).
    name : str, keyword-only
        Parameter name in the messages.
    finite : bool, keyword-only
        Require every value to be finite.

    Returns
    -------
    ndarray, shape (n, 2), float64

    Raises
    ------
    ValueError
        Naming the parameter and the problem.
    """
    ST = np.asarray(ST, dtype=np.float64)
    if ST.ndim != 2 or ST.shape[1] != 2:
        raise ValueError(f"{name}: expected shape (n, 2), got {ST.shape}")
    if n is not None and len(ST) != n:
        raise ValueError(f"{name}: expected {n} rows (one per vertex), got {len(ST)}")
    if finite and not np.isfinite(ST).all():
        raise ValueError(f"{name}: expected finite coordinates")
    return ST


def face_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Unnormalised triangle normals ``(b - a) x (c - a)`` (length = twice the area).

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        x/y/z metres.
    F : ndarray, shape (m, 3), int64
        Triangles; the normal follows their winding by the right-hand rule.

    Returns
    -------
    ndarray, shape (m, 3), float64
        Square metres.
    """
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return cross_rows(b - a, c - a)


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of two (m, 3) arrays (written out: faster than ``np.cross`` here)."""
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
                     a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


def face_areas(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Unsigned 3D area of each triangle.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        x/y/z metres.
    F : ndarray, shape (m, 3), int64

    Returns
    -------
    ndarray, shape (m,), float64
        Square metres (0 for a degenerate triangle).
    """
    return 0.5 * np.linalg.norm(face_normals(np.asarray(V, np.float64), np.asarray(F, np.int64)), axis=1)


def vertex_areas(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Area of each vertex: a third of the 3D area of its triangles (barycentric lumping).

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        x/y/z metres.
    F : ndarray, shape (m, 3), int64

    Returns
    -------
    ndarray, shape (n,), float64
        Square metres; they sum to :func:`surface_area`. 0 for a vertex
        used by no triangle.
    """
    A = face_areas(V, F) / 3.0
    return np.bincount(np.asarray(F, np.int64).ravel(), weights=np.repeat(A, 3), minlength=len(V))


def surface_area(V: np.ndarray, F: np.ndarray) -> float:
    """Total 3D area of the mesh, square metres."""
    return float(face_areas(V, F).sum())


def signed_areas(ST: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Signed area of each triangle in the ``(s, t)`` plane.

    Parameters
    ----------
    ST : array_like, shape (n, 2), float64
        Flat positions, ``(s, t)`` metres.
    F : array_like, shape (m, 3), int64
        Triangles in the package winding.

    Returns
    -------
    ndarray, shape (m,), float64
        Square metres, ``((b - a) x (c - a)) / 2`` with ``x`` the 2D cross
        product ``s1 t2 - t1 s2``; positive when the triangle keeps the
        package orientation, negative when flipped.
    """
    ST = check_flat(ST)
    F = check_faces(F, len(ST), allow_empty=True)
    return signed_areas_pass(np.ascontiguousarray(ST), F)


@njit(cache=True, nogil=True)
def signed_areas_pass(ST, F):
    """:func:`signed_areas` without the checks, one pass (``F`` must index ``ST``), shape (m,).

    The arithmetic of the numpy formula ``0.5 * (e1_s e2_t - e1_t e2_s)`` with
    ``e1 = b - a``, ``e2 = c - a``, operation by operation (the same bits), and
    no (m, 2) gathers: 0.01 s instead of 0.15 s at a megapixel.
    """
    out = np.empty(F.shape[0])
    for f in range(F.shape[0]):
        a, b, c = F[f, 0], F[f, 1], F[f, 2]
        e1s, e1t = ST[b, 0] - ST[a, 0], ST[b, 1] - ST[a, 1]
        e2s, e2t = ST[c, 0] - ST[a, 0], ST[c, 1] - ST[a, 1]
        out[f] = 0.5 * (e1s * e2t - e1t * e2s)
    return out


def _tolerance(area: np.ndarray) -> float:
    fin = np.isfinite(area)
    mag = np.abs(area if fin.all() else area[fin])
    return _FLIP_RTOL * float(np.median(mag, overwrite_input=True)) if mag.size else 0.0  # mag is ours


def flipped_triangles(area: np.ndarray) -> np.ndarray:
    """Flipped triangles from their signed ``(s, t)`` areas (see :func:`signed_areas`).

    Negative beyond rounding: ``area < -1e-9 * median(|area|)``, so zero-area
    (collapsed) triangles are not counted as foldovers.

    Parameters
    ----------
    area : ndarray, shape (m,), float64

    Returns
    -------
    ndarray, shape (m,), bool
    """
    area = np.asarray(area, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        return area < -_tolerance(area)


def collapsed_triangles(area: np.ndarray) -> np.ndarray:
    """Triangles squeezed to zero flat area: ``|area| <= 1e-9 * median(|area|)``.

    Parameters
    ----------
    area : ndarray, shape (m,), float64
        Signed (or unsigned) ``(s, t)`` areas.

    Returns
    -------
    ndarray, shape (m,), bool
    """
    area = np.asarray(area, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        return np.abs(area) <= _tolerance(area)


def folded_triangles(ST: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Ids of the triangles a map folds: flipped or collapsed in ``(s, t)``, shape (b,), int64.

    :func:`flipped_triangles` or :func:`collapsed_triangles` of the
    :func:`signed_areas`, with their one tolerance computed once. What a
    fold-free (injective) map has none of.

    Parameters
    ----------
    ST : array_like, shape (n, 2), float64
        Flat positions, ``(s, t)`` metres.
    F : array_like, shape (m, 3), int64
        Triangles in the package winding.
    """
    area = signed_areas(ST, F)
    tol = _tolerance(area)
    with np.errstate(invalid="ignore"):
        return np.flatnonzero((area < -tol) | (np.abs(area) <= tol))
