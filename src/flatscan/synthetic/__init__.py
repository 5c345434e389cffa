"""Synthetic textured range images with known geometry (samples, tests, benchmarks).

Each function returns a :class:`SyntheticScan`: a depth image in metres (0 where
there is no surface), an RGB uint8 texture on the same grid and the sidecar
text that describes them. :func:`write_scan_folder` writes one as a scan folder
(``range.exr`` + ``texture.png`` + ``scan.yaml``), as a scanner would deliver it.

* :func:`cylinder` -- radius ``R`` seen side-on by an orthographic scanner (the
  paper's Fig. 4); the texture is painted in arc length, so a faithful flat
  texture is an unrolled rectangle of even bands;
* :func:`sinsin` -- the graph ``z = A sin(x) sin(y)`` (the paper's Fig. 11);
* :func:`face` -- a face-like surface seen by a pinhole camera, background
  invalid, at any image size (the face fills the frame's height).

The same module holds the analytic surfaces the tests and benchmarks measure
against, each an :class:`AnalyticSurface` with its exact geodesic distance
and, where developable, its exact flat (s, t):

* on a range-image grid (triangulated like a scan): :func:`grid_plane`,
  :func:`grid_cylinder`, :func:`grid_sphere_cap`, :func:`grid_sinsin`,
  :func:`grid_face`;
* irregular (jittered points, Delaunay): :func:`mesh_plane`,
  :func:`mesh_cylinder`, :func:`mesh_sphere_cap`.
"""

from flatscan.synthetic.analytic import (AnalyticSurface, disk_points, grid_cylinder, grid_face, grid_plane,
                                         grid_sinsin, grid_sphere_cap, mesh_cylinder, mesh_plane, mesh_sphere_cap,
                                         rectangle_points)
from flatscan.synthetic.scans import SyntheticScan, cylinder, face, face_height, sinsin, write_scan_folder
# _skin_texture: tests/sequence/test_align.py imports it from here
from flatscan.synthetic.sequences import SequenceFrame, _skin_texture, face_sequence, write_sequence_folder  # noqa: F401

__all__ = ["SyntheticScan", "cylinder", "sinsin", "face", "face_height", "write_scan_folder",
           "AnalyticSurface", "grid_plane", "grid_cylinder", "grid_sphere_cap", "grid_sinsin", "grid_face",
           "mesh_plane", "mesh_cylinder", "mesh_sphere_cap", "rectangle_points", "disk_points",
           "SequenceFrame", "face_sequence", "write_sequence_folder"]
