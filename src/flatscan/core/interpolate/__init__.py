"""Stage 5: (u, v) -> (s, t) for every vertex and pixel.

* :func:`bilinear_st` -- the paper's bilinear patches between neighbouring
  landmarks (Section VI, Figs. 6-7);
* :func:`landmark_st` -- landmark MDS from each vertex's own geodesic
  distances to the landmarks (de Silva and Tenenbaum 2003; beyond the paper);
* :func:`upsample_st` -- full-resolution (s, t) from a decimated geodesic level.
"""

from flatscan.core.interpolate.bilinear import bilinear_st
from flatscan.core.interpolate.landmark import landmark_st
from flatscan.core.interpolate.multires import upsample_st

__all__ = ["bilinear_st", "landmark_st", "upsample_st"]
