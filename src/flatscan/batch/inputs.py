"""Header-only checks that every input of a batch exists and opens (``flatscan validate``).

Nothing is decoded beyond file headers: EXR headers through OpenEXR, image
headers through Pillow (OpenCV as a fallback, which decodes). Grid sizes
found in the headers are compared between range and texture and against the
ROI, so the mistakes a run would hit late are reported up front.
"""

from __future__ import annotations

from pathlib import Path

from flatscan.batch.config import BatchConfig
from flatscan.batch.sources import ScanJob, is_mesh, scan_inputs
from flatscan.sources.range.range import range_header

__all__ = ["check_inputs", "check_scan_inputs"]


def _image_size(path: Path) -> tuple[int, int] | None:
    """(H, W) of an image file from its header; raises ValueError/FileNotFoundError if it does not open."""
    if not path.exists():
        raise FileNotFoundError(f"{path}: file not found")
    if not path.is_file():
        raise ValueError(f"{path}: not a file")
    try:
        from PIL import Image, UnidentifiedImageError
    except ImportError:  # pragma: no cover -- Pillow comes with matplotlib
        Image = None
    if Image is not None:
        try:
            with Image.open(path) as im:
                w, h = im.size
            return int(h), int(w)
        except (UnidentifiedImageError, OSError, ValueError, SyntaxError):
            pass  # Pillow does not know every variant OpenCV reads: try a full read
    from flatscan.formats.images import read_image

    img = read_image(path)  # ValueError naming the file when it does not open
    return int(img.shape[0]), int(img.shape[1])


def _exr_size(path: Path) -> tuple[int, int] | None:
    import OpenEXR

    try:
        with OpenEXR.File(str(path), separate_channels=True, header_only=True) as f:
            (x0, y0), (x1, y1) = f.header()["dataWindow"]
        return int(y1 - y0 + 1), int(x1 - x0 + 1)
    except (RuntimeError, KeyError, TypeError, ValueError):
        return None


def check_scan_inputs(job: ScanJob) -> list[str]:
    """Problems with one scan's input files (empty when they all open).

    Each message names the file: missing, unreadable, wrong kind, missing EXR
    channel, range and texture of different sizes, ROI outside the grid, no
    camera for a depth image.
    """
    sc = job.source
    if is_mesh(sc):
        return _check_mesh_inputs(job)
    problems: list[str] = []
    shape = None
    try:
        header = range_header(sc.range)
    except (ValueError, OSError) as exc:
        problems.append(str(exc))
        header = None
    if header is not None:
        suffix = sc.range.suffix.lower()
        channels = header.get("channels")
        if channels is not None:
            if sc.channel is not None and sc.channel not in channels:
                problems.append(f"{sc.range}: missing channel {sc.channel} "
                                f"(the file has {', '.join(channels) or 'none'})")
            points = sc.channel is None and {"X", "Y", "Z"} <= set(channels)
            if not points and sc.channel is None and "Z" not in channels and len(channels) != 1:
                problems.append(f"{sc.range}: cannot tell the depth channel among {', '.join(channels)}; "
                                "name it with `channel:` in the sidecar (or give X, Y, Z channels)")
            if not points and sc.camera is None:
                problems.append(f"{sc.path}: `camera:` is needed to back-project the depth image {sc.range.name} "
                                "(pinhole {fx, fy, cx, cy} or {pixel_pitch: [dx, dy]})")
            shape = _exr_size(sc.range)
        elif suffix in (".png", ".tif", ".tiff"):
            try:
                shape = _image_size(sc.range)
            except (ValueError, OSError) as exc:
                problems.append(str(exc))
            if sc.camera is None:
                problems.append(f"{sc.path}: `camera:` is needed to back-project the depth image {sc.range.name} "
                                "(pinhole {fx, fy, cx, cy} or {pixel_pitch: [dx, dy]})")
    if sc.texture is not None:
        try:
            tshape = _image_size(sc.texture)
        except (ValueError, OSError) as exc:
            problems.append(str(exc))
        else:
            if shape is not None and tshape is not None and tshape != shape:
                problems.append(f"{sc.texture}: texture is {tshape[1]}x{tshape[0]} (width x height) but the range "
                                f"grid {sc.range.name} is {shape[1]}x{shape[0]}; they must be registered on the "
                                "same grid")
    if sc.roi is not None and shape is not None and (sc.roi.row1 > shape[0] or sc.roi.col1 > shape[1]):
        problems.append(f"{sc.path}: roi rows {sc.roi.row0}:{sc.roi.row1}, cols {sc.roi.col0}:{sc.roi.col1} "
                        f"lies outside the {shape[0]}x{shape[1]} range grid of {sc.range.name}")
    image = job.settings.chessboard.image
    if image is not None:
        try:
            _image_size(Path(image))
        except (ValueError, OSError) as exc:
            problems.append(f"chessboard.image: {exc}")
    for role, p in scan_inputs(job).items():
        if role.startswith("extra") and not Path(p).exists():
            problems.append(f"{p}: file not found (sidecar key {role[len('extra.'):]})")
    return problems


def _check_mesh_inputs(job) -> list[str]:
    """A mesh file exists and starts like its format; its texture override opens."""
    problems = []
    for role, p in scan_inputs(job).items():
        p = Path(p)
        if not p.is_file():
            problems.append(f"{p}: file not found" + ("" if role == "mesh" else f" ({role})"))
        elif role == "mesh" and p.suffix.lower() == ".ply":
            with open(p, "rb") as f:
                if f.read(3) != b"ply":
                    problems.append(f"{p}: not a PLY file (it does not start with 'ply')")
        elif role in ("texture", "chessboard_image"):
            try:
                _image_size(p)
            except (ValueError, OSError) as exc:
                problems.append(str(exc))
    return problems


def check_inputs(config: BatchConfig) -> dict[str, list[str]]:
    """``{scan name: problems}`` for every scan of the batch (empty lists when fine)."""
    return {job.name: check_scan_inputs(job) for job in config.scans}
