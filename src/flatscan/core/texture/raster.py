"""Scan conversion of a flattened mesh into a flat image (the paper's Section VI).

After the flattening every vertex has a position ``(s, t)`` in the flat plane
(metres). The flat texture image (the paper's Figs. 3b, 4b) is made by scan
conversion: each mesh triangle is rasterised in the ``(s, t)`` plane and any
per-vertex attribute -- typically the ``(row, col)`` pixel of the vertex in the
capture -- is interpolated barycentrically at the pixel centres it covers
(the paper's Fig. 7 maps ``P^MDS`` back to ``P^R`` this way). The capture's
texture is then sampled at those ``(row, col)`` positions
(:func:`flatscan.core.texture.flat_texture`).

Image convention (used by every function of :mod:`flatscan.core.texture`)
-------------------------------------------------------------------
The image covers ``bounds = (s0, t0, s1, t1)`` with ``size = (h, w)``; pixel
sizes are ``ds = (s1 - s0) / w`` and ``dt = (t1 - t0) / h``. Pixel ``(i, j)``
(row ``i``, column ``j``) has its centre at::

    s = s0 + (j + 0.5) * ds
    t = t0 + (i + 0.5) * dt

so columns grow with ``s`` and rows grow with ``t``: the flat image shows the
``(s, t)`` plane exactly the way the capture shows its ``(u, v)`` grid
(``u = col`` right, ``v = row`` down, row 0 at the top). This is the only
choice consistent with the package's orientation rule -- ``F`` is
counter-clockwise in ``(u, v)`` and a non-mirrored flattening has positive
signed ``(s, t)`` area, with ``s`` roughly along ``u`` and ``t`` along ``v``:
the identity flattening ``(s, t) = pitch * (u, v)`` then reproduces the
capture's picture pixel for pixel. (Drawing ``t`` upwards instead would show
every non-flipped flattening as a vertical mirror image of the capture.)
For a textured OBJ, whose ``vt`` has ``v = 0`` at the *bottom* image row, use
:func:`texcoords`. :func:`st_to_pixel` and :func:`pixel_centers` implement
the convention.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flatscan.core._threads import in_ranges, range_workers
from flatscan.core.geometry import check_faces, check_flat, flipped_triangles, signed_areas, signed_areas_pass
from flatscan.core.metrics._kernels import areas as _areas
from flatscan.core.texture._kernels import scan_rows
from flatscan.core.texture.sampling import flat_texture, sample_image  # re-exported

__all__ = [
    "Raster",
    "auto_resolution",
    "flat_texture",
    "flat_bounds",
    "pixel_centers",
    "rasterize",
    "raster_size",
    "sample_image",
    "flipped_triangles",  # re-exported from flatscan.core.geometry
    "signed_areas",  # re-exported from flatscan.core.geometry
    "st_to_pixel",
    "texcoords",
]

# Barycentric tolerance: pixel centres on an edge (to rounding) are covered.
_EPS = 1e-12
# Triangles below which one thread scan-converts (a pool costs ~1 ms).
_THREAD_MIN = 50_000


@dataclass(frozen=True, eq=False)
class Raster:
    """The result of scan-converting a flattened mesh.

    Attributes
    ----------
    values : ndarray, shape (h, w, k), float64
        Per-vertex attributes interpolated barycentrically at each pixel
        centre; NaN where no triangle covers the pixel.
    coverage : ndarray, shape (h, w), bool
        Pixels whose centre lies in (or on the edge of) some triangle.
    triangle : ndarray, shape (h, w), int64
        Index into ``F`` of the triangle that painted the pixel; ``-1``
        outside. Where triangles overlap, the last one drawn wins (flipped
        triangles are drawn after all others, each pass in index order).
    foldover : ndarray, shape (h, w), bool
        Pixels covered by a flipped triangle (negative signed area in
        ``(s, t)``). Because flipped triangles are drawn last, these are
        exactly the pixels whose ``triangle`` is flipped.
    n_foldovers : int
        Number of flipped triangles in the whole mesh (drawn or not).
    bounds : tuple of float
        ``(s0, t0, s1, t1)`` in metres, the extent of the image.
    """

    values: np.ndarray
    coverage: np.ndarray
    triangle: np.ndarray
    foldover: np.ndarray
    n_foldovers: int
    bounds: tuple[float, float, float, float]

    @property
    def size(self) -> tuple[int, int]:
        """Image size ``(h, w)``."""
        return self.coverage.shape

    @property
    def pixel_size(self) -> tuple[float, float]:
        """``(ds, dt)``: metres per pixel along s (columns) and t (rows)."""
        s0, t0, s1, t1 = self.bounds
        h, w = self.coverage.shape
        return (s1 - s0) / w, (t1 - t0) / h


def _check_bounds_size(bounds, size) -> tuple[tuple[float, float, float, float], tuple[int, int]]:
    try:
        b = tuple(float(x) for x in bounds)
    except (TypeError, ValueError):
        raise ValueError(f"bounds: expected (s0, t0, s1, t1), got {bounds!r}") from None
    if len(b) != 4 or not all(np.isfinite(b)) or not (b[2] > b[0] and b[3] > b[1]):
        raise ValueError(f"bounds: expected finite (s0, t0, s1, t1) with s1 > s0 and t1 > t0, got {bounds!r}")
    try:
        sz = tuple(int(x) for x in size)
        ok = len(sz) == 2 and all(int(x) == x for x in size) and min(sz) >= 1
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"size: expected (height, width) positive integers, got {size!r}")
    return b, sz


def _check_st(ST, name="ST") -> np.ndarray:
    return check_flat(ST, name=name)


def _check_faces(F, n) -> np.ndarray:
    return check_faces(F, n, allow_empty=True)


def st_to_pixel(st: np.ndarray, bounds, size) -> np.ndarray:
    """Map ``(s, t)`` metres to float ``(row, col)`` pixel coordinates.

    Parameters
    ----------
    st : ndarray, shape (..., 2), float64
        Points in the flat plane, metres.
    bounds : (s0, t0, s1, t1)
        Extent of the image, metres.
    size : (h, w)
        Image size in pixels.

    Returns
    -------
    ndarray, shape (..., 2), float64
        ``(row, col)`` with integer values at pixel centres:
        ``col = (s - s0) / ds - 0.5`` and ``row = (t - t0) / dt - 0.5``
        (row 0 at the top = smallest t; see the module docstring).
    """
    (s0, t0, s1, t1), (h, w) = _check_bounds_size(bounds, size)
    st = np.asarray(st, dtype=np.float64)
    if st.shape[-1:] != (2,):
        raise ValueError(f"st: expected shape (..., 2), got {st.shape}")
    ds, dt = (s1 - s0) / w, (t1 - t0) / h
    col = (st[..., 0] - s0) / ds - 0.5
    row = (st[..., 1] - t0) / dt - 0.5
    return np.stack([row, col], axis=-1)


def texcoords(ST: np.ndarray, bounds) -> np.ndarray:
    """OBJ/glTF texture coordinates of flat positions in an image over ``bounds``.

    Texture coordinates put ``(0, 0)`` at the *bottom-left* corner of the
    image and ``(1, 1)`` at the top-right. With this module's convention
    (row 0 = smallest ``t``) that is ``u' = (s - s0) / (s1 - s0)`` and
    ``v' = 1 - (t - t0) / (t1 - t0)``.

    Parameters
    ----------
    ST : ndarray, shape (n, 2), float64
        Flat positions, metres.
    bounds : (s0, t0, s1, t1)
        Extent of the texture image, metres.

    Returns
    -------
    ndarray, shape (n, 2), float64
        ``(u', v')`` in [0, 1] for points inside ``bounds``.
    """
    ST = _check_st(ST)
    (s0, t0, s1, t1), _ = _check_bounds_size(bounds, (1, 1))
    return np.stack([(ST[:, 0] - s0) / (s1 - s0), 1.0 - (ST[:, 1] - t0) / (t1 - t0)], axis=1)


def pixel_centers(bounds, size) -> np.ndarray:
    """``(s, t)`` of every pixel centre of an image.

    Parameters
    ----------
    bounds : (s0, t0, s1, t1)
        Extent of the image, metres.
    size : (h, w)
        Image size in pixels.

    Returns
    -------
    ndarray, shape (h, w, 2), float64
        ``[i, j] = (s0 + (j + 0.5) ds, t0 + (i + 0.5) dt)``.
    """
    (s0, t0, s1, t1), (h, w) = _check_bounds_size(bounds, size)
    ds, dt = (s1 - s0) / w, (t1 - t0) / h
    s = s0 + (np.arange(w) + 0.5) * ds
    t = t0 + (np.arange(h) + 0.5) * dt
    S, T = np.meshgrid(s, t)
    return np.stack([S, T], axis=-1)


def flat_bounds(ST: np.ndarray, pad: float = 0.0, *, pixel: float | None = None) -> tuple[float, float, float, float]:
    """Bounding box of a flattening, padded.

    Parameters
    ----------
    ST : ndarray, shape (n, 2), float64
        Flat positions in metres; non-finite rows are ignored.
    pad : float
        Margin added on every side, metres (>= 0).
    pixel : float, optional, keyword-only
        Pixel size in metres. When given, the box is grown symmetrically so
        that both extents are whole multiples of ``pixel``; then
        :func:`raster_size` gives square pixels of exactly that size.

    Returns
    -------
    (s0, t0, s1, t1) : tuple of float
        Metres.
    """
    ST = _check_st(ST)
    if not (np.isfinite(pad) and pad >= 0):
        raise ValueError(f"pad: expected a non-negative number, got {pad!r}")
    if pixel is not None and not (np.isfinite(pixel) and pixel > 0):
        raise ValueError(f"pixel: expected a positive number, got {pixel!r}")
    good = np.isfinite(ST[:, 0]) & np.isfinite(ST[:, 1])
    if not good.any():
        raise ValueError("ST: no finite point")
    P = ST if good.all() else ST[good]
    lo = np.array([P[:, 0].min(), P[:, 1].min()]) - pad
    hi = np.array([P[:, 0].max(), P[:, 1].max()]) + pad
    if pixel is not None:
        ext = hi - lo
        n = np.maximum(np.ceil(ext / pixel - 1e-9), 1.0)
        grow = (n * pixel - ext) / 2
        lo, hi = lo - grow, hi + grow
    else:
        # A degenerate extent still gives a valid (tiny) image.
        same = hi <= lo
        lo, hi = np.where(same, lo - 0.5e-3, lo), np.where(same, hi + 0.5e-3, hi)
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


def raster_size(bounds, pixel: float) -> tuple[int, int]:
    """Image size ``(h, w)`` for square pixels of about ``pixel`` metres.

    Parameters
    ----------
    bounds : (s0, t0, s1, t1)
        Metres.
    pixel : float
        Pixel size, metres.

    Returns
    -------
    (h, w) : tuple of int
        ``round(extent / pixel)``, at least 1. Exact when ``bounds`` came
        from :func:`flat_bounds` with the same ``pixel``.
    """
    (s0, t0, s1, t1), _ = _check_bounds_size(bounds, (1, 1))
    if not (np.isfinite(pixel) and pixel > 0):
        raise ValueError(f"pixel: expected a positive number, got {pixel!r}")
    h = max(int(round((t1 - t0) / pixel)), 1)
    w = max(int(round((s1 - s0) / pixel)), 1)
    return h, w


def auto_resolution(V: np.ndarray, F: np.ndarray, ST: np.ndarray, *, scale: float = 1.0) -> float:
    """Pixel size of the flat image so one output pixel ~ one input pixel.

    The surface footprint of an input pixel is estimated per triangle as
    ``sqrt(2 * A)`` with ``A`` its 3D area: a grid-mesh triangle is half of a
    2x2 pixel cell, so this is the side of the (square-equivalent) cell.
    The median over triangles is taken, then converted to ``(s, t)`` units by
    the global scale of the flattening, ``sqrt(sum A_st / sum A_3d)`` (1 for a
    metric flattening such as classical scaling; it makes the function work
    for parameterisations of another scale, e.g. a unit disk).

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        Vertex positions, x/y/z metres.
    F : ndarray, shape (m, 3), int64
        Triangles.
    ST : ndarray, shape (n, 2), float64
        Flat positions, metres.
    scale : float, keyword-only
        Multiplier of the result: 2.0 gives pixels twice as large (an image
        half as wide).

    Returns
    -------
    float
        Pixel size in ``(s, t)`` metres.
    """
    V = np.asarray(V, dtype=np.float64)
    if V.ndim != 2 or V.shape[1] != 3:
        raise ValueError(f"V: expected shape (n, 3), got {V.shape}")
    ST = _check_st(ST)
    if len(ST) != len(V):
        raise ValueError(f"ST: expected {len(V)} rows (one per vertex), got {len(ST)}")
    F = _check_faces(F, len(V))
    if not (np.isfinite(scale) and scale > 0):
        raise ValueError(f"scale: expected a positive number, got {scale!r}")
    return resolution_from_areas(*surface_and_flat_areas(V, F, ST), scale=scale)


def surface_and_flat_areas(V: np.ndarray, F: np.ndarray, ST: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """3D and unsigned ``(s, t)`` area of every triangle (one compiled pass; NaN stays NaN), both (m,)."""
    A3, A2 = np.empty(len(F)), np.empty(len(F))
    _areas(np.ascontiguousarray(V), np.ascontiguousarray(ST), np.ascontiguousarray(F), A3, A2)
    np.abs(A2, out=A2)
    return A3, A2


def resolution_from_areas(A3: np.ndarray, A2: np.ndarray, *, scale: float = 1.0) -> float:
    """:func:`auto_resolution` from the areas :func:`surface_and_flat_areas` gives (no checks)."""
    good = np.isfinite(A3) & np.isfinite(A2) & (A3 > 0)
    if not good.any():
        raise ValueError("F: no triangle with a positive, finite surface area")
    foot = np.median(np.sqrt(2.0 * A3[good]))
    ratio = np.sqrt(A2[good].sum() / A3[good].sum())
    if not ratio > 0:
        raise ValueError("ST: the flattening has zero total area")
    return float(scale * foot * ratio)


def rasterize(ST: np.ndarray, F: np.ndarray, attrs: np.ndarray, *, bounds, size) -> Raster:
    """Scan-convert a flattened mesh (the paper's Section VI).

    Every triangle of ``F`` is rasterised in the ``(s, t)`` plane; a pixel is
    covered when its centre lies inside the triangle or on its edge (edges
    shared by two triangles go to the one drawn last, so there are no gaps).
    ``attrs`` is interpolated with barycentric weights, so an attribute that
    is an affine function of ``(s, t)`` is reproduced exactly (to rounding).

    Triangles with negative signed area (beyond rounding, see :func:`flipped_triangles`) in ``(s, t)`` are *flipped*
    (the grid mesh's ``F`` is counter-clockwise in ``(u, v)``, so a faithful
    flattening has positive areas). Flipped triangles are drawn after all
    the others, so foldovers are visible on top rather than averaged away.
    Zero-area triangles cover nothing and are not counted as flipped.

    Parameters
    ----------
    ST : ndarray, shape (n, 2), float64
        Flat positions ``(s, t)`` of the vertices, metres.
    F : ndarray, shape (m, 3), int64
        Triangles, counter-clockwise in ``(u, v)``.
    attrs : ndarray, shape (n, k), float64
        Per-vertex attributes, e.g. the ``(row, col)`` pixel of each vertex
        in the capture.
    bounds : (s0, t0, s1, t1), keyword-only
        Extent of the image, metres (see :func:`flat_bounds`).
    size : (h, w), keyword-only
        Image size in pixels (see :func:`raster_size`).

    Returns
    -------
    Raster
        Image convention: columns grow with ``s``, rows with ``t`` (row 0
        at the top is the smallest ``t``, as ``v = row`` in the capture);
        pixel ``(i, j)`` has its centre at
        ``(s0 + (j + 0.5) ds, t0 + (i + 0.5) dt)``.

    Raises
    ------
    ValueError
        On shapes that disagree, bad ``bounds``/``size`` or indices out of
        range.
    """
    ST = _check_st(ST)
    F = _check_faces(F, len(ST))
    attrs = np.asarray(attrs, dtype=np.float64)
    if attrs.ndim == 1:
        attrs = attrs[:, None]
    if attrs.ndim != 2 or attrs.shape[0] != len(ST):
        raise ValueError(f"attrs: expected shape ({len(ST)}, k), got {attrs.shape}")
    b, (h, w) = _check_bounds_size(bounds, size)
    rc = st_to_pixel(ST, b, (h, w))
    XY = np.ascontiguousarray(rc[:, ::-1])  # (x, y) = (col, row)
    area = signed_areas_pass(np.ascontiguousarray(ST), np.ascontiguousarray(F))
    with np.errstate(invalid="ignore"):
        flipped = flipped_triangles(area)
    values = np.full((h, w, attrs.shape[1]), np.nan)
    owner = np.full((h, w), -1, np.int64)
    args = (XY, np.ascontiguousarray(F), np.ascontiguousarray(attrs), flipped, _EPS, values, owner)
    # bands of rows on threads: each pixel sees the same triangles in the same order
    in_ranges(scan_rows, h, *args, workers=range_workers(len(F), _THREAD_MIN) if h > 1 else 1)
    coverage = owner >= 0
    foldover = np.zeros((h, w), bool)
    foldover[coverage] = flipped[owner[coverage]]
    return Raster(
        values=values,
        coverage=coverage,
        triangle=owner,
        foldover=foldover,
        n_foldovers=int(flipped.sum()),
        bounds=b,
    )
