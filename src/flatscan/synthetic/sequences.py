"""A face seen from several head poses (capture sequences, :mod:`flatscan.sequence`).

See :mod:`flatscan.synthetic`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flatscan.synthetic.scans import SyntheticScan, _u8, face_height, write_scan_folder

__all__ = ["SequenceFrame", "face_sequence", "head_height", "write_sequence_folder"]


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


def head_height(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Height (m, towards the camera) of a deep head with a neck over (X, Y) metres; NaN outside.

    The features of :func:`flatscan.synthetic.face_height` on an ellipsoid
    0.15 m wide, 0.2 m tall and 0.085 m deep (its sides steep, so a turn of
    the head shows or hides a band of cheek and temple), over a neck of
    radius 0.05 m set 0.045 m back under the chin, down to ``Y = 0.17`` m.
    """
    from flatscan.synthetic.scans import face_height

    ex, ey = X / 0.075, (Y + 0.005) / 0.10
    r2 = ex ** 2 + ey ** 2
    flat = 0.06 * np.sqrt(np.clip(1 - r2, 0, None))
    h = np.nan_to_num(face_height(X, Y)) - flat + 0.085 * np.sqrt(np.clip(1 - r2, 0, None))
    head = np.where(r2 < 0.97, h, np.nan)
    neck_ok = (np.abs(X) < 0.048) & (Y > 0.0) & (Y < 0.17)
    neck = np.where(neck_ok, np.sqrt(np.clip(0.05 ** 2 - X ** 2, 0, None)) - 0.045, np.nan)
    return np.fmax(head, neck)


def _skin_texture(X: np.ndarray, Y: np.ndarray, seed: int = 7, *, fine: float = 0.0) -> np.ndarray:
    """RGB in [0, 1] painted on the head at (X, Y) metres: aperiodic blotches plus eyes and lips.

    A sum of random plane waves (wavelengths 12..40 mm) gives a texture with no
    repeating period, so an image alignment has one optimum. ``fine`` adds
    that much (relative amplitude) of finer waves, wavelengths 4..8 mm: the
    detail that a blurred or misaligned mean loses first.
    """
    rng = np.random.default_rng(seed)
    rgb = np.zeros(X.shape + (3,))
    if fine:
        frng = np.random.default_rng(seed + 1)
        for _ in range(24):
            lam, th, ph = frng.uniform(0.004, 0.008), frng.uniform(0, np.pi), frng.uniform(0, 2 * np.pi)
            w = np.cos(2 * np.pi * (X * np.cos(th) + Y * np.sin(th)) / lam + ph)
            rgb += fine * 6.0 / np.sqrt(24 / 2) * w[..., None] * frng.normal(0, 1, 3)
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


def _cast(d: np.ndarray, R: np.ndarray, T: np.ndarray, lam: np.ndarray, height=None) -> tuple[np.ndarray, np.ndarray]:
    """First hit of the rays ``lam * d`` with the posed head surface ``Q_z = -h(Q_x, Q_y)``.

    ``Q = R^T (lam d - T)`` in the head frame. The rays are marched over the
    ``lam`` samples and the first sign change of ``Q_z + h`` is refined by
    bisection; a crossing into the surface's cut edge (h undefined on the
    near side) counts as no hit, so silhouettes stay clean.
    """
    height = face_height if height is None else height

    def g(l):
        Q = (l[..., None] * d - T) @ R  # rows: R^T (p - T)
        h = height(Q[..., 0], Q[..., 1])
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
                  focal: float | None = None, head: bool = False) -> list[SequenceFrame]:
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
        about 80 % of the height at rest; with ``head``, ``2.2 * rows``).
    head : bool, keyword-only
        The deep head with a neck (:func:`head_height`) and a texture with
        fine detail, instead of the shallow face: a turn then shows each
        frame another part of the surface.

    Returns
    -------
    list of SequenceFrame
    """
    cols = rows if cols is None else cols
    if rows < 16 or cols < 16:
        raise ValueError(f"rows, cols: expected at least 16 pixels, got {rows} x {cols}")
    f = (2.2 if head else 2.6) * rows if focal is None else float(focal)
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
        z, xy = _cast(d, R, T, lam, head_height if head else None)
        valid = np.isfinite(z)
        rgb = _skin_texture(np.nan_to_num(xy[..., 0]), np.nan_to_num(xy[..., 1]), fine=0.35 if head else 0.0)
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
