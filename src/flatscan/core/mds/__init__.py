"""Stage 4: landmarks and their flattening by multi-dimensional scaling.

* :func:`select_landmarks` -- the paper's regular sub-grid of key vertices
  (Sections IV and VI);
* :func:`classical_scaling` -- classical scaling of the landmark geodesic
  distances (Section IV), with the spectrum's share and negative mass;
* :func:`orient` -- deterministic orientation (s along u, t along v, no mirror);
* :func:`farthest_points` -- geodesic farthest-point landmarks for general meshes;
* :func:`smacof`, :func:`stress1` -- optional stress-majorization refinement
  and Kruskal's Stress-1 (beyond the paper).
"""

from flatscan.core.mds.classical import ClassicalScaling, classical_scaling
from flatscan.core.orient import orient  # re-exported: the grid orientation of the landmarks
from flatscan.core.mds.fps import FarthestPoints, farthest_points
from flatscan.core.mds.landmarks import Landmarks, select_landmarks
from flatscan.core.mds.smacof import SmacofResult, smacof
from flatscan.core.metrics.stress import stress1  # the one Stress-1, re-exported

__all__ = [
    "ClassicalScaling",
    "FarthestPoints",
    "Landmarks",
    "SmacofResult",
    "classical_scaling",
    "farthest_points",
    "orient",
    "select_landmarks",
    "smacof",
    "stress1",
]
