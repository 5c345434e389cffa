"""Irregular (jittered, Delaunay) meshes of analytic surfaces, as ``(V, F, params)`` tuples.

The surfaces live in :mod:`flatscan.synthetic` (the one synthetic-surface
module of the tests and benchmarks); this module only keeps the tuple form
these tests unpack. Triangles are counter-clockwise in the parameter domain.
"""

from __future__ import annotations

import numpy as np

from flatscan import synthetic
from flatscan.synthetic import disk_points, rectangle_points

__all__ = ["cylinder_patch", "sphere_cap", "plane_patch", "rectangle_points", "disk_points"]


def cylinder_patch(radius=0.05, angle=np.radians(120), height=0.08, h=0.004, seed=0):
    """:func:`flatscan.synthetic.mesh_cylinder` as ``V, F, (arc length, y)``."""
    s = synthetic.mesh_cylinder(radius, angle, height, h, seed)
    return s.V, s.F, s.params


def sphere_cap(radius=0.1, cap_deg=50.0, h=0.005, seed=0):
    """:func:`flatscan.synthetic.mesh_sphere_cap` as ``V, F, azimuthal-equidistant params``."""
    s = synthetic.mesh_sphere_cap(radius, cap_deg, h, seed)
    return s.V, s.F, s.params


def plane_patch(width=0.06, height=0.04, h=0.004, seed=0):
    """:func:`flatscan.synthetic.mesh_plane` as ``V, F, (x, y)``."""
    s = synthetic.mesh_plane(width, height, h, seed)
    return s.V, s.F, s.params
