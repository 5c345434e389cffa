"""What a sequence writes into ``OUT/sequence/``: statistics, contact sheet, video, table.

All images are on the reference's (s, t) canvas (columns along s, rows along
t; :mod:`flatscan.core.texture.raster`), RGBA uint8 with alpha = coverage.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import cv2
import numpy as np

__all__ = ["CSV_COLUMNS", "texture_stats", "contact_sheet", "write_video", "write_alignment_csv",
           "count_image", "distance_image"]

#: Columns of ``alignment.csv``, in order. Angles in degrees, shifts in metres of (s, t)
#: (``st_ref = R(angle) st_frame + shift``), ECC in [-1, 1], flow in canvas pixels. The 3D motion
#: (``x_ref = R x + t``, the reference camera's x/y/z metres) as angle, unit axis and translation, with the
#: ICP's RMS point-to-plane residual (mm), its inlier share, the share of vertices that took the
#: reference's (s, t) (``matched``) and where ICP started (``coarse``); empty with ``register: 2d``.
CSV_COLUMNS = ("frame", "status", "in_mean", "angle_deg", "shift_s_m", "shift_t_m", "initial_angle_deg",
               "ecc_before", "ecc_rigid", "ecc_after", "residual_flow_mean_px", "residual_flow_max_px",
               "rot_angle_deg", "rot_axis_x", "rot_axis_y", "rot_axis_z", "tx_m", "ty_m", "tz_m", "icp_rms_mm",
               "icp_inliers", "matched", "coarse", "grid", "flat_size", "error")


def texture_stats(textures: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-texel mean and median colour of aligned textures, and how many frames cover each texel.

    Parameters
    ----------
    textures : list of ndarray, shape (h, w, 4), uint8
        Aligned flat textures on one canvas (alpha > 127 = covered).

    Returns
    -------
    mean, median : ndarray, shape (h, w, 4), uint8
        Over the frames covering the texel (alpha 255 where at least one does).
    count : ndarray, shape (h, w), int64
    """
    if not textures:
        raise ValueError("textures: expected at least one texture")
    shapes = {t.shape for t in textures}
    if len(shapes) != 1:
        raise ValueError(f"textures: expected one canvas, got shapes {sorted(shapes)}")
    stack = np.stack([t[..., :3] for t in textures]).astype(np.float64)
    cov = np.stack([t[..., 3] > 127 for t in textures])
    count = cov.sum(axis=0)
    seen = count > 0
    mean = np.zeros(textures[0].shape, np.uint8)
    median = np.zeros_like(mean)
    tot = (stack * cov[..., None]).sum(axis=0)
    mean[seen, :3] = np.round(tot[seen] / count[seen, None]).astype(np.uint8)
    vals = np.where(cov[..., None], stack, np.nan)[:, seen]  # (n, k, 3): no all-NaN column
    median[seen, :3] = np.round(np.nanmedian(vals, axis=0)).astype(np.uint8)
    mean[seen, 3] = median[seen, 3] = 255
    return mean, median, count


def count_image(count: np.ndarray, n: int) -> np.ndarray:
    """A viewable RGB picture of a count image: black = no frame, colour map up to ``n`` frames."""
    scaled = np.round(np.clip(count / max(n, 1), 0, 1) * 255).astype(np.uint8)
    rgb = cv2.cvtColor(cv2.applyColorMap(scaled, cv2.COLORMAP_VIRIDIS), cv2.COLOR_BGR2RGB)
    rgb[count == 0] = 0
    return rgb


def distance_image(d: np.ndarray, scale: float) -> np.ndarray:
    """A registration residual map (h, w) metres as RGBA: colour map from 0 to ``scale`` metres, clear where NaN."""
    if not scale > 0:
        raise ValueError(f"scale: expected a positive distance, got {scale!r}")
    ok = np.isfinite(d)
    v = np.round(np.clip(np.nan_to_num(d) / scale, 0, 1) * 255).astype(np.uint8)
    rgb = cv2.cvtColor(cv2.applyColorMap(v, cv2.COLORMAP_INFERNO), cv2.COLOR_BGR2RGB)
    out = np.zeros(d.shape + (4,), np.uint8)
    out[ok, :3] = rgb[ok]
    out[ok, 3] = 255
    return out


def _on_grey(rgba: np.ndarray, grey: int = 64) -> np.ndarray:
    a = rgba[..., 3:4].astype(np.float32) / 255.0
    return np.round(rgba[..., :3] * a + grey * (1 - a)).astype(np.uint8)


def _label(rgb: np.ndarray, text: str) -> np.ndarray:
    out = np.ascontiguousarray(rgb.copy())
    scale = max(0.3, min(out.shape[1] / 300.0, 0.8))
    cv2.putText(out, text, (3, 3 + int(14 * scale)), cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1,
                cv2.LINE_AA)
    return out


def contact_sheet(tiles: list[tuple[str, np.ndarray]], *, columns: int | None = None, gap: int = 4) -> np.ndarray:
    """Labelled tiles (RGBA, one canvas) side by side on a dark grid; RGB uint8.

    Parameters
    ----------
    tiles : list of (label, rgba)
    columns : int, optional, keyword-only
        Tiles per row; by default ``ceil(sqrt(len(tiles)))``.
    gap : int, keyword-only
        Pixels between tiles.
    """
    if not tiles:
        raise ValueError("tiles: expected at least one tile")
    h, w = tiles[0][1].shape[:2]
    cols = columns or math.ceil(math.sqrt(len(tiles)))
    rows = math.ceil(len(tiles) / cols)
    sheet = np.full((rows * h + (rows + 1) * gap, cols * w + (cols + 1) * gap, 3), 24, np.uint8)
    for k, (name, rgba) in enumerate(tiles):
        r, c = divmod(k, cols)
        y, x = gap + r * (h + gap), gap + c * (w + gap)
        sheet[y:y + h, x:x + w] = _label(_on_grey(rgba), name)
    return sheet


def write_video(path: str | Path, frames: list[tuple[str, np.ndarray]], *, fps: float = 5.0,
                min_side: int = 240) -> Path:
    """An MP4 (MPEG-4 part 2, fourcc ``mp4v``: the codec OpenCV's wheels can always write) of labelled frames.

    Small canvases are enlarged by a whole factor (nearest) so the shorter
    side reaches ``min_side``; sizes are padded to even numbers, as the
    encoder needs.

    Raises
    ------
    ValueError
        If there is no frame, or the video cannot be written.
    """
    if not frames:
        raise ValueError("frames: expected at least one frame")
    path = Path(path)
    h, w = frames[0][1].shape[:2]
    k = max(1, math.ceil(min_side / max(1, min(h, w))))
    H, W = h * k + (h * k) % 2, w * k + (w * k) % 2
    tmp = path.with_name(f".tmp-{path.name}")
    vw = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), float(fps), (W, H))
    if not vw.isOpened():
        raise ValueError(f"{path}: OpenCV cannot write an mp4v video here")
    try:
        for name, rgba in frames:
            img = cv2.resize(_on_grey(rgba), (w * k, h * k), interpolation=cv2.INTER_NEAREST)
            img = np.pad(_label(img, name), ((0, H - h * k), (0, W - w * k), (0, 0)))
            vw.write(cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    finally:
        vw.release()
    tmp.replace(path)
    return path


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.6g}"
    return str(v)


def write_alignment_csv(path: str | Path, rows: list[dict]) -> Path:
    """``alignment.csv``: one row per frame with :data:`CSV_COLUMNS` (missing values empty)."""
    from flatscan.outputs import write_text
    import io

    buf = io.StringIO()
    wr = csv.writer(buf, lineterminator="\n")
    wr.writerow(CSV_COLUMNS)
    for row in rows:
        wr.writerow([_fmt(row.get(c)) for c in CSV_COLUMNS])
    write_text(path, buf.getvalue())
    return Path(path)
