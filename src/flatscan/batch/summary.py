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

__all__ = ["STATUSES", "SUMMARY_COLUMNS", "BatchResult", "BatchLog", "log", "log_record", "write_summary"]

STATUSES = ("ok", "failed", "skipped", "interrupted")
SUMMARY_COLUMNS = ["scan", "status", "stage", "error", "seconds", "folder"]

log = logging.getLogger("flatscan.batch")


class _TqdmHandler(logging.Handler):
    """Log lines on stderr that leave a tqdm bar intact."""

    def emit(self, record):
        try:
            from tqdm import tqdm

            tqdm.write(self.format(record), file=sys.stderr)
        except Exception:  # noqa: BLE001
            self.handleError(record)


@dataclass
class BatchLog:
    """The batch's log handlers: ``OUT/flatscan.log`` always, stderr on request."""

    handlers: list = field(default_factory=list)

    def start(self, out: Path, stderr: bool) -> None:
        fh = logging.FileHandler(out / "flatscan.log", encoding="utf-8")
        fh.setLevel(logging.DEBUG)
        fh.setFormatter(logging.Formatter("%(asctime)s %(levelname)-7s %(message)s"))
        self.handlers.append(fh)
        if stderr:
            sh = _TqdmHandler()
            sh.setLevel(logging.INFO)
            sh.setFormatter(logging.Formatter("%(message)s"))
            self.handlers.append(sh)
        for h in self.handlers:
            log.addHandler(h)
        log.setLevel(logging.DEBUG)

    def stop(self) -> None:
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
