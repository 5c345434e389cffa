"""Stanford/Cyberware range-grid PLY: a laser range image on its (u, v) grid.

The Stanford 3D Scanning Repository's raw scans (``bun000.ply`` ...) are
range images of a Cyberware 3030MS laser triangulation scanner -- the paper's
own setting (Section VI: "a textured range image on a rectangular grid that
is considered as a parameterization plane"). The file holds::

    obj_info num_cols 512
    obj_info num_rows 400
    element vertex 40256              # float x, y, z in metres
    element range_grid 204800         # num_rows * num_cols, row-major
    property list uchar int vertex_indices   # "0" no sample, "1 <vertex>"

Row order: the file's grid row 0 is the *bottom* of the scan (in
``bun000.ply`` the first rows hold the bunny's base, y ~ 0.04 m, the last
ones its ears, y ~ 0.19 m, with y up). The reader flips the rows so that
row 0 is the top, as in an image seen from the scanner; columns follow +x.
With the scanner on the +z side (the surface normals of the outward side
point to +z), the grid is then not mirrored: like a pinhole capture, the
(u, v) cross product ``dP/du x dP/dv`` points away from the scanner.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flatscan.formats.headers import check_size
from flatscan.formats.ply import load_ply
from flatscan.formats.plygrid import read_ascii_range_grid
from flatscan.sources.range.formats.rangedata import RangeData

__all__ = ["read_range_grid_ply", "range_grid_points", "check_range_grid_ply"]


def _obj_info(ply) -> dict[str, str]:
    return _obj_info_lines(ply.obj_info)


def _obj_info_lines(lines) -> dict[str, str]:
    info = {}
    for line in lines:
        parts = str(line).split(None, 1)
        if parts:
            info[parts[0]] = parts[1].strip() if len(parts) > 1 else ""
    return info


def range_grid_points(xyz: np.ndarray, lists, rows: int, cols: int) -> tuple[np.ndarray, np.ndarray]:
    """Place vertices on the range grid.

    Parameters
    ----------
    xyz : ndarray, shape (n, 3), float
        Vertex positions.
    lists : sequence of int arrays, length ``rows * cols``
        The ``range_grid`` entries in file order (row-major, file row 0
        first): empty for no sample, one vertex index otherwise.
    rows, cols : int
        ``num_rows`` and ``num_cols`` of the file.

    Returns
    -------
    points : ndarray, shape (rows, cols, 3), float64
        x/y/z on the (row, col) grid with row 0 at the top (file rows
        flipped); NaN where there is no sample.
    index : ndarray, shape (rows, cols), int64
        Vertex index of each pixel, -1 where there is no sample.
    """
    lens = np.fromiter((len(e) for e in lists), dtype=np.int64, count=len(lists))
    if len(lens) != rows * cols:
        raise ValueError(f"range_grid: expected num_rows x num_cols = {rows} x {cols} = {rows * cols} "
                         f"entries, got {len(lens)}")
    if lens.max(initial=0) > 1:
        raise ValueError(f"range_grid: entries hold at most one vertex index, got one with {lens.max()}")
    index = np.full(rows * cols, -1, np.int64)
    one = lens == 1
    if one.any():
        index[one] = np.concatenate([np.asarray(e, dtype=np.int64) for e, k in zip(lists, one) if k])
    return _place(xyz, index, rows, cols)


def _place(xyz: np.ndarray, index: np.ndarray, rows: int, cols: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`range_grid_points` from the cells' vertex ids in file order (``index``, -1: no sample)."""
    if len(index) != rows * cols:
        raise ValueError(f"range_grid: expected num_rows x num_cols = {rows} x {cols} = {rows * cols} "
                         f"entries, got {len(index)}")
    n = len(xyz)
    one = index >= 0
    if (one.any() and index[one].max() >= n) or (index < -1).any():
        raise ValueError(f"range_grid: vertex index out of range (the file has {n} vertices)")
    index = index.reshape(rows, cols)[::-1].copy()
    points = np.full((rows, cols, 3), np.nan)
    ok = index >= 0
    points[ok] = np.asarray(xyz, dtype=np.float64)[index[ok]]
    return points, index


def read_range_grid_ply(path: Path, sidecar=None) -> RangeData:
    """Range reader for ``.ply``: a Cyberware/Stanford ``range_grid`` PLY.

    Points are in the file's units times ``depth_scale`` (default 1: the
    Stanford scans are in metres). No camera is needed: the file holds the
    3D points of its grid.

    Returns
    -------
    RangeData
        ``points`` (num_rows, num_cols, 3) float64 on the (row, col) grid,
        row 0 at the top; ``meta`` has the obj_info facts and the counts.

    Raises
    ------
    ValueError
        Not a PLY, no ``range_grid`` element, or inconsistent sizes.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: file not found")
    check_range_grid_ply(path, sidecar, None if sidecar is None else sidecar.max_pixels)
    fast = read_ascii_range_grid(path)  # the ASCII Cyberware layout, ~30x faster than plyfile; else None
    if fast is not None:
        xyz, cells, lines = fast
        info = _obj_info_lines(lines)
        rows, cols = _grid_shape(path, info)
        try:
            points, index = _place(xyz, cells, rows, cols)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
    else:
        xyz, points, index, info, rows, cols = _read_plyfile(path)
    scale = 1.0 if sidecar is None or sidecar.depth_scale is None else sidecar.depth_scale
    meta = {"range_kind": "ply_range_grid", "num_rows": rows, "num_cols": cols,
            "vertices": int(len(xyz)), "samples": int((index >= 0).sum()),
            "row_order": "flipped (file row 0 is the bottom of the scan)",
            "obj_info": {k: info[k] for k in info if not k.startswith("echo_")}}
    return RangeData(points=points * scale, meta=meta)


def _grid_shape(path, info) -> tuple[int, int]:
    try:
        return int(info["num_rows"]), int(info["num_cols"])
    except (KeyError, ValueError):
        raise ValueError(f"{path}: range-grid PLY needs `obj_info num_rows` and `obj_info num_cols`") from None


def _read_plyfile(path):
    """Any range-grid PLY through plyfile: ``(xyz, points, index, obj_info, rows, cols)``."""
    ply = load_ply(path)
    names = [e.name for e in ply.elements]
    if "range_grid" not in names:
        raise ValueError(f"{path}: not a range-grid PLY (elements {', '.join(names)}; flatscan reads "
                         "range images: a PLY needs `element range_grid` and num_rows/num_cols)")
    if "vertex" not in names:
        raise ValueError(f"{path}: range-grid PLY without `element vertex`")
    info = _obj_info(ply)
    rows, cols = _grid_shape(path, info)
    v = ply["vertex"]
    try:
        xyz = np.stack([np.asarray(v[k], dtype=np.float64) for k in ("x", "y", "z")], axis=-1)
    except (KeyError, ValueError):
        raise ValueError(f"{path}: vertices need x, y, z properties") from None
    grid = ply["range_grid"]
    prop = grid.properties[0].name if grid.properties else None
    if prop is None:
        raise ValueError(f"{path}: element range_grid has no property")
    try:
        points, index = range_grid_points(xyz, grid[prop], rows, cols)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    return xyz, points, index, info, rows, cols


def check_range_grid_ply(path: Path, sidecar, max_pixels: int | None) -> tuple[tuple[int, int] | None, str]:
    """Header check (the text up to ``end_header``): ``((num_rows, num_cols), "points")``.

    Raises
    ------
    ValueError
        Not a PLY, a header that does not end, or a grid above ``max_pixels``.
    """
    path = Path(path)
    with open(path, "rb") as fh:
        head = fh.read(1 << 16)
    if not head.startswith(b"ply"):
        raise ValueError(f"{path}: not a readable PLY file (it does not start with 'ply')")
    end = head.find(b"end_header")
    if end < 0:
        raise ValueError(f"{path}: not a readable PLY file (no end_header in the first 64 KiB)")
    info = {}
    for line in head[:end].decode("ascii", "replace").splitlines():
        parts = line.split()
        if len(parts) >= 3 and parts[0] == "obj_info" and parts[1] in ("num_rows", "num_cols"):
            info[parts[1]] = parts[2]
    try:
        shape = (int(info["num_rows"]), int(info["num_cols"]))
    except (KeyError, ValueError):
        return None, "points"  # the reader says what is missing
    check_size(path, shape[0], shape[1], max_pixels)
    return shape, "points"
