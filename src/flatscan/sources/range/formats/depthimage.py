"""Depth images in PNG or TIFF: one channel of 16-bit (or 32-bit, float) depth, scaled to metres."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flatscan.formats.headers import ImageHeader, image_header
from flatscan.formats.images import read_image
from flatscan.sources.range.formats.rangedata import RangeData

__all__ = ["read_depth_image", "check_depth_image", "depth_image_problem"]

_DTYPES = ("uint16", "uint32", "int32", "float32", "float64")


def depth_image_problem(path: Path, channels: int, dtype: str, sidecar, names: tuple = ()) -> str | None:
    """The message a run gives for a depth image of this kind, or None when it is readable.

    ``names``: the channels as the header names them (``("Y", "A")``), for the message.
    """
    if channels != 1:
        if tuple(names) == ("Y", "A"):
            return (f"{path}: expected a single-channel depth image, got 2 channels (Y, A) "
                    "(grey and alpha: save the depth without an alpha channel)")
        return f"{path}: expected a single-channel depth image, got {channels} channels (is this the colour image?)"
    if dtype == "uint8":
        return (f"{path}: expected 16-bit depth, got 8-bit (uint8): "
                "8 bits cannot hold scanner depth; export the raw 16-bit depth")
    if dtype not in _DTYPES:
        return f"{path}: unsupported depth dtype {dtype} (expected uint16 or float)"
    if sidecar.depth_scale is None and dtype[0] in "ui":
        return (f"{path}: integer depth needs `depth_scale:` in the sidecar "
                "(file units to metres, e.g. 0.001 for mm, 0.0002 for 5000 per metre)")
    return None


def check_depth_image(path: Path, sidecar, max_pixels: int | None) -> tuple[ImageHeader, str]:
    """Header check of a depth image: ``(header, "depth")``; raises ValueError as a run would."""
    hdr = image_header(path, max_pixels=max_pixels)
    problem = depth_image_problem(path, len(hdr.channels), hdr.dtype, sidecar, hdr.channels)
    if problem:
        raise ValueError(problem)
    return hdr, "depth"


def read_depth_image(path: Path, sidecar) -> RangeData:
    """Range reader for ``.png``/``.tif``/``.tiff``: depth times ``depth_scale`` (float files: default 1)."""
    check_depth_image(path, sidecar, sidecar.max_pixels)  # the channels as stored (a decoder may add some)
    img = read_image(path, max_pixels=sidecar.max_pixels)
    problem = depth_image_problem(path, 1 if img.ndim == 2 else img.shape[2], str(img.dtype), sidecar)
    if problem:
        raise ValueError(problem)
    scale = 1.0 if sidecar.depth_scale is None else sidecar.depth_scale
    return RangeData(depth=img.astype(np.float64) * scale,
                     meta={"range_kind": "image_depth", "dtype": str(img.dtype)})
