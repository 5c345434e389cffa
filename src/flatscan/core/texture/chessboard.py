"""Reverse mapping: a flat texture laid on the (s, t) plane and mapped back (Section V).

The paper maps a chessboard from the flat plane onto the surface (its Figs.
8-11): every surface point takes the colour of the flat texture at its
``(s, t)`` position. Squares of equal size in ``(s, t)`` metres then show how
much the flattening distorts lengths and angles on the surface. The same
applies to any user image spanning a box of the plane.

The image convention of :mod:`flatscan.core.texture.raster` holds here too:
columns grow with ``s``, rows with ``t``, row 0 is the smallest ``t``.
"""

from __future__ import annotations

import numpy as np

from flatscan.core.texture._kernels import blend, board_colors
from flatscan.core.texture.raster import _check_bounds_size, pixel_centers, sample_image, st_to_pixel

__all__ = ["chessboard", "chessboard_image", "overlay", "texture_from_image"]

_WHITE_BLACK = ((1.0, 1.0, 1.0), (0.0, 0.0, 0.0))


def _check_colors(colors) -> np.ndarray:
    c = np.asarray(colors, dtype=np.float64)
    if c.shape != (2, 3):
        raise ValueError(f"colors: expected two (r, g, b) colours, got {colors!r}")
    return c


def chessboard(
    st: np.ndarray,
    *,
    square: float = 0.01,
    origin: tuple[float, float] = (0.0, 0.0),
    colors=_WHITE_BLACK,
) -> np.ndarray:
    """Colours of a chessboard in the ``(s, t)`` plane at given points.

    Square ``(a, b)`` covers ``origin + [a, a + 1) * square`` along ``s`` and
    ``origin + [b, b + 1) * square`` along ``t``; it takes ``colors[0]`` when
    ``a + b`` is even (so the square with its corner at ``origin`` is
    ``colors[0]``) and ``colors[1]`` when odd.

    Parameters
    ----------
    st : ndarray, shape (..., 2), float64
        Points in the flat plane, metres.
    square : float, keyword-only
        Side of a square in metres (default 10 mm).
    origin : (s, t), keyword-only
        A corner of the board, metres.
    colors : pair of (r, g, b), keyword-only
        The two colours in [0, 1]; white and black by default.

    Returns
    -------
    ndarray, shape (..., 3), float64
        RGB; NaN where ``st`` is not finite.
    """
    st = np.asarray(st, dtype=np.float64)
    if st.shape[-1:] != (2,):
        raise ValueError(f"st: expected shape (..., 2), got {st.shape}")
    if not (np.isfinite(square) and square > 0):
        raise ValueError(f"square: expected a positive number of metres, got {square!r}")
    o = np.asarray(origin, dtype=np.float64)
    if o.shape != (2,) or not np.isfinite(o).all():
        raise ValueError(f"origin: expected finite (s, t), got {origin!r}")
    c = _check_colors(colors)
    out = np.empty(st.shape[:-1] + (3,))
    board_colors(np.ascontiguousarray(st.reshape(-1, 2)), float(o[0]), float(o[1]), float(square),
                 np.ascontiguousarray(c), out.reshape(-1, 3))
    return out


def chessboard_image(bounds, size, square: float = 0.01, *, origin=(0.0, 0.0), colors=_WHITE_BLACK) -> np.ndarray:
    """The flat chessboard as an image (for ``flat_chessboard.png``).

    Parameters
    ----------
    bounds : (s0, t0, s1, t1)
        Extent of the image, metres.
    size : (h, w)
        Image size in pixels.
    square, origin, colors
        As in :func:`chessboard`.

    Returns
    -------
    ndarray, shape (h, w, 3), float64
        RGB in [0, 1], sampled at pixel centres with the convention of
        :func:`flatscan.core.texture.rasterize` (combine with its ``coverage`` for
        transparency outside the surface).
    """
    return chessboard(pixel_centers(bounds, size), square=square, origin=origin, colors=colors)


def texture_from_image(st: np.ndarray, image: np.ndarray, *, bounds) -> np.ndarray:
    """Colours of a user image laid on the ``(s, t)`` plane, at given points.

    The image spans ``bounds`` with the package's image convention (columns
    along ``s``, rows along ``t``, row 0 at ``t0``); it is sampled
    bilinearly.

    Parameters
    ----------
    st : ndarray, shape (..., 2), float64
        Points in the flat plane, metres.
    image : ndarray, shape (h, w) or (h, w, C), uint8 or float
        The flat texture, in the channel order it is given (cv2 reads BGR).
        uint8 is scaled to [0, 1]; floats are used as they are.
    bounds : (s0, t0, s1, t1), keyword-only
        The box of the plane the image covers, metres.

    Returns
    -------
    ndarray, shape (..., C) (or (...) for a 2D image), float64
        NaN for points that are not finite or lie outside ``bounds``.
    """
    image = np.asarray(image)
    if image.ndim not in (2, 3):
        raise ValueError(f"image: expected shape (h, w) or (h, w, C), got {image.shape}")
    b, size = _check_bounds_size(bounds, (1, 1))
    size = image.shape[:2]
    rc = st_to_pixel(st, b, size)
    out = sample_image(image, rc)
    if image.dtype == np.uint8:
        out /= 255.0
    return out


def overlay(texture: np.ndarray, colors: np.ndarray, mask: np.ndarray, *, alpha: float = 0.5) -> np.ndarray:
    """Blend colours over a texture where ``mask`` is set (the chessboard overlay).

    Parameters
    ----------
    texture : ndarray, shape (H, W, 3), float
        The capture's texture in [0, 1], scanner view ``(row, col)``.
    colors : ndarray, shape (H, W, 3), float
        Colours to blend in, e.g. :func:`chessboard` at each pixel's
        ``(s, t)``; NaN entries leave the texture unchanged.
    mask : ndarray, shape (H, W), bool
        Where to blend (e.g. the pixels of the flattened component).
    alpha : float, keyword-only
        Weight of ``colors`` in [0, 1].

    Returns
    -------
    ndarray, shape (H, W, 3), float32
        ``(1 - alpha) * texture + alpha * colors`` inside the mask, the
        texture elsewhere.
    """
    texture = np.asarray(texture)
    if texture.ndim != 3 or texture.shape[2] != 3:
        raise ValueError(f"texture: expected shape (H, W, 3), got {texture.shape}")
    colors = np.asarray(colors, dtype=np.float64)
    if colors.shape != texture.shape:
        raise ValueError(f"colors: expected shape {texture.shape}, got {colors.shape}")
    mask = np.asarray(mask)
    if mask.shape != texture.shape[:2]:
        raise ValueError(f"mask: expected shape {texture.shape[:2]}, got {mask.shape}")
    if not (0.0 <= alpha <= 1.0):
        raise ValueError(f"alpha: expected a number in [0, 1], got {alpha!r}")
    out = np.array(texture, dtype=np.float32, order="C")  # a copy
    blend(out, np.ascontiguousarray(colors), np.ascontiguousarray(mask, dtype=bool), float(alpha))
    return out
