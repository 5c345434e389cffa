"""Analytic test surfaces on a range-image grid with a 0.01 m pitch, and comparison helpers.

The surfaces come from :mod:`flatscan.synthetic` (the one synthetic-surface
module of the tests and benchmarks): each is an
:class:`~flatscan.synthetic.AnalyticSurface` with ``mesh``, the exact flat
``(s, t)`` where developable and ``D(rows, cols)`` exact geodesic distances.
"""

from __future__ import annotations

import numpy as np

from flatscan import synthetic

PITCH = 0.01  # metres per pixel


def _rotation(seed: int = 3) -> np.ndarray:
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def plane(H=41, W=51, mask=None) -> synthetic.AnalyticSurface:
    """A plane tilted in space: (u, v) * PITCH rotated and shifted; geodesic = Euclidean."""
    return synthetic.grid_plane(H, W, pitch=PITCH, rotation=_rotation(), offset=(0.1, -0.2, 1.0), mask=mask)


def cylinder(H=31, W=61, radius=0.4) -> synthetic.AnalyticSurface:
    """A cylinder, angle = u * PITCH / radius (span < pi), height = v * PITCH; flat = (u, v) * PITCH."""
    return synthetic.grid_cylinder(H, W, radius=radius, ds=PITCH, dt=PITCH)


def sphere_cap(H=41, W=41, radius=0.3, extent=0.8) -> synthetic.AnalyticSurface:
    """A spherical cap seen orthographically, x^2 + y^2 < (extent R)^2; great-circle distance."""
    return synthetic.grid_sphere_cap(H, W, radius=radius, pitch=PITCH, extent=extent)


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
    """Signed area of each triangle in the (s, t) plane (positive = counter-clockwise)."""
    a = ST[F[:, 1]] - ST[F[:, 0]]
    b = ST[F[:, 2]] - ST[F[:, 0]]
    return 0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
