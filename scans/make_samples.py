"""Regenerate the sample captures in this folder.

Run ``python scans/make_samples.py`` from the repository root. Each sample is a
textured range image as a scanner would deliver it: an EXR depth image (``Z``
channel, metres), a PNG texture on the same grid and a ``scan.yaml`` sidecar.

* ``cylinder``: a cylinder of radius 0.1 m seen side-on by an orthographic
  range scanner (the paper's Fig. 4), texture painted in arc length so the flat
  texture must come out as an unrolled rectangle of even stripes;
* ``sinsin``: the graph surface ``z = A sin(x) sin(y)`` over two periods
  (the paper's Fig. 11: saddles, maxima and minima);
* ``face``: a synthetic face-like surface seen by a pinhole camera at 0.6 m,
  with background pixels invalid (zero depth), as from a structured-light sensor.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flatscan.io.images import write_exr, write_png

HERE = Path(__file__).resolve().parent
N = 200


def _checker_stripes(a: np.ndarray, b: np.ndarray, period: float) -> np.ndarray:
    """RGB pattern in surface coordinates (a, b) in metres: colour bands + grid lines."""
    hue = (np.floor(a / period) % 6) / 6.0
    r = 0.55 + 0.4 * np.cos(2 * np.pi * hue)
    g = 0.55 + 0.4 * np.cos(2 * np.pi * (hue - 1 / 3))
    bl = 0.55 + 0.4 * np.cos(2 * np.pi * (hue - 2 / 3))
    rgb = np.stack([r, g, bl], -1)
    line = (np.abs(((a / period) + 0.5) % 1 - 0.5) < 0.04) | (np.abs(((b / period) + 0.5) % 1 - 0.5) < 0.04)
    rgb[line] = 0.1
    return rgb


def _write(name: str, depth: np.ndarray, rgb: np.ndarray, sidecar: str) -> None:
    out = HERE / name
    out.mkdir(exist_ok=True)
    write_exr(out / "range.exr", {"Z": depth})
    write_png(out / "texture.png", np.clip(np.round(rgb * 255), 0, 255).astype(np.uint8))
    (out / "scan.yaml").write_text(sidecar)


def cylinder() -> None:
    R, z0 = 0.1, 0.5
    dx = 2 * R * np.sin(np.radians(70)) / (N - 1)  # cover +-70 degrees of arc
    cols = np.arange(N) * dx
    rows = np.arange(N) * dx
    x = cols - cols.mean()
    depth = np.broadcast_to(z0 - np.sqrt(R * R - x * x), (N, N)).copy()
    arc = R * np.arcsin(x / R)
    A, B = np.meshgrid(arc, rows)
    _write("cylinder", depth, _checker_stripes(A - arc.min(), B, 0.02),
           f"# Cylinder R = 0.1 m seen side-on by an orthographic range scanner (paper Fig. 4).\n"
           f"range: range.exr\nchannel: Z\ntexture: texture.png\n"
           f"camera:\n  pixel_pitch: [{dx:.9g}, {dx:.9g}]\n")


def sinsin() -> None:
    L, A = 0.2, 0.02  # 0.2 m square, 2 cm amplitude, two periods each way
    d = L / (N - 1)
    c = np.arange(N) * d
    X, Y = np.meshgrid(c, c)
    depth = 0.5 - A * np.sin(2 * np.pi * X / (L / 2)) * np.sin(2 * np.pi * Y / (L / 2))
    _write("sinsin", depth, _checker_stripes(X, Y, 0.02),
           f"# z = A sin(x) sin(y) graph surface (paper Fig. 11), orthographic range image.\n"
           f"range: range.exr\ntexture: texture.png\ncamera:\n  pixel_pitch: [{d:.9g}, {d:.9g}]\n")


def face_depth(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Height (m, towards the camera) of a face-like surface over (X, Y) in metres; NaN outside."""
    ex, ey = X / 0.075, (Y + 0.005) / 0.10
    r2 = ex ** 2 + ey ** 2
    h = 0.06 * np.sqrt(np.clip(1 - r2, 0, None))
    g = lambda x0, y0, sx, sy: np.exp(-(((X - x0) / sx) ** 2 + ((Y - y0) / sy) ** 2))
    h += 0.022 * g(0, 0.005, 0.010, 0.030) * (1 - 0.3 / (1 + np.exp((Y - 0.005) / 0.004)))  # nose
    h -= 0.010 * (g(-0.032, -0.025, 0.016, 0.010) + g(0.032, -0.025, 0.016, 0.010))  # eye sockets
    h += 0.006 * (g(-0.030, -0.040, 0.022, 0.006) + g(0.030, -0.040, 0.022, 0.006))  # brows
    h += 0.004 * g(0, 0.045, 0.020, 0.006)  # lips
    h -= 0.003 * g(0, 0.058, 0.030, 0.008)
    h += 0.005 * (g(-0.045, 0.015, 0.020, 0.025) + g(0.045, 0.015, 0.020, 0.025))  # cheeks
    return np.where(r2 < 0.97, h, np.nan)


def face() -> None:
    f, z0 = 600.0, 0.60  # pinhole focal length (px), distance to the face base plane
    cx = cy = (N - 1) / 2
    rows, cols = np.mgrid[0:N, 0:N].astype(np.float64)
    # Solve z = z0 - h(x, y) with x = (col - cx) z / f by fixed-point iteration.
    z = np.full((N, N), z0 - 0.03)
    for _ in range(30):
        X, Y = (cols - cx) * z / f, (rows - cy) * z / f
        h = face_depth(X, Y)
        z = np.where(np.isfinite(h), z0 - np.nan_to_num(h), z0)
    valid = np.isfinite(face_depth((cols - cx) * z / f, (rows - cy) * z / f))
    depth = np.where(valid, z, 0.0)
    X, Y = (cols - cx) * z / f, (rows - cy) * z / f
    skin = np.stack([0.85 + 0 * X, 0.66 + 0 * X, 0.55 + 0 * X], -1)
    rgb = 0.75 * skin + 0.25 * _checker_stripes(X + 0.1, Y + 0.1, 0.02)
    g = lambda x0, y0, sx, sy: np.exp(-(((X - x0) / sx) ** 2 + ((Y - y0) / sy) ** 2))[..., None]
    rgb = rgb * (1 - 0.8 * (g(-0.032, -0.025, 0.009, 0.005) + g(0.032, -0.025, 0.009, 0.005)))
    rgb = rgb * (1 - g(0, 0.045, 0.018, 0.005)) + g(0, 0.045, 0.018, 0.005) * np.array([0.7, 0.2, 0.25])
    rgb[~valid] = 0.2
    _write("face", depth, rgb,
           f"# Synthetic face at 0.6 m seen by a pinhole depth camera; background has zero depth.\n"
           f"range: range.exr\ntexture: texture.png\n"
           f"camera: {{fx: {f}, fy: {f}, cx: {cx}, cy: {cy}}}\n"
           f"invalid: {{zero: true, max_depth: 1.0}}\n")


if __name__ == "__main__":
    cylinder()
    sinsin()
    face()
    for p in sorted(HERE.glob("*/*")):
        print(f"{p.relative_to(HERE)}: {p.stat().st_size / 1024:.0f} KB")
