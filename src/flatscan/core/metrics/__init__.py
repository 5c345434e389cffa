"""Stage 7: distortion of a flattening: per-triangle measures, summaries and Stress-1.

For any mesh ``(V, F)`` and flat positions ``ST`` this module measures how far
the map from the surface to the plane is from an isometry -- the property the
paper's geodesic flattening aims for (Section IV; Fig. 5 compares geodesic
and flat distances; Fig. 13 compares the distortion with Floater's method).

Direction and scale conventions
-------------------------------
Per triangle, ``J`` is the Jacobian of the affine map from the triangle in
3D (expressed in an orthonormal frame of its own plane, metres) to its image
in ``(s, t)`` (metres); ``sigma1 >= sigma2 >= 0`` are its singular values,
so ``sigma > 1`` means the flattening *stretches* the surface.

Sander's stretch (Sander, Snyder, Gortler, Hoppe, "Texture mapping
progressive meshes", SIGGRAPH 2001) is defined for the opposite direction,
the map from the texture plane to the surface, whose singular values are
``Gamma = 1 / sigma2 >= gamma = 1 / sigma1``: per triangle
``L2 = sqrt((Gamma^2 + gamma^2) / 2)`` and ``Linf = Gamma``. The mesh norm
``L2 = sqrt(sum A_3d L2^2 / sum A_3d)`` is area-weighted over the surface.

Every measure is computed after the best global scale: unless
``normalize=False``, ``ST`` is first multiplied by
``c = sqrt(sum A_3d / sum |A_st|)`` so the flat and surface areas agree
(this is Sander's normalisation of the L2 norm). Hence an isometry, or an
isometry followed by any uniform scaling, scores stretch 1.0, conformal
factor 1.0 and zero area and angle distortion.

A triangle is *flipped* when its signed area in ``(s, t)`` is negative
(``F`` of a grid mesh is counter-clockwise in ``(u, v)``, so a faithful
flattening has positive areas everywhere; see
:func:`flatscan.core.texture.signed_areas`).
"""

from flatscan.core.metrics.distortion import (
    TriangleDistortion, distortion_summary, log_area_ratio, summarize_distortion, triangle_distortion,
    triangle_values_to_pixels,
)
from flatscan.core.metrics.stress import (
    STRESS_SCALES, PairStress, check_weights, pair_sample, sample_pairs_stress, stress1, stress1_pairs,
)

__all__ = [
    "PairStress",
    "STRESS_SCALES",
    "TriangleDistortion",
    "check_weights",
    "distortion_summary",
    "log_area_ratio",
    "pair_sample",
    "sample_pairs_stress",
    "stress1",
    "stress1_pairs",
    "summarize_distortion",
    "triangle_distortion",
    "triangle_values_to_pixels",
]
