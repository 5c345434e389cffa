"""Stage 7: distortion of a flattening and Stress-1.

* :mod:`flatscan.core.metrics.distortion` -- per-triangle measures (Sander's stretch, area and angle
  distortion, conformal factor, foldovers) and their summaries, after the best global scale; its
  docstring gives the direction and scale conventions;
* :mod:`flatscan.core.metrics.stress` -- Kruskal's Stress-1 over landmark pairs and a fixed sample of
  vertex pairs, at the metric and at the best scale (the paper's Fig. 5 in one number).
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
