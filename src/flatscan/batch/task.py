"""One scan of a batch as a picklable task, run into an atomic ``OUT/<name>/`` folder.

:func:`run_task` is what every executor runs, in this process or in a worker:
it calls the per-scan function (:func:`process_function`, the one place that
names it), writes ``config.yaml`` and ``run.json`` beside the outputs and
returns the scan's summary record. A failing scan leaves no folder.
"""

from __future__ import annotations

import os
import re
import shutil
import socket
import time
import traceback
import warnings
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable

import yaml

from flatscan.batch.resume import CONFIG_YAML, RUN_JSON
from flatscan.batch.sources import ScanSource, plain
from flatscan.config.settings import Settings
from flatscan.errors import ScanError
from flatscan.outputs import TMP_PREFIX, atomic_output_dir, disk_full_message, write_json, write_text
from flatscan.outputs.tmpnames import tmp_stem

__all__ = ["Task", "run_task", "record", "now", "remove_tmp", "process_function"]


def process_function() -> Callable:
    """The per-scan function: ``process(source, out_dir, settings) -> metrics dict``.

    The one call site of the pipeline in the batch: :func:`flatscan.run.flatten_scan`,
    which takes a range capture's sidecar or a mesh file alike. A test
    replaces it per task (:attr:`Task.process`) or here.
    """
    import flatscan.run

    return flatscan.run.flatten_scan


@dataclass(frozen=True)
class Task:
    """Everything a worker needs to run one scan (picklable)."""

    name: str
    source: ScanSource
    settings: Settings
    out: str
    key: str
    inputs: dict
    config: dict
    batch_config: str
    process: Callable | None = None
    resolved_paths: dict | None = None  # {role: the input file with its links followed}, for run.json
    storage: object | None = None  # a flatscan.batch.remote.RemoteSpec when inputs or outputs are URLs


def now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def record(name: str, status: str, *, stage: str = "", error: str = "", seconds: float = 0.0,
            folder: str = "", key: str = "", metrics: dict | None = None, **more) -> dict:
    rec = {"scan": name, "status": status, "stage": stage, "error": error, "seconds": seconds,
           "folder": folder, "key": key, "metrics": metrics or {}}
    rec.update(more)
    return rec


def _list_outputs(root: Path) -> list[dict]:
    out = []
    for p in sorted(root.rglob("*")):
        if p.is_file():
            out.append({"path": p.relative_to(root).as_posix(), "bytes": p.stat().st_size})
    return out


def run_task(task: Task) -> dict:
    """Run one scan into ``OUT/<name>/`` atomically and return its summary record.

    Never raises for a failing scan: a :class:`~flatscan.errors.ScanError` or any
    other exception becomes a ``failed`` record (with ``stage``, ``error`` and
    ``traceback``). ``KeyboardInterrupt`` propagates after the temporary folder
    is removed. Warnings raised by the scan are recorded, not printed.
    """
    if task.storage is not None:  # object storage: inputs fetched, result uploaded, by this worker
        from flatscan.batch.remote import run_remote

        return run_remote(task, run_task)
    t0 = time.perf_counter()
    started = now()
    final = Path(task.out) / task.name
    process = task.process or process_function()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        try:
            with atomic_output_dir(final) as tmp:
                metrics = process(task.source, tmp, task.settings)
                metrics = plain(dict(metrics or {}))
                outputs = _list_outputs(tmp)
                seconds = time.perf_counter() - t0
                write_text(tmp / CONFIG_YAML, _config_text(task))
                from flatscan import __version__

                write_json(tmp / RUN_JSON, {
                    "scan": task.name, "status": "ok", "key": task.key, "flatscan": __version__,
                    "batch_config": task.batch_config, "started": started, "finished": now(),
                    "seconds": seconds, "host": socket.gethostname(), "pid": os.getpid(),
                    "inputs": task.inputs, "resolved_paths": task.resolved_paths or {}, "outputs": outputs, "metrics": metrics,
                    "warnings": _warning_lines(caught)})
        except ScanError as exc:
            return record(task.name, "failed", stage=exc.stage, error=disk_full_message(exc, final) or str(exc.cause),
                           seconds=time.perf_counter() - t0, key=task.key, warnings=_warning_lines(caught))
        except Exception as exc:  # noqa: BLE001 -- a batch reports a scan's failure and goes on
            error = disk_full_message(exc, final) or f"{type(exc).__name__}: {exc}"
            return record(task.name, "failed", stage="", error=error,
                           seconds=time.perf_counter() - t0, key=task.key, warnings=_warning_lines(caught),
                           traceback=traceback.format_exc())
    return record(task.name, "ok", seconds=seconds, folder=str(final), key=task.key, metrics=metrics,
                   warnings=_warning_lines(caught))


def _warning_lines(caught) -> list[str]:
    lines = []
    for w in caught or ():
        line = f"{w.category.__name__}: {w.message} ({Path(w.filename).name}:{w.lineno})"
        if line not in lines:
            lines.append(line)
    return lines[:20]


def _config_text(task: Task) -> str:
    what = ("the batch entry of a mesh file" if "mesh_options" in task.config.get("sidecar", {})
            else "a valid scan.yaml")
    head = (f"# Resolved config of scan {task.name!r} (flatscan batch {task.batch_config}).\n"
            f"# `sidecar:` is {what}; `settings:` valid `defaults:` of a batch config.\n")
    return head + yaml.safe_dump(task.config, sort_keys=False, allow_unicode=True, default_flow_style=None)


_TMP_RE = r"^{prefix}{name}\.(?:[a-z0-9_]{{8}}|old\.\d+)$"


def remove_tmp(out: str | Path, name: str) -> None:
    """Remove the temporary folders of scan ``name`` (its worker died or was stopped)."""
    rx = re.compile(_TMP_RE.format(prefix=re.escape(TMP_PREFIX), name=re.escape(tmp_stem(name))))
    root = Path(out)
    try:
        for p in root.iterdir():
            if rx.match(p.name) and p.is_dir():
                shutil.rmtree(p, ignore_errors=True)
    except OSError:
        pass

