"""Helpers of the core's tests: grid meshes as core surfaces, a fixed tilt, masks and rigid fits."""

from __future__ import annotations

import numpy as np

from flatscan.core.mesh import GridMesh
from flatscan.core.surface import Cleaning, Grid, Surface


def grid_surface(mesh: GridMesh, *, footprint=None, name: str = "grid") -> Surface:
    """A :class:`Surface` with the pixel grid of a :class:`GridMesh` (no colours)."""
    return Surface(name, mesh.V, mesh.F, grid=Grid(mesh.vertex_pixel, mesh.pixel_vertex, footprint=footprint),
                   cleaning=Cleaning(depth_jump_triangles=mesh.cut_triangles,
                                     dropped_component_sizes=tuple(mesh.component_sizes[1:])))


# A fixed rotation tilting the test planes in space (seeded: the same in every run).
_q, _ = np.linalg.qr(np.random.default_rng(3).normal(size=(3, 3)))
TILT = _q * np.sign(np.linalg.det(_q))
# synthetic.grid_plane(H, W, **TILTED): the tilted, shifted 0.01 m-pitch plane of the core's tests
TILTED = dict(pitch=0.01, rotation=TILT, offset=(0.1, -0.2, 1.0))


def disk_mask(H, W, centre, radius) -> np.ndarray:
    """True everywhere except a disk hole of ``radius`` pixels around ``centre`` (row, col)."""
    r, c = np.mgrid[0:H, 0:W]
    return (r - centre[0]) ** 2 + (c - centre[1]) ** 2 > radius**2


def rigid_error(P, Q, *, allow_mirror=False) -> float:
    """Max distance between P and Q after the best rigid motion of P onto Q (Procrustes)."""
    Pc, Qc = P - P.mean(0), Q - Q.mean(0)
    U, _, Vt = np.linalg.svd(Pc.T @ Qc)
    d = 1.0 if allow_mirror else np.sign(np.linalg.det(U @ Vt))
    R = U @ np.diag([1.0] * (P.shape[1] - 1) + [d]) @ Vt
    return float(np.linalg.norm(Pc @ R - Qc, axis=1).max())


def signed_areas(F, ST) -> np.ndarray:
    """Signed area of each triangle in the (s, t) plane (positive = counter-clockwise), computed here."""
    a = ST[F[:, 1]] - ST[F[:, 0]]
    b = ST[F[:, 2]] - ST[F[:, 0]]
    return 0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
