"""Run a validated batch: one atomic result folder per scan, a summary and a log.

The jobs are wired here; each job lives in its own module:

* :mod:`~flatscan.batch.resume`: what a scan's result depends on (its key) and
  whether ``OUT/<name>/`` already holds it (then the scan is ``skipped``);
* :mod:`~flatscan.batch.task`: one scan as a picklable task, run into a
  temporary folder renamed into place only when every output, ``config.yaml``
  and ``run.json`` are written; a failing scan leaves no folder;
* :mod:`~flatscan.batch.executors`: serial, processes or dask, one interface;
* :mod:`~flatscan.batch.sequences`: the ``sequence:`` entries, after the scans,
  each into ``OUT/<name>/`` (:func:`flatscan.sequence.run.flatten_sequence`);
* :mod:`~flatscan.batch.summary`: ``OUT/summary.csv``, ``OUT/summary.json``,
  ``OUT/flatscan.log`` and the progress bar.

A failing scan is reported and the other scans go on. With ``strict``, a scan
whose metrics carry a quality warning counts as failed, with the reasons.
"""

from __future__ import annotations

import dataclasses
import os
import socket
import sys
import time
from pathlib import Path
from typing import Callable

from flatscan.batch.config import BatchConfig, BatchError
from flatscan.batch.executors import make_executor
from flatscan.batch.sequences import run_sequences
from flatscan.batch.resume import CONFIG_YAML, RUN_JSON, file_sha256, input_hashes, scan_key, up_to_date
from flatscan.batch.sources import scan_inputs, source_to_dict
from flatscan.batch.summary import (STATUSES, SUMMARY_COLUMNS, SUMMARY_FILES, BatchLog, BatchResult, log, log_record,
                                    summary_still_true, write_summary)
from flatscan.batch.task import Task, now, record, run_task
from flatscan.config.settings import settings_to_dict
from flatscan.batch.remote import (RemoteSpec, display, is_remote, previous_summary, publish, pull_log, report_rows,
                                   to_urls)
from flatscan.outputs import remove_stale
from flatscan.storage import StorageError, default_mirror, url_of

__all__ = ["BatchResult", "BatchError", "Task", "run_batch", "run_task", "scan_inputs", "scan_key",
           "file_sha256", "quality_warning", "STATUSES", "SUMMARY_COLUMNS", "RUN_JSON",
           "CONFIG_YAML"]

LOCK_NAME = ".flatscan.lock"
REPORT_LIMIT = 2000  # scans of a report.html written to object storage (each needs its metrics.json fetched)


def _lock(out: Path):
    path = out / LOCK_NAME
    f = open(path, "a+", encoding="utf-8")
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        return f
    try:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.seek(0)
        who = f.read().strip()
        f.close()
        raise BatchError(f"{out}: another flatscan run is writing here ({who or 'unknown process'})") from None
    f.seek(0)
    f.truncate()
    f.write(f"pid {os.getpid()} on {socket.gethostname()}\n")
    f.flush()
    return f


class _Locks:
    """This client's lock file in the mirror and the prefix's lock on object storage, released together."""

    def __init__(self, local, prefix):
        self.local, self.prefix = local, prefix

    def close(self) -> None:
        self.local.close()
        try:
            self.prefix.release()
        except StorageError as exc:
            print(f"flatscan run: {exc}", file=sys.stderr)


def _remote_lock(config: BatchConfig, local) -> _Locks:
    """Take the out prefix's lock (:mod:`flatscan.storage.lock`), then list the prefix again under it."""
    from flatscan.outputs import OutputTargetError
    from flatscan.storage.lock import acquire

    try:
        prefix = acquire(url_of(config.out), config.storage_options)
    except StorageError as exc:
        local.close()
        raise BatchError(f"{exc}; nothing was written") from None
    locks = _Locks(local, prefix)
    try:
        config.check_out()  # what is done is decided under the lock: another run may have finished meanwhile
    except OutputTargetError as exc:
        locks.close()
        raise BatchError(str(exc)) from None
    return locks


def _prepare(config: BatchConfig, force: bool, process: Callable | None) -> list:
    """Per scan: a Task to run, or a finished record (skipped, or failed reading inputs)."""
    out = []
    opts = config.storage_options
    for job in config.scans:
        final = config.out / job.name
        sc_dict = to_urls(source_to_dict(job.source))  # a mirror path is its URL (the key stays the same)
        st_dict = settings_to_dict(job.settings)
        try:
            inputs = input_hashes(job, opts)
        except StorageError as exc:
            out.append(record(job.name, "failed", stage="read", error=str(exc)))
            continue
        except FileNotFoundError as exc:
            out.append(record(job.name, "failed", stage="read", error=f"{exc.filename}: file not found"))
            continue
        except OSError as exc:
            out.append(record(job.name, "failed", stage="read",
                              error=f"{exc.filename}: cannot read ({exc.strerror or exc})"))
            continue
        key = scan_key(sc_dict, st_dict, inputs)
        stored = None if force else up_to_date(final, key, opts)
        if stored is not None:
            out.append(record(job.name, "skipped", seconds=float(stored.get("seconds") or 0.0),
                              folder=display(final), key=key, metrics=stored.get("metrics") or {}))
            continue
        remote = url_of(final) is not None or is_remote(job)
        files = scan_inputs(job)
        out.append(Task(name=job.name, source=job.source, settings=job.settings, out=str(config.out), key=key,
                        inputs=inputs, config={"scan": job.name, "sidecar": sc_dict, "settings": st_dict},
                        batch_config=display(config.path), process=process,
                        resolved_paths={role: url_of(p) or os.path.realpath(p) for role, p in files.items()},
                        storage=RemoteSpec(root=str(default_mirror().root), options=opts,
                                           inputs=tuple(u for u in map(url_of, files.values()) if u))
                        if remote else None))
    return out


def quality_warning(metrics: dict) -> str | None:
    """The reasons of a scan's quality warning (``metrics["quality"] == "warning"``), or None.

    The verdict may be a string beside ``quality_reasons``, or a mapping
    ``{verdict | status, reasons}``; reasons are a string or a list of them.
    """
    q = (metrics or {}).get("quality")
    reasons = (metrics or {}).get("quality_reasons")
    if isinstance(q, dict):
        reasons = q.get("reasons", reasons)
        q = q.get("verdict", q.get("status"))
    if q != "warning":
        return None
    if isinstance(reasons, (list, tuple)):
        reasons = "; ".join(str(r) for r in reasons)
    return str(reasons) if reasons else "no reason given"


def _strict(rec: dict) -> dict:
    """``--strict``: an ok (or up-to-date) scan with a quality warning becomes a failure, folder kept."""
    if rec["status"] not in ("ok", "skipped"):
        return rec
    why = quality_warning(rec.get("metrics") or {})
    if why is None:
        return rec
    return {**rec, "status": "failed", "stage": "quality", "error": f"quality warning (--strict): {why}"}


def _run_tasks(config: BatchConfig, tasks: list[Task], done: Callable[[dict], None]) -> bool:
    """Run the tasks on the configured executor; True when interrupted."""
    ex = config.executor
    try:
        make_executor(dataclasses.replace(ex, workers=min(ex.n_workers, len(tasks)))).run(tasks, done)
    except KeyboardInterrupt:
        log.warning("interrupted: finished scans are kept, the others left no folder; "
                    "rerun the same command to complete the batch")
        return True
    return False


def _finish(config: BatchConfig, rows: dict, interrupted: bool, strict: bool, started: str,
            t0: float, logs: BatchLog, sequences: list | None = None) -> BatchResult:
    ordered = []
    for job in config.scans:
        rec = rows.get(job.name) or record(job.name, "interrupted", error="not run (interrupted)")
        if strict:
            before, rec = rec, _strict(rec)
            if rec is not before:
                log_record(rec)
        ordered.append(rec)
    failed = (any(r["status"] == "failed" for r in ordered)
              or any(q["status"] not in ("ok", "skipped") for q in sequences or ()))
    result = BatchResult(rows=tuple(ordered), interrupted=interrupted, out=config.out,
                         exit_code=130 if interrupted else (1 if failed else 0), sequences=tuple(sequences or ()))
    if summary_still_true(_previous_summary(config), result):  # a rerun that did nothing writes nothing
        logs.discard()
        n, q = len(result.rows), len(result.sequences)
        log.info("nothing to do: %d scan%s%s up to date; %s left as it was (its summary, log and report are "
                 "the last run's that did work)", n, "" if n == 1 else "s",
                 f" and {q} sequence{'' if q == 1 else 's'}" if q else "", display(config.out))
        return result
    logs.commit()
    write_summary(config, result, started, time.perf_counter() - t0)
    remote = url_of(config.out) is not None
    if remote and len(ordered) > REPORT_LIMIT:  # one GET per scan and a page nobody scrolls
        log.info("report.html not written: %d scans (a page on object storage shows at most %d; split the batch "
                 "into shards, or `flatscan report` a prefix of them)", len(ordered), REPORT_LIMIT)
    else:
        try:  # the page over all scans; a failure here must not cost the batch its results
            from flatscan.report.html import write_report

            scans = report_rows(config.out, list(ordered), config.storage_options) if remote else None
            write_report(config.out, scans)
        except Exception as exc:  # noqa: BLE001
            log.warning("report.html not written: %s", exc)
    if remote:  # the summary and the report go to the out prefix (the log at the very end)
        try:
            publish(config.out, ("summary.json", "summary.csv", "report.html"), config.storage_options)
        except StorageError as exc:
            log.error("summary not uploaded: %s", exc)
    c = result.counts
    seqs = ""
    if result.sequences:
        n = {s: sum(q["status"] == s for q in result.sequences) for s in ("ok", "skipped", "partial", "failed")}
        seqs = "; sequences: " + ", ".join(f"{v} {k}" for k, v in n.items() if v)
    log.info("done in %.1f s: %d ok, %d failed, %d skipped%s%s; summary in %s", time.perf_counter() - t0,
             c["ok"], c["failed"], c["skipped"], f", {c['interrupted']} interrupted" if interrupted else "", seqs,
             display(config.out / "summary.csv"))
    return result


def _previous_summary(config: BatchConfig) -> dict | None:
    """The output root's ``summary.json`` when it also holds the rest of a batch's files (else None)."""
    import json

    if url_of(config.out) is not None:
        names = SUMMARY_FILES if len(config.scans) <= REPORT_LIMIT else tuple(n for n in SUMMARY_FILES
                                                                              if n != "report.html")
        try:
            return previous_summary(config.out, names, config.storage_options)
        except StorageError:  # unreadable: written again (and the upload says why if it fails)
            return None
    if not all((config.out / n).is_file() for n in SUMMARY_FILES):
        return None
    try:
        return json.loads((config.out / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _count(n: int, what: str) -> str:
    return f"{n} {what}{'' if n == 1 else 's'}"


def _announce(config: BatchConfig, tasks: list[Task], rows: dict) -> None:
    """The log's first line, then the scans already decided (skipped, or failed reading inputs)."""
    ex = config.executor
    workers = "" if ex.type == "serial" else (
        f", {ex.address}" if ex.address else f", {_count(min(ex.n_workers, max(1, len(tasks))), 'worker')}")
    log.info("flatscan run %s: %d scans (%d to run), executor %s%s, out %s", display(config.path),
             len(config.scans), len(tasks), ex.type, workers, display(config.out))
    for rec in rows.values():
        log_record(rec)


def run_batch(config: BatchConfig, *, force: bool = False, progress: bool | None = None,
              process: Callable | None = None, log_to_stderr: bool = True, strict: bool = False) -> BatchResult:
    """Run every scan of a validated batch config.

    Parameters
    ----------
    config : BatchConfig
        From :func:`flatscan.batch.config.load_batch_config`.
    force : bool
        Redo scans whose results are up to date.
    progress : bool, optional
        Show a tqdm bar over scans; default: when stderr is a terminal.
    process : callable, optional
        ``process(source, out_dir, settings) -> dict`` run per scan (must be
        importable by name in worker processes); default
        :func:`flatscan.batch.task.process_function`.
    log_to_stderr : bool
        Also print the log lines (``OUT/flatscan.log`` always gets them).
    strict : bool
        A scan whose metrics carry a quality warning counts as failed
        (``flatscan run --strict``); its folder is kept.

    Returns
    -------
    BatchResult
        ``exit_code`` 0, 1 (some scan failed) or 130 (interrupted: the scans
        not finished are ``interrupted`` and leave no folder; rerun to finish).

    Raises
    ------
    BatchError
        The output root cannot be used (it overlaps an input, is locked by
        another run or is not writable; a prefix on object storage holds
        objects flatscan did not write or cannot be listed), or the executor
        cannot start. A URL ``out:`` gets the summary and ``report.html`` when the
        scans are done and ``flatscan.log`` last. A rerun that finds every scan
        (and sequence) up to date, with the summary already saying so, writes
        nothing at all (:func:`~flatscan.batch.summary.summary_still_true`):
        its log lines go to stderr only.
    """
    from tqdm import tqdm

    from flatscan.outputs import OutputTargetError

    remote = url_of(config.out) is not None
    try:
        config.check_out(fresh=not remote)  # never write where an input is, nor over a user's folder
    except OutputTargetError as exc:
        raise BatchError(str(exc)) from None
    t0, started, out = time.perf_counter(), now(), config.out
    try:
        out.mkdir(parents=True, exist_ok=True)
        lock = _lock(out)
    except OSError as exc:
        raise BatchError(f"{out}: cannot use the output root ({exc.strerror or exc})") from None
    if remote:
        lock = _remote_lock(config, lock)
        pull_log(out, config.storage_options)  # this run's log lines go after the earlier runs'
    logs = BatchLog()
    logs.start(out, log_to_stderr)
    bar = None
    try:
        for p in remove_stale(out):
            logs.commit()
            log.info("removed the temporary folder %s left by an interrupted run", p.name)
        prepared = _prepare(config, force, process)
        tasks = [p for p in prepared if isinstance(p, Task)]
        rows: dict[str, dict] = {p["scan"]: p for p in prepared if isinstance(p, dict)}
        if tasks or any(r["status"] != "skipped" for r in rows.values()):
            logs.commit()  # the run does something: its log is written as it goes
        _announce(config, tasks, rows)
        show = sys.stderr.isatty() if progress is None else progress
        bar = tqdm(total=len(config.scans), initial=len(rows), unit="scan", desc="flatscan", disable=not show,
                   file=sys.stderr, dynamic_ncols=True)

        def done(rec: dict) -> None:
            rows[rec["scan"]] = rec
            log_record(rec)
            bar.set_postfix_str(rec["scan"], refresh=False)
            bar.update(1)

        interrupted = _run_tasks(config, tasks, done) if tasks else False
        seqs = [] if interrupted or not config.sequences else run_sequences(config, force=force)
        return _finish(config, rows, interrupted, strict, started, t0, logs, seqs)  # a sequence failed or partial: exit 1
    finally:
        if bar is not None:
            bar.close()
        logs.stop()
        if remote and logs.written:
            _publish_log(config)
        lock.close()  # the log is uploaded while the prefix is still this run's


def _publish_log(config: BatchConfig) -> None:
    try:
        publish(config.out, ("flatscan.log",), config.storage_options)
    except StorageError as exc:
        print(f"flatscan run: flatscan.log not uploaded: {exc}", file=sys.stderr)
