"""Is a flattening to be trusted? A verdict from arrays, and stretch figures flagged when they mean nothing.

The paper's method assumes a disk-like surface that is close to developable
(Sections I, IV). Non-disk inputs -- a full-frame scene, a tube, a Moebius
strip -- still come out as an image, but folded or collapsed. This module
measures the symptoms on the result and turns them into ``ok`` / ``warning``
with the reasons (:func:`assess`), against thresholds that are settings
(:class:`flatscan.core.settings.QualitySettings`):

- the fraction of triangles flipped in ``(s, t)`` (foldovers);
- the fraction of the surface area in *collapsed* triangles, whose flat area
  is below ``collapse_ratio`` of their surface area after the global scale;
- a non-orientable surface (no consistent winding exists);
- several boundary loops with a long inner one (a tube, or objects in a
  scene, rather than a disk with small holes);

  (these two topology figures are the core's:
  :func:`flatscan.core.mesh.topology.is_non_orientable` and
  :func:`~flatscan.core.mesh.topology.boundary_loop_lengths`, over one edge table);
- the share of the two kept eigenvalues in the classical-scaling spectrum
  (Section IV: a flat surface has exactly two).

Stretch (Sander's L2 / L-infinity) and the conformal factor are unbounded on collapsed triangles, so a
handful of them dominate the mesh norm (a face scan reading "L2 stretch
3990824443829.8"). :func:`flag_stretch` reports such figures as null with a
note, and the L2 norm over the other triangles.
"""

from __future__ import annotations

import numpy as np

from flatscan.core.mesh.topology import boundary_loop_lengths, edges, is_non_orientable
from flatscan.outputs.metrics import Distortion, Quality

__all__ = ["assess", "collapsed_by_area_ratio", "flag_stretch"]


def collapsed_by_area_ratio(tri, collapse_ratio: float) -> np.ndarray:
    """Triangles whose flat area is below ``collapse_ratio`` of their surface area, shape (m,), bool.

    Parameters
    ----------
    tri : TriangleDistortion
        From :func:`flatscan.core.metrics.triangle_distortion` (after the
        best global scale); triangles of zero surface area never count.
    collapse_ratio : float
    """
    with np.errstate(invalid="ignore"):
        return tri.valid & (tri.area_ratio < collapse_ratio)


def flag_stretch(summary: dict, tri, collapse_ratio: float) -> Distortion:
    """The ``distortion`` section: ``summary`` with stretch figures that mean nothing set to null.

    Parameters
    ----------
    summary : dict
        :func:`flatscan.core.metrics.distortion_summary` of the flattening.
    tri : TriangleDistortion
        :func:`flatscan.core.metrics.triangle_distortion` of the same one.
    collapse_ratio : float
        See :func:`collapsed_by_area_ratio`.

    Returns
    -------
    Distortion
        ``stretch_l2`` null when it is not finite or when the collapsed
        triangles carry more than half of ``sum A L2^2``; ``stretch_linf``
        null when not finite or attained on a collapsed triangle; ``conformal_mean``
        null when not finite or more than half carried by collapsed triangles;
        ``stretch_note`` says why ("not finite (12 collapsed triangles)",
        "dominated by 12 collapsed triangles"); ``stretch_l2_uncollapsed``
        is the L2 norm over the other triangles.
    """
    ok = tri.valid
    col = collapsed_by_area_ratio(tri, collapse_ratio)
    n_col = int(col.sum())
    A = np.where(ok, tri.area_surface, 0.0)
    with np.errstate(invalid="ignore", over="ignore"):
        w = np.where(ok, A * tri.stretch_l2 ** 2, 0.0)
        keep = ok & ~col
        l2_rest = float(np.sqrt(w[keep].sum() / A[keep].sum())) if A[keep].sum() > 0 else None
        total = float(w.sum())
        share = float(w[col].sum()) / total if np.isfinite(total) and total > 0 else 1.0
    d = {k: summary.get(k) for k in ("stretch_l2", "stretch_linf", "area_distortion_mean", "area_distortion_p95",
                                     "angle_distortion_mean_deg", "angle_distortion_p95_deg", "conformal_mean",
                                     "conformal_p95", "foldovers", "scale", "n_triangles", "n_degenerate")}
    note = None
    l2, linf = d["stretch_l2"], d["stretch_linf"]
    if l2 is None or not np.isfinite(l2):
        d["stretch_l2"], note = None, f"not finite ({n_col} collapsed triangles)"
    elif n_col and share > 0.5:
        d["stretch_l2"], note = None, f"dominated by {n_col} collapsed triangles"
    conf = tri.conformal[ok]
    with np.errstate(invalid="ignore", over="ignore"):
        c_total = float(conf.sum())
        c_share = float(conf[col[ok]].sum()) / c_total if np.isfinite(c_total) and c_total > 0 else 1.0
    if d["conformal_mean"] is None or not np.isfinite(d["conformal_mean"]) or (n_col and c_share > 0.5):
        d["conformal_mean"] = None
        note = note or f"dominated by {n_col} collapsed triangles"
    linf_all = np.where(ok, tri.stretch_linf, -np.inf)  # NaN-free: invalid triangles never the largest
    at_col = bool(n_col) and bool(col[int(np.argmax(np.nan_to_num(linf_all, nan=-np.inf, posinf=np.inf)))])
    if linf is None or not np.isfinite(linf) or at_col:
        d["stretch_linf"] = None
        note = note or (f"not finite ({n_col} collapsed triangles)" if linf is None or not np.isfinite(linf)
                        else f"L-inf at one of {n_col} collapsed triangles")
    surface = float(A.sum())
    return Distortion(**d, collapsed_triangles=n_col,
                      collapsed_area_fraction=float(A[col].sum() / surface) if surface > 0 else 0.0,
                      stretch_l2_uncollapsed=l2_rest, stretch_note=note)


def assess(V: np.ndarray, F: np.ndarray, *, foldovers: int, collapsed_area_fraction: float,
           spectrum_share: float | None, settings, extra_reasons=(), dropped_sizes=()) -> Quality:
    """The verdict on a flattening: ``ok``, or ``warning`` with one reason per symptom.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        The flattened surface, metres.
    F : ndarray, shape (m, 3), int
        Its triangles (either winding).
    foldovers : int
        Triangles flipped in ``(s, t)``.
    collapsed_area_fraction : float
        Of the surface area (:attr:`Distortion.collapsed_area_fraction`).
    spectrum_share : float or None
        Of the classical scaling (:class:`flatscan.core.mds.ClassicalScaling`).
    settings : QualitySettings
        The thresholds.
    extra_reasons : sequence of str, keyword-only
        Warnings of earlier stages, listed first: e.g. "refinement could not
        remove N folded triangles: ..." when ``refine: injective`` did not
        reach a fold-free map (a fold is never silent, whatever the
        foldover threshold).
    dropped_sizes : sequence of int, keyword-only
        Vertex counts of the components the clean-up dropped (the surface
        ``V`` is the kept one): more than ``max_dropped_fraction`` of all
        vertices dropped is a warning naming the share.

    Returns
    -------
    Quality
    """
    F = np.asarray(F, np.int64)
    fold = foldovers / max(len(F), 1)
    table = edges(F, len(V))
    loops = boundary_loop_lengths(V, F, table=table)
    inner = float(loops[1] / loops[0]) if len(loops) > 1 and loops[0] > 0 else None
    non_orient = is_non_orientable(F, table=table)
    s = settings
    reasons = [str(r) for r in extra_reasons]
    if fold > s.max_foldover_fraction:
        reasons.append(f"foldovers: {100 * fold:.1f} % of the triangles are flipped "
                       f"(limit {100 * s.max_foldover_fraction:g} %)")
    if collapsed_area_fraction > s.max_collapsed_area_fraction:
        reasons.append(f"collapsed: {100 * collapsed_area_fraction:.2f} % of the surface area has (nearly) zero "
                       f"flat area (limit {100 * s.max_collapsed_area_fraction:g} %)")
    if non_orient:
        reasons.append("non-orientable surface (no consistent winding, e.g. a Moebius strip)")
    if inner is not None and inner > s.max_inner_loop_ratio:
        reasons.append(f"{len(loops)} boundary loops, the longest inner one {100 * inner:.0f} % of the outer "
                       f"(limit {100 * s.max_inner_loop_ratio:g} %): not a disk (a tube, or a scene)")
    dropped = int(sum(dropped_sizes))
    share = dropped / (dropped + len(V)) if dropped else 0.0
    if share > s.max_dropped_fraction:
        reasons.append(f"dropped: {100 * share:.1f} % of the vertices ({dropped} of {dropped + len(V)}) lie in "
                       f"{len(dropped_sizes)} separate piece{'s' if len(dropped_sizes) > 1 else ''} left out of the "
                       f"flattening (limit {100 * s.max_dropped_fraction:g} %); only the largest is flattened")
    if spectrum_share is not None and spectrum_share < s.min_spectrum_share:
        reasons.append(f"spectrum share {spectrum_share:.3f} below {s.min_spectrum_share:g}: the geodesic "
                       "distances are far from those of a flat surface")
    return Quality(verdict="warning" if reasons else "ok", reasons=tuple(reasons), foldover_fraction=fold,
                   collapsed_area_fraction=float(collapsed_area_fraction), non_orientable=non_orient,
                   boundary_loops=int(len(loops)), inner_loop_ratio=inner, spectrum_share=spectrum_share,
                   dropped_fraction=share)
