"""OpenEXR range files: a depth channel (``Z`` or the sidecar's ``channel:``) or an X, Y, Z point grid."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flatscan.formats.headers import ImageHeader, exr_header
from flatscan.formats.images import read_exr_channels
from flatscan.sources.range.formats.rangedata import RangeData

__all__ = ["read_exr_range", "check_exr_range", "exr_range_channels"]


def exr_range_channels(path: Path, names, sidecar) -> tuple[str, list[str]]:
    """``(kind, channels)`` to read: ``("points", [X, Y, Z])`` or ``("depth", [name])``.

    Raises
    ------
    ValueError
        The sidecar's ``channel:`` is missing, or the depth channel is ambiguous.
    """
    names = sorted(names)
    if sidecar.channel is not None:
        if sidecar.channel not in names:
            raise ValueError(
                f"{path}: missing channel {sidecar.channel} (the file has {', '.join(names) or 'none'})")
        return "depth", [sidecar.channel]
    if {"X", "Y", "Z"} <= set(names):
        return "points", ["X", "Y", "Z"]
    if "Z" in names:
        return "depth", ["Z"]
    if len(names) == 1:
        return "depth", names
    raise ValueError(
        f"{path}: cannot tell the depth channel among {', '.join(names)}; "
        "name it with `channel:` in the sidecar (or give X, Y, Z channels)")


def check_exr_range(path: Path, sidecar, max_pixels: int | None) -> tuple[ImageHeader, str]:
    """Header check of an EXR range file: ``(header, kind)``; raises as :func:`read_exr_range` would."""
    hdr = exr_header(path, max_pixels=max_pixels)
    kind, _ = exr_range_channels(path, hdr.channels, sidecar)
    return hdr, kind


def read_exr_range(path: Path, sidecar) -> RangeData:
    """Range reader for ``.exr``: depth (times ``depth_scale``, default 1) or X, Y, Z points in metres."""
    hdr, kind = check_exr_range(path, sidecar, sidecar.max_pixels)
    _, wanted = exr_range_channels(path, hdr.channels, sidecar)
    ch = read_exr_channels(path, wanted, max_pixels=sidecar.max_pixels)
    scale = 1.0 if sidecar.depth_scale is None else sidecar.depth_scale
    if kind == "points":
        pts = np.stack([ch["X"], ch["Y"], ch["Z"]], axis=-1) * scale
        return RangeData(points=pts, meta={"range_kind": "exr_points", "channels": wanted})
    return RangeData(depth=ch[wanted[0]] * scale, meta={"range_kind": "exr_depth", "channels": wanted})
