"""Stage 7: how good is a flattening -- distortion metrics and figures.

:mod:`flatscan.report.metrics` measures any ``(V, F, ST)``: Sander's stretch,
area and angle distortion, conformal factor, foldovers and Kruskal's
Stress-1; :mod:`flatscan.report.plots` draws the paper's Fig. 5 scatter and
distortion heat maps in the scanner's view.
"""

from flatscan.report.metrics import (
    PairStress,
    TriangleDistortion,
    distortion_summary,
    pair_sample,
    sample_pairs_stress,
    stress1,
    stress1_pairs,
    triangle_distortion,
    triangle_values_to_pixels,
)
from flatscan.report.plots import plot_distortion_map, plot_geodesic_vs_flat

__all__ = [
    "PairStress",
    "TriangleDistortion",
    "distortion_summary",
    "pair_sample",
    "plot_distortion_map",
    "plot_geodesic_vs_flat",
    "sample_pairs_stress",
    "stress1",
    "stress1_pairs",
    "triangle_distortion",
    "triangle_values_to_pixels",
]
