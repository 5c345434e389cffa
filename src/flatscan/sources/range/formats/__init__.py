"""Range files: one module per format, and the table that picks one by extension.

Every format is one module with a reader ``read(path, sidecar) -> RangeData``
and a header check ``check(path, sidecar, max_pixels) -> (shape | None, kind)``
that opens no more of the file than it must (``kind`` is ``"depth"``, which
needs ``camera:``, or ``"points"``). The table is written out here; nothing
registers itself on import.

======== ================================================= ===============================
suffix   module                                            holds
======== ================================================= ===============================
.exr     :mod:`~flatscan.sources.range.formats.exr`        depth channel or X, Y, Z points
.png     :mod:`~flatscan.sources.range.formats.depthimage` 16-bit (or float) depth
.tif     :mod:`~flatscan.sources.range.formats.depthimage` same
.ply     :mod:`~flatscan.sources.range.formats.ply`        Cyberware/Stanford range grid
.pcd     :mod:`~flatscan.sources.range.formats.pcd`        organized PCL point cloud
.obj     :mod:`~flatscan.sources.range.formats.objgrid`    grid mesh with pixel ``vt``
======== ================================================= ===============================
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from flatscan.formats.headers import require_regular_file
from flatscan.sources.range.formats import depthimage, exr, objgrid, pcd, ply
from flatscan.sources.range.formats.rangedata import RangeData

__all__ = ["RangeData", "RangeFormat", "RANGE_READERS", "read_range_file", "range_format"]


@dataclass(frozen=True)
class RangeFormat:
    """One range file format: its name, reader and header check."""

    name: str
    read: Callable
    check: Callable
    has_texture: bool = False   # the reader itself reads the sidecar's texture (any size)


def _image_check(fn):
    def check(path, sidecar, max_pixels):
        hdr, kind = fn(path, sidecar, max_pixels)
        return hdr.shape, kind
    return check


_DEPTH_IMAGE = RangeFormat("depth image", depthimage.read_depth_image, _image_check(depthimage.check_depth_image))

RANGE_READERS: dict[str, RangeFormat] = {
    ".exr": RangeFormat("OpenEXR", exr.read_exr_range, _image_check(exr.check_exr_range)),
    ".png": _DEPTH_IMAGE,
    ".tif": _DEPTH_IMAGE,
    ".tiff": _DEPTH_IMAGE,
    ".ply": RangeFormat("range-grid PLY", ply.read_range_grid_ply, ply.check_range_grid_ply),
    ".pcd": RangeFormat("organized PCD", pcd.read_organized_pcd, pcd.check_organized_pcd),
    ".obj": RangeFormat("grid OBJ", objgrid.read_obj_grid, objgrid.check_obj_grid, has_texture=True),
}


def range_format(path: str | Path) -> RangeFormat:
    """The table entry for a range file; ValueError naming the known suffixes otherwise."""
    path = Path(path)
    fmt = RANGE_READERS.get(path.suffix.lower())
    if fmt is None:
        raise ValueError(
            f"{path}: unknown range file type {path.suffix!r} "
            f"(expected one of {', '.join(sorted(RANGE_READERS))})")
    return fmt


def read_range_file(path: str | Path, sidecar) -> RangeData:
    """Read a range file named in a sidecar.

    Raises
    ------
    ValueError
        Unknown extension, not a regular file, corrupt file, missing channel,
        wrong dtype, a declared size above ``max_pixels``.
    FileNotFoundError
        The file does not exist.
    """
    path = Path(path)
    fmt = range_format(path)
    require_regular_file(path)
    return fmt.read(path, sidecar)
