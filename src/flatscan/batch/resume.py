"""Resume: what a scan's result depends on, and whether ``OUT/<name>/`` already holds it.

A scan is skipped when ``OUT/<name>/run.json`` holds the same key -- the
SHA-256 of the resolved sidecar and settings, the input files' SHA-256 (their
ETags on object storage) and the flatscan version -- and every output it lists
is there with its size.

A sequence entry is skipped the same way (:func:`sequence_key`,
:func:`sequence_up_to_date`): its key covers every frame's scan key, in order
and by name, the reference and the alignment options; only a run in which
every frame made the mean is reused (a frame that failed is tried again).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from flatscan.batch.sources import ScanJob, scan_inputs

__all__ = ["RUN_JSON", "CONFIG_YAML", "file_sha256", "input_hashes", "scan_key", "sequence_key",
           "sequence_up_to_date", "up_to_date"]

RUN_JSON = "run.json"
CONFIG_YAML = "config.yaml"


def file_sha256(path: str | Path, *, chunk: int = 1 << 20) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(chunk):
            h.update(block)
    return h.hexdigest()


def _swap(x: Any, table: dict) -> Any:
    if isinstance(x, str):
        return table.get(x, x)
    if isinstance(x, dict):
        return {k: _swap(v, table) for k, v in x.items()}
    if isinstance(x, list):
        return [_swap(v, table) for v in x]
    return x


def scan_key(sidecar: dict, settings: dict, inputs: dict) -> str:
    """Resume key: SHA-256 over what the results depend on.

    ``sidecar`` and ``settings`` are the resolved mappings, ``inputs``
    ``{role: {"sha256": ...}}``. File locations and the scan name are left
    out, so moving the data or renaming a scan does not redo it; contents are in.
    """
    from flatscan import __version__

    # extras name files by path: put their hashes in instead
    swap = {v["path"]: _content(v) for role, v in inputs.items() if role.startswith("extra")}
    sc = _swap({k: v for k, v in sidecar.items() if k not in ("name", "range", "texture")}, swap)
    st = json.loads(json.dumps(settings))
    st.get("chessboard", {}).pop("image", None)
    doc = {"flatscan": __version__, "sidecar": sc, "settings": st,
           "inputs": {role: v["sha256"] if "sha256" in v else _content(v) for role, v in sorted(inputs.items())}}
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _content(v: dict) -> str:
    """What identifies an input's bytes: its SHA-256, or its ETag on object storage."""
    return "sha256:" + v["sha256"] if "sha256" in v else "etag:" + v["etag"]


def up_to_date(final: Path, key: str, storage_options: dict | None = None) -> dict | None:
    """The stored run.json when ``final`` holds complete results for ``key`` (a URL prefix's too)."""
    from flatscan.storage import url_of

    if url_of(final) is not None:
        from flatscan.batch.remote import remote_up_to_date

        return remote_up_to_date(final, key, storage_options or {})
    try:
        run = json.loads((final / RUN_JSON).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(run, dict) or run.get("status") != "ok" or run.get("key") != key:
        return None
    if not (final / CONFIG_YAML).is_file():
        return None
    return run if _files_intact(final, run.get("outputs")) else None


def _files_intact(folder: Path, listed, skip: str | None = None) -> bool:
    """Every file of a marker's ``outputs`` list (``{path, bytes}``) is in ``folder`` with its size (``skip`` aside)."""
    for o in listed or []:
        try:
            if o["path"] != skip and (folder / o["path"]).stat().st_size != o["bytes"]:
                return False
        except (OSError, KeyError, TypeError):
            return False
    return True



def input_hashes(job: ScanJob, storage_options: dict | None = None) -> dict[str, dict]:
    """``{role: {path, sha256, bytes}}`` of every file the scan reads (OSError when one does not open).

    Files on object storage are identified by their ETag instead (``{path: URL, etag, bytes}``).
    """
    from flatscan.batch.remote import is_remote, remote_input_hashes as remote_hashes

    if is_remote(job):
        return remote_hashes(job, storage_options or {})
    inputs = {}
    for role, p in scan_inputs(job).items():
        inputs[role] = {"path": str(p), "sha256": file_sha256(p), "bytes": p.stat().st_size}
    return inputs


def sequence_key(job) -> str | None:
    """Resume key of a batch's sequence entry (a :class:`~flatscan.sequence.config.SequenceJob`).

    None when a frame's sidecar or input file cannot be read: the sequence
    then runs, and reports that frame.
    """
    from flatscan import __version__
    from flatscan.batch.sources import source_to_dict
    from flatscan.config.settings import settings_to_dict
    from flatscan.sequence.run import SequenceError, frame_names
    from flatscan.sources.range.sidecar import read_sidecar

    settings = settings_to_dict(job.settings)
    try:
        frames = []
        for name, fr in zip(frame_names(job.frames), job.frames):
            sc = read_sidecar(Path(fr)) if isinstance(fr, (str, Path)) else fr
            one = ScanJob(name=name, folder=Path(sc.path).parent, source=sc, settings=job.settings, entry=0)
            frames.append([name, scan_key(source_to_dict(sc), settings, input_hashes(one))])
    except (SequenceError, ValueError, OSError):
        return None
    doc = {"flatscan": __version__, "frames": frames, "reference": job.reference, "align": job.align}
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=True, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def sequence_up_to_date(folder: Path, key: str | None) -> dict | None:
    """The sequence marker of ``folder`` when it holds a complete run for ``key`` with every file it lists."""
    from flatscan.outputs.files import read_marker

    marker = read_marker(folder) if key is not None else None
    if (marker is None or marker.get("kind") != "sequence" or marker.get("status") != "done"
            or marker.get("key") != key or marker.get("complete") is not True):
        return None
    # the marker lists itself as written when the run started ("running"): its own size has changed
    return marker if _files_intact(folder, marker.get("outputs"), skip=RUN_JSON) else None
