"""The output root must not overlap any input: a batch never writes where it reads.

``out: in`` with ``scans: [in/scanA]`` would replace ``in/scanA`` (the capture)
with its results. Both ``flatscan validate`` and ``flatscan run`` refuse an
output root that is, lies inside, or holds a scan folder or any file a scan
reads (range, texture, sidecar-referenced files, mesh files, chessboard image).
"""

from __future__ import annotations

import os
from pathlib import Path

from flatscan.batch.sources import ScanJob, is_mesh, scan_inputs

__all__ = ["overlaps", "output_overlaps"]


def _real(p: Path) -> Path:
    return Path(os.path.realpath(p))


def overlaps(out: Path, item: Path) -> str | None:
    """How ``out`` overlaps ``item`` (``"is"``, ``"lies inside"``, ``"holds"``), or None.

    Paths are compared after resolving symbolic links, so a link to the
    scans is caught too.
    """
    out, item = _real(out), _real(item)
    if out == item:
        return "is"
    if item in out.parents:
        return "lies inside"
    if out in item.parents:
        return "holds"
    return None


def _job_paths(job: ScanJob) -> list[tuple[str, Path]]:
    paths = [] if is_mesh(job.source) else [("scan folder", job.folder)]
    sidecar = getattr(job.source, "path", None)
    if not is_mesh(job.source) and sidecar is not None and Path(sidecar).exists():
        paths.append(("sidecar", Path(sidecar)))
    paths += [(role.replace("_", " ").replace("extra.", "file of sidecar key "), Path(p))
              for role, p in scan_inputs(job).items()]
    return paths


def output_overlaps(out: Path, jobs: list[ScanJob]) -> list[str]:
    """One message per scan whose inputs the output root overlaps (empty when none)."""
    found = []
    for job in jobs:
        for role, p in _job_paths(job):
            how = overlaps(out, p)
            if how is not None:
                found.append(f"the output root {out} {how} the {role} {p} of scan {job.name!r}; the results "
                             "would overwrite it: choose an output root apart from every input")
                break
    return found
