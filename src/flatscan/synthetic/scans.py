"""Synthetic textured range images with known geometry, and their scan folders.

See :mod:`flatscan.synthetic`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["SyntheticScan", "cylinder", "sinsin", "face", "face_height", "write_scan_folder"]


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



def write_scan_folder(scan: SyntheticScan, folder: str | Path) -> Path:
    """Write ``range.exr`` (channel Z), ``texture.png`` and ``scan.yaml`` into ``folder``."""
    from flatscan.formats.images import write_exr, write_png

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    write_exr(folder / "range.exr", {"Z": scan.depth})
    write_png(folder / "texture.png", scan.texture)
    (folder / "scan.yaml").write_text(scan.sidecar)
    return folder
