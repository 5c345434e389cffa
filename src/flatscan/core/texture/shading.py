"""Shaded renderings: the texture of a scan or a mesh that has no colour."""

from __future__ import annotations

import numpy as np

from flatscan.core.geometry import face_normals

__all__ = ["shade_grid", "vertex_shading"]

# Light from the scanner, a little from the upper left (camera frame: y down, z forward).
_LIGHT = np.array([-0.3, -0.4, -1.0]) / np.linalg.norm([-0.3, -0.4, -1.0])


def shade_grid(points: np.ndarray, mask: np.ndarray, *, ambient: float = 0.15) -> np.ndarray:
    """Lambert shading of a range grid, as grey RGB.

    Normals come from central differences along rows and columns of the
    grid, turned towards the scanner (negative z); a pixel without valid
    neighbours on both axes is mid-grey.

    Parameters
    ----------
    points : ndarray, shape (H, W, 3), float64
        x/y/z metres on the (row, col) grid, NaN where invalid.
    mask : ndarray, shape (H, W), bool
        Valid pixels.
    ambient : float, keyword-only
        Brightness of a surface facing away from the light, in [0, 1).

    Returns
    -------
    ndarray, shape (H, W, 3), float32
        RGB in [0, 1]; 0.5 outside ``mask``.
    """
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 3 or points.shape[2] != 3:
        raise ValueError(f"points: expected shape (H, W, 3), got {points.shape}")
    if not 0 <= ambient < 1:
        raise ValueError(f"ambient: expected a number in [0, 1), got {ambient!r}")
    P = np.where(np.asarray(mask, bool)[..., None], points, np.nan)

    def diff(axis):
        fwd = np.diff(P, axis=axis, append=np.nan)
        bwd = np.diff(P, axis=axis, prepend=np.nan)
        both = np.where(np.isfinite(fwd), fwd, bwd)  # one-sided at borders and holes
        return both

    with np.errstate(invalid="ignore"):
        n = np.cross(diff(1), diff(0))
        norm = np.linalg.norm(n, axis=-1, keepdims=True)
        n = n / norm
        n *= np.where(n[..., 2:3] > 0, -1.0, 1.0)  # towards the scanner
        lum = ambient + (1 - ambient) * np.clip(n @ _LIGHT, 0, 1)
    lum = np.where(np.isfinite(lum) & mask, lum, 0.5).astype(np.float32)
    return np.repeat(lum[..., None], 3, axis=2)


def vertex_shading(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Grey per-vertex shading from the normals (for meshes without texture or colours).

    Vertex normals are the sums of their triangles' area-weighted normals,
    the front side being the one the package winding faces
    (:mod:`flatscan.core.geometry`); the light comes from the mean normal's
    direction.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        x/y/z metres.
    F : ndarray, shape (m, 3), int64
        Triangles in the package winding.

    Returns
    -------
    ndarray, shape (n, 3), float64
        Grey RGB in [0.25, 1].
    """
    N = -face_normals(V, F)  # the package winding runs clockwise seen from the front
    Nv = np.zeros_like(V)
    for k in range(3):
        np.add.at(Nv, F[:, k], N)
    Nv /= np.maximum(np.linalg.norm(Nv, axis=1, keepdims=True), 1e-300)
    mean = Nv.mean(axis=0)
    view = mean / max(np.linalg.norm(mean), 1e-300)
    g = 0.25 + 0.75 * np.clip(Nv @ view, 0.0, 1.0)
    return np.repeat(g[:, None], 3, axis=1)
