"""Synthetic range-image-like surfaces for the benchmarks, N x N grids over the (u, v) square.

The surfaces are :mod:`flatscan.synthetic`'s (the one synthetic-surface module
of the tests and benchmarks), triangulated like a scanned range image; this
module keeps the benchmarks' names and their ``exact(sources, targets)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from flatscan import synthetic
from flatscan.core.mesh import GridMesh

__all__ = ["Surface", "landmarks", "sinsin", "face", "plane", "cylinder", "sphere_cap", "SURFACES"]


@dataclass(frozen=True, eq=False)
class Surface:
    """A triangulated synthetic surface: ``name``, ``mesh`` (metres) and ``exact`` geodesics or None."""

    name: str
    mesh: GridMesh
    exact: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None

    @property
    def V(self) -> np.ndarray:
        return self.mesh.V

    @property
    def F(self) -> np.ndarray:
        return self.mesh.F


def _wrap(s: synthetic.AnalyticSurface) -> Surface:
    return Surface(s.name, s.mesh, s.distance)


def landmarks(mesh: GridMesh, k: int = 25) -> np.ndarray:
    """Vertex indices of the ``k x k`` landmark sub-grid (rows/cols ``round(linspace(0, N - 1, k))``)."""
    H, W = mesh.shape
    r = np.round(np.linspace(0, H - 1, k)).astype(int)
    c = np.round(np.linspace(0, W - 1, k)).astype(int)
    idx = mesh.pixel_vertex[np.ix_(r, c)].ravel()
    return idx[idx >= 0]


def sinsin(N: int, *, extent: float = 0.3, amplitude: float = 1.0) -> Surface:
    """The paper's Fig. 11 graph surface ``z = sin x sin y``, scaled to ``extent`` metres."""
    return _wrap(synthetic.grid_sinsin(N, extent=extent, amplitude=amplitude))


def face(N: int) -> Surface:
    """A face-like relief, 0.20 m x 0.25 m."""
    return _wrap(synthetic.grid_face(N))


def plane(N: int, *, extent: float = 0.3) -> Surface:
    """A plane tilted 30 degrees about the x axis; geodesic distance = Euclidean distance."""
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    R = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    return _wrap(synthetic.grid_plane(N, N, pitch=extent / (N - 1), rotation=R))


def cylinder(N: int, *, radius: float = 0.1, angle: float = 0.9 * np.pi, height: float = 0.3) -> Surface:
    """``angle`` radians of a cylinder (axis along y); distance = distance in the unrolled plane."""
    return _wrap(synthetic.grid_cylinder(N, N, radius=radius, ds=radius * angle / (N - 1),
                                         dt=height / (N - 1), s0=-radius * angle / 2))


def sphere_cap(N: int, *, radius: float = 0.15, half_angle: float = np.pi / 3) -> Surface:
    """A spherical cap of ``half_angle`` around +z, the whole grid mapped onto it; great-circle distance."""
    return _wrap(synthetic.grid_sphere_cap(N, N, radius=radius, sampling="disc", half_angle=half_angle))


SURFACES = {"sinsin": sinsin, "face": face, "plane": plane, "cylinder": cylinder, "sphere_cap": sphere_cap}
