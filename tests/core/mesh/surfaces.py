"""Irregular (randomly jittered, non-grid) triangle meshes of analytic surfaces.

Points are scattered in a parameter domain -- a jittered lattice with random
row offsets, its boundary sampled at random spacing -- and triangulated by
scipy's Delaunay, then mapped to 3D. Triangles are wound counter-clockwise
in the parameter domain (the package convention: a flattening equal to the
parameters up to a rotation has positive signed area).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import Delaunay


def _ccw(P: np.ndarray, F: np.ndarray) -> np.ndarray:
    a, b, c = P[F[:, 0]], P[F[:, 1]], P[F[:, 2]]
    cross = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
    F = F.copy()
    F[cross < 0] = F[cross < 0][:, [0, 2, 1]]
    return F.astype(np.int64)


def _lattice(lo, hi, h, rng, jitter=0.4):
    """Jittered points with spacing ~h strictly inside the box [lo, hi]."""
    xs = np.arange(lo[0] + h / 2, hi[0] - h / 4, h)
    ys = np.arange(lo[1] + h / 2, hi[1] - h / 4, h * np.sqrt(3) / 2)
    pts = []
    for k, y in enumerate(ys):
        off = rng.uniform(0, h)
        x = xs + off - h / 2
        pts.append(np.stack([x, np.full_like(x, y)], axis=1))
    P = np.concatenate(pts)
    P += rng.uniform(-jitter * h, jitter * h, P.shape)
    return P


def rectangle_points(width, height, h, seed=0):
    """Irregular points filling [0, width] x [0, height], boundary included."""
    rng = np.random.default_rng(seed)
    P = _lattice((0.0, 0.0), (width, height), h, rng)
    m = 0.3 * h
    P = P[(P[:, 0] > m) & (P[:, 0] < width - m) & (P[:, 1] > m) & (P[:, 1] < height - m)]
    edges = []
    for length, make in ((width, lambda s: np.stack([s, 0 * s], 1)), (width, lambda s: np.stack([s, 0 * s + height], 1)),
                         (height, lambda s: np.stack([0 * s, s], 1)), (height, lambda s: np.stack([0 * s + width, s], 1))):
        k = max(int(length / h), 2)
        s = np.sort(np.concatenate([[0.0, length], rng.uniform(0, length, k - 1)]))
        edges.append(make(s))
    B = np.unique(np.round(np.concatenate(edges), 12), axis=0)
    return np.concatenate([B, P])


def disk_points(radius, h, seed=0):
    """Irregular points filling the disk of ``radius``, boundary circle included."""
    rng = np.random.default_rng(seed)
    P = _lattice((-radius, -radius), (radius, radius), h, rng)
    P = P[np.linalg.norm(P, axis=1) < radius - 0.3 * h]
    k = max(int(2 * np.pi * radius / h), 8)
    phi = np.sort(rng.uniform(0, 2 * np.pi, k))
    B = radius * np.stack([np.cos(phi), np.sin(phi)], axis=1)
    return np.concatenate([B, P])


def triangulate(P):
    F = Delaunay(P).simplices
    F = _ccw(P, F)
    # Drop slivers Delaunay makes along a straight boundary (zero area).
    a, b, c = P[F[:, 0]], P[F[:, 1]], P[F[:, 2]]
    area = 0.5 * ((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    return F[area > 1e-12 * np.ptp(P, axis=0).max() ** 2]


def cylinder_patch(radius=0.05, angle=np.radians(120), height=0.08, h=0.004, seed=0):
    """Cylinder patch around the y axis; returns V, F and the unrolled parameters (a, y).

    ``x = R sin(a / R)``, ``y``, ``z = R cos(a / R)`` with arc length
    ``a`` in ``[-R angle / 2, R angle / 2]``: the unrolled patch is the
    rectangle of the parameters, so geodesics are straight lines there.
    """
    w = radius * angle
    P = rectangle_points(w, height, h, seed)
    F = triangulate(P)
    a = P[:, 0] - w / 2
    V = np.stack([radius * np.sin(a / radius), P[:, 1], radius * np.cos(a / radius)], axis=1)
    return V, F, np.stack([a, P[:, 1]], axis=1)


def sphere_cap(radius=0.1, cap_deg=50.0, h=0.005, seed=0):
    """Cap around +z; returns V, F and azimuthal-equidistant parameters (rho cos phi, rho sin phi)."""
    rho_max = radius * np.radians(cap_deg)
    P = disk_points(rho_max, h, seed)
    F = triangulate(P)
    rho = np.linalg.norm(P, axis=1)
    phi = np.arctan2(P[:, 1], P[:, 0])
    th = rho / radius
    V = radius * np.stack([np.sin(th) * np.cos(phi), np.sin(th) * np.sin(phi), np.cos(th)], axis=1)
    return V, F, P


def plane_patch(width=0.06, height=0.04, h=0.004, seed=0):
    P = rectangle_points(width, height, h, seed)
    F = triangulate(P)
    V = np.stack([P[:, 0], P[:, 1], np.zeros(len(P))], axis=1)
    return V, F, P
