"""PCL organized point clouds (``.pcd``) through ``pypcd4``.

An *organized* PCD keeps the sensor's pixel grid: ``WIDTH`` x ``HEIGHT``
points stored row by row (row 0 at the top), NaN x/y/z where the sensor had
no data. That grid is the range image's (u, v) grid. Colour comes from an
``rgb`` / ``rgba`` field, PCL's packed ``0xAARRGGBB`` in a uint32 (or the
same bits stored as a float32).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flatscan.formats.headers import check_size
from flatscan.formats.headers import excerpt
from flatscan.sources.range.formats.rangedata import RangeData

__all__ = ["read_organized_pcd", "unpack_rgb", "check_organized_pcd"]


def unpack_rgb(packed: np.ndarray) -> np.ndarray:
    """PCL packed colour to RGB.

    Parameters
    ----------
    packed : ndarray, shape (...), uint32 or float32
        ``0xAARRGGBB`` (a float32 is reinterpreted bit for bit, as PCL does
        for its ``rgb`` field).

    Returns
    -------
    ndarray, shape (..., 3), float32
        RGB in [0, 1].
    """
    packed = np.asarray(packed)
    if packed.dtype == np.float32:
        packed = packed.view(np.uint32)
    elif packed.dtype.kind == "f":
        packed = packed.astype(np.float32).view(np.uint32)
    packed = packed.astype(np.uint32)
    rgb = np.stack([(packed >> 16) & 255, (packed >> 8) & 255, packed & 255], axis=-1)
    return rgb.astype(np.float32) / np.float32(255.0)


def read_organized_pcd(path: Path, sidecar=None) -> RangeData:
    """Range reader for ``.pcd``: an organized PCL point cloud.

    Returns
    -------
    RangeData
        ``points`` (HEIGHT, WIDTH, 3) float64, x/y/z in the file's units
        times ``depth_scale`` (default 1: PCL clouds are in metres), NaN
        where invalid; ``color`` (HEIGHT, WIDTH, 3) float32 from an
        ``rgb``/``rgba`` field when the cloud has one.

    Raises
    ------
    ValueError
        Unreadable file, missing x/y/z, or an unorganized cloud (HEIGHT 1).
    """
    from pypcd4 import PointCloud

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: file not found")
    check_organized_pcd(path, sidecar, None if sidecar is None else sidecar.max_pixels)
    try:
        pc = PointCloud.from_path(path)
    except Exception as exc:  # pypcd4 raises assorted errors on a bad header or payload
        raise ValueError(f"{path}: not a readable PCD file ({type(exc).__name__}: {excerpt(exc)})") from None
    md = pc.metadata
    W, H = int(md.width), int(md.height)
    fields = list(md.fields)
    missing = [k for k in ("x", "y", "z") if k not in fields]
    if missing:
        raise ValueError(f"{path}: PCD needs fields x, y, z (missing {', '.join(missing)}; "
                         f"the file has {', '.join(fields)})")
    if H <= 1:
        raise ValueError(f"{path}: unorganized point cloud (WIDTH {W}, HEIGHT {H}); flatscan needs an "
                         "organized cloud that keeps the sensor's WIDTH x HEIGHT pixel grid")
    data = pc.pc_data
    if len(data) != W * H:
        raise ValueError(f"{path}: {len(data)} points but WIDTH x HEIGHT = {W} x {H}")
    for k in ("x", "y", "z"):
        if data.dtype[k].shape:
            raise ValueError(f"{path}: field {k} has COUNT {data.dtype[k].shape[0]}, expected 1")
    scale = 1.0 if sidecar is None or sidecar.depth_scale is None else sidecar.depth_scale
    pts = np.stack([np.asarray(data[k], dtype=np.float64) for k in ("x", "y", "z")], axis=-1)
    pts = pts.reshape(H, W, 3) * scale
    color = None
    cfield = next((k for k in ("rgba", "rgb") if k in fields), None)
    if cfield is not None:
        color = unpack_rgb(np.asarray(data[cfield])).reshape(H, W, 3)
    meta = {"range_kind": "pcd_organized", "pcd_fields": fields, "pcd_encoding": str(md.data.value),
            "viewpoint": [float(x) for x in md.viewpoint], "color_field": cfield}
    return RangeData(points=pts, color=color, meta=meta)


def check_organized_pcd(path: Path, sidecar, max_pixels: int | None) -> tuple[tuple[int, int] | None, str]:
    """Header check (the lines up to ``DATA``): ``((HEIGHT, WIDTH), "points")``.

    Raises
    ------
    ValueError
        No PCD header, or WIDTH x HEIGHT above ``max_pixels``.
    """
    path = Path(path)
    with open(path, "rb") as fh:
        head = fh.read(1 << 14).decode("ascii", "replace")
    fields = {}
    for line in head.splitlines():
        parts = line.split()
        if parts and parts[0] in ("WIDTH", "HEIGHT") and len(parts) > 1:
            fields[parts[0]] = parts[1]
        if parts and parts[0] == "DATA":
            break
    try:
        W, H = int(fields["WIDTH"]), int(fields["HEIGHT"])
    except (KeyError, ValueError):
        raise ValueError(f"{path}: not a readable PCD file (no WIDTH and HEIGHT in its header)") from None
    check_size(path, H, W, max_pixels)
    return (H, W), "points"
