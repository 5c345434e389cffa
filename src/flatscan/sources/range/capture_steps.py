"""The steps run on a capture after reading, in the order of :data:`CAPTURE_STEPS`.

Colour from the separate camera (``texture_camera:``, on every valid point
inside the ROI, so occluders outside the depth window still hide what is
behind them), the depth window (``depth_window:``), then the clean-up filters
(``cleanup:``). Each is ``step(capture, sidecar) -> Capture`` and a no-op when
its sidecar key is absent (:class:`~flatscan.sources.range.sidecar_keys.SidecarExtras`).

What each hook did is recorded in ``capture.meta["cleanup"]`` (written to
``metrics.json`` by the pipeline) and ``capture.meta["texture_registration"]``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from typing import TYPE_CHECKING

from flatscan.core import grid_footprint
from flatscan.sources.range import cleanup as _cl
from flatscan.sources.range import sidecar_keys
from flatscan.sources.range.camera import backproject, camera_from_meta
from flatscan.sources.range.texture_camera import texture_camera_hook, texture_coverage

if TYPE_CHECKING:  # the steps take and give a Capture (flatscan.sources.range.capture runs them)
    from flatscan.sources.range.capture import Capture

__all__ = ["depth_window_hook", "cleanup_hook", "apply_cleanup", "CAPTURE_STEPS"]


def _camera_of(cap: Capture):
    return camera_from_meta(cap.meta.get("camera"))


def _rebuild(cap: Capture, depth: np.ndarray, mask: np.ndarray, *, points=None, moved: bool = True) -> tuple:
    """Points and footprint for a new depth map: back-projected with the capture's camera,
    else (point grids) ``points`` with z replaced. ``moved=False``: only pixels were dropped,
    so a point grid keeps its footprint estimate (it is slow to redo)."""
    cam = _camera_of(cap)
    d = np.where(mask, depth, np.nan)
    if cam is not None:
        pts, fp = backproject(d, cam, origin=tuple(cap.meta.get("roi_origin", (0, 0))))
    else:
        pts = (cap.points if points is None else points).copy()
        pts[..., 2] = d
        pts[~mask] = np.nan
        fp = grid_footprint(pts, mask) if moved else cap.footprint
    pts = np.where(mask[..., None], pts, np.nan)
    return pts, np.where(mask, fp, np.nan)


def _cleanup_meta(cap: Capture, key: str, value) -> dict:
    meta = dict(cap.meta)
    meta["cleanup"] = {**(meta.get("cleanup") or {}), key: value}
    if cap.texture_mask is not None:
        meta["texture_coverage"] = texture_coverage(cap.mask, cap.texture_mask)
    return meta


def depth_window_hook(cap: Capture, sidecar) -> Capture:
    """Capture hook for ``depth_window:`` (no-op without it)."""
    win = sidecar.extra.depth_window
    if win is None:
        return cap
    mask, near = _cl.depth_window(cap.depth, cap.mask, width=win.width, near_percentile=win.near_percentile)
    if not mask.any():
        raise ValueError(f"{sidecar.path}: depth_window leaves no valid pixel")
    removed = int(cap.mask.sum() - mask.sum())
    pts = np.where(mask[..., None], cap.points, np.nan)
    fp = np.where(mask, cap.footprint, np.nan)
    cap = dataclasses.replace(cap, points=pts, mask=mask, footprint=fp)
    return dataclasses.replace(cap, meta=_cleanup_meta(cap, "depth_window", {
        "near_m": near, "far_m": near + win.width, "near_percentile": win.near_percentile,
        "pixels_removed": removed}))


def apply_cleanup(cap: Capture, cfg: sidecar_keys.Cleanup) -> Capture:
    """Run the configured clean-up filters on a capture, in order.

    Median outliers, then small islands, then hole filling, then smoothing.
    Depth changes keep pinhole points on their camera rays (re-back-projected
    with the capture's camera); point grids without a camera change z only,
    and filled pixels get x, y, z (and colour) by harmonic interpolation.
    Counts land in ``meta["cleanup"]``; filled pixels are listed as
    ``meta["filled_pixels"]`` ((row, col) pairs).
    """
    report = dict(cap.meta.get("cleanup") or {})
    mask = cap.mask.copy()
    depth = cap.depth
    points = cap.points
    texture = cap.texture
    tmask = cap.texture_mask
    filled = np.zeros_like(mask)
    if cfg.median_outlier is not None:
        out = _cl.median_outliers(depth, mask, size=cfg.median_outlier.size,
                                  threshold=cfg.median_outlier.threshold)
        mask &= ~out
        report["median_outlier"] = {"size": cfg.median_outlier.size, "threshold_m": cfg.median_outlier.threshold,
                                    "pixels_removed": int(out.sum())}
    if cfg.min_island is not None:
        before = int(mask.sum())
        mask, n = _cl.remove_islands(mask, min_size=cfg.min_island)
        report["min_island"] = {"min_size": cfg.min_island, "islands_removed": n,
                                "pixels_removed": before - int(mask.sum())}
    if not mask.any():
        raise ValueError(f"{cap.name}: clean-up leaves no valid pixel")
    depth = np.where(mask, depth, np.nan)
    if cfg.fill_holes is not None:
        fill, n, left = _cl.enclosed_holes(mask, max_area=cfg.fill_holes.max_area)
        if fill.any():
            depth = _cl.harmonic_fill(np.where(mask, depth, 0.0), fill)
            if _camera_of(cap) is None:
                points = _cl.harmonic_fill(np.where(mask[..., None], points, 0.0), fill)
            texture = _cl.harmonic_fill(np.where(mask[..., None], texture, 0.0), fill).astype(np.float32)
            if tmask is not None:
                known = _cl.harmonic_fill(np.where(mask, tmask, False).astype(np.float64), fill)
                tmask = np.where(fill, known > 1 - 1e-9, tmask)  # all of the rim seen
            mask = mask | fill
            filled = fill
        report["fill_holes"] = {"max_area": cfg.fill_holes.max_area, "holes_filled": n,
                                "pixels_filled": int(fill.sum()), "holes_left_open": left}
    if cfg.smooth is not None:
        new = _cl.smooth_depth(depth, mask, sigma=cfg.smooth.sigma, depth_sigma=cfg.smooth.depth_sigma)
        change = np.abs(new - depth)[mask]
        report["smooth"] = {"sigma_px": cfg.smooth.sigma, "depth_sigma_m": cfg.smooth.depth_sigma,
                            "mean_abs_change_m": float(change.mean()), "max_abs_change_m": float(change.max())}
        depth = new
    pts, fp = _rebuild(cap, depth, mask, points=points, moved=bool(filled.any()) or cfg.smooth is not None)
    meta = dict(cap.meta)
    meta["cleanup"] = report
    if filled.any():
        meta["filled_pixels"] = np.argwhere(filled).tolist()
    if tmask is not None:
        tmask = tmask & mask
        meta["texture_coverage"] = texture_coverage(mask, tmask)
    return dataclasses.replace(cap, points=pts, mask=mask, footprint=fp,
                               texture=np.ascontiguousarray(texture, np.float32), texture_mask=tmask,
                               meta=meta)


def cleanup_hook(cap: Capture, sidecar) -> Capture:
    """Capture hook for ``cleanup:`` (no-op without it)."""
    cfg = sidecar.extra.cleanup
    if cfg is None:
        return cap
    return apply_cleanup(cap, cfg)


# What runs after reading, in order (colour first: occluders outside the window still occlude).
CAPTURE_STEPS = (texture_camera_hook, depth_window_hook, cleanup_hook)
