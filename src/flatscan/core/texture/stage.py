"""Stage 6: every image of a flattened surface, for both inputs (arrays in, arrays out; no I/O).

:func:`texture_stage` scan-converts the flattened mesh into the flat plane
(paper Section VI) and maps a flat chessboard back onto the surface
(Section V):

* the flat texture (RGBA; foldover pixels tinted magenta) from the
  surface's :class:`~flatscan.core.surface.Colors`: its texture image through
  per-vertex (a range capture) or per-corner (a mesh file's UVs) texture
  positions, else its vertex colours, else a shading of its normals;
* the flat chessboard (or a user image laid on the plane);
* the chessboard mapped back: onto the capture view when the surface has a
  pixel grid, into the mesh's own texture space when it has a texture, else
  not at all; with it the st map, the (s, t) of every such pixel;
* the per-pixel area distortion ``|log(flat area / surface area)|``: in the
  capture view with a grid, in the flat frame without.

Image convention: see :mod:`flatscan.core.texture.raster` (columns along s,
rows along t, row 0 at the smallest t).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from flatscan.core.geometry import signed_areas
from flatscan.core.metrics import triangle_values_to_pixels
from flatscan.core.metrics.distortion import log_area_from_areas
from flatscan.core.surface import Surface
from flatscan.core.texture.chessboard import chessboard, chessboard_image, overlay, texture_from_image
from flatscan.core.texture.raster import (Raster, flat_bounds, pixel_centers, raster_size, rasterize,
                                          resolution_from_areas, surface_and_flat_areas)
from flatscan.core.texture.sampling import flat_texture
from flatscan.core.texture.shading import vertex_shading

__all__ = ["FOLDOVER_TINT", "TextureImages", "bleed", "flat_texture_tiled", "rgba", "texture_stage", "to_u8"]

#: Colour foldover pixels are blended with (half and half), as :func:`flat_texture` does.
FOLDOVER_TINT = (1.0, 0.0, 1.0)

# Rows of the flat texture sampled at a time (bounds the float64 temporaries of the sampling).
_TILE_ROWS = 512


@dataclass(frozen=True, eq=False)
class TextureImages:
    """The images of one flattened surface.

    Attributes
    ----------
    raster : Raster
        The scan conversion of the flattened mesh (coverage, foldovers).
    bounds : (s0, t0, s1, t1)
        The flat image's box, metres.
    pixel : float
        Metres per flat-image pixel.
    source : str
        Colours of the flat texture: ``"capture"`` (a range capture's
        texture), ``"texture"`` (a mesh file's), ``"vertex_colors"`` or
        ``"shading"``.
    flat_rgba, board_rgba : ndarray, shape (h, w, 4), uint8
        Flat texture and flat chessboard; alpha 0 off the surface, where the
        flat texture's RGB is the nearest surface colour (:func:`bleed`) and
        the chessboard's the board itself.
    overlay : ndarray, shape (H, W, 3), float64, optional
        The chessboard mapped back (Section V) over the capture or the
        mesh's texture, RGB in [0, 1]; None without either.
    st_map : ndarray, shape (H, W, 2), float64, optional
        ``(s, t)`` metres of every pixel of that image, NaN off the surface.
    area_map : ndarray, float64
        ``|log(flat area / surface area)|`` per pixel, NaN off the surface;
        shape (H, W) of the capture with a grid, (h, w) of the flat image
        without.
    area_frame : {"capture", "flat"}
    area_background : ndarray, shape like ``area_map`` + (3,), float
        The image to draw the map over (the capture's texture, or the flat
        texture on white).
    """

    raster: Raster
    bounds: tuple
    pixel: float
    source: str
    flat_rgba: np.ndarray
    board_rgba: np.ndarray
    overlay: np.ndarray | None
    st_map: np.ndarray | None
    area_map: np.ndarray
    area_frame: str
    area_background: np.ndarray

    @property
    def size(self) -> tuple[int, int]:
        """Flat image ``(h, w)``."""
        return self.raster.size


def to_u8(img: np.ndarray) -> np.ndarray:
    """Float image in [0, 1] to uint8 (clipped, rounded)."""
    return np.round(np.clip(img, 0, 1) * 255).astype(np.uint8)


def rgba(rgb: np.ndarray, good: np.ndarray) -> np.ndarray:
    """RGBA uint8 from float RGB (h, w, 3) in [0, 1]: opaque where ``good``, transparent black elsewhere."""
    out = np.zeros(good.shape + (4,), np.uint8)
    out[good, :3] = to_u8(rgb[good])
    out[good, 3] = 255
    return out


def bleed(img: np.ndarray) -> np.ndarray:
    """Copy the nearest covered colour into the transparent pixels (alpha stays 0).

    Texture lookups at the surface's boundary (a renderer's bilinear or
    mip-map filtering at the new UVs) then do not pick up black from outside
    the surface.
    """
    from scipy.ndimage import distance_transform_edt

    empty = img[..., 3] == 0
    if not empty.any() or empty.all():
        return img
    ri, ci = distance_transform_edt(empty, return_distances=False, return_indices=True)  # the indices only
    out = img.copy()
    out[empty, :3] = img[ri[empty], ci[empty], :3]
    return out


def flat_texture_tiled(raster: Raster, texture: np.ndarray, mask: np.ndarray | None,
                       rows: int = _TILE_ROWS) -> np.ndarray:
    """:func:`flatscan.core.texture.flat_texture` in bands of ``rows`` image rows (the same result)."""
    h, w = raster.size
    if h <= rows:
        return flat_texture(raster, texture, mask=mask)
    s0, t0, s1, t1 = raster.bounds
    dt = (t1 - t0) / h
    out = np.empty((h, w, 4), np.uint8)
    if np.issubdtype(np.asarray(texture).dtype, np.floating):  # the float64 copy sample_image makes, made once
        texture = np.ascontiguousarray(texture, dtype=np.float64)
    for a in range(0, h, rows):
        b = min(a + rows, h)
        band = Raster(values=raster.values[a:b], coverage=raster.coverage[a:b], triangle=raster.triangle[a:b],
                      foldover=raster.foldover[a:b], n_foldovers=raster.n_foldovers,
                      bounds=(s0, t0 + a * dt, s1, t0 + b * dt))
        out[a:b] = flat_texture(band, texture, mask=mask)
    return out


def _frame(surface: Surface, ST: np.ndarray, ts, areas) -> tuple[tuple, tuple[int, int], float]:
    """Bounds, size and pixel of the flat image: one output pixel ~ one input (texture) pixel.

    ``areas``: the 3D and unsigned flat areas of the triangles (:func:`surface_and_flat_areas`).
    """
    c = surface.colors
    pixel = ts.pixel_size
    if pixel is None and c.corner_rc is not None:
        # a mesh's texture: flat area over texture-pixel area
        a_st = float(np.abs(signed_areas(ST, surface.F)).sum())
        m = len(surface.F)
        a_px = float(np.abs(signed_areas(c.corner_rc.reshape(-1, 2)[:, ::-1], np.arange(3 * m).reshape(m, 3))).sum())
        pixel = ts.scale * float(np.sqrt(a_st / a_px)) if a_px > 0 else None
    if pixel is None:
        pixel = resolution_from_areas(*areas, scale=ts.scale)  # auto_resolution, the areas computed once
    bounds = flat_bounds(ST, pad=2 * pixel, pixel=pixel)
    size = raster_size(bounds, pixel)
    if max(size) > ts.max_size:  # keep the image within the cap (a bound on memory), same aspect
        # the padding is 2 pixels a side: the extent itself gets max_size - 4 of them
        good = np.isfinite(ST).all(axis=1)
        ext = float(np.ptp(ST[good], axis=0).max())
        pixel = max(pixel, ext / max(ts.max_size - 4, 1))
        bounds = flat_bounds(ST, pad=2 * pixel, pixel=pixel)
        size = raster_size(bounds, pixel)
        while max(size) > ts.max_size:  # a rounding step at the limit
            pixel *= 1.0 + 1e-6
            bounds = flat_bounds(ST, pad=2 * pixel, pixel=pixel)
            size = raster_size(bounds, pixel)
    return bounds, size, pixel


def _corners(ST: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unwelded copy of a mesh: one vertex per triangle corner (for per-corner attributes)."""
    m = len(F)
    return ST[F].reshape(-1, 2), np.arange(3 * m, dtype=np.int64).reshape(m, 3)


def _flat_colours(surface: Surface, ST: np.ndarray, bounds, size, log_area: np.ndarray):
    """The scan conversion and the flat texture; ``(raster, flat_rgba, source, area_img or None)``.

    ``log_area``: :func:`flatscan.core.metrics.log_area_ratio` of every triangle.
    """
    c, F = surface.colors, surface.F
    if surface.grid is not None and c.vertex_rc is not None:
        raster = rasterize(ST, F, c.vertex_rc, bounds=bounds, size=size)
        return raster, flat_texture_tiled(raster, c.texture, c.texture_mask), "capture", None
    # Without a grid the area distortion is drawn in the flat frame: a per-triangle channel.
    ST_c, F_c = _corners(ST, F)
    area_c = np.repeat(log_area, 3)[:, None]
    if c.texture is not None:
        rc = c.corner_rc.reshape(-1, 2) if c.corner_rc is not None else c.vertex_rc[F].reshape(-1, 2)
        raster = rasterize(ST_c, F_c, np.hstack([rc, area_c]), bounds=bounds, size=size)
        return raster, flat_texture_tiled(raster, c.texture, c.texture_mask), "texture", raster.values[..., 2]
    source, col = ("vertex_colors", c.vertex_rgb) if c.vertex_rgb is not None else \
        ("shading", vertex_shading(surface.V, F))
    raster = rasterize(ST_c, F_c, np.hstack([col[F].reshape(-1, 3), area_c]), bounds=bounds, size=size)
    rgb = raster.values[..., :3].copy()
    fo = raster.foldover
    rgb[fo] = 0.5 * rgb[fo] + 0.5 * np.array(FOLDOVER_TINT)
    return raster, rgba(rgb, raster.coverage & np.isfinite(rgb).all(axis=-1)), source, raster.values[..., 3]


def _map_back(surface: Surface, ST: np.ndarray, board_at) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The chessboard mapped back onto the capture or the texture (Section V), and the st map."""
    c = surface.colors
    if surface.grid is not None:
        g = surface.grid
        st = np.full(g.shape + (2,), np.nan)
        st[g.vertex_pixel[:, 0], g.vertex_pixel[:, 1]] = ST
        on = g.pixel_vertex >= 0
        if c.texture is None:
            return None, st
        return overlay(c.texture, board_at(st), on, alpha=0.6), st  # NaN st (off the surface): NaN colours
    if c.texture is None:
        return None, None
    # Every texture pixel a triangle covers in UV space takes the board's colour at its (s, t).
    H, W = c.texture.shape[:2]
    rc = c.corner_rc.reshape(-1, 2) if c.corner_rc is not None else c.vertex_rc[surface.F].reshape(-1, 2)
    ST_c, F_c = _corners(ST, surface.F)
    xy = np.stack([rc[:, 1] + 0.5, rc[:, 0] + 0.5], axis=1)  # pixel (row, col) -> raster (x, y)
    uv_raster = rasterize(xy, F_c, ST_c, bounds=(0.0, 0.0, float(W), float(H)), size=(H, W))
    st = np.where(uv_raster.coverage[..., None], uv_raster.values, np.nan)
    return overlay(c.texture, board_at(st), uv_raster.coverage, alpha=0.6), st


def _capture_frame(surface: Surface, ST: np.ndarray, board_at, log_area: np.ndarray):
    """``(overlay, st_map, area map or None)``: :func:`_map_back` and, on a grid, the area map in pixels."""
    over, st_map = _map_back(surface, ST, board_at)
    if surface.grid is None:
        return over, st_map, None
    g = surface.grid
    return over, st_map, triangle_values_to_pixels(log_area, surface.F, g.vertex_pixel, g.shape)


def texture_stage(surface: Surface, ST: np.ndarray, settings, *, board_image: np.ndarray | None = None,
                  frame: tuple | None = None) -> TextureImages:
    """Every image of a flattened surface (module docstring; paper Sections V and VI).

    Parameters
    ----------
    surface : Surface
    ST : ndarray, shape (n, 2), float64
        The flattening, ``(s, t)`` metres.
    settings : Settings
        ``texture`` (pixel size, scale, size cap) and ``chessboard.square``.
    board_image : ndarray, shape (h, w, 3), optional, keyword-only
        A user image laid on the flat plane instead of the chessboard
        (``settings.chessboard.image``, read by the caller).
    frame : (bounds, size, pixel), optional, keyword-only
        The flat image's box ``(s0, t0, s1, t1)`` metres, ``(h, w)`` and
        metres per pixel, when the caller fixed them (an atlas's packed
        image); by default one output pixel ~ one input pixel around ``ST``.

    Returns
    -------
    TextureImages
    """
    ST = np.asarray(ST, dtype=np.float64)
    if ST.shape != (surface.n_vertices, 2):
        raise ValueError(f"ST: expected shape ({surface.n_vertices}, 2), got {ST.shape}")
    areas = surface_and_flat_areas(surface.V, surface.F, ST)  # once, for the pixel size and the area map
    log_area = log_area_from_areas(*areas)
    bounds, size, pixel = _frame(surface, ST, settings.texture, areas) if frame is None else frame
    square = settings.chessboard.square
    if board_image is not None:
        board = texture_from_image(pixel_centers(bounds, size), board_image, bounds=bounds)
        board_at = lambda st: texture_from_image(st, board_image, bounds=bounds)  # noqa: E731
    else:
        board = chessboard_image(bounds, size, square)
        board_at = lambda st: chessboard(st, square=square)  # noqa: E731
    # The capture-frame images (the board mapped back, the area map) in a thread while the flat-frame
    # ones are made here: independent passes, mostly compiled or numpy, that leave a core free.
    with ThreadPoolExecutor(max_workers=1) as pool:
        back = pool.submit(_capture_frame, surface, ST, board_at, log_area)
        raster, flat_rgba, source, area_img = _flat_colours(surface, ST, bounds, size, log_area)
        # The board's colours everywhere (alpha on the surface only), so texture filtering at the
        # boundary of mesh_chessboard.mtl's texture finds the board, not black.
        board_rgba = np.dstack([to_u8(np.nan_to_num(board)), np.where(raster.coverage, 255, 0).astype(np.uint8)])
        flat_rgba = bleed(flat_rgba)
        over, st_map, area = back.result()
    if surface.grid is not None:
        g = surface.grid
        frame = "capture"
        background = surface.colors.texture if surface.colors.texture is not None else np.ones(g.shape + (3,))
    else:
        area, frame = area_img, "flat"
        background = np.where(flat_rgba[..., 3:] > 0, flat_rgba[..., :3] / 255.0, 1.0)  # white off the surface
    return TextureImages(raster=raster, bounds=bounds, pixel=float(pixel), source=source, flat_rgba=flat_rgba,
                         board_rgba=board_rgba, overlay=over, st_map=st_map, area_map=area, area_frame=frame,
                         area_background=background)
