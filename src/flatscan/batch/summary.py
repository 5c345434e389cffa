"""What a batch reports: ``OUT/summary.csv``, ``OUT/summary.json``, ``OUT/flatscan.log`` and the console.

One record per scan (``scan, status, stage, error, seconds, folder, key,
metrics``); ``summary.csv`` flattens each scan's metrics into columns
(``mesh.n_vertices``), ``summary.json`` keeps them nested. The batch's
``sequence:`` entries follow the scans: in ``summary.json`` under
``sequences``, in ``summary.csv`` as rows whose stage is ``sequence``
(status ``ok``, ``skipped``, ``partial`` or ``failed``, frame counts in
``sequence_frames`` and ``sequence_in_mean``).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import logging
import sys
from dataclasses import dataclass, field
from pathlib import Path

from flatscan.batch.config import BatchConfig
from flatscan.batch.sources import plain
from flatscan.batch.task import now
from flatscan.outputs import write_json, write_text
from flatscan.storage import url_of

__all__ = ["STATUSES", "SUMMARY_COLUMNS", "SUMMARY_FILES", "BatchResult", "BatchLog", "log", "log_record", "write_summary",
           "summary_still_true"]

STATUSES = ("ok", "failed", "skipped", "interrupted")
SUMMARY_COLUMNS = ["scan", "status", "stage", "error", "seconds", "folder"]

log = logging.getLogger("flatscan.batch")

#: What a batch writes at the output root itself (besides the scan folders).
SUMMARY_FILES = ("summary.json", "summary.csv", "flatscan.log", "report.html")


class _TqdmHandler(logging.Handler):
    """Log lines on stderr that leave a tqdm bar intact."""

    def emit(self, record):
        try:
            from tqdm import tqdm

            tqdm.write(self.format(record), file=sys.stderr)
        except Exception:  # noqa: BLE001
            self.handleError(record)


class _DeferredFile(logging.Handler):
    """``OUT/flatscan.log``, opened (and appended to) only once the run is known to do something.

    Until :meth:`open`, records are held in memory; :meth:`drop` forgets them
    (a run that found everything up to date leaves the log as it was).
    """

    def __init__(self, path: Path):
        super().__init__(logging.DEBUG)
        self.path = path
        self.held: list[logging.LogRecord] | None = []
        self.file: logging.FileHandler | None = None

    def open(self) -> None:
        if self.file is None and self.held is not None:
            self.file = logging.FileHandler(self.path, encoding="utf-8")
            self.file.setFormatter(self.formatter)
            for r in self.held:
                self.file.handle(r)
            self.held = None

    def drop(self) -> None:
        self.held = None

    def emit(self, record):
        if self.file is not None:
            self.file.handle(record)
        elif self.held is not None:
            self.held.append(record)

    def close(self):
        if self.file is not None:
            self.file.close()
        super().close()


@dataclass
class BatchLog:
    """The batch's log handlers: ``OUT/flatscan.log`` (once the run does something), stderr on request."""

    handlers: list = field(default_factory=list)
    file: _DeferredFile | None = None

    def start(self, out: Path, stderr: bool) -> None:
        self.file = _DeferredFile(out / "flatscan.log")
        self.file.setFormatter(logging.Formatter("%(asctime)s %(levelname)-7s %(message)s"))
        self.handlers.append(self.file)
        if stderr:
            sh = _TqdmHandler()
            sh.setLevel(logging.INFO)
            sh.setFormatter(logging.Formatter("%(message)s"))
            self.handlers.append(sh)
        for h in self.handlers:
            log.addHandler(h)
        log.setLevel(logging.DEBUG)

    def commit(self) -> None:
        """The run does something: its lines (those so far and the rest) go to ``OUT/flatscan.log``."""
        if self.file is not None:
            self.file.open()

    def discard(self) -> None:
        """The run did nothing: ``OUT/flatscan.log`` is left as it was (the lines went to stderr only)."""
        if self.file is not None:
            self.file.drop()

    @property
    def written(self) -> bool:
        """Whether this run appended to ``OUT/flatscan.log``."""
        return self.file is not None and self.file.file is not None

    def stop(self) -> None:
        """Detach the handlers; a run neither committed nor discarded (an error) keeps its lines."""
        self.commit()
        for h in self.handlers:
            log.removeHandler(h)
            h.close()
        self.handlers.clear()


@dataclass(frozen=True)
class BatchResult:
    """Outcome of :func:`run_batch`.

    Attributes
    ----------
    rows : tuple of dict
        One record per scan in config order (``scan, status, stage, error,
        seconds, folder, key, metrics``), as in ``summary.json``.
    exit_code : int
        0 all ok or skipped, 1 some scan failed (or a sequence is
        ``partial`` or ``failed``), 130 interrupted.
    sequences : tuple of dict
        One record per ``sequence:`` entry (``name, status, error, frames,
        in_mean, folder, seconds``; :func:`flatscan.batch.sequences.run_sequences`).
    """

    rows: tuple
    exit_code: int
    interrupted: bool
    out: Path
    sequences: tuple = ()

    @property
    def counts(self) -> dict[str, int]:
        return {s: sum(r["status"] == s for r in self.rows) for s in STATUSES}


def _fmt_metric(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def log_record(rec: dict) -> None:
    name, status = rec["scan"], rec["status"]
    if status == "ok":
        m = rec.get("metrics") or {}
        bits = [f"{k} {_fmt_metric(m[k])}" for k in ("n_vertices", "stress1_pairs", "foldovers") if k in m]
        log.info("ok       %s (%.1f s%s)", name, rec["seconds"], "; " + ", ".join(bits) if bits else "")
    elif status == "skipped":
        log.info("skipped  %s (up to date)", name)
    elif status == "failed":
        stage = f"{rec['stage']}: " if rec.get("stage") else ""
        log.error("FAILED   %s: %s%s", name, stage, rec["error"])
    else:
        log.warning("stopped  %s (%s)", name, rec.get("error") or status)
    for w in rec.get("warnings") or ():
        log.warning("warning  %s: %s", name, w)
    if rec.get("traceback"):
        log.debug("traceback of %s:\n%s", name, rec["traceback"].rstrip())


def _flat(metrics: dict, prefix: str = "") -> dict:
    flat = {}
    for k, v in metrics.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            flat.update(_flat(v, name + "."))
        elif isinstance(v, (list, tuple)):
            flat[name] = "x".join(str(x) for x in v) if all(isinstance(x, (int, float)) for x in v) \
                else json.dumps(plain(v))
        else:
            flat[name] = v
    return flat


def write_summary(config: BatchConfig, result: BatchResult, started: str, seconds: float) -> None:
    from flatscan import __version__

    rows = [{k: v for k, v in r.items() if k != "traceback"} for r in result.rows]
    write_json(config.out / "summary.json", {
        "config": url_of(config.path) or str(config.path), "out": url_of(config.out) or str(config.out),
        "flatscan": __version__, "started": started,
        "finished": now(), "seconds": seconds, "executor": dataclasses.asdict(config.executor),
        "interrupted": result.interrupted, "exit_code": result.exit_code, "counts": result.counts, "scans": rows,
        "sequences": list(result.sequences)})
    # A sequence is one more row after the scans: stage "sequence", its frames in the metric columns.
    seq_rows = [{"scan": q["name"], "status": q["status"], "stage": "sequence", "error": q.get("error", ""),
                 "seconds": q.get("seconds", 0.0), "folder": q.get("folder", ""),
                 "metrics": {"sequence_frames": q.get("frames"), "sequence_in_mean": q.get("in_mean")}}
                for q in result.sequences]
    metric_cols: list[str] = []
    flats = []
    for r in (*result.rows, *seq_rows):
        f = {(f"metric_{k}" if k in SUMMARY_COLUMNS else k): v for k, v in _flat(r.get("metrics") or {}).items()
             if k != "scan"}
        flats.append(f)
        metric_cols += [k for k in f if k not in metric_cols]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(SUMMARY_COLUMNS + metric_cols)
    for r, f in zip((*result.rows, *seq_rows), flats):
        row = [r["scan"], r["status"], r.get("stage", ""), r.get("error", ""), f"{r.get('seconds', 0.0):.3f}",
               r.get("folder", "")]
        row += ["" if f.get(k) is None else (repr(f[k]) if isinstance(f[k], float) else f[k]) for k in metric_cols]
        w.writerow(row)
    write_text(config.out / "summary.csv", buf.getvalue())


def summary_still_true(previous: dict | None, result: BatchResult) -> bool:
    """Whether a run that did nothing leaves ``previous`` (the output root's ``summary.json``) true as it is.

    True when every scan and sequence of ``result`` was skipped (up to date,
    not interrupted) and ``previous`` lists the same scans with the same keys
    and the same sequences, in the same order, all ``ok`` or ``skipped``, with
    exit code 0. Such a rerun writes nothing: the summary, the log and the
    report stay those of the last run that did work, byte for byte (on object
    storage: the same ETags, not uploaded again).
    """
    if not isinstance(previous, dict) or result.interrupted or result.exit_code != 0:
        return False
    if any(r["status"] != "skipped" for r in result.rows) or any(q["status"] != "skipped" for q in result.sequences):
        return False
    scans, seqs = previous.get("scans"), previous.get("sequences") or []
    if previous.get("exit_code") != 0 or previous.get("interrupted") or not isinstance(scans, list) \
            or not isinstance(seqs, list):
        return False
    if not all(isinstance(r, dict) and r.get("status") in ("ok", "skipped") for r in (*scans, *seqs)):
        return False
    return ([(r.get("scan"), r.get("key")) for r in scans] == [(r["scan"], r.get("key")) for r in result.rows]
            and [q.get("name") for q in seqs] == [q["name"] for q in result.sequences])
