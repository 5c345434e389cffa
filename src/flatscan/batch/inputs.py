"""Header-only checks that every input of a batch exists and opens (``flatscan validate``).

Nothing is decoded beyond file headers. A range capture's files are checked
against its sidecar by the range front end
(:func:`flatscan.sources.range.check_capture_headers`: regular files, EXR
channels and data window, depth dtype and channels, ``depth_scale`` for integer
depth, sizes within ``max_pixels``, texture on the range grid, ROI inside it),
with the messages a run gives; a mesh file must start like its format. The
chessboard image and the files sidecar extensions name must open too.
"""

from __future__ import annotations

from pathlib import Path

from flatscan.batch.config import BatchConfig
from flatscan.batch.sources import ScanJob, is_mesh, scan_inputs
from flatscan.formats.headers import image_header
from flatscan.sources import check_capture_headers

__all__ = ["check_inputs", "check_scan_inputs"]


def _image_problem(path: Path, max_pixels: int | None = None) -> str | None:
    try:
        image_header(path, max_pixels=max_pixels)
    except (ValueError, OSError) as exc:
        return str(exc)
    return None


def check_scan_inputs(job: ScanJob) -> list[str]:
    """Problems with one scan's input files (empty when they all open).

    Each message names the file: missing, not a regular file, unreadable,
    wrong kind, not what the sidecar says, too large, range and texture of
    different sizes, ROI outside the grid, no camera for a depth image.
    """
    if is_mesh(job.source):
        return _check_mesh_inputs(job)
    sc = job.source
    problems = list(check_capture_headers(sc))
    image = job.settings.chessboard.image
    if image is not None:
        bad = _image_problem(Path(image), sc.max_pixels)
        if bad:
            problems.append(f"chessboard.image: {bad}")
    for role, p in scan_inputs(job).items():
        if role.startswith("extra") and not Path(p).exists():
            problems.append(f"{p}: file not found (sidecar key {role[len('extra.'):]})")
    return problems


def _check_mesh_inputs(job: ScanJob) -> list[str]:
    """A mesh file exists and starts like its format; its texture override and chessboard image open."""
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
            bad = _image_problem(p)
            if bad:
                problems.append(bad)
    return problems


def check_inputs(config: BatchConfig) -> dict[str, list[str]]:
    """``{scan name: problems}`` for every scan of the batch (empty lists when fine).

    A scan on object storage: each URL exists (from the listing the config
    made) and its first bytes read (:func:`flatscan.batch.remote.check_remote_inputs`).
    """
    from flatscan.batch.remote import check_remote_inputs as check_urls, is_remote

    return {job.name: check_urls(job, config.storage_options) if is_remote(job) else check_scan_inputs(job)
            for job in config.scans}
