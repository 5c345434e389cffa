"""Stage 6: scan conversion and texture mapping between surface and plane.

Scan conversion of the flattened mesh into the flat texture image (the
paper's Section VI) and the reverse mapping of a flat texture -- a chessboard
or any image -- back onto the surface (Section V). Image convention: see
:mod:`flatscan.core.texture.raster` (columns along ``s``, rows along ``t``, row 0
at the smallest ``t``, exactly as the capture shows ``(u, v)``).
"""

from flatscan.core.texture.shading import shade_grid, vertex_shading
from flatscan.core.texture.chessboard import chessboard, chessboard_image, overlay, texture_from_image
from flatscan.core.texture.raster import (
    Raster,
    auto_resolution,
    flat_bounds,
    flat_texture,
    pixel_centers,
    raster_size,
    rasterize,
    sample_image,
    flipped_triangles,
    signed_areas,
    st_to_pixel,
    texcoords,
)

__all__ = [
    "Raster",
    "auto_resolution",
    "chessboard",
    "chessboard_image",
    "flat_bounds",
    "flat_texture",
    "overlay",
    "pixel_centers",
    "raster_size",
    "rasterize",
    "sample_image",
    "shade_grid",
    "flipped_triangles",
    "signed_areas",
    "st_to_pixel",
    "texcoords",
    "texture_from_image",
    "vertex_shading",
]
