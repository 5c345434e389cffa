"""Analytic surfaces with exact geodesics: one source for the tests and the benchmarks.

See :mod:`flatscan.synthetic`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

__all__ = ["AnalyticSurface", "grid_plane", "grid_cylinder", "grid_sphere_cap", "grid_sinsin", "grid_face",
           "mesh_plane", "mesh_cylinder", "mesh_sphere_cap", "rectangle_points", "disk_points"]


@dataclass(frozen=True, eq=False)
class AnalyticSurface:
    """A triangulated analytic surface with what is known of it exactly.

    Attributes
    ----------
    name : str
    V : ndarray, shape (n, 3), float64
        Vertices, metres.
    F : ndarray, shape (m, 3), int64
        Triangles (grid winding of :func:`flatscan.core.mesh.triangulate_grid`,
        or counter-clockwise in ``params`` for the irregular meshes).
    distance : callable or None
        ``distance(a, b) -> (len(a), len(b))`` exact geodesic distances
        between vertex index arrays; None when no closed form exists.
    flat : ndarray, shape (n, 2), float64, or None
        Exact developed (s, t) metres of a developable surface.
    params : ndarray, shape (n, 2), float64, or None
        Parameter-domain positions of the irregular meshes (unrolled or
        azimuthal-equidistant: flat (s, t) up to the surface's distortion).
    mesh : GridMesh or None
        The grid mesh of the grid-sampled surfaces (``V``, ``F`` are its own).
    """

    name: str
    V: np.ndarray
    F: np.ndarray
    distance: Callable | None = None
    flat: np.ndarray | None = None
    params: np.ndarray | None = None
    mesh: object = None

    def D(self, rows, cols=None) -> np.ndarray:
        """Exact distances from vertices ``rows`` to ``cols`` (all vertices by default)."""
        cols = np.arange(len(self.V)) if cols is None else cols
        return self.distance(np.asarray(rows), np.asarray(cols))


def _euclid(P: np.ndarray) -> Callable:
    return lambda a, b: np.linalg.norm(P[a][:, None, :] - P[b][None, :, :], axis=-1)


def _great_circle(V: np.ndarray, radius: float) -> Callable:
    U = V / np.linalg.norm(V, axis=1, keepdims=True)

    def distance(a, b):
        p, q = U[a][:, None], U[b][None]
        return radius * np.arctan2(np.linalg.norm(np.cross(p, q), axis=-1), (p * q).sum(-1))
    return distance


def _gridded(name: str, points: np.ndarray, mask=None, *, flat_grid=None, distance=None) -> AnalyticSurface:
    """Triangulate a (H, W, 3) point grid (no depth-jump cut); ``flat_grid`` (H, W, 2) exact (s, t)."""
    from flatscan.core import triangulate_grid

    mask = np.ones(points.shape[:2], bool) if mask is None else mask
    mesh = triangulate_grid(points, mask, jump_factor=np.inf)
    flat = None if flat_grid is None else flat_grid[tuple(mesh.vertex_pixel.T)]
    dist = distance(mesh.V) if distance is not None else None if flat is None else _euclid(flat)
    return AnalyticSurface(name, mesh.V, mesh.F, dist, flat, None, mesh)


def grid_plane(H: int, W: int, *, pitch: float = 0.01, rotation=None, offset=(0.0, 0.0, 0.0),
               mask=None) -> AnalyticSurface:
    """The (col, row) * ``pitch`` plane, rotated and shifted in space; geodesic = Euclidean."""
    r, c = np.mgrid[0:H, 0:W].astype(np.float64)
    flat = np.stack([c * pitch, r * pitch], -1)
    R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
    points = np.concatenate([flat, 0 * r[..., None]], -1) @ R.T + np.asarray(offset, dtype=np.float64)
    return _gridded("plane", points, mask, flat_grid=flat)


def grid_cylinder(H: int, W: int, *, radius: float, ds: float, dt: float, s0: float = 0.0) -> AnalyticSurface:
    """Cylinder about the y axis: arc length ``s = s0 + col ds``, height ``t = row dt``.

    ``(x, y, z) = (R sin(s / R), t, R cos(s / R))``; the arc must span less
    than pi, so the unrolled straight line is the geodesic (distance = |Δ(s, t)|).
    """
    r, c = np.mgrid[0:H, 0:W].astype(np.float64)
    s, t = s0 + c * ds, r * dt
    if np.ptp(s) / radius >= np.pi:
        raise ValueError(f"ds: the arc spans {np.ptp(s) / radius:.3g} rad; it must be below pi")
    points = np.stack([radius * np.sin(s / radius), t, radius * np.cos(s / radius)], -1)
    return _gridded("cylinder", points, flat_grid=np.stack([s, t], -1))


def grid_sphere_cap(H: int, W: int, *, radius: float, sampling: str = "orthographic", pitch: float = 0.01,
                    extent: float = 0.8, half_angle: float = np.pi / 3) -> AnalyticSurface:
    """A spherical cap around +z (centre at the origin); distance = great circle.

    ``sampling="orthographic"``: seen from above on a ``pitch`` grid, pixels
    with ``x^2 + y^2 < (extent R)^2``. ``"disc"``: the whole (u, v) square
    mapped onto the cap of ``half_angle`` (elliptical grid mapping, then polar
    angle), so the grid boundary samples the cap boundary and the cells near
    the square's corners are sheared into obtuse triangles.
    """
    r, c = np.mgrid[0:H, 0:W].astype(np.float64)
    mask = None
    if sampling == "orthographic":
        x, y = (c - (W - 1) / 2) * pitch, (r - (H - 1) / 2) * pitch
        rho2 = x ** 2 + y ** 2
        mask = rho2 < (extent * radius) ** 2
        points = np.stack([x, y, np.sqrt(np.clip(radius ** 2 - rho2, 0, None))], -1)
    elif sampling == "disc":
        a, b = 2 * c / (W - 1) - 1, 2 * r / (H - 1) - 1
        p, q = a * np.sqrt(1 - b * b / 2), b * np.sqrt(1 - a * a / 2)
        rho, phi = half_angle * np.minimum(np.hypot(p, q), 1.0), np.arctan2(q, p)
        points = radius * np.stack([np.sin(rho) * np.cos(phi), np.sin(rho) * np.sin(phi), np.cos(rho)], -1)
    else:
        raise ValueError(f"sampling: expected 'orthographic' or 'disc', got {sampling!r}")
    return _gridded("sphere_cap", points, mask, distance=lambda V: _great_circle(V, radius))


def grid_sinsin(N: int, *, extent: float = 0.3, amplitude: float = 1.0) -> AnalyticSurface:
    """The paper's Fig. 11 graph ``z = sin x sin y`` on ``[0, 2 pi]^2``, scaled to ``extent`` metres."""
    x, y = np.meshgrid(extent * np.linspace(0.0, 1.0, N), extent * np.linspace(0.0, 1.0, N))
    w = 2.0 * np.pi / extent
    return _gridded("sinsin", np.stack([x, y, amplitude / w * np.sin(w * x) * np.sin(w * y)], -1))


def grid_face(N: int) -> AnalyticSurface:
    """A face-like relief 0.20 m x 0.25 m over the whole grid (dome, nose, eyes, brows, cheeks, lips, chin)."""
    t = np.linspace(0.0, 1.0, N)
    u, v = np.meshgrid(t, t)
    x, y = 0.2 * (u - 0.5), 0.25 * (0.5 - v)  # row 0 at the top of the face

    def g(cx, cy, sx, sy, a):
        return a * np.exp(-(((x - cx) / sx) ** 2 + ((y - cy) / sy) ** 2))

    z = g(0, 0, 0.085, 0.11, 0.07)
    z += g(0, 0.005, 0.008, 0.03, 0.012) + g(0, -0.015, 0.011, 0.011, 0.012)  # nose
    z += g(-0.034, 0.03, 0.016, 0.011, -0.012) + g(0.034, 0.03, 0.016, 0.011, -0.012)  # eyes
    z += g(-0.032, 0.047, 0.022, 0.007, 0.005) + g(0.032, 0.047, 0.022, 0.007, 0.005)  # brows
    z += g(-0.045, -0.015, 0.02, 0.02, 0.006) + g(0.045, -0.015, 0.02, 0.02, 0.006)  # cheeks
    z += g(0, -0.045, 0.02, 0.006, 0.005) + g(0, -0.053, 0.018, 0.004, -0.003)  # lips
    z += g(0, -0.08, 0.02, 0.012, 0.006)  # chin
    return _gridded("face", np.stack([x, y, z], -1))


def _lattice(lo, hi, h, rng, jitter=0.4) -> np.ndarray:
    """Jittered points with spacing ~h inside the box [lo, hi], rows randomly offset."""
    xs = np.arange(lo[0] + h / 2, hi[0] - h / 4, h)
    ys = np.arange(lo[1] + h / 2, hi[1] - h / 4, h * np.sqrt(3) / 2)
    P = np.concatenate([np.stack([xs + rng.uniform(0, h) - h / 2, np.full_like(xs, y)], 1) for y in ys])
    return P + rng.uniform(-jitter * h, jitter * h, P.shape)


def _delaunay(P: np.ndarray) -> np.ndarray:
    """Delaunay triangles of 2D points, counter-clockwise, zero-area boundary slivers dropped."""
    from scipy.spatial import Delaunay

    F = Delaunay(P).simplices.astype(np.int64)
    a, b, c = P[F[:, 0]], P[F[:, 1]], P[F[:, 2]]
    cross = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
    F[cross < 0] = F[cross < 0][:, [0, 2, 1]]
    return F[np.abs(cross) > 2e-12 * np.ptp(P, axis=0).max() ** 2]


def rectangle_points(width: float, height: float, h: float, seed: int = 0) -> np.ndarray:
    """Irregular 2D points filling [0, width] x [0, height], its boundary sampled at random spacing."""
    rng = np.random.default_rng(seed)
    P = _lattice((0.0, 0.0), (width, height), h, rng)
    m = 0.3 * h
    P = P[(P[:, 0] > m) & (P[:, 0] < width - m) & (P[:, 1] > m) & (P[:, 1] < height - m)]
    edges = []
    for length, make in ((width, lambda s: np.stack([s, 0 * s], 1)), (width, lambda s: np.stack([s, 0 * s + height], 1)),
                         (height, lambda s: np.stack([0 * s, s], 1)), (height, lambda s: np.stack([0 * s + width, s], 1))):
        s = np.sort(np.concatenate([[0.0, length], rng.uniform(0, length, max(int(length / h), 2) - 1)]))
        edges.append(make(s))
    return np.concatenate([np.unique(np.round(np.concatenate(edges), 12), axis=0), P])


def disk_points(radius: float, h: float, seed: int = 0) -> np.ndarray:
    """Irregular 2D points filling the disk of ``radius``, its boundary circle included."""
    rng = np.random.default_rng(seed)
    P = _lattice((-radius, -radius), (radius, radius), h, rng)
    P = P[np.linalg.norm(P, axis=1) < radius - 0.3 * h]
    phi = np.sort(rng.uniform(0, 2 * np.pi, max(int(2 * np.pi * radius / h), 8)))
    return np.concatenate([radius * np.stack([np.cos(phi), np.sin(phi)], axis=1), P])


def mesh_plane(width=0.06, height=0.04, h=0.004, seed=0) -> AnalyticSurface:
    """Irregular (Delaunay) mesh of a plane rectangle; ``params`` = ``flat`` = (x, y)."""
    P = rectangle_points(width, height, h, seed)
    V = np.stack([P[:, 0], P[:, 1], np.zeros(len(P))], axis=1)
    return AnalyticSurface("plane", V, _delaunay(P), _euclid(P), P, P)


def mesh_cylinder(radius=0.05, angle=np.radians(120), height=0.08, h=0.004, seed=0) -> AnalyticSurface:
    """Irregular cylinder patch about the y axis; ``params`` = ``flat`` = (arc length, y), centred in s."""
    w = radius * angle
    P = rectangle_points(w, height, h, seed)
    a = P[:, 0] - w / 2
    V = np.stack([radius * np.sin(a / radius), P[:, 1], radius * np.cos(a / radius)], axis=1)
    st = np.stack([a, P[:, 1]], axis=1)
    return AnalyticSurface("cylinder", V, _delaunay(P), _euclid(st), st, st)


def mesh_sphere_cap(radius=0.1, cap_deg=50.0, h=0.005, seed=0) -> AnalyticSurface:
    """Irregular cap around +z; ``params`` azimuthal-equidistant (rho cos phi, rho sin phi)."""
    P = disk_points(radius * np.radians(cap_deg), h, seed)
    th, phi = np.linalg.norm(P, axis=1) / radius, np.arctan2(P[:, 1], P[:, 0])
    V = radius * np.stack([np.sin(th) * np.cos(phi), np.sin(th) * np.sin(phi), np.cos(th)], axis=1)
    return AnalyticSurface("sphere_cap", V, _delaunay(P), _great_circle(V, radius), None, P)
