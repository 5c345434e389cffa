"""Range file readers: a file becomes a depth image or a point grid in metres.

Readers are chosen by file extension (:data:`RANGE_READERS`). Each returns a
:class:`RangeData`; input stages that bring new kinds (laser range-grid PLY,
organized PCD) add a reader to the table.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from flatscan.formats.images import exr_channel_names, read_exr_channels, read_image

__all__ = ["RangeData", "read_range", "RANGE_READERS", "range_header"]


@dataclass(frozen=True, eq=False)
class RangeData:
    """What a range file holds, on its (row, col) grid.

    Exactly one of ``depth`` and ``points`` is set.

    Attributes
    ----------
    depth : ndarray, shape (H, W), float64, optional
        Depth in metres (z, or distance along the ray for ``depth_is: ray``);
        invalid samples as stored (0 or NaN).
    points : ndarray, shape (H, W, 3), float64, optional
        x/y/z in metres; NaN where there is no sample.
    color : ndarray, shape (H, W, 3), float32, optional
        RGB in [0, 1] when the range file carries colour itself.
    meta : dict
    """

    depth: np.ndarray | None = None
    points: np.ndarray | None = None
    color: np.ndarray | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int]:
        return (self.depth if self.depth is not None else self.points).shape[:2]


def _read_exr(path: Path, sidecar) -> RangeData:
    names = exr_channel_names(path)
    if sidecar.channel is not None:
        if sidecar.channel not in names:
            raise ValueError(
                f"{path}: missing channel {sidecar.channel} (the file has {', '.join(names) or 'none'})")
        kind, wanted = "depth", [sidecar.channel]
    elif {"X", "Y", "Z"} <= set(names):
        kind, wanted = "points", ["X", "Y", "Z"]
    elif "Z" in names:
        kind, wanted = "depth", ["Z"]
    elif len(names) == 1:
        kind, wanted = "depth", names
    else:
        raise ValueError(
            f"{path}: cannot tell the depth channel among {', '.join(names)}; "
            "name it with `channel:` in the sidecar (or give X, Y, Z channels)")
    ch = read_exr_channels(path, wanted)
    scale = 1.0 if sidecar.depth_scale is None else sidecar.depth_scale
    if kind == "points":
        pts = np.stack([ch["X"], ch["Y"], ch["Z"]], axis=-1) * scale
        return RangeData(points=pts, meta={"range_kind": "exr_points", "channels": wanted})
    return RangeData(depth=ch[wanted[0]] * scale, meta={"range_kind": "exr_depth", "channels": wanted})


def _read_int_depth(path: Path, sidecar) -> RangeData:
    img = read_image(path)
    if img.ndim != 2:
        raise ValueError(
            f"{path}: expected a single-channel depth image, got {img.shape[2]} channels "
            "(is this the colour image?)")
    if img.dtype == np.uint8:
        raise ValueError(f"{path}: expected 16-bit depth, got 8-bit (uint8): "
                         "8 bits cannot hold scanner depth; export the raw 16-bit depth")
    if img.dtype not in (np.uint16, np.uint32, np.int32, np.float32, np.float64):
        raise ValueError(f"{path}: unsupported depth dtype {img.dtype} (expected uint16 or float)")
    if sidecar.depth_scale is None:
        if img.dtype.kind in "ui":
            raise ValueError(
                f"{path}: integer depth needs `depth_scale:` in the sidecar "
                "(file units to metres, e.g. 0.001 for mm, 0.0002 for 5000 per metre)")
        scale = 1.0
    else:
        scale = sidecar.depth_scale
    return RangeData(depth=img.astype(np.float64) * scale,
                     meta={"range_kind": "image_depth", "dtype": str(img.dtype)})


RANGE_READERS: dict[str, Callable] = {
    ".exr": _read_exr,
    ".png": _read_int_depth,
    ".tif": _read_int_depth,
    ".tiff": _read_int_depth,
}


def read_range(path: str | Path, sidecar) -> RangeData:
    """Read a range file named in a sidecar.

    Raises
    ------
    ValueError
        Unknown extension, corrupt file, missing channel, wrong dtype.
    FileNotFoundError
        The file does not exist.
    """
    path = Path(path)
    reader = RANGE_READERS.get(path.suffix.lower())
    if reader is None:
        raise ValueError(
            f"{path}: unknown range file type {path.suffix!r} "
            f"(expected one of {', '.join(sorted(RANGE_READERS))})")
    return reader(path, sidecar)


def range_header(path: str | Path) -> dict:
    """Check that a range file exists and opens, reading as little as possible."""
    path = Path(path)
    if path.suffix.lower() == ".exr":
        return {"channels": exr_channel_names(path)}
    if path.suffix.lower() in RANGE_READERS:
        if not path.is_file():
            raise FileNotFoundError(f"{path}: file not found")
        return {}
    raise ValueError(f"{path}: unknown range file type {path.suffix!r} "
                     f"(expected one of {', '.join(sorted(RANGE_READERS))})")
