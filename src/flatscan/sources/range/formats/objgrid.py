"""A grid mesh saved as Wavefront OBJ, read back onto its pixel grid.

Some tools save a back-projected depth image as an OBJ mesh, one vertex per
valid pixel, with texture coordinates ``vt`` that are the pixel positions
scaled to [0, 1] (the RealSense face in ``../shared/scans``: 18,722 vertices
whose ``vt`` are exact multiples of 1/256). The (u, v) grid is recovered from
``vt``: the grid pitch is the smallest step between distinct ``vt`` values,
``col = round(vt_u N)`` and ``row = round((1 - vt_v) N)`` (OBJ's ``vt`` origin
is at the bottom left; image row 0 is at the top). The grid is cropped to the
occupied pixels. The OBJ's own faces are not used: the grid is triangulated
again like every range image.

Colour: when the sidecar names ``texture:``, the image is the one the ``vt``
index (any size; sampled bilinearly at ``(vt_u W_t - 0.5, (1 - vt_v) H_t - 0.5)``,
pixel centres on integers), so it need not be the grid's size.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flatscan.core import sample_image
from flatscan.formats.images import read_color
from flatscan.formats.objread import read_obj_tables
from flatscan.sources.range.formats.rangedata import RangeData

__all__ = ["read_obj_grid", "parse_obj", "vt_grid", "check_obj_grid"]

_NEEDS_SCALE = ("OBJ coordinates have no units; give `depth_scale:` in the sidecar "
                "(file units to metres, e.g. 0.001 for mm)")


def parse_obj(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices, texture coordinates and each vertex's ``vt`` index of an OBJ.

    The file is parsed by the mesh reader's OBJ parser
    (:func:`flatscan.formats.objread.read_obj_tables`).

    Returns
    -------
    V : ndarray, shape (n, 3), float64
    VT : ndarray, shape (k, 2), float64
    vertex_vt : ndarray, shape (n,), int64
        The ``vt`` index faces pair with each vertex (from ``f v/vt``), or
        the vertex's own index when the file has as many ``vt`` as ``v`` and
        the faces pair every ``v`` with the ``vt`` of the same number (then
        vertices outside faces get theirs too); -1 where a vertex has none.
    """
    V, F, _, UV, F_uv, _, _, _, _ = read_obj_tables(path)
    n = len(V)
    VT = np.zeros((0, 2)) if UV is None else UV
    vertex_vt = np.full(n, -1, np.int64)
    if F_uv is not None:
        vi, ti = F.ravel(), F_uv.ravel()
        vertex_vt[vi] = ti
        if (vertex_vt[vi] != ti).any():
            raise ValueError(f"{path}: a vertex has several texture coordinates; not a grid mesh")
        if len(VT) == n and (vi == ti).all():
            vertex_vt = np.arange(n)
    return V, VT, vertex_vt


def vt_grid(vt: np.ndarray, *, tol: float = 0.05) -> tuple[np.ndarray, np.ndarray, int]:
    """(row, col) grid positions of texture coordinates on a regular pitch.

    Parameters
    ----------
    vt : ndarray, shape (n, 2), float64
        ``(u, v)`` texture coordinates in [0, 1], v up.
    tol : float, keyword-only
        Largest allowed distance from a grid position, in grid pitches.

    Returns
    -------
    rows, cols : ndarray, shape (n,), int64
        ``row = round((1 - v) N)``, ``col = round(u N)``.
    N : int
        Grid pixels per unit of ``vt``.

    Raises
    ------
    ValueError
        If the coordinates do not lie on one regular grid.
    """
    steps = []
    for k in (0, 1):
        d = np.diff(np.unique(vt[:, k]))
        d = d[d > 1e-9]
        if len(d):
            steps.append(d.min())
    if not steps:
        raise ValueError("vt: all texture coordinates are equal; no pixel grid")
    N = int(round(1.0 / min(steps)))
    g = np.stack([(1.0 - vt[:, 1]) * N, vt[:, 0] * N], axis=-1)
    err = float(np.abs(g - np.rint(g)).max())
    if err > tol:
        raise ValueError(f"vt: texture coordinates are not on a regular grid (off by {err:.3g} of a "
                         f"pitch of 1/{N})")
    gi = np.rint(g).astype(np.int64)
    return gi[:, 0], gi[:, 1], N


def read_obj_grid(path: Path, sidecar=None) -> RangeData:
    """Range reader for ``.obj``: a grid mesh back onto its (row, col) grid.

    OBJ has no units: ``depth_scale`` (file units to metres) is required.

    Returns
    -------
    RangeData
        ``points`` (H, W, 3) float64 cropped to the occupied grid, NaN where
        no vertex; ``color`` sampled from the sidecar's ``texture:`` at the
        vertices' ``vt`` when given (``meta["texture_read"]``).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: file not found")
    check_obj_grid(path, sidecar, None)
    V, VT, vvt = parse_obj(path)
    if len(V) == 0:
        raise ValueError(f"{path}: no vertices")
    if (vvt < 0).any() or len(VT) == 0:
        raise ValueError(f"{path}: {int((vvt < 0).sum())} of {len(V)} vertices have no texture coordinate "
                         "(vt); the pixel grid is recovered from vt")
    uv = VT[vvt]
    try:
        rows, cols, N = vt_grid(uv)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    r0, c0 = int(rows.min()), int(cols.min())
    H, W = int(rows.max()) - r0 + 1, int(cols.max()) - c0 + 1
    rr, cc = rows - r0, cols - c0
    flat = rr * W + cc
    if len(np.unique(flat)) != len(flat):
        raise ValueError(f"{path}: several vertices share a grid pixel; not a grid mesh")
    pts = np.full((H, W, 3), np.nan)
    pts[rr, cc] = V * sidecar.depth_scale
    meta = {"range_kind": "obj_grid", "vt_pixels_per_unit": N, "grid_offset": [r0, c0],
            "vertices": int(len(V))}
    color = None
    if sidecar.texture is not None:
        img = read_color(sidecar.texture, max_pixels=sidecar.max_pixels)
        Ht, Wt = img.shape[:2]
        rc = np.stack([(1.0 - uv[:, 1]) * Ht - 0.5, uv[:, 0] * Wt - 0.5], axis=-1)
        color = np.full((H, W, 3), 0.5, np.float32)
        vals = sample_image(img, rc)
        ok = np.isfinite(vals).all(axis=-1)
        color[rr[ok], cc[ok]] = vals[ok].astype(np.float32)
        meta["texture_read"] = True
    return RangeData(points=pts, color=color, meta=meta)


def check_obj_grid(path: Path, sidecar, max_pixels: int | None) -> tuple[None, str]:
    """Header check of a grid OBJ (it has no header): ``depth_scale`` must be given."""
    if sidecar is None or sidecar.depth_scale is None:
        raise ValueError(f"{path}: {_NEEDS_SCALE}")
    return None, "points"
