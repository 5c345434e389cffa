"""Ground-truth agreement of flat maps across synthetic frames (the head point each pixel sees)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy.interpolate import LinearNDInterpolator

from flatscan.formats.images import read_exr_channels


def st_map(folder: Path) -> np.ndarray:
    ch = read_exr_channels(Path(folder) / "st_map.exr", ["S", "T"])
    return np.stack([ch["S"], ch["T"]], -1)


def pixel_size(folder: Path) -> float:
    tex = json.loads((Path(folder) / "metrics.json").read_text())["texture"]
    s0, _, s1, _ = tex["bounds_st_m"]
    return (s1 - s0) / tex["size"][1]


def _head_to_st(head_xy: np.ndarray, st: np.ndarray) -> LinearNDInterpolator:
    ok = np.isfinite(head_xy).all(-1) & np.isfinite(st).all(-1)
    return LinearNDInterpolator(head_xy[ok], st[ok])


def texel_rms(head_xys: list, sts: list, ref: int, pixel: float, *, erode: int = 0):
    """RMS over frames of |st_i(X) - st_ref(X)| / pixel at the head points every frame sees.

    The common region: the reference's pixels whose head point lies inside
    every frame's flattened area (linear interpolation defined), shrunk by
    ``erode`` pixels of the reference grid. Returns (rms per frame, points).
    """
    import cv2

    ref_xy = head_xys[ref]
    ok = np.isfinite(ref_xy).all(-1) & np.isfinite(sts[ref]).all(-1)
    if erode:
        ok = cv2.erode(ok.astype(np.uint8), np.ones((2 * erode + 1,) * 2, np.uint8)).astype(bool)
    X = ref_xy[ok]
    st_ref = sts[ref][ok]
    maps = [_head_to_st(h, s)(X) for h, s in zip(head_xys, sts)]
    common = np.all([np.isfinite(m).all(-1) for m in maps], axis=0)
    rms = [float(np.sqrt(np.mean(np.sum((m[common] - st_ref[common]) ** 2, -1))) / pixel) for m in maps]
    return rms, int(common.sum())
