"""Analytic test surfaces on a range-image grid, with their exact geodesic distances.

Each builder returns a :class:`Surface`: the triangulated grid, the exact
flat (s, t) position of every vertex where the surface is developable, and a
function giving exact geodesic distances between vertex sets (shared by the
``tests/mds`` and ``tests/interpolate`` suites; no fast marching involved).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from flatscan.core.mesh import triangulate_grid

PITCH = 0.01  # metres per pixel


@dataclass(frozen=True)
class Surface:
    mesh: object
    flat: np.ndarray | None  # (n, 2) exact (s, t) = (u, v) * PITCH, or None if not developable
    distance: Callable[[np.ndarray, np.ndarray], np.ndarray]  # (a,), (b,) vertex ids -> (a, b)

    def D(self, rows, cols=None) -> np.ndarray:
        cols = np.arange(self.mesh.n_vertices) if cols is None else cols
        return self.distance(np.asarray(rows), np.asarray(cols))


def _rotation(seed: int = 3) -> np.ndarray:
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def _grid(H, W):
    r, c = np.mgrid[0:H, 0:W].astype(np.float64)
    return r, c


def plane(H=41, W=51, mask=None) -> Surface:
    """A plane tilted in space: (u, v) * PITCH rotated and shifted; geodesic = Euclidean."""
    r, c = _grid(H, W)
    flat = np.stack([c * PITCH, r * PITCH, 0 * r], -1)
    points = flat @ _rotation().T + np.array([0.1, -0.2, 1.0])
    mask = np.ones((H, W), bool) if mask is None else mask
    mesh = triangulate_grid(points, mask, jump_factor=np.inf)
    V = mesh.V

    def distance(a, b):
        return np.linalg.norm(V[a][:, None, :] - V[b][None, :, :], axis=-1)

    vp = mesh.vertex_pixel.astype(np.float64)
    return Surface(mesh, vp[:, ::-1] * PITCH, distance)


def cylinder(H=31, W=61, radius=0.4) -> Surface:
    """A cylinder of the given radius, angle = u * PITCH / radius (span < pi), height = v * PITCH.

    Geodesic distance = Euclidean distance in the unrolled (s, t) = (u, v) * PITCH plane.
    """
    r, c = _grid(H, W)
    theta = c * PITCH / radius
    assert theta.max() < np.pi  # the unrolled straight line is then the shortest path
    points = np.stack([radius * np.sin(theta), r * PITCH, radius * np.cos(theta)], -1)
    mesh = triangulate_grid(points, np.ones((H, W), bool), jump_factor=np.inf)
    vp = mesh.vertex_pixel.astype(np.float64)
    flat = vp[:, ::-1] * PITCH

    def distance(a, b):
        return np.linalg.norm(flat[a][:, None, :] - flat[b][None, :, :], axis=-1)

    return Surface(mesh, flat, distance)


def sphere_cap(H=41, W=41, radius=0.3, extent=0.8) -> Surface:
    """A spherical cap seen orthographically: z = sqrt(R^2 - x^2 - y^2) for x^2 + y^2 < (extent R)^2.

    Geodesic distance = great-circle distance 2 R asin(|p - q| / 2R).
    """
    r, c = _grid(H, W)
    x = (c - (W - 1) / 2) * PITCH
    y = (r - (H - 1) / 2) * PITCH
    rho2 = x**2 + y**2
    mask = rho2 < (extent * radius) ** 2
    z = np.sqrt(np.clip(radius**2 - rho2, 0, None))
    points = np.stack([x, y, z], -1)
    mesh = triangulate_grid(points, mask, jump_factor=np.inf)
    V = mesh.V

    def distance(a, b):
        chord = np.linalg.norm(V[a][:, None, :] - V[b][None, :, :], axis=-1)
        return 2 * radius * np.arcsin(np.clip(chord / (2 * radius), 0, 1))

    return Surface(mesh, None, distance)


def disk_mask(H, W, centre, radius) -> np.ndarray:
    """True everywhere except a disk hole of ``radius`` pixels around ``centre`` (row, col)."""
    r, c = _grid(H, W)
    return (r - centre[0]) ** 2 + (c - centre[1]) ** 2 > radius**2


def rigid_error(P, Q, *, allow_mirror=False) -> float:
    """Max distance between P and Q after the best rigid motion of P onto Q (Procrustes)."""
    Pc, Qc = P - P.mean(0), Q - Q.mean(0)
    U, _, Vt = np.linalg.svd(Pc.T @ Qc)
    d = 1.0 if allow_mirror else np.sign(np.linalg.det(U @ Vt))
    R = U @ np.diag([1.0] * (P.shape[1] - 1) + [d]) @ Vt
    return float(np.linalg.norm(Pc @ R - Qc, axis=1).max())


def signed_areas(F, ST) -> np.ndarray:
    """Signed area of each triangle in the (s, t) plane (positive = counter-clockwise)."""
    a = ST[F[:, 1]] - ST[F[:, 0]]
    b = ST[F[:, 2]] - ST[F[:, 0]]
    return 0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
