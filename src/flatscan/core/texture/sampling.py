"""Sampling images at fractional pixels, and the flat texture sampled from a capture (paper Section VI).

:func:`sample_image` reads an image bilinearly at ``(row, col)`` positions;
:func:`flat_texture` samples a capture's (or a mesh's) texture at the
``(row, col)`` a scan conversion interpolated (:func:`flatscan.core.texture.rasterize`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numba import njit

if TYPE_CHECKING:
    from flatscan.core.texture.raster import Raster

__all__ = ["flat_texture", "sample_image"]


def sample_image(image: np.ndarray, rowcol: np.ndarray, *, mask: np.ndarray | None = None) -> np.ndarray:
    """Bilinear sampling of an image at float ``(row, col)`` positions.

    Pixel ``(r, c)`` of ``image`` is the value *at* integer position
    ``(r, c)`` (pixel centres on integers, row 0 at the top); in between, the
    four surrounding pixels are blended bilinearly, so a linear image is
    reproduced exactly. Positions up to half a pixel outside the outermost
    centres are clamped to the edge; further out, or NaN, give NaN.
    (Implemented in numpy rather than ``cv2.remap``, whose interpolation
    weights are quantised to 1/32 pixel.)

    Parameters
    ----------
    image : ndarray, shape (H, W) or (H, W, C), any real dtype
        Values are used as they are (a uint8 image gives 0-255 floats).
    rowcol : ndarray, shape (..., 2), float64
        ``(row, col)`` positions in pixels.
    mask : ndarray, shape (H, W), bool, optional, keyword-only
        Valid pixels. Invalid neighbours get zero weight and the remaining
        weights are renormalised; a position with no valid neighbour of
        positive weight gives NaN.

    Returns
    -------
    ndarray, shape (..., C) (or (...) for a 2D image), float64
    """
    image = np.asarray(image)
    if image.ndim not in (2, 3) or image.shape[0] < 1 or image.shape[1] < 1:
        raise ValueError(f"image: expected shape (H, W) or (H, W, C), got {image.shape}")
    if not (np.issubdtype(image.dtype, np.number) or image.dtype == bool) or np.iscomplexobj(image):
        raise ValueError(f"image: expected a real-valued array, got dtype {image.dtype}")
    rowcol = np.asarray(rowcol, dtype=np.float64)
    if rowcol.shape[-1:] != (2,):
        raise ValueError(f"rowcol: expected shape (..., 2), got {rowcol.shape}")
    H, W = image.shape[:2]
    if mask is not None:
        mask = np.asarray(mask)
        if mask.shape != (H, W):
            raise ValueError(f"mask: expected shape {(H, W)}, got {mask.shape}")
        mask = mask.astype(bool)
    img = np.ascontiguousarray(image.reshape(H, W, -1), dtype=np.float64)
    lead = rowcol.shape[:-1]
    rc = np.ascontiguousarray(rowcol.reshape(-1, 2))
    no_mask = np.zeros((1, 1), np.bool_)
    out = _bilinear(img, rc, no_mask if mask is None else np.ascontiguousarray(mask), mask is not None)
    if image.ndim == 2:
        return out[:, 0].reshape(lead)
    return out.reshape(lead + (img.shape[2],))


@njit(cache=True, nogil=True)
def _bilinear(img, rc, mask, masked):
    """:func:`sample_image`'s loop: ``(p, C)`` float64, the four corners summed in a fixed order.

    Out of range (beyond half a pixel) or NaN positions, and masked positions
    without a valid neighbour of positive weight, give NaN.
    """
    H, W, C = img.shape
    out = np.empty((rc.shape[0], C))
    for p in range(rc.shape[0]):
        r, c = rc[p, 0], rc[p, 1]
        ok = r >= -0.5 and r <= H - 0.5 and c >= -0.5 and c <= W - 0.5
        if not ok:
            out[p, :] = np.nan
            continue
        r = min(max(r, 0.0), H - 1.0)
        c = min(max(c, 0.0), W - 1.0)
        r0 = min(int(np.floor(r)), max(H - 2, 0))
        c0 = min(int(np.floor(c)), max(W - 2, 0))
        r1, c1 = min(r0 + 1, H - 1), min(c0 + 1, W - 1)
        fr, fc = r - r0, c - c0
        rr = (r0, r0, r1, r1)
        cc = (c0, c1, c0, c1)
        ww = ((1 - fr) * (1 - fc), (1 - fr) * fc, fr * (1 - fc), fr * fc)
        for k in range(C):
            out[p, k] = 0.0
        if not masked:
            for q in range(4):
                for k in range(C):
                    out[p, k] += ww[q] * img[rr[q], cc[q], k]
            continue
        den = 0.0
        for q in range(4):
            wm = ww[q] if mask[rr[q], cc[q]] else 0.0
            if wm > 0:  # NaN or garbage of masked pixels stays out of the sum
                for k in range(C):
                    out[p, k] += wm * img[rr[q], cc[q], k]
            den += wm
        for k in range(C):
            out[p, k] = out[p, k] / den if den > 0 else np.nan
    return out


def flat_texture(
    raster: Raster,
    texture: np.ndarray,
    *,
    mask: np.ndarray | None = None,
    foldover_color: tuple[float, float, float] = (1.0, 0.0, 1.0),
    foldover_mix: float = 0.5,
) -> np.ndarray:
    """The flat texture image (the paper's Figs. 3b, 4b) as RGBA.

    The capture's texture is sampled bilinearly (:func:`sample_image`) at
    the ``(row, col)`` positions that :func:`rasterize` interpolated, so
    ``raster.values[..., :2]`` must be the capture's ``(row, col)`` of each
    vertex. Pixels outside the surface are fully transparent. Foldover
    pixels are blended with ``foldover_color`` so they stand out.

    Parameters
    ----------
    raster : Raster
        From :func:`rasterize` with ``attrs[:, :2] = (row, col)`` of the
        vertices in the capture.
    texture : ndarray, shape (H, W, 3), float32 or float64
        The capture's colours (RGB) in [0, 1], ``(row, col)`` frame.
    mask : ndarray, shape (H, W), bool, optional, keyword-only
        Valid pixels of ``texture`` (see :func:`sample_image`).
    foldover_color : (r, g, b), keyword-only
        Tint of foldover pixels, in [0, 1]; magenta by default.
    foldover_mix : float, keyword-only
        Weight of the tint in [0, 1] (1 paints foldovers solid).

    Returns
    -------
    ndarray, shape (h, w, 4), uint8
        RGBA; alpha is 255 on covered pixels with a defined colour, 0
        elsewhere (where RGB is 0).
    """
    from flatscan.core.texture.raster import Raster

    if not isinstance(raster, Raster):
        raise ValueError(f"raster: expected a Raster, got {type(raster).__name__}")
    if raster.values.shape[2] < 2:
        raise ValueError(f"raster: expected values with (row, col) in the first 2 channels, got {raster.values.shape[2]} channel(s)")
    texture = np.asarray(texture)
    if texture.ndim != 3 or texture.shape[2] != 3:
        raise ValueError(f"texture: expected shape (H, W, 3), got {texture.shape}")
    if not np.issubdtype(texture.dtype, np.floating):
        raise ValueError(f"texture: expected float RGB in [0, 1], got dtype {texture.dtype}")
    fc = np.asarray(foldover_color, dtype=np.float64)
    if fc.shape != (3,):
        raise ValueError(f"foldover_color: expected (r, g, b), got {foldover_color!r}")
    if not (0.0 <= foldover_mix <= 1.0):
        raise ValueError(f"foldover_mix: expected a number in [0, 1], got {foldover_mix!r}")
    rgb = sample_image(texture, raster.values[..., :2], mask=mask)
    out = np.zeros(raster.coverage.shape + (4,), np.uint8)
    _rgba(rgb, np.ascontiguousarray(raster.coverage), np.ascontiguousarray(raster.foldover), np.ascontiguousarray(fc),
          float(foldover_mix), out)
    return out


@njit(cache=True, nogil=True)
def _rgba(rgb, coverage, foldover, fc, mix, out):
    """:func:`flat_texture`'s last step in place: the foldover tint, then ``round(clip(rgb) * 255)``.

    The numpy arithmetic it replaced, operation by operation:
    ``(1 - mix) * rgb + mix * fc`` on foldover pixels, then RGB and alpha 255
    where covered with a finite colour (``np.rint`` rounds half to even, as
    ``np.round``); ``out`` stays 0 elsewhere.
    """
    keep = 1.0 - mix
    for i in range(rgb.shape[0]):
        for j in range(rgb.shape[1]):
            r, g, b = rgb[i, j, 0], rgb[i, j, 1], rgb[i, j, 2]
            if foldover[i, j]:
                r, g, b = keep * r + mix * fc[0], keep * g + mix * fc[1], keep * b + mix * fc[2]
            if not (coverage[i, j] and np.isfinite(r) and np.isfinite(g) and np.isfinite(b)):
                continue
            out[i, j, 0] = np.uint8(np.rint(min(max(r, 0.0), 1.0) * 255.0))
            out[i, j, 1] = np.uint8(np.rint(min(max(g, 0.0), 1.0) * 255.0))
            out[i, j, 2] = np.uint8(np.rint(min(max(b, 0.0), 1.0) * 255.0))
            out[i, j, 3] = 255
