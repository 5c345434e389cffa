"""The range camera: its two models (``camera:`` of a sidecar) and the back-projection of depth to x/y/z.

A capture keeps its camera in ``meta["camera"]`` (the model's fields), so a
step that changes depth (the clean-up filters) back-projects with the same
camera again (:func:`camera_from_meta`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Orthographic", "Pinhole", "backproject", "camera_from_meta"]


@dataclass(frozen=True)
class Pinhole:
    """Pinhole intrinsics in pixels; ``(cx, cy)`` in (col, row) of the full frame."""

    fx: float
    fy: float
    cx: float
    cy: float


@dataclass(frozen=True)
class Orthographic:
    """Orthographic range image: ``dx`` metres per column, ``dy`` per row."""

    dx: float
    dy: float


def camera_from_meta(cam: dict | None) -> Pinhole | Orthographic | None:
    """The camera recorded in a capture's ``meta["camera"]`` (None: a point grid, no camera)."""
    if not cam:
        return None
    return Pinhole(**cam) if "fx" in cam else Orthographic(**cam)


def backproject(depth: np.ndarray, camera: Pinhole | Orthographic, *, origin=(0, 0),
                depth_is: str = "z") -> tuple[np.ndarray, np.ndarray]:
    """Back-project a depth image to 3D.

    Parameters
    ----------
    depth : ndarray, shape (H, W), float64
        Metres; NaN where invalid.
    camera : Pinhole or Orthographic
        Pinhole: ``x = (col - cx) z / fx``, ``y = (row - cy) z / fy``; cx, cy
        refer to the full frame, so ``origin = (row0, col0)`` of a crop shifts
        the pixel grid. Orthographic: ``x = col dx``, ``y = row dy``.
    depth_is : {"z", "ray"}
        Whether ``depth`` is the z coordinate or the distance along the ray
        (pinhole only).

    Returns
    -------
    points : ndarray, shape (H, W, 3), float64
        x/y/z in metres.
    footprint : ndarray, shape (H, W), float64
        Surface size of a pixel in metres (``z / sqrt(fx fy)`` or
        ``sqrt(dx dy)``).
    """
    H, W = depth.shape
    # One row and one column of pixel coordinates, broadcast (the same values as full grids).
    rows = (np.arange(H, dtype=np.float64) + origin[0])[:, None]
    cols = (np.arange(W, dtype=np.float64) + origin[1])[None, :]
    pts = np.empty((H, W, 3))
    if isinstance(camera, Pinhole):
        a = (cols - camera.cx) / camera.fx
        b = (rows - camera.cy) / camera.fy
        z = depth / np.sqrt(1.0 + a * a + b * b) if depth_is == "ray" else depth
        np.multiply(a, z, out=pts[..., 0])
        np.multiply(b, z, out=pts[..., 1])
        pts[..., 2] = z
        fp = z / np.sqrt(camera.fx * camera.fy)
    elif isinstance(camera, Orthographic):
        pts[..., 0] = cols * camera.dx
        pts[..., 1] = rows * camera.dy
        pts[..., 2] = depth
        fp = np.full((H, W), np.sqrt(camera.dx * camera.dy))
        fp[~np.isfinite(depth)] = np.nan
    else:
        raise TypeError(f"camera: expected Pinhole or Orthographic, got {type(camera).__name__}")
    return pts, fp
