"""Synthetic range-image-like surfaces for the benchmarks.

Each builder samples an N x N ``(u, v)`` grid (``u = col``, ``v = row``) of
x/y/z points in metres and triangulates it with
:func:`flatscan.core.mesh.triangulate_grid`, so the meshes have exactly the
structure of a scanned range image. Surfaces with a closed-form geodesic
distance carry it as ``exact(sources, targets)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from flatscan.core.mesh import GridMesh, triangulate_grid

__all__ = [
    "Surface",
    "landmarks",
    "sinsin",
    "face",
    "plane",
    "cylinder",
    "sphere_cap",
    "SURFACES",
]


@dataclass(frozen=True, eq=False)
class Surface:
    """A triangulated synthetic surface.

    Attributes
    ----------
    name : str
        Short name used in tables and cache files.
    mesh : GridMesh
        The triangulated grid; ``mesh.V`` in metres.
    exact : callable or None
        ``exact(sources, targets) -> (len(sources), len(targets)) float64``,
        the analytic geodesic distance between vertices, or None when only a
        numerical exact reference exists.
    """

    name: str
    mesh: GridMesh
    exact: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None

    @property
    def V(self) -> np.ndarray:
        return self.mesh.V

    @property
    def F(self) -> np.ndarray:
        return self.mesh.F


def _grid(N: int) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) in [0, 1]^2, both (N, N), ``u`` along columns, ``v`` along rows."""
    t = np.linspace(0.0, 1.0, N)
    u, v = np.meshgrid(t, t)
    return u, v


def _mesh(points: np.ndarray) -> GridMesh:
    return triangulate_grid(points, np.ones(points.shape[:2], bool), jump_factor=np.inf)


def landmarks(mesh: GridMesh, k: int = 25) -> np.ndarray:
    """Vertex indices of the ``k x k`` landmark sub-grid of the (u, v) grid.

    Rows and columns ``round(linspace(0, N - 1, k))``, row-major; pixels that
    are not vertices are skipped.
    """
    H, W = mesh.shape
    r = np.round(np.linspace(0, H - 1, k)).astype(int)
    c = np.round(np.linspace(0, W - 1, k)).astype(int)
    idx = mesh.pixel_vertex[np.ix_(r, c)].ravel()
    return idx[idx >= 0]


def sinsin(N: int, *, extent: float = 0.3, amplitude: float = 1.0) -> Surface:
    """The paper's Fig. 11 graph surface ``z = sin x sin y``, ``x, y in [0, 2 pi]``.

    Scaled to ``extent`` metres: ``z = a (extent / 2 pi) sin(2 pi x / extent)
    sin(2 pi y / extent)`` with ``a = amplitude`` (1: exactly sin x sin y).
    """
    u, v = _grid(N)
    x, y = extent * u, extent * v
    w = 2.0 * np.pi / extent
    z = amplitude / w * np.sin(w * x) * np.sin(w * y)
    return Surface("sinsin", _mesh(np.stack([x, y, z], -1)))


def face(N: int) -> Surface:
    """A face-like relief (depth map), 0.20 m x 0.25 m.

    Head dome, nose ridge and tip, eye sockets, brow ridge, cheeks, lips and
    chin as Gaussian bumps on the dome; z points towards the camera.
    """
    u, v = _grid(N)
    x = 0.2 * (u - 0.5)
    y = 0.25 * (0.5 - v)  # row 0 at the top of the face

    def g(cx, cy, sx, sy, a):
        return a * np.exp(-(((x - cx) / sx) ** 2 + ((y - cy) / sy) ** 2))

    z = g(0, 0, 0.085, 0.11, 0.07)
    z += g(0, 0.005, 0.008, 0.03, 0.012) + g(0, -0.015, 0.011, 0.011, 0.012)  # nose
    z += g(-0.034, 0.03, 0.016, 0.011, -0.012) + g(0.034, 0.03, 0.016, 0.011, -0.012)  # eyes
    z += g(-0.032, 0.047, 0.022, 0.007, 0.005) + g(0.032, 0.047, 0.022, 0.007, 0.005)  # brows
    z += g(-0.045, -0.015, 0.02, 0.02, 0.006) + g(0.045, -0.015, 0.02, 0.02, 0.006)  # cheeks
    z += g(0, -0.045, 0.02, 0.006, 0.005) + g(0, -0.053, 0.018, 0.004, -0.003)  # lips
    z += g(0, -0.08, 0.02, 0.012, 0.006)  # chin
    return Surface("face", _mesh(np.stack([x, y, z], -1)))


def plane(N: int, *, extent: float = 0.3) -> Surface:
    """A tilted plane; geodesic distance = Euclidean distance."""
    u, v = _grid(N)
    P = np.stack([extent * u, extent * v, np.zeros_like(u)], -1)
    # tilt 30 degrees about the x axis so the plane is not z = const
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    R = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    P = P @ R.T
    mesh = _mesh(P)

    def exact(src, tgt):
        V = mesh.V
        return np.linalg.norm(V[src][:, None] - V[tgt][None], axis=-1)

    return Surface("plane", mesh, exact)


def cylinder(N: int, *, radius: float = 0.1, angle: float = 0.9 * np.pi, height: float = 0.3) -> Surface:
    """Part of a cylinder (axis along y), ``angle`` radians of arc.

    Geodesic distance = distance in the unrolled plane,
    ``hypot(radius * dtheta, dy)`` (the patch is convex once unrolled).
    """
    u, v = _grid(N)
    th = angle * (u - 0.5)
    y = height * v
    P = np.stack([radius * np.sin(th), y, radius * np.cos(th)], -1)
    mesh = _mesh(P)
    th_v = th.ravel()[mesh.pixel_vertex.ravel() >= 0]
    y_v = y.ravel()[mesh.pixel_vertex.ravel() >= 0]

    def exact(src, tgt):
        return np.hypot(radius * (th_v[src][:, None] - th_v[tgt][None]), y_v[src][:, None] - y_v[tgt][None])

    return Surface("cylinder", mesh, exact)


def sphere_cap(N: int, *, radius: float = 0.15, half_angle: float = np.pi / 3) -> Surface:
    """A spherical cap of ``half_angle`` around +z; distance = great-circle.

    The square (u, v) grid is mapped onto the disc by the elliptical grid
    mapping and the disc onto the cap by polar angle, so the cap boundary is
    sampled by the grid boundary (a cap smaller than a hemisphere is
    geodesically convex) and the cells near the square's corners are sheared
    into obtuse triangles.
    """
    u, v = _grid(N)
    a, b = 2 * u - 1, 2 * v - 1
    p = a * np.sqrt(1 - b * b / 2)
    q = b * np.sqrt(1 - a * a / 2)
    rho = half_angle * np.minimum(np.hypot(p, q), 1.0)
    phi = np.arctan2(q, p)
    P = radius * np.stack([np.sin(rho) * np.cos(phi), np.sin(rho) * np.sin(phi), np.cos(rho)], -1)
    mesh = _mesh(P)

    def exact(src, tgt):
        U = mesh.V / np.linalg.norm(mesh.V, axis=1, keepdims=True)
        a, b = U[src][:, None], U[tgt][None]
        sin_ang = np.linalg.norm(np.cross(a, b), axis=-1)
        cos_ang = (a * b).sum(-1)
        return radius * np.arctan2(sin_ang, cos_ang)

    return Surface("sphere_cap", mesh, exact)


SURFACES = {"sinsin": sinsin, "face": face, "plane": plane, "cylinder": cylinder, "sphere_cap": sphere_cap}
