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

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

__all__ = ["SyntheticScan", "cylinder", "sinsin", "face", "face_height", "write_scan_folder",
           "AnalyticSurface", "grid_plane", "grid_cylinder", "grid_sphere_cap", "grid_sinsin", "grid_face",
           "mesh_plane", "mesh_cylinder", "mesh_sphere_cap", "rectangle_points", "disk_points"]


@dataclass(frozen=True, eq=False)
class SyntheticScan:
    """A synthetic capture.

    Attributes
    ----------
    depth : ndarray, shape (H, W), float32
        z in metres, 0 where invalid.
    texture : ndarray, shape (H, W, 3), uint8
        RGB on the same (row, col) grid.
    sidecar : str
        ``scan.yaml`` text for ``range.exr`` and ``texture.png``.
    """

    depth: np.ndarray
    texture: np.ndarray
    sidecar: str


def _pattern(a: np.ndarray, b: np.ndarray, period: float) -> np.ndarray:
    """RGB in [0, 1] painted in surface coordinates (a, b) metres: colour bands + grid lines."""
    hue = (np.floor(a / period) % 6) / 6.0
    rgb = np.stack([0.55 + 0.4 * np.cos(2 * np.pi * (hue - k / 3)) for k in range(3)], -1)
    line = ((np.abs(((a / period) + 0.5) % 1 - 0.5) < 0.04)
            | (np.abs(((b / period) + 0.5) % 1 - 0.5) < 0.04))
    rgb[line] = 0.1
    return rgb


def _u8(rgb: np.ndarray) -> np.ndarray:
    return np.clip(np.round(rgb * 255), 0, 255).astype(np.uint8)


def cylinder(n: int = 200, *, radius: float = 0.1, half_angle_deg: float = 70.0, z0: float = 0.5) -> SyntheticScan:
    """Cylinder along the rows (y), axis at depth ``z0``, seen side-on (orthographic)."""
    dx = 2 * radius * np.sin(np.radians(half_angle_deg)) / (n - 1)
    x = np.arange(n) * dx
    x -= x.mean()
    depth = np.broadcast_to(z0 - np.sqrt(radius ** 2 - x ** 2), (n, n)).astype(np.float32)
    arc = radius * np.arcsin(x / radius)
    A, B = np.meshgrid(arc - arc.min(), np.arange(n) * dx)
    return SyntheticScan(depth, _u8(_pattern(A, B, 0.02)), (
        f"# Cylinder R = {radius:g} m seen side-on by an orthographic range scanner (paper Fig. 4).\n"
        f"range: range.exr\nchannel: Z\ntexture: texture.png\n"
        f"camera:\n  pixel_pitch: [{dx:.9g}, {dx:.9g}]\n"))


def sinsin(n: int = 200, *, size: float = 0.2, amplitude: float = 0.02, periods: float = 2.0,
           z0: float = 0.5) -> SyntheticScan:
    """``z = z0 - A sin(2 pi x / P) sin(2 pi y / P)`` over a ``size`` square, orthographic."""
    d = size / (n - 1)
    c = np.arange(n) * d
    X, Y = np.meshgrid(c, c)
    w = 2 * np.pi * periods / size
    depth = (z0 - amplitude * np.sin(w * X) * np.sin(w * Y)).astype(np.float32)
    return SyntheticScan(depth, _u8(_pattern(X, Y, 0.02)), (
        "# z = A sin(x) sin(y) graph surface (paper Fig. 11), orthographic range image.\n"
        f"range: range.exr\ntexture: texture.png\ncamera:\n  pixel_pitch: [{d:.9g}, {d:.9g}]\n"))


def face_height(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Height (m, towards the camera) of a face-like surface over (X, Y) metres; NaN outside.

    An ellipsoidal head 0.15 m wide and 0.2 m tall with nose, eye sockets,
    brows, lips and cheeks; Y grows downwards (image rows).
    """
    ex, ey = X / 0.075, (Y + 0.005) / 0.10
    r2 = ex ** 2 + ey ** 2
    h = 0.06 * np.sqrt(np.clip(1 - r2, 0, None))

    def g(x0, y0, sx, sy):
        return np.exp(-(((X - x0) / sx) ** 2 + ((Y - y0) / sy) ** 2))

    h = h + 0.022 * g(0, 0.005, 0.010, 0.030) * (1 - 0.3 / (1 + np.exp((Y - 0.005) / 0.004)))  # nose
    h -= 0.010 * (g(-0.032, -0.025, 0.016, 0.010) + g(0.032, -0.025, 0.016, 0.010))  # eye sockets
    h += 0.006 * (g(-0.030, -0.040, 0.022, 0.006) + g(0.030, -0.040, 0.022, 0.006))  # brows
    h += 0.004 * g(0, 0.045, 0.020, 0.006)  # lips
    h -= 0.003 * g(0, 0.058, 0.030, 0.008)
    h += 0.005 * (g(-0.045, 0.015, 0.020, 0.025) + g(0.045, 0.015, 0.020, 0.025))  # cheeks
    return np.where(r2 < 0.97, h, np.nan)


def face(rows: int = 200, cols: int | None = None, *, z0: float = 0.6) -> SyntheticScan:
    """A face-like surface seen by a pinhole camera at ``z0``, filling the image height.

    The focal length scales with ``rows`` so every size shows the same face;
    background pixels have zero depth (invalid), as from a structured-light sensor.
    """
    cols = rows if cols is None else cols
    f = 3.0 * rows  # 200 rows -> f = 600 px, the face spans ~0.2 m of the frame
    cx, cy = (cols - 1) / 2, (rows - 1) / 2
    r, c = np.mgrid[0:rows, 0:cols].astype(np.float64)
    z = np.full((rows, cols), z0 - 0.03)
    for _ in range(30):  # z = z0 - h(x, y) with x = (col - cx) z / f: fixed point
        h = face_height((c - cx) * z / f, (r - cy) * z / f)
        z = np.where(np.isfinite(h), z0 - np.nan_to_num(h), z0)
    X, Y = (c - cx) * z / f, (r - cy) * z / f
    valid = np.isfinite(face_height(X, Y))
    depth = np.where(valid, z, 0.0).astype(np.float32)
    skin = np.array([0.85, 0.66, 0.55])
    rgb = 0.75 * skin + 0.25 * _pattern(X + 0.1, Y + 0.1, 0.02)

    def g(x0, y0, sx, sy):
        return np.exp(-(((X - x0) / sx) ** 2 + ((Y - y0) / sy) ** 2))[..., None]

    rgb = rgb * (1 - 0.8 * (g(-0.032, -0.025, 0.009, 0.005) + g(0.032, -0.025, 0.009, 0.005)))
    lips = g(0, 0.045, 0.018, 0.005)
    rgb = rgb * (1 - lips) + lips * np.array([0.7, 0.2, 0.25])
    rgb[~valid] = 0.2
    return SyntheticScan(depth, _u8(rgb), (
        f"# Synthetic face at {z0:g} m seen by a pinhole depth camera; background has zero depth.\n"
        f"range: range.exr\ntexture: texture.png\n"
        f"camera: {{fx: {f:g}, fy: {f:g}, cx: {cx:g}, cy: {cy:g}}}\n"
        f"invalid: {{zero: true, max_depth: 1.0}}\n"))


# --- Analytic surfaces with exact geodesics: one source for the tests and the benchmarks ---------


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
    from flatscan.core.mesh import triangulate_grid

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


def write_scan_folder(scan: SyntheticScan, folder: str | Path) -> Path:
    """Write ``range.exr`` (channel Z), ``texture.png`` and ``scan.yaml`` into ``folder``."""
    from flatscan.formats.images import write_exr, write_png

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    write_exr(folder / "range.exr", {"Z": scan.depth})
    write_png(folder / "texture.png", scan.texture)
    (folder / "scan.yaml").write_text(scan.sidecar)
    return folder


# --- A face seen from several head poses (capture sequences, flatscan.sequence) -------------------

@dataclass(frozen=True, eq=False)
class SequenceFrame:
    """One frame of :func:`face_sequence`.

    Attributes
    ----------
    scan : SyntheticScan
        Depth (z, metres, 0 = no surface), RGB texture on the same grid and the sidecar.
    head_xy : ndarray, shape (H, W, 2), float64
        The surface point each pixel sees, in the head's own (X, Y) metres
        (the domain of :func:`face_height`; NaN where there is no surface):
        the ground truth that ties the frames together.
    pose : tuple of float
        ``(rx, ry, rz, tx, ty, tz)``: rotations in degrees about the camera's
        x (pitch), y (yaw) and z (roll, the optical axis) axes, applied in
        that order, and the translation in metres from the rest position.
    """

    scan: SyntheticScan
    head_xy: np.ndarray
    pose: tuple


def _rotation(rx: float, ry: float, rz: float) -> np.ndarray:
    """``Rz @ Ry @ Rx`` for angles in degrees (camera frame: x right, y down, z forward)."""
    a, b, c = np.radians([rx, ry, rz])
    Rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    Ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    Rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _skin_texture(X: np.ndarray, Y: np.ndarray, seed: int = 7) -> np.ndarray:
    """RGB in [0, 1] painted on the head at (X, Y) metres: aperiodic blotches plus eyes and lips.

    A sum of random plane waves (wavelengths 12..40 mm) gives a texture with no
    repeating period, so an image alignment has one optimum.
    """
    rng = np.random.default_rng(seed)
    rgb = np.zeros(X.shape + (3,))
    for _ in range(36):
        lam = rng.uniform(0.012, 0.04)
        th = rng.uniform(0, np.pi)
        ph = rng.uniform(0, 2 * np.pi)
        w = np.cos(2 * np.pi * (X * np.cos(th) + Y * np.sin(th)) / lam + ph)
        rgb += w[..., None] * rng.normal(0, 1, 3)
    rgb = 0.5 + 0.18 * rgb / np.sqrt(36 / 2)
    skin = np.array([0.85, 0.66, 0.55])
    rgb = 0.5 * skin + 0.5 * np.clip(rgb, 0, 1)

    def g(x0, y0, sx, sy):
        return np.exp(-(((X - x0) / sx) ** 2 + ((Y - y0) / sy) ** 2))[..., None]

    rgb = rgb * (1 - 0.8 * (g(-0.032, -0.025, 0.009, 0.005) + g(0.032, -0.025, 0.009, 0.005)))
    lips = g(0, 0.045, 0.018, 0.005)
    return np.clip(rgb * (1 - lips) + lips * np.array([0.7, 0.2, 0.25]), 0, 1)


def _cast(d: np.ndarray, R: np.ndarray, T: np.ndarray, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First hit of the rays ``lam * d`` with the posed head surface ``Q_z = -h(Q_x, Q_y)``.

    ``Q = R^T (lam d - T)`` in the head frame. The rays are marched over the
    ``lam`` samples and the first sign change of ``Q_z + h`` is refined by
    bisection; a crossing into the surface's cut edge (h undefined on the
    near side) counts as no hit, so silhouettes stay clean.
    """
    def g(l):
        Q = (l[..., None] * d - T) @ R  # rows: R^T (p - T)
        h = face_height(Q[..., 0], Q[..., 1])
        return Q[..., 2] + np.nan_to_num(h, nan=-1.0) * np.isfinite(h) - (~np.isfinite(h)), np.isfinite(h), Q

    prev, prev_ok, _ = g(np.full(d.shape[:-1], lam[0]))
    lo = np.full(d.shape[:-1], np.nan)
    for l0, l1 in zip(lam[:-1], lam[1:]):
        cur, cur_ok, _ = g(np.full(d.shape[:-1], l1))
        hit = np.isnan(lo) & (prev < 0) & (cur >= 0)
        lo = np.where(hit & prev_ok & cur_ok, l0, np.where(hit, -1.0, lo))
        prev, prev_ok = cur, cur_ok
    ok = lo > 0
    step = lam[1] - lam[0]
    a, b = np.where(ok, lo, lam[0]), np.where(ok, lo + step, lam[0] + step)
    for _ in range(30):
        m = 0.5 * (a + b)
        gm = g(m)[0]
        a, b = np.where(gm < 0, m, a), np.where(gm < 0, b, m)
    lam_hit = 0.5 * (a + b)
    Q = g(lam_hit)[2]
    return np.where(ok, lam_hit, np.nan), np.where(ok[..., None], Q[..., :2], np.nan)


def face_sequence(poses, rows: int = 120, cols: int | None = None, *, z0: float = 0.6,
                  focal: float | None = None) -> list[SequenceFrame]:
    """The textured face of :func:`face_height` seen by one pinhole camera in several head poses.

    The texture (:func:`_skin_texture`) is painted on the surface in head
    coordinates, so every frame shows the same skin at the same surface
    point: what a range camera with a registered colour image records while
    the head turns. Depth is ray-cast exactly (z along the optical axis).

    Parameters
    ----------
    poses : sequence of (rx, ry, rz, tx, ty, tz)
        Degrees about the camera's x, y, z axes (``rz`` is an in-plane roll,
        which rotates the face in the image about the principal point) and
        metres of translation from the rest pose (face centre on the
        optical axis at ``z0``).
    rows, cols : int
        Image size (``cols`` defaults to ``rows``).
    z0 : float, keyword-only
        Distance of the head's rest position, metres.
    focal : float, optional, keyword-only
        Focal length in pixels; by default ``2.6 * rows`` (the face fills
        about 80 % of the height at rest).

    Returns
    -------
    list of SequenceFrame
    """
    cols = rows if cols is None else cols
    if rows < 16 or cols < 16:
        raise ValueError(f"rows, cols: expected at least 16 pixels, got {rows} x {cols}")
    f = 2.6 * rows if focal is None else float(focal)
    cx, cy = (cols - 1) / 2, (rows - 1) / 2
    r, c = np.mgrid[0:rows, 0:cols].astype(np.float64)
    d = np.stack([(c - cx) / f, (r - cy) / f, np.ones_like(r)], -1)
    out = []
    for pose in poses:
        pose = tuple(float(x) for x in pose)
        if len(pose) != 6:
            raise ValueError(f"poses: expected (rx, ry, rz, tx, ty, tz), got {pose!r}")
        R = _rotation(*pose[:3])
        T = np.array([pose[3], pose[4], z0 + pose[5]])
        lam = np.arange(T[2] - 0.12, T[2] + 0.08, 0.001)
        z, xy = _cast(d, R, T, lam)
        valid = np.isfinite(z)
        rgb = _skin_texture(np.nan_to_num(xy[..., 0]), np.nan_to_num(xy[..., 1]))
        rgb[~valid] = 0.2
        depth = np.where(valid, z, 0.0).astype(np.float32)
        side = (f"# Synthetic textured face, pose (rx, ry, rz) = ({pose[0]:g}, {pose[1]:g}, {pose[2]:g}) deg, "
                f"t = ({pose[3]:g}, {pose[4]:g}, {pose[5]:g}) m, pinhole depth camera.\n"
                f"range: range.exr\nchannel: Z\ntexture: texture.png\n"
                f"camera: {{fx: {f:g}, fy: {f:g}, cx: {cx:g}, cy: {cy:g}}}\n"
                f"invalid: {{zero: true, max_depth: 2.0}}\n")
        out.append(SequenceFrame(SyntheticScan(depth, _u8(rgb), side), xy, pose))
    return out


def write_sequence_folder(frames, folder: str | Path, *, prefix: str = "frame_") -> list[Path]:
    """Write :func:`face_sequence` frames as scan folders ``prefix000``, ``prefix001``, ... in ``folder``."""
    folder = Path(folder)
    return [write_scan_folder(fr.scan, folder / f"{prefix}{i:03d}") for i, fr in enumerate(frames)]


__all__ += ["SequenceFrame", "face_sequence", "write_sequence_folder"]
