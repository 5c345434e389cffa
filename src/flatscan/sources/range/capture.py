"""A scan folder read into a :class:`Capture`: its range grid, mask and texture, in metres.

sidecar (:mod:`~flatscan.sources.range.sidecar`) -> the range file (its format
from :data:`~flatscan.sources.range.formats.RANGE_READERS`) -> the ROI crop -> the
validity mask (:func:`valid_mask`) -> back-projection
(:func:`~flatscan.sources.range.camera.backproject`) -> the texture on the same
grid -> the steps of :data:`~flatscan.sources.range.capture_steps.CAPTURE_STEPS`.
The front end then makes it a surface (:mod:`~flatscan.sources.range.surface`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flatscan.core import grid_footprint
from flatscan.formats.images import read_color
from flatscan.sources.range.camera import Pinhole, backproject
from flatscan.sources.range.capture_steps import CAPTURE_STEPS
from flatscan.sources.range.formats import range_format, read_range_file
from flatscan.sources.range.sidecar import Sidecar, read_sidecar

__all__ = ["Capture", "read_capture", "capture_from_sidecar", "valid_mask", "ABSURD_DEPTH_M"]


@dataclass(frozen=True, eq=False)
class Capture:
    """A textured range image on a regular (u, v) grid.

    Attributes
    ----------
    name : str
        Scan name (the scan folder's name unless the sidecar says otherwise).
    points : ndarray, shape (H, W, 3), float64
        x/y/z in metres for each ``(row, col)`` pixel, NaN where invalid.
    mask : ndarray, shape (H, W), bool
        Valid pixels (all invalid rules applied).
    texture : ndarray, shape (H, W, 3), float32
        RGB colour in [0, 1] registered to the range grid; mid-grey when the
        scan has no texture.
    footprint : ndarray, shape (H, W), float64
        Surface size of one pixel in metres (``z / f`` for a pinhole camera,
        the pitch for an orthographic grid, estimated for point grids), NaN
        where invalid.
    meta : dict
        Provenance: source files, range kind, camera, units, ROI offset
        ``(row0, col0)`` of the crop in the original frame, and any other
        facts a reader learned.
    texture_mask : ndarray, shape (H, W), bool, optional
        Pixels whose colour is known (False where a separate colour camera
        could not see the point). ``None`` means all valid pixels.
    """

    name: str
    points: np.ndarray
    mask: np.ndarray
    texture: np.ndarray
    footprint: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)
    texture_mask: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape ``(H, W)``."""
        return self.mask.shape

    @property
    def depth(self) -> np.ndarray:
        """z in metres, shape (H, W), NaN where invalid."""
        return np.where(self.mask, self.points[..., 2], np.nan)

    @property
    def source(self) -> Path | None:
        s = self.meta.get("scan_dir")
        return Path(s) if s else None


# No range sensor measures beyond this (metres): larger values are a wrong depth_scale or garbage.
ABSURD_DEPTH_M = 1e4


def _crop(a, roi):
    return a if roi is None else a[roi.row0:roi.row1, roi.col0:roi.col1]


def valid_mask(depth: np.ndarray, sc: Sidecar, *, points: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
    """The validity mask of a depth grid under the sidecar's ``invalid:`` rules.

    Parameters
    ----------
    depth : ndarray, shape (H, W), float64
        Metres (z of a point grid when ``points`` is given).
    sc : Sidecar
    points : ndarray, shape (H, W, 3), float64, optional
        A point grid: every coordinate must be finite.

    Returns
    -------
    mask : ndarray, shape (H, W), bool
    counts : dict
        Pixels dropped by each rule (``non_finite``, ``zero``, ``below_min_depth``,
        ``above_max_depth``), for ``metrics.json``.

    Raises
    ------
    ValueError
        Depths no camera measures, not dropped by an explicit rule: negative
        depth of a pinhole camera (set ``invalid: {min_depth: ...}``), or
        magnitudes above :data:`ABSURD_DEPTH_M` (set ``max_depth``); or no
        valid pixel left. The message names the file and gives the count.
    """
    inv = sc.invalid
    finite = np.isfinite(depth) if points is None else np.isfinite(points).all(axis=-1)
    d = np.where(finite, depth, 0.0)
    mask = finite.copy()
    counts = {"non_finite": int((~finite).sum())}
    if inv.zero:
        counts["zero"] = int((mask & (d == 0)).sum())
        mask &= d != 0
    rules = [("min_depth", inv.min_depth, d < (inv.min_depth or 0.0), "below_min_depth"),
             ("max_depth", inv.max_depth, d > (inv.max_depth or 0.0), "above_max_depth")]
    for _, limit, outside, key in rules:
        if limit is not None:
            counts[key] = int((mask & outside).sum())
            mask &= ~outside
    _refuse_impossible(d, mask, sc, points is not None)
    if not mask.any():
        names = ["non-finite"] + (["zero"] if inv.zero else [])
        names += [f"{n}={v:g}" for n, v, _, _ in rules if v is not None]
        raise ValueError(f"{sc.range}: no valid pixels after the invalid rules ({', '.join(names)})")
    return mask, counts


def _refuse_impossible(d: np.ndarray, mask: np.ndarray, sc: Sidecar, is_points: bool) -> None:
    n = int(mask.sum())
    if not is_points and isinstance(sc.camera, Pinhole) and sc.invalid.min_depth is None:
        neg = mask & (d < 0)
        if neg.any():
            raise ValueError(
                f"{sc.range}: {int(neg.sum())} of {n} valid pixels have negative depth (down to "
                f"{float(d[neg].min()):.4g} m), which a pinhole camera cannot see; check the export and "
                "depth_scale, or drop them with `invalid: {min_depth: ...}` in the sidecar")
    if sc.invalid.max_depth is None:
        big = mask & (np.abs(d) > ABSURD_DEPTH_M)
        if big.any():
            raise ValueError(
                f"{sc.range}: {int(big.sum())} of {n} valid pixels have a depth beyond {ABSURD_DEPTH_M:g} m "
                f"(up to {float(np.abs(d[big]).max()):.3g} m); check depth_scale, or drop them with "
                "`invalid: {max_depth: ...}` in the sidecar")


def _refuse_vast(pts: np.ndarray, mask: np.ndarray, sc: Sidecar, camera) -> None:
    """A surface wider than :data:`ABSURD_DEPTH_M` is a wrong camera (``fx: 1e-9``), as a deeper one is."""
    P = pts[mask]
    span = float(np.ptp(P[:, :2], axis=0).max()) if len(P) else 0.0
    if span > ABSURD_DEPTH_M:
        where = ("the point grid's X and Y" if camera is None else "camera: {" + ", ".join(
            f"{k}: {getattr(camera, k):g}" for k in camera.__dataclass_fields__) + "} (fx, fy in pixels; "
            "pixel_pitch in metres)")
        raise ValueError(f"{sc.path}: the surface is {span:.3g} m across, beyond the {ABSURD_DEPTH_M:g} m no "
                         f"range sensor sees; check {where} and depth_scale")


def _texture(sc: Sidecar, data, pts, mask, shape, meta) -> np.ndarray:
    """Colour on the range grid: the sidecar's texture, the range file's own, or a shading."""
    H, W = shape
    # A step or the range reader itself may read the texture (a separate colour
    # camera's image, an OBJ's vt-indexed image): then it need not match the grid.
    elsewhere = sc.extra.texture_camera is not None or bool(data.meta.get("texture_read"))
    if sc.texture is not None and not elsewhere:
        tex = read_color(sc.texture, max_pixels=sc.max_pixels)
        if tex.shape[:2] != (H, W):
            raise ValueError(
                f"{sc.texture}: texture is {tex.shape[1]}x{tex.shape[0]} (width x height) but the range grid "
                f"{sc.range.name} is {W}x{H}; they must be registered on the same grid")
        return _crop(tex, sc.roi)
    if data.color is not None:
        return _crop(data.color, sc.roi)
    from flatscan.core.texture.shading import shade_grid  # no colour: a shading shows the surface

    meta["texture_kind"] = "shading"
    return shade_grid(pts, mask)


def capture_from_sidecar(sc: Sidecar) -> Capture:
    """Read the files a validated sidecar names into a :class:`Capture`.

    ``meta`` records the files as named and as resolved (``resolved_paths``)
    and the pixels each invalid rule dropped (``invalid_counts``).

    Raises
    ------
    ValueError
        A file is missing, corrupt, of the wrong kind or size, the ROI lies
        outside the grid, depths are impossible, or no pixel is valid; the
        message names the file.
    """
    range_format(sc.range)
    data = read_range_file(sc.range, sc)
    H, W = data.shape
    if sc.roi is not None and (sc.roi.row1 > H or sc.roi.col1 > W):
        raise ValueError(
            f"{sc.path}: roi rows {sc.roi.row0}:{sc.roi.row1}, cols {sc.roi.col0}:{sc.roi.col1} "
            f"lies outside the {H}x{W} range grid of {sc.range.name}")
    origin = (sc.roi.row0, sc.roi.col0) if sc.roi is not None else (0, 0)
    resolved = {"range": os.path.realpath(sc.range)}
    if sc.texture is not None:
        resolved["texture"] = os.path.realpath(sc.texture)
    meta = {"scan_dir": str(sc.path.parent), "sidecar": str(sc.path), "range": str(sc.range),
            "texture": str(sc.texture) if sc.texture else None, "resolved_paths": resolved,
            "grid_shape": [H, W], "roi_origin": list(origin), **data.meta}
    if data.points is None and sc.camera is None:
        raise ValueError(
            f"{sc.path}: `camera:` is needed to back-project the depth image {sc.range.name} "
            "(pinhole {fx, fy, cx, cy} or {pixel_pitch: [dx, dy]})")
    pts = None if data.points is None else _crop(data.points, sc.roi)
    depth = pts[..., 2] if pts is not None else _crop(data.depth, sc.roi)
    mask, meta["invalid_counts"] = valid_mask(depth, sc, points=pts)
    fp = None
    if pts is None:
        pts, fp = backproject(np.where(mask, depth, np.nan), sc.camera, origin=origin, depth_is=sc.depth_is)
        meta["camera"] = {k: getattr(sc.camera, k) for k in sc.camera.__dataclass_fields__}
        pts[~mask] = np.nan  # our own array: in place
    else:
        pts = np.where(mask[..., None], pts, np.nan)  # the reader's array stays as it was
    _refuse_vast(pts, mask, sc, sc.camera if data.points is None else None)
    fp = grid_footprint(pts, mask) if fp is None else fp
    fp[~mask] = np.nan  # a new array either way
    tex = _texture(sc, data, pts, mask, (H, W), meta)
    cap = Capture(name=sc.name, points=pts, mask=mask, texture=np.ascontiguousarray(tex, np.float32),
                  footprint=fp, meta=meta)
    for step in CAPTURE_STEPS:
        cap = step(cap, sc)
    return cap


def read_capture(scan: str | Path, *, allow_outside_paths: bool = False) -> Capture:
    """Read a scan folder described by its ``scan.yaml`` sidecar.

    Parameters
    ----------
    scan : str or Path
        Folder holding ``scan.yaml`` (or the sidecar file itself).
    allow_outside_paths : bool, keyword-only
        Accept range/texture files outside the scan folder.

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
    return capture_from_sidecar(read_sidecar(scan, allow_outside_paths=allow_outside_paths))
