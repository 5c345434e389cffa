"""Motions of the flat (s, t) plane and resampling of flat textures under them.

A :class:`RigidST` maps a frame's (s, t) into the reference's: ``st_ref =
R(angle) st_frame + shift`` (metres) with ``R(a) = [[cos a, -sin a], [sin a,
cos a]]`` acting on (s, t) column vectors; rows of a flat image grow with t
(:mod:`flatscan.core.texture.raster`), so a positive angle turns the picture
clockwise on screen. No scale: the flat maps are metric. A :class:`Residual`
adds a small dense field ``d(st_ref)``: ``st_frame = RigidST^-1(st_ref +
d(st_ref))``.

A *canvas* is ``bounds = (s0, t0, s1, t1)`` metres and ``size = (h, w)``
pixels with the convention of :mod:`flatscan.core.texture.raster` (pixel ``(row,
col)`` centred at ``s = s0 + (col + 0.5) ds``, ``t = t0 + (row + 0.5) dt``).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["RigidST", "Residual", "rigid_from_warp", "frame_to_reference", "reference_to_frame",
           "resample_rgba", "canvas_centers"]


@dataclass(frozen=True)
class RigidST:
    """``st_ref = R(angle) st_frame + shift`` (metres; see the module docstring)."""

    angle_deg: float = 0.0
    shift: tuple[float, float] = (0.0, 0.0)

    @property
    def R(self) -> np.ndarray:
        a = np.radians(self.angle_deg)
        return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


@dataclass(frozen=True, eq=False)
class Residual:
    """Dense non-rigid residual on the reference canvas.

    Attributes
    ----------
    d : ndarray, shape (h, w, 2), float32
        ``(ds, dt)`` metres at each canvas pixel centre.
    bounds : (s0, t0, s1, t1)
    size : (h, w)
    """

    d: np.ndarray
    bounds: tuple
    size: tuple

    def at(self, st: np.ndarray) -> np.ndarray:
        """``d`` bilinearly at (s, t) points, shape (..., 2); 0 outside the canvas."""
        from flatscan.core import st_to_pixel

        from scipy.ndimage import map_coordinates

        st = np.asarray(st, np.float64)
        rc = st_to_pixel(st, self.bounds, self.size).reshape(-1, 2).T
        out = [map_coordinates(self.d[..., k], rc, order=1, mode="constant", cval=0.0) for k in range(2)]
        return np.stack(out, -1).reshape(st.shape)


def rigid_from_warp(W: np.ndarray, bounds, size) -> RigidST:
    """The (s, t) motion of a canvas warp (ref pixel -> frame pixel, :class:`RigidFit`.warp).

    With ``st = o + p (x + 1/2)`` on the canvas, ``st_frame = A st_ref + c``
    where ``A = W[:, :2]`` and ``c = p W[:, 2] + (I - A)(o + p/2)``; the
    RigidST is its inverse, ``R = A^T``, ``shift = -A^T c``.
    """
    (s0, t0, s1, t1), (h, w) = bounds, size
    p = np.array([(s1 - s0) / w, (t1 - t0) / h])
    A = np.asarray(W, np.float64)[:, :2]
    o = np.array([s0, t0]) + p / 2
    c = p * np.asarray(W, np.float64)[:, 2] + (np.eye(2) - A) @ o
    R = A.T
    shift = -R @ c
    return RigidST(float(np.degrees(np.arctan2(R[1, 0], R[0, 0]))), (float(shift[0]), float(shift[1])))


def reference_to_frame(st_ref: np.ndarray, rigid: RigidST, residual: Residual | None = None) -> np.ndarray:
    """Reference-plane (s, t) (..., 2) -> the frame's own (s, t), metres."""
    st_ref = np.asarray(st_ref, np.float64)
    z = st_ref + residual.at(st_ref) if residual is not None else st_ref
    return (z - np.asarray(rigid.shift)) @ rigid.R  # R^T (z - shift), row vectors


def frame_to_reference(st: np.ndarray, rigid: RigidST, residual: Residual | None = None,
                       *, iterations: int = 8) -> np.ndarray:
    """A frame's own (s, t) (..., 2) -> the reference plane, metres; NaN rows stay NaN.

    With a residual, ``x + d(x) = z`` (``z`` the rigid image) is solved by
    fixed-point iteration ``x <- z - d(x)``, which converges since ``d`` is
    smooth and small (a contraction when its gradient is below 1).
    """
    st = np.asarray(st, np.float64)
    z = st @ rigid.R.T + np.asarray(rigid.shift)
    if residual is None:
        return z
    x = z.copy()
    ok = np.isfinite(z).all(axis=-1)
    for _ in range(iterations):
        x[ok] = z[ok] - residual.at(x[ok])
    return x


def canvas_centers(bounds, size) -> np.ndarray:
    """(s, t) of the canvas pixel centres, shape (h, w, 2) (:func:`flatscan.core.texture.pixel_centers`)."""
    from flatscan.core import pixel_centers

    return pixel_centers(bounds, size)


def resample_rgba(rgba: np.ndarray, src_bounds, dst_st: np.ndarray, *, nearest: bool = False) -> np.ndarray:
    """Sample an RGBA flat texture at (s, t) points of its own plane (one bilinear resampling).

    Colour is interpolated premultiplied by alpha, so uncovered (black)
    pixels do not darken the edge; a sample keeps alpha 255 when at least
    half of its bilinear weight is covered.

    Parameters
    ----------
    rgba : ndarray, shape (h, w, 4), uint8
        Over ``src_bounds`` (its own (s, t) plane).
    dst_st : ndarray, shape (H, W, 2), float64
        Where to sample, in the source's (s, t) metres (NaN: uncovered).
    nearest : bool, keyword-only
        Nearest-neighbour sampling (for label-like images).

    Returns
    -------
    ndarray, shape (H, W, 4), uint8
    """
    from flatscan.core import st_to_pixel

    rgba = np.asarray(rgba)
    rc = st_to_pixel(np.nan_to_num(dst_st, nan=-1e9), src_bounds, rgba.shape[:2]).astype(np.float32)
    mx, my = rc[..., 1], rc[..., 0]
    interp = cv2.INTER_NEAREST if nearest else cv2.INTER_LINEAR
    a = rgba[..., 3].astype(np.float32) / 255.0
    pre = rgba[..., :3].astype(np.float32) * a[..., None]
    A = cv2.remap(a, mx, my, interp, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    C = cv2.remap(pre, mx, my, interp, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    good = (A >= 0.5) & np.isfinite(dst_st).all(axis=-1)
    out = np.zeros(dst_st.shape[:2] + (4,), np.uint8)
    out[good, :3] = np.clip(np.round(C[good] / A[good, None]), 0, 255).astype(np.uint8)
    out[good, 3] = 255
    return out


