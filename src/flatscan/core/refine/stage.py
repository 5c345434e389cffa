"""``refine: injective`` on a pipeline surface: the manifold part refined, the rest reported.

:func:`flatscan.core.refine.refine_injective` needs an edge-connected
manifold mesh (its Tutte start and its boundary loops do). A surface from a
range capture may still hold pieces hinged to it at single (pinch)
vertices; :func:`refine_surface` refines the surface's manifold part
(:func:`flatscan.core.mesh.manifold.manifold_mesh`, ``pinch="drop"``: the
largest edge-connected component, the smaller fans of every pinch vertex
dropped), leaves the other vertices where they were, and judges the result
on the whole surface: ``fold_free`` is true only when no triangle of the
surface is flipped or collapsed, and ``reason`` says what was left out.

The refined map is moved back onto the interpolated one by the best rigid
motion (rotation and translation, no reflection; the energy does not change):
a Tutte start has its own frame, and the map keeps the pipeline's
orientation (s along u) and its place beside the vertices left out.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from flatscan.core.geometry import collapsed_triangles, flipped_triangles, signed_areas
from flatscan.core.mesh.manifold import manifold_mesh
from flatscan.core.refine.injective import InjectiveResult, refine_injective

__all__ = ["align_rigid", "refine_surface"]


def _failed(ST0: np.ndarray, why: str) -> InjectiveResult:
    nan = float("nan")
    return InjectiveResult(ST=ST0, iterations=0, energy=np.zeros(0), stress_initial=nan, stress_final=nan,
                           min_area=np.zeros(0), seconds=0.0, start="none", untangle_iterations=0, converged=False,
                           fold_free=False, reason=why)


def align_rigid(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """``X`` moved by the rotation and translation (no reflection) that bring it closest to ``Y`` (both (n, 2))."""
    cx, cy = X.mean(axis=0), Y.mean(axis=0)
    U, _, Wt = np.linalg.svd((X - cx).T @ (Y - cy))
    R = U @ np.diag([1.0, np.sign(np.linalg.det(U @ Wt))]) @ Wt
    return (X - cx) @ R + cy


def refine_surface(V: np.ndarray, F: np.ndarray, ST0: np.ndarray, D: np.ndarray, landmark_vertex: np.ndarray,
                   **options) -> InjectiveResult:
    """:func:`refine_injective` on the manifold part of a surface; the result judged on the whole surface.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        x/y/z metres.
    F : ndarray, shape (m, 3), int64
        Triangles in the package winding.
    ST0 : ndarray, shape (n, 2), float64
        The interpolated map, ``(s, t)`` metres.
    D : ndarray, shape (k, n), float64
        Geodesic distances from the landmarks to every vertex of the surface.
    landmark_vertex : ndarray, shape (k,), int64
    **options
        ``mu``, ``max_iter``, ``tol``, ``max_landmarks``, ``seed`` of
        :func:`refine_injective`.

    Returns
    -------
    InjectiveResult
        ``ST`` of every surface vertex. When the refinement could not run
        (e.g. zero-area surface triangles) ``ST0`` itself with
        ``fold_free=False`` and the reason ("not run: ..."), never an
        exception.
    """
    n = len(V)
    F = np.asarray(F, dtype=np.int64)
    mm = manifold_mesh(F, n, pinch="drop")
    whole = mm.n_vertices == n and len(mm.F) == len(F)
    lv = np.asarray(landmark_vertex, dtype=np.int64)
    if whole:
        sub_V, sub_F, sub_ST, sub_D, sub_lv = V, F, ST0, D, lv
    else:
        keep = mm.vertex_new[lv] >= 0  # landmarks on the manifold part
        sub_V, sub_F, sub_ST = V[mm.vertex_old], mm.F, ST0[mm.vertex_old]
        sub_D, sub_lv = D[keep][:, mm.vertex_old], mm.vertex_new[lv[keep]]
    try:
        res = refine_injective(sub_V, sub_F, np.ascontiguousarray(sub_ST), np.ascontiguousarray(sub_D), sub_lv,
                               **options)
    except ValueError as exc:
        return _failed(ST0, f"not run: {exc}")
    moved = align_rigid(res.ST, sub_ST) if res.start not in ("none", "given") else res.ST
    if whole:
        return dataclasses.replace(res, ST=moved)
    ST = ST0.copy()
    ST[mm.vertex_old] = moved
    area = signed_areas(ST, F)
    bad = int((flipped_triangles(area) | collapsed_triangles(area)).sum())
    reason = res.reason
    if mm.dropped_triangles:
        reason += (f"; {mm.dropped_triangles} triangles outside the surface's manifold part (pieces hinged at "
                   "single vertices, or not edge-connected) were not refined")
    return dataclasses.replace(res, ST=ST, fold_free=bool(res.fold_free and bad == 0), reason=reason)
