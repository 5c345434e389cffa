"""Colour from a separate camera: project each depth point into the colour image.

The paper's scanner (Section VI) delivers "a textured range image on a
rectangular grid": colour already registered to the (u, v) grid. Consumer
RGB-D sensors (Kinect v1, the Biwi face) have separate IR-depth and colour
cameras, so the colour of a depth pixel has to be looked up: its 3D point
``X`` (metres, depth-camera frame) goes to the colour frame by
``X_color = R X + T``, projects to ``(col, row) = (fx x / z + cx, fy y / z + cy)``
in the colour image and is sampled there bilinearly. A point may be hidden
from the colour camera by a nearer point (the baseline gives the colour
camera a slightly different view); a z-buffer in the colour view detects it,
and such pixels (and those that project outside the colour image) get
``texture_mask = False`` and grey colour, never a guess.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from typing import TYPE_CHECKING

import numpy as np

from flatscan.core import sample_image
from flatscan.formats.images import read_color
from flatscan.sources.range.sidecar_keys import TextureCamera

if TYPE_CHECKING:  # a step of flatscan.sources.range.capture_steps
    from flatscan.sources.range.capture import Capture

__all__ = ["RegisteredTexture", "project_points", "register_texture", "texture_camera_hook",
           "texture_coverage"]

GREY = np.float32(0.5)


@dataclass(frozen=True, eq=False)
class RegisteredTexture:
    """Colour resampled onto the depth grid.

    Attributes
    ----------
    texture : ndarray, shape (H, W, 3), float32
        RGB in [0, 1] on the depth (row, col) grid; grey where not seen.
    texture_mask : ndarray, shape (H, W), bool
        Valid depth pixels whose colour was seen by the colour camera.
    rowcol : ndarray, shape (H, W, 2), float64
        ``(row, col)`` of each depth pixel in the colour image; NaN where
        invalid or behind the colour camera.
    outside : int
        Valid pixels projecting outside the colour image (or behind it).
    occluded : int
        Valid pixels hidden behind nearer points in the colour view.
    """

    texture: np.ndarray
    texture_mask: np.ndarray
    rowcol: np.ndarray
    outside: int
    occluded: int


def project_points(points: np.ndarray, camera: TextureCamera) -> tuple[np.ndarray, np.ndarray]:
    """Project depth-frame points into the colour image.

    Parameters
    ----------
    points : ndarray, shape (..., 3), float64
        x/y/z in metres in the depth camera's frame.
    camera : TextureCamera

    Returns
    -------
    rowcol : ndarray, shape (..., 2), float64
        ``(row, col)`` in the colour image (pixel centres on integers); NaN
        for points at or behind the colour camera's plane.
    z : ndarray, shape (...), float64
        Depth of each point in the colour frame, metres.
    """
    P = np.asarray(points, dtype=np.float64)
    Xc = P @ np.asarray(camera.R, dtype=np.float64).T + camera.T_m
    z = Xc[..., 2]
    with np.errstate(invalid="ignore", divide="ignore"):
        front = z > 0
        col = np.where(front, camera.fx * Xc[..., 0] / z + camera.cx, np.nan)
        row = np.where(front, camera.fy * Xc[..., 1] / z + camera.cy, np.nan)
    return np.stack([row, col], axis=-1), z


def register_texture(points: np.ndarray, mask: np.ndarray, color: np.ndarray, camera: TextureCamera,
                     *, occlusion_tolerance: float | None = None) -> RegisteredTexture:
    """Resample a separate camera's colour image onto the depth grid.

    Every valid depth pixel's point is projected into ``color``; its colour
    is sampled bilinearly there. Occlusion: each projected point writes its
    colour-frame depth into the four colour pixels around its projection
    (a min z-buffer, so the buffer has no gaps where points land sparser
    than one per colour pixel); a point whose depth exceeds the buffer at
    its nearest colour pixel by more than the tolerance is hidden.

    Parameters
    ----------
    points : ndarray, shape (H, W, 3), float64
        x/y/z in metres (depth-camera frame), any value where ``mask`` is False.
    mask : ndarray, shape (H, W), bool
        Valid depth pixels.
    color : ndarray, shape (Hc, Wc, 3), float
        The colour image, RGB in [0, 1], (row, col) with row 0 at the top.
    camera : TextureCamera
        Colour intrinsics and depth->colour extrinsics (``T`` in metres).
    occlusion_tolerance : float, optional, keyword-only
        Metres; defaults to ``camera.occlusion_tolerance``.

    Returns
    -------
    RegisteredTexture

    Raises
    ------
    ValueError
        If the shapes disagree or the tolerance is not positive.
    """
    points = np.asarray(points, dtype=np.float64)
    mask = np.asarray(mask, dtype=bool)
    color = np.asarray(color)
    if points.ndim != 3 or points.shape[2] != 3:
        raise ValueError(f"points: expected shape (H, W, 3), got {points.shape}")
    if mask.shape != points.shape[:2]:
        raise ValueError(f"mask: expected shape {points.shape[:2]}, got {mask.shape}")
    if color.ndim != 3 or color.shape[2] != 3:
        raise ValueError(f"color: expected shape (Hc, Wc, 3), got {color.shape}")
    tol = camera.occlusion_tolerance if occlusion_tolerance is None else float(occlusion_tolerance)
    if not tol > 0:
        raise ValueError(f"occlusion_tolerance: expected a positive number, got {tol!r}")
    H, W = mask.shape
    Hc, Wc = color.shape[:2]
    mask = mask & np.isfinite(points).all(axis=-1)

    rowcol, z = project_points(points, camera)
    rowcol[~mask] = np.nan
    r, c = rowcol[..., 0], rowcol[..., 1]
    with np.errstate(invalid="ignore"):
        inside = mask & (r >= -0.5) & (r <= Hc - 0.5) & (c >= -0.5) & (c <= Wc - 0.5)

    # min z-buffer in the colour view, each point splatted to its 4 surrounding pixels
    zbuf = np.full(Hc * Wc, np.inf)
    ri, ci, zi = r[inside], c[inside], z[inside]
    r0 = np.floor(ri).astype(np.int64)
    c0 = np.floor(ci).astype(np.int64)
    for dr in (0, 1):
        for dc in (0, 1):
            rr = np.clip(r0 + dr, 0, Hc - 1)
            cc = np.clip(c0 + dc, 0, Wc - 1)
            np.minimum.at(zbuf, rr * Wc + cc, zi)
    rn = np.clip(np.rint(ri).astype(np.int64), 0, Hc - 1)
    cn = np.clip(np.rint(ci).astype(np.int64), 0, Wc - 1)
    hidden = zi > zbuf[rn * Wc + cn] + tol

    seen = inside.copy()
    seen[inside] = ~hidden
    tex = np.full((H, W, 3), GREY, np.float32)
    if seen.any():
        vals = sample_image(color, rowcol[seen])
        tex[seen] = np.clip(vals, 0.0, 1.0).astype(np.float32)
    return RegisteredTexture(texture=tex, texture_mask=seen, rowcol=rowcol,
                             outside=int((mask & ~inside).sum()), occluded=int(hidden.sum()))


def texture_coverage(mask: np.ndarray, texture_mask: np.ndarray | None) -> float:
    """Fraction of valid pixels whose colour is known."""
    n = int(mask.sum())
    if texture_mask is None or n == 0:
        return 1.0
    return float((mask & texture_mask).sum() / n)


def texture_camera_hook(cap: Capture, sidecar) -> Capture:
    """Capture hook: colour the capture from ``texture_camera:`` (no-op without it).

    Reads the sidecar's ``texture:`` image (any size: it is the colour
    camera's own image) and registers it with :func:`register_texture`.
    Records ``meta["texture_registration"]`` (counts) and
    ``meta["texture_coverage"]``.
    """
    cam = sidecar.extra.texture_camera
    if cam is None:
        return cap
    if sidecar.texture is None:
        raise ValueError(f"{sidecar.path}: `texture_camera:` needs `texture:`, the colour camera's image")
    color = read_color(sidecar.texture, max_pixels=sidecar.max_pixels)
    reg = register_texture(cap.points, cap.mask, color, cam)
    meta = dict(cap.meta)
    meta["texture_registration"] = {
        "color_image": [int(color.shape[1]), int(color.shape[0])], "seen": int(reg.texture_mask.sum()),
        "outside": reg.outside, "occluded": reg.occluded, "occlusion_tolerance_m": cam.occlusion_tolerance}
    meta["texture_coverage"] = texture_coverage(cap.mask, reg.texture_mask)
    return dataclasses.replace(cap, texture=reg.texture, texture_mask=reg.texture_mask, meta=meta)
