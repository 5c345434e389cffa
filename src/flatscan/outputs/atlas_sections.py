"""The ``atlas``, ``distortion`` and ``quality`` sections of an atlas (arrays in, schema dataclasses out).

:func:`atlas_sections` measures an :class:`~flatscan.core.atlas.build.Atlas`
as a whole -- Sander's L2 stretch after the best global scale, flipped or
collapsed triangles, texels covered twice, the seams' share of the edge
length, the utilization -- and chart by chart. Its quality verdict is
``atlas`` with the chart count when every chart is fold-free and no texel is
covered twice, else ``warning`` with what went wrong.
"""

from __future__ import annotations

import numpy as np

from flatscan.outputs.atlas_metrics import AtlasInfo, AtlasChart
from flatscan.outputs.metrics import Distortion, Quality

__all__ = ["atlas_sections", "seam_length_share"]


def seam_length_share(V: np.ndarray, F: np.ndarray, chart: np.ndarray) -> float:
    """Length of the edges between two charts over the length of all edges (each edge once).

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        The surface, metres.
    F : ndarray, shape (m, 3), int64
        Its triangles (surface vertex ids).
    chart : ndarray, shape (m,), int64
    """
    n = len(V)
    a = F.reshape(-1)
    b = F[:, [1, 2, 0]].reshape(-1)
    key = np.minimum(a, b) * n + np.maximum(a, b)
    c = np.repeat(chart, 3)
    order = np.lexsort((c, key))
    k, c = key[order], c[order]
    first = np.r_[True, k[1:] != k[:-1]]
    edge = np.cumsum(first) - 1
    nchart = np.bincount(edge, weights=np.r_[True, (c[1:] != c[:-1]) | first[1:]].astype(float))
    ek = k[first]
    length = np.linalg.norm(V[ek // n] - V[ek % n], axis=1)
    total = float(length.sum())
    return float(length[nchart > 1].sum() / total) if total > 0 else 0.0


def atlas_sections(V: np.ndarray, F: np.ndarray, atlas, reason: str, quality_settings) -> dict:
    """``atlas``, ``distortion`` and ``quality`` sections of an atlas.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        The surface, metres.
    F : ndarray, shape (m, 3), int64
        Its triangles, package winding.
    atlas : flatscan.core.atlas.build.Atlas
        :func:`flatscan.core.atlas.build.build_atlas` of that surface.
    reason : str
        Why an atlas (:mod:`flatscan.core.atlas.decide`).
    quality_settings : QualitySettings
        ``collapse_ratio`` (of the stretch figures' flags).

    Returns
    -------
    dict
        ``atlas`` (:class:`AtlasInfo`), ``distortion`` (:class:`Distortion`),
        ``quality`` (:class:`Quality`).
    """
    from flatscan.core.atlas.overlap import texel_cover_counts
    from flatscan.core.geometry import face_areas, folded_triangles
    from flatscan.core.metrics import summarize_distortion, triangle_distortion
    from flatscan.outputs.quality import flag_stretch

    Va = V[atlas.vertex]
    tri = triangle_distortion(Va, atlas.F, atlas.ST)
    dist = flag_stretch(summarize_distortion(tri), tri, quality_settings.collapse_ratio)
    flips = int(len(folded_triangles(atlas.ST, atlas.F)))
    overlap = int((texel_cover_counts(atlas.ST / atlas.pixel, atlas.F, atlas.size) > 1).sum())
    A = face_areas(V, F)
    kept = float(A[tri.area_flat > 0].sum() / A.sum()) if A.sum() > 0 else 0.0
    per, s_num, s_den = [], 0.0, 0.0
    for c, cm in enumerate(atlas.charts):
        a = float(A[cm.faces].sum())
        per.append(AtlasChart(chart=c, triangles=int(len(cm.faces)), vertices=int(len(cm.vertices)),
                              area_share=a / float(A.sum()), method=cm.method, stretch_l2=cm.stretch_l2,
                              stress1=cm.stress1, flips=int(cm.folded)))
        if cm.stress1 is not None and np.isfinite(cm.stress1):
            s_num, s_den = s_num + a * cm.stress1 ** 2, s_den + a
    section = AtlasInfo(reason=reason, charts=atlas.n_charts, seam_length_share=seam_length_share(V, F, atlas.chart),
                    utilization=float(atlas.utilization), stretch_l2=dist.stretch_l2,
                    stress1=float(np.sqrt(s_num / s_den)) if s_den > 0 else None, flips=flips,
                    overlap_texels=overlap, area_kept=kept, size=tuple(int(x) for x in atlas.size),
                    gutter=int(atlas.gutter), pixel_size_m=float(atlas.pixel), per_chart=tuple(per))
    reasons = [f"atlas of {atlas.n_charts} charts: {reason}"]
    if flips:
        reasons.append(f"{flips} triangles of the atlas are flipped or collapsed")
    if overlap:
        reasons.append(f"{overlap} texels are covered by two triangles")
    quality = Quality(verdict="atlas" if len(reasons) == 1 else "warning", reasons=tuple(reasons),
                      foldover_fraction=dist.foldovers / max(len(F), 1),
                      collapsed_area_fraction=dist.collapsed_area_fraction, non_orientable=False)
    return dict(atlas=section, distortion=dist, quality=quality)

