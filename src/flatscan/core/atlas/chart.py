"""One chart flattened: the paper's method (geodesic MDS + the injective refinement) on the chart's submesh.

:func:`flatten_chart` cuts the chart's triangles out of the surface as a
:class:`~flatscan.core.surface.Surface` of its own and runs
:func:`flatscan.core.flatten.flatten` on it (farthest-point landmarks,
landmark MDS, ``settings.refine``). Two cases have an exact answer and take
it instead:

* a **planar** chart (every vertex within ``1e-9`` of the chart's size of
  its best-fit plane): its geodesics are Euclidean distances, whose
  classical scaling is the projection onto that plane (an isometry, L2
  stretch 1);
* a chart too small for landmarks (fewer than 6 vertices): projected onto
  the plane of its mean normal.

The map is then scaled by the best scale of its Sander L2 stretch, so that
every chart has the same texel density on the surface.

Frames: ``V`` x/y/z metres; the chart's ``ST`` (s, t) metres, package
winding (positive signed areas when fold-free).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from flatscan.core.geometry import folded_triangles, signed_areas
from flatscan.core.metrics.distortion import triangle_distortion
from flatscan.core.settings import Settings

__all__ = ["ChartMap", "flatten_chart", "restrict_chart", "submesh"]

_PLANAR_RTOL = 1e-9
_MIN_LANDMARK_VERTICES = 6


@dataclass(frozen=True, eq=False)
class ChartMap:
    """The flattening of one chart.

    Attributes
    ----------
    faces : ndarray, shape (mc,), int64
        Triangle ids of the chart in the surface's ``F``.
    vertices : ndarray, shape (nc,), int64
        Surface vertex ids of the chart (sorted); ``F[faces]`` in local ids
        is ``local_F``.
    local_F : ndarray, shape (mc, 3), int64
    ST : ndarray, shape (nc, 2), float64
        (s, t) metres, at the chart's best L2 scale.
    method : {"flatten", "plane"}
        The paper's method, or the exact projection of a planar or tiny chart.
    stretch_l2 : float
        Sander's L2 stretch of the chart (after its best scale).
    folded : int
        Flipped or collapsed triangles.
    stress1 : float or None
        Stress-1 of the chart's landmark -> vertex geodesics against the flat
        distances (the refinement's figure), None for a projection.
    landmark_D : ndarray, shape (k, k), float64, optional
        Geodesic distances between the chart's landmarks, metres (None for a
        projection).
    landmark_X : ndarray, shape (k, 2), float64, optional
        Their (s, t) in ``ST``.
    """

    faces: np.ndarray
    vertices: np.ndarray
    local_F: np.ndarray
    ST: np.ndarray
    method: str
    stretch_l2: float
    folded: int
    stress1: float | None = None
    landmark_D: np.ndarray | None = None
    landmark_X: np.ndarray | None = None


def submesh(F: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``vertices, local_F``: the sorted vertex ids of ``F[faces]`` and those triangles renumbered into them."""
    sub = np.asarray(F)[faces]
    vertices, inv = np.unique(sub.ravel(), return_inverse=True)
    return vertices.astype(np.int64), inv.reshape(-1, 3).astype(np.int64)


def _projection(P: np.ndarray, Fl: np.ndarray, axis: np.ndarray | None) -> np.ndarray:
    """Orthogonal projection of ``P`` onto its best-fit plane (or the plane normal to ``axis``), winding kept."""
    c = P.mean(axis=0)
    if axis is None:
        _, _, Wt = np.linalg.svd(P - c, full_matrices=False)
        e1, e2 = Wt[0], Wt[1]
    else:
        n = axis / np.linalg.norm(axis)
        e1 = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)
    ST = np.stack([(P - c) @ e1, (P - c) @ e2], axis=1)
    if signed_areas(ST, Fl).sum() < 0:
        ST[:, 1] *= -1
    return ST


def _is_planar(P: np.ndarray) -> bool:
    c = P - P.mean(axis=0)
    size = float(np.linalg.norm(np.ptp(P, axis=0)))
    if size == 0:
        return True
    s = np.linalg.svd(c, compute_uv=False)
    normal = np.linalg.svd(c, full_matrices=False)[2][-1]
    return s[-1] < np.sqrt(len(P)) * size * _PLANAR_RTOL or float(np.abs(c @ normal).max()) <= _PLANAR_RTOL * size


def flatten_chart(V: np.ndarray, F: np.ndarray, faces: np.ndarray, settings: Settings = Settings(), *,
                  landmarks: int = 32, max_fold_share: float | None = None) -> ChartMap:
    """Flatten one chart of a surface (module docstring).

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        The surface's vertices, x/y/z metres.
    F : ndarray, shape (m, 3), int64
        The surface's triangles, package winding.
    faces : ndarray, shape (mc,), int64
        The chart's triangles: a topological disk.
    settings : Settings
        ``geodesic.method``, ``refine``, ``injective``, ``smacof`` are used.
    landmarks : int, keyword-only
        Farthest-point landmarks of the chart (at most its vertex count).
    max_fold_share : float or None, keyword-only
        With ``refine: injective``: when the landmark MDS map folds more
        than this share of the chart's triangles, the map is returned as
        it is, unrefined (folded: a caller that splits failing charts
        splits it at once). None: always refined.

    Returns
    -------
    ChartMap

    Raises
    ------
    ValueError
        From the flattening (e.g. a chart that is not connected).
    """
    from flatscan.core.flatten import flatten
    from flatscan.core.refine.stage import refine_map
    from flatscan.core.surface import Surface

    faces = np.asarray(faces, np.int64)
    vertices, Fl = submesh(F, faces)
    P = np.asarray(V, np.float64)[vertices]
    stress = lm_D = lm_X = None
    if _is_planar(P):
        ST, method = _projection(P, Fl, None), "plane"
    elif len(vertices) < _MIN_LANDMARK_VERTICES:
        from flatscan.core.geometry import face_normals

        ST, method = _projection(P, Fl, face_normals(P, Fl).sum(axis=0)), "plane"
    else:
        # every triangle weighs its area: a mesh's triangles may differ tenfold from their neighbours' (the
        # capsule's poles and sides), and a chart is judged on all of them (with the outlier rule the
        # capsule came out in 23 charts, not 5)
        chart_settings = dataclasses.replace(settings, injective=dataclasses.replace(settings.injective,
                                                                                     outlier_area=None))
        surface = Surface("chart", P, Fl)
        n_landmarks = int(min(landmarks, len(vertices)))
        if max_fold_share is not None and settings.refine == "injective":
            flat = flatten(surface, dataclasses.replace(chart_settings, refine="none"), n_landmarks=n_landmarks)
            if len(folded_triangles(flat.ST, Fl)) <= max_fold_share * len(Fl):
                flat = refine_map(surface, flat, chart_settings)  # what flatten() with refine: injective does
        else:
            flat = flatten(surface, chart_settings, n_landmarks=n_landmarks)
        ST, method = flat.ST, "flatten"
        res = flat.refinement
        stress = None if res is None else res.stress_final
        lm_D, lm_X = flat.D_landmarks, flat.ST[flat.landmark_vertex]
    return _measured(faces, vertices, P, Fl, ST, method, stress, lm_D, lm_X)


def _measured(faces, vertices, P, Fl, ST, method, stress, lm_D, lm_X) -> ChartMap:
    """The chart's map at its best L2 scale, measured."""
    d = triangle_distortion(P, Fl, ST)
    ST = ST * d.scale
    ok = d.valid
    A = d.area_surface[ok]
    l2 = float(np.sqrt(np.sum(A * d.stretch_l2[ok] ** 2) / np.sum(A))) if ok.any() else float("nan")
    return ChartMap(faces=faces, vertices=vertices, local_F=Fl, ST=ST, method=method, stretch_l2=l2,
                    folded=int(len(folded_triangles(ST, Fl))), stress1=None if stress is None else float(stress),
                    landmark_D=lm_D, landmark_X=None if lm_X is None else lm_X * d.scale)


def restrict_chart(V: np.ndarray, F: np.ndarray, cm: ChartMap, faces: np.ndarray) -> ChartMap:
    """The map of a chart ``cm`` restricted to some of its triangles ``faces``, rescaled and measured.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        The surface's vertices, x/y/z metres.
    F : ndarray, shape (m, 3), int64
        The surface's triangles.
    cm : ChartMap
        A chart's flattening.
    faces : ndarray, shape (mc,), int64
        Triangle ids (of ``F``), all in ``cm.faces``.

    Returns
    -------
    ChartMap
        ``method`` of ``cm``; no Stress-1 (``cm``'s is over the whole
        chart's pairs) and no landmarks.

    Raises
    ------
    ValueError
        When a triangle of ``faces`` uses a vertex outside ``cm``.
    """
    faces = np.asarray(faces, np.int64)
    vertices, Fl = submesh(F, faces)
    where = np.searchsorted(cm.vertices, vertices)
    if not np.array_equal(cm.vertices[np.minimum(where, len(cm.vertices) - 1)], vertices):
        raise ValueError("faces: not all in the chart cm")
    return _measured(faces, vertices, np.asarray(V, np.float64)[vertices], Fl, cm.ST[where], cm.method,
                     None, None, None)
