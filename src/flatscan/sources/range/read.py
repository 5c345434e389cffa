"""Read a scan folder (sidecar + files) into a :class:`~flatscan.sources.range.Capture`."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from flatscan.sources.range.capture import Capture
from flatscan.formats.images import read_color
from flatscan.sources.range.range import read_range
from flatscan.sources.range.sidecar import Orthographic, Pinhole, Sidecar, read_sidecar
from flatscan.core.mesh.triangulate import grid_footprint

__all__ = ["read_capture", "capture_from_sidecar", "backproject", "CAPTURE_HOOKS", "TEXTURE_HOOK_KEYS"]


# Extra steps run on the capture after reading, in order: ``hook(capture, sidecar) -> Capture``.
CAPTURE_HOOKS: list[Callable] = []

# Sidecar keys whose hook reads ``texture:`` itself (any size): the same-grid check is skipped.
TEXTURE_HOOK_KEYS: set[str] = set()


def backproject(depth: np.ndarray, camera: Pinhole | Orthographic, *, origin=(0, 0),
                depth_is: str = "z") -> tuple[np.ndarray, np.ndarray]:
    """Back-project a depth image to 3D.

    Parameters
    ----------
    depth : ndarray, shape (H, W), float64
        Metres; NaN where invalid.
    camera : Pinhole or Orthographic
        Pinhole: ``x = (col - cx) z / fx``, ``y = (row - cy) z / fy``; cx, cy
        refer to the full frame, so ``origin = (row0, col0)`` of a crop shifts
        the pixel grid. Orthographic: ``x = col dx``, ``y = row dy``.
    depth_is : {"z", "ray"}
        Whether ``depth`` is the z coordinate or the distance along the ray
        (pinhole only).

    Returns
    -------
    points : ndarray, shape (H, W, 3), float64
        x/y/z in metres.
    footprint : ndarray, shape (H, W), float64
        Surface size of a pixel in metres (``z / sqrt(fx fy)`` or
        ``sqrt(dx dy)``).
    """
    H, W = depth.shape
    rows, cols = np.mgrid[0:H, 0:W].astype(np.float64)
    rows += origin[0]
    cols += origin[1]
    if isinstance(camera, Pinhole):
        a = (cols - camera.cx) / camera.fx
        b = (rows - camera.cy) / camera.fy
        z = depth / np.sqrt(1.0 + a * a + b * b) if depth_is == "ray" else depth
        pts = np.stack([a * z, b * z, z], axis=-1)
        fp = z / np.sqrt(camera.fx * camera.fy)
    elif isinstance(camera, Orthographic):
        pts = np.stack([cols * camera.dx, rows * camera.dy, depth], axis=-1)
        fp = np.full((H, W), np.sqrt(camera.dx * camera.dy))
        fp[~np.isfinite(depth)] = np.nan
    else:
        raise TypeError(f"camera: expected Pinhole or Orthographic, got {type(camera).__name__}")
    return pts, fp


def _crop(a, roi):
    return a if roi is None else a[roi.row0:roi.row1, roi.col0:roi.col1]


def capture_from_sidecar(sc: Sidecar) -> Capture:
    """Read the files a validated sidecar names into a :class:`Capture`.

    Raises
    ------
    ValueError
        A file is missing, corrupt, of the wrong kind or size, the ROI lies
        outside the grid, or no pixel is valid; the message names the file.
    """
    data = read_range(sc.range, sc)
    H, W = data.shape
    if sc.roi is not None and (sc.roi.row1 > H or sc.roi.col1 > W):
        raise ValueError(
            f"{sc.path}: roi rows {sc.roi.row0}:{sc.roi.row1}, cols {sc.roi.col0}:{sc.roi.col1} "
            f"lies outside the {H}x{W} range grid of {sc.range.name}")
    origin = (sc.roi.row0, sc.roi.col0) if sc.roi is not None else (0, 0)
    meta = {"scan_dir": str(sc.path.parent), "sidecar": str(sc.path), "range": str(sc.range),
            "texture": str(sc.texture) if sc.texture else None, "grid_shape": [H, W],
            "roi_origin": list(origin), **data.meta}

    if data.points is not None:
        pts = _crop(data.points, sc.roi)
        depth = pts[..., 2]
        fp = None
    else:
        if sc.camera is None:
            raise ValueError(
                f"{sc.path}: `camera:` is needed to back-project the depth image {sc.range.name} "
                "(pinhole {fx, fy, cx, cy} or {pixel_pitch: [dx, dy]})")
        depth = _crop(data.depth, sc.roi)
        pts = fp = None

    with np.errstate(invalid="ignore"):
        mask = np.isfinite(depth)
        if data.points is not None:
            mask &= np.isfinite(pts).all(axis=-1)
        if sc.invalid.zero:
            mask &= depth != 0
        if sc.invalid.min_depth is not None:
            mask &= depth >= sc.invalid.min_depth
        if sc.invalid.max_depth is not None:
            mask &= depth <= sc.invalid.max_depth
    if not mask.any():
        rules = ["non-finite"] + (["zero"] if sc.invalid.zero else [])
        if sc.invalid.min_depth is not None:
            rules.append(f"min_depth={sc.invalid.min_depth:g}")
        if sc.invalid.max_depth is not None:
            rules.append(f"max_depth={sc.invalid.max_depth:g}")
        raise ValueError(f"{sc.range}: no valid pixels after the invalid rules ({', '.join(rules)})")

    if pts is None:
        d = np.where(mask, depth, np.nan)
        pts, fp = backproject(d, sc.camera, origin=origin, depth_is=sc.depth_is)
        meta["camera"] = {k: getattr(sc.camera, k) for k in sc.camera.__dataclass_fields__}
    pts = np.where(mask[..., None], pts, np.nan)
    if fp is None:
        fp = grid_footprint(pts, mask)
    fp = np.where(mask, fp, np.nan)

    # A hook or the range reader itself may read the texture (a separate colour
    # camera's image, an OBJ's vt-indexed image): then it need not match the grid.
    texture_elsewhere = bool(TEXTURE_HOOK_KEYS & set(sc.extra)) or bool(data.meta.get("texture_read"))
    if sc.texture is not None and not texture_elsewhere:
        tex = read_color(sc.texture)
        if tex.shape[:2] != (H, W):
            raise ValueError(
                f"{sc.texture}: texture is {tex.shape[1]}x{tex.shape[0]} (width x height) but the range grid "
                f"{sc.range.name} is {W}x{H}; they must be registered on the same grid")
        tex = _crop(tex, sc.roi)
    elif data.color is not None:
        tex = _crop(data.color, sc.roi)
    else:  # no colour: a shaded rendering shows the surface in the flat texture and overlay
        from flatscan.core.texture.shading import shade_grid

        tex = shade_grid(pts, mask)
        meta["texture_kind"] = "shading"
    cap = Capture(name=sc.name, points=pts, mask=mask, texture=np.ascontiguousarray(tex, np.float32),
                  footprint=fp, meta=meta)
    for hook in CAPTURE_HOOKS:
        cap = hook(cap, sc)
    return cap


def read_capture(scan: str | Path) -> Capture:
    """Read a scan folder described by its ``scan.yaml`` sidecar.

    Parameters
    ----------
    scan : str or Path
        Folder holding ``scan.yaml`` (or the sidecar file itself).

    Returns
    -------
    Capture
        Points in metres on the (row, col) grid (cropped to ``roi``), the
        validity mask, the RGB texture on the same grid, and metadata.

    Raises
    ------
    FileNotFoundError, ValueError
        With the file and the problem in the message.
    """
    return capture_from_sidecar(read_sidecar(scan))
