"""Stage 4 of the flattening, :func:`refine_map`; ``refine: injective`` on a pipeline surface.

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

A surface over ``injective.max_vertices`` with a geodesic level within it
(the multi-resolution path of :func:`flatscan.core.flatten.flatten`) is
refined on the level (:func:`refine_level`, before the upsampling); when
the upsampled map folds, its vertices outside every coarse triangle are
re-placed (:func:`flatscan.core.interpolate.multires.fill_outside`), the
folds left are unfolded locally, and the whole map judged at full
resolution (:func:`injective_map`).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from flatscan.core.geometry import folded_triangles
from flatscan.core.mesh.manifold import manifold_mesh
from flatscan.core.refine.injective import InjectiveResult, landmark_subset, refine_injective
from flatscan.core.refine.local import unfold_local

__all__ = ["REFINE_METHODS", "align_points_rigid", "check_refine", "injective_map", "refine_level", "refine_map",
           "refine_surface"]

#: ``settings.refine`` values: SMACOF refines the landmarks before interpolation
#: (:func:`flatscan.core.flatten.flatten`); ``injective`` refines the whole map in :func:`refine_map`.
REFINE_METHODS = ("none", "smacof", "injective")


def _failed(ST0: np.ndarray, why: str) -> InjectiveResult:
    nan = float("nan")
    return InjectiveResult(ST=ST0, iterations=0, energy=np.zeros(0), stress_initial=nan, stress_final=nan,
                           min_area=np.zeros(0), seconds=0.0, start="none", untangle_iterations=0, converged=False,
                           fold_free=False, reason=why)


def align_points_rigid(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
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
        ``mu``, ``max_iter``, ``tol``, ``max_landmarks``, ``seed``, ``outlier_area``, ``boundary`` of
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
    moved = align_points_rigid(res.ST, sub_ST) if res.start not in ("none", "given") else res.ST
    if whole:
        return dataclasses.replace(res, ST=moved)
    ST = ST0.copy()
    ST[mm.vertex_old] = moved
    bad = len(folded_triangles(ST, F))
    reason = res.reason
    if mm.dropped_triangles:
        reason += (f"; {mm.dropped_triangles} triangles outside the surface's manifold part (pieces hinged at "
                   "single vertices, or not edge-connected) were not refined")
    return dataclasses.replace(res, ST=ST, fold_free=bool(res.fold_free and bad == 0), reason=reason)


def injective_map(surface, flat, settings, solver=None):
    """``refine: injective`` of a :class:`~flatscan.core.flatten.Flattening`, at full resolution.

    The stress runs over the landmark -> vertex distances of the
    flattening; on the multi-resolution path (the geodesics ran on a coarse
    level) over a farthest-point subset of ``settings.injective.max_landmarks``
    landmarks whose distances are computed on the surface itself
    (``solver``, else one made by ``settings.geodesic.method``), so the
    result is fold-free at full resolution. Returns the flattening with
    ``ST``, ``X`` (the landmarks' refined (s, t)), ``refinement`` and
    ``seconds["refine"]`` replaced.

    A surface over ``injective.max_vertices`` whose geodesic level is within
    it had the level's map refined before the upsampling (:func:`refine_level`,
    called by :func:`flatscan.core.flatten.flatten`); here the upsampled map's
    folds are unfolded locally (:func:`flatscan.core.refine.local.unfold_local`)
    and the result judged at full resolution (``refinement.on`` is then
    ``"geodesic level"``, ``refinement.vertices`` the level's vertex count).
    """
    from flatscan.core.geodesic import make_solver

    inj = settings.injective
    if _on_level(surface.n_vertices, flat.level, settings):
        return _upsampled(surface, flat)
    if inj.max_vertices is not None and surface.n_vertices > inj.max_vertices:
        why = (f"not run: the surface has {surface.n_vertices} vertices, more than injective.max_vertices "
               f"{inj.max_vertices} (raise it, or set it to null, to refine; refine: none for the paper's map)")
        return dataclasses.replace(flat, refinement=_failed(flat.ST, why))
    t0 = time.perf_counter()
    lv, D = flat.landmark_vertex, flat.D
    if flat.level is not None or D.shape[1] != surface.n_vertices:
        # the geodesics ran on a coarse level: the subset's distances on the surface itself
        rows = landmark_subset(flat.D_landmarks, np.arange(len(lv)), inj.max_landmarks, inj.seed)
        lv = lv[rows]
        solver = solver or make_solver(settings.geodesic.method, surface.V, surface.F)
        D = solver.distances(lv)
    res = refine_surface(surface.V, surface.F, flat.ST, D, lv, mu=inj.mu, max_iter=inj.max_iter, tol=inj.tol,
                         max_landmarks=inj.max_landmarks, seed=inj.seed, outlier_area=inj.outlier_area,
                         boundary=inj.boundary)
    sec = {**flat.seconds, "refine": time.perf_counter() - t0}
    return dataclasses.replace(flat, ST=res.ST, X=res.ST[flat.landmark_vertex].copy(), seconds=sec,
                               refinement=res)


def _on_level(n_vertices: int, level, settings) -> bool:
    """Whether ``refine: injective`` runs on the coarse level: the surface is over ``injective.max_vertices``, its level not."""
    maxv = settings.injective.max_vertices
    return (settings.refine == "injective" and level is not None and maxv is not None and n_vertices > maxv
            and level.mesh.n_vertices <= maxv)


def refine_level(n_vertices: int, coarse, level, settings):
    """``refine: injective`` of the coarse level's flattening, before it is upsampled (None: not on the level).

    When the surface (``n_vertices``) has more than
    ``settings.injective.max_vertices`` vertices and its geodesic level
    at most that many, the level's map is refined
    (:func:`injective_map` on ``level.mesh`` with the level's own landmarks
    and distances) so the full-resolution map interpolated from it inherits
    its injectivity (:func:`flatscan.core.interpolate.multires.upsample_st`
    is affine inside every coarse triangle). Returns the refined coarse
    flattening, or None when the refinement does not run on the level.
    """
    if not _on_level(n_vertices, level, settings):
        return None
    return injective_map(level.mesh, coarse, settings)


def _upsampled(surface, flat):
    """The full-resolution verdict of a map refined on the coarse level and upsampled (:func:`refine_level`)."""
    t0 = time.perf_counter()
    if flat.coarse is None or flat.coarse.refinement is None:
        raise ValueError("flat: its coarse level's map was not refined (a flattening made with refine other than "
                         "'injective'); flatten the surface with refine: injective instead")
    res, lvl = flat.coarse.refinement, flat.level
    ST, what, bad = _unfold_upsampled(surface, flat)
    reason = (f"on the geodesic level ({lvl.mesh.n_vertices} vertices, lattice step {lvl.step} pixels), then upsampled "
              f"to the surface's {surface.n_vertices} vertices: {res.reason}{what}")
    # fold_free judges the full-resolution map (what is written), whatever the level's refinement reached
    out = dataclasses.replace(res, ST=ST, fold_free=bad == 0, reason=reason,
                              vertices=lvl.mesh.n_vertices, on="geodesic level")
    X = ST[flat.landmark_vertex].copy()
    sec = {**flat.seconds, "refine": flat.seconds.get("refine", 0.0) + time.perf_counter() - t0}
    return dataclasses.replace(flat, ST=ST, X=X, seconds=sec, refinement=out)


def _unfold_upsampled(surface, flat):
    """The upsampled map with its folds unfolded locally: ``(ST, what was done for the reason, folds left)``.

    A map that folds first has its vertices outside every coarse triangle
    re-placed by :func:`flatscan.core.interpolate.multires.fill_outside`:
    the extrapolation throws border vertices far out where the nearest
    coarse triangle is a distorted sliver (flat areas up to ~5000 times the
    median on a scene), and the unfolding from there threw vertices farther
    still. A fold-free map is left as it is.
    """
    from flatscan.core.interpolate.multires import fill_outside, upsample_st

    V, F, ST = surface.V, surface.F, flat.ST
    before = len(folded_triangles(ST, F))
    if not before:
        return ST, "", 0
    pixels = surface.grid.vertex_pixel
    # which vertices lie in a coarse triangle depends on the pixels and the lattice only
    _, inside = upsample_st(pixels, flat.level, np.zeros((flat.level.mesh.n_vertices, 1)), return_inside=True)
    ST, start, bad, freed = unfold_local(V, F, fill_outside(pixels, F, ST, inside))
    what = (f"; the upsampled map had {before} folded triangles, {start} after re-placing its {int((~inside).sum())} "
            f"vertices outside the level (a Poisson fill), {start - bad} unfolded by moving {freed} vertices near "
            f"them (the rest pinned)")
    if bad:
        what += f"; {bad} left folded"
    return ST, what, bad


def refine_map(surface, flat, settings, solver=None):
    """Stage 4: refine the whole (s, t) map after interpolation (``refine: injective``).

    ``refine: none`` and ``refine: smacof`` (which refines the landmarks in
    stage 2) leave the map as interpolated; ``refine: injective`` makes it
    locally injective (:func:`flatscan.core.refine.stage.injective_map`:
    options ``settings.injective``, at full resolution, the surface's
    manifold part, or on the geodesic level of a surface over
    ``injective.max_vertices``; its seconds under ``"refine"``).

    Parameters
    ----------
    surface : Surface
    flat : Flattening
        Stages 1-3 of :func:`flatscan.core.flatten.flatten` and the orientation.
    settings : Settings
        ``refine``, ``injective``, ``geodesic.method``.
    solver : optional
        A solver on the surface itself (full resolution), for the
        multi-resolution path; built when needed and omitted.

    Returns
    -------
    Flattening
        With ``refinement`` set for ``refine: injective`` (when no fold-free
        map was reached ``refinement.fold_free`` is False: the quality
        verdict warns).

    Raises
    ------
    ValueError
        On an unknown ``settings.refine``.
    """
    check_refine(settings.refine)
    if settings.refine != "injective":
        return flat
    return injective_map(surface, flat, settings, solver)


def check_refine(refine: str) -> None:
    """ValueError unless ``refine`` is one of :data:`REFINE_METHODS`."""
    if refine not in REFINE_METHODS:
        names = list(map(repr, REFINE_METHODS))
        raise ValueError(f"refine: expected {', '.join(names[:-1])} or {names[-1]}, got {refine!r}")
