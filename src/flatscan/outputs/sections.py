"""The sections of ``metrics.json`` that both inputs fill the same way, from the flattening's results.

Each function takes plain results (a classical scaling, a pair sample, the
mesh and its (s, t)) and returns one section of :class:`flatscan.outputs.metrics.Metrics`.
"""

from __future__ import annotations

import numpy as np

from flatscan.outputs.metrics import Distortion, Mds, Quality, Refinement, Smacof, Stress1, Summary
from flatscan.outputs.quality import assess, flag_stretch

__all__ = ["measure", "mds_section", "refinement_section", "refinement_warning", "stress_section",
           "summary_section"]


def mds_section(scaling, refined, refine: str, refinement: Refinement | None = None) -> Mds:
    """The ``mds`` section: the spectrum of the classical scaling and the refinement (if any).

    Parameters
    ----------
    scaling : ClassicalScaling
        ``eigenvalues``, ``share``, ``negative_mass`` are read.
    refined : SmacofResult or None
    refine : str
        The ``refine`` setting.
    refinement : Refinement or None
        ``refine: injective`` (:func:`refinement_section`).
    """
    sm = None if refined is None else Smacof(stress1_before=refined.stress_before, stress1_after=refined.stress_after,
                                             iterations=int(refined.iterations), converged=bool(refined.converged))
    return Mds(eigenvalues=tuple(float(e) for e in np.asarray(scaling.eigenvalues).ravel()),
               spectrum_share=scaling.share, negative_mass=scaling.negative_mass, refine=refine, smacof=sm,
               refinement=refinement)


def refinement_section(result, F: np.ndarray, seconds: float | None = None) -> Refinement | None:
    """The ``mds.refinement`` section of an :class:`~flatscan.core.refine.InjectiveResult` (None: no refinement).

    Parameters
    ----------
    result : InjectiveResult or None
    F : ndarray, shape (m, 3), int64
        The triangles of the refined map (to count what is left folded).
    seconds : float, optional
        The whole refinement stage (full-resolution distances included).
    """
    from flatscan.core.geometry import folded_triangles
    from flatscan.core.refine.overlap import boundary_overlaps

    if result is None:
        return None
    folded = len(folded_triangles(result.ST, F))
    overlaps = boundary_overlaps(result.ST, F)
    return Refinement(method="injective", start=str(result.start), iterations=int(result.iterations),
                      untangle_iterations=int(result.untangle_iterations),
                      stress1_before=_finite(result.stress_initial), stress1_after=_finite(result.stress_final),
                      fold_free=bool(result.fold_free), folded_triangles=0 if result.fold_free else folded,
                      converged=bool(result.converged), reason=str(result.reason),
                      landmarks=int(result.landmarks),
                      seconds=None if seconds is None else float(seconds), on=str(getattr(result, "on", "mesh")),
                      vertices=int(result.vertices) if getattr(result, "vertices", 0) else None,
                      boundary_overlaps=overlaps)


def refinement_warning(refinement: Refinement | None) -> str | None:
    """The quality reason of a refinement that did not reach a fold-free, globally injective map (None when it did)."""
    if refinement is None:
        return None
    why = []
    if not refinement.fold_free:
        why.append(f"refinement could not remove {refinement.folded_triangles} folded triangles: {refinement.reason}")
    if refinement.boundary_overlaps:
        why.append(f"the map's boundary crosses itself ({refinement.boundary_overlaps} pairs of boundary edges "
                   "overlap in (s, t)): two parts of the surface share texels")
    return "; ".join(why) or None


def _finite(x) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else None


def stress_section(D_landmarks: np.ndarray, X: np.ndarray, pairs, ST_pairs: np.ndarray, *, seed: int,
                   on: str = "mesh") -> Stress1:
    """The ``stress1`` section, at metric scale and at the best scale, for landmark and vertex pairs.

    Parameters
    ----------
    D_landmarks : ndarray, shape (k, k), float64
        Landmark geodesic distances, metres.
    X : ndarray, shape (k, 2), float64
        The landmarks' (s, t), metres.
    pairs : PairStress
        :func:`flatscan.core.metrics.sample_pairs_stress` over ``ST_pairs``.
    ST_pairs : ndarray, shape (n_g, 2), float64
        The (s, t) of the vertices the pairs index.
    seed : int
        Seed of the pair sample.
    on : str
        Where the pairs were sampled (``"mesh"`` or ``"geodesic level"``).
    """
    from flatscan.core import stress1

    return Stress1(landmark_pairs=stress1(D_landmarks, X), vertex_pairs=pairs.stress,
                   vertex_pairs_count=int(len(pairs.i)), seed=int(seed),
                   landmark_pairs_best_scale=stress1(D_landmarks, X, scale="best"),
                   vertex_pairs_best_scale=pairs.stress_best,
                   vertex_pairs_on=on)


def measure(V: np.ndarray, F: np.ndarray, ST: np.ndarray, *, spectrum_share, settings,
            extra_reasons=(), dropped_sizes=()) -> tuple[Distortion, Quality]:
    """The ``distortion`` and ``quality`` sections of a flattening.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        Vertex positions, metres.
    F : ndarray, shape (m, 3), int64
        Triangles in the package winding (counter-clockwise in (s, t) with
        t down: a faithful flattening has positive signed areas).
    ST : ndarray, shape (n, 2), float64
    spectrum_share : float or None
    settings : QualitySettings
    extra_reasons : sequence of str
        Warnings of earlier stages (e.g. :func:`refinement_warning`), first
        among the reasons.
    dropped_sizes : sequence of int
        Vertex counts of the components the clean-up dropped (see :func:`assess`).

    Returns
    -------
    (Distortion, Quality)
    """
    from flatscan.core.metrics import summarize_distortion, triangle_distortion

    tri = triangle_distortion(V, F, ST)  # once: the summary and the flags both read it
    dist = flag_stretch(summarize_distortion(tri), tri, settings.collapse_ratio)
    q = assess(V, F, foldovers=dist.foldovers, collapsed_area_fraction=dist.collapsed_area_fraction,
               spectrum_share=spectrum_share, settings=settings, extra_reasons=extra_reasons,
               dropped_sizes=dropped_sizes)
    return dist, q


def summary_section(name: str, kind: str, n_vertices: int, n_triangles: int, *, n_landmarks: int,
                    stress: Stress1, mds: Mds, foldovers: int, texture_size, quality: Quality,
                    geodesic_step: int | None = None) -> Summary:
    """The ``summary`` section (a batch's ``summary.csv`` row); ``kind`` is ``"range"`` or ``"mesh"``."""
    return Summary(scan=str(name), input=kind, n_vertices=int(n_vertices), n_triangles=int(n_triangles),
                   n_landmarks=int(n_landmarks), stress1_landmarks=stress.landmark_pairs,
                   stress1_pairs=stress.vertex_pairs, spectrum_share=mds.spectrum_share,
                   negative_mass=mds.negative_mass, foldovers=int(foldovers),
                   flat_texture_size=tuple(int(s) for s in texture_size), quality=quality.verdict,
                   quality_reasons="; ".join(quality.reasons), geodesic_step=geodesic_step)
