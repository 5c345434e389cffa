"""Run a validated batch: one atomic result folder per scan, a summary and a log.

Each scan runs :func:`flatscan.pipeline.process_scan` into a temporary folder
beside ``OUT/<name>/`` that is renamed into place only when every output,
``config.yaml`` (the resolved sidecar and settings) and ``run.json`` (input
hashes, resume key, metrics) are written (:func:`flatscan.outputs.files.atomic_output_dir`).
A failing scan leaves no folder and is reported in ``OUT/summary.csv``,
``OUT/summary.json`` and ``OUT/flatscan.log``; the other scans go on.

Executors (``executor.type``):

* ``serial``: in this process, one scan after the other;
* ``processes``: a small pool of spawned worker processes, each running one scan
  at a time, so memory is bounded by the number of workers. The pool is ours,
  not ``concurrent.futures``: it knows which scan each worker runs, so a worker
  that dies (``os._exit``, SIGKILL, out of memory) fails exactly that scan and is
  replaced, while a ``ProcessPoolExecutor`` would break every pending future;
* ``dask``: the same per-scan function on a Dask cluster (``address:``) or a
  ``LocalCluster`` on 127.0.0.1 without dashboard (``pip install 'flatscan[dask]'``).
  Workers must see the output root at the same path.

Resume: a scan is skipped when ``OUT/<name>/run.json`` holds the same key --
the SHA-256 of the resolved sidecar and settings, the input files' SHA-256 and
the flatscan version -- and every output it lists is there.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
import json
import logging
import os
import re
import shutil
import signal
import socket
import sys
import threading
import time
import traceback
import warnings
from collections import deque
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable

import yaml

from flatscan.batch.config import BatchConfig, ExecutorConfig, ScanJob
from flatscan.config.settings import Settings, settings_to_dict
from flatscan.errors import ScanError
from flatscan.outputs.files import TMP_PREFIX, atomic_output_dir, remove_stale, write_json, write_text
from flatscan.sources.range.sidecar import Orthographic, Pinhole, Sidecar

__all__ = ["BatchResult", "BatchError", "Task", "run_batch", "run_task", "scan_inputs", "scan_key",
           "sidecar_to_dict", "file_sha256", "STATUSES", "SUMMARY_COLUMNS"]

STATUSES = ("ok", "failed", "skipped", "interrupted")
SUMMARY_COLUMNS = ["scan", "status", "stage", "error", "seconds", "folder"]
RUN_JSON = "run.json"
CONFIG_YAML = "config.yaml"
LOCK_NAME = ".flatscan.lock"
GRACE_SECONDS = 10.0  # for interrupted workers to remove their temporary folders

log = logging.getLogger("flatscan.batch")


class BatchError(RuntimeError):
    """The batch cannot start (output root locked or not writable, Dask missing)."""


# --- what a scan's result depends on ---------------------------------------------------------------

def file_sha256(path: str | Path, *, chunk: int = 1 << 20) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(chunk):
            h.update(block)
    return h.hexdigest()


def _plain(x: Any, paths: dict | None = None, where: str = "") -> Any:
    """JSON/YAML-ready copy of a value; ``Path`` values are noted in ``paths``."""
    if isinstance(x, Path):
        if paths is not None:
            paths[where] = x
        return str(x)
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: _plain(getattr(x, f.name), paths, f"{where}.{f.name}") for f in dataclasses.fields(x)}
    if isinstance(x, dict):
        return {str(k): _plain(v, paths, f"{where}.{k}") for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v, paths, f"{where}[{i}]") for i, v in enumerate(x)]
    if isinstance(x, (bool, int, float, str)) or x is None:
        return x
    if hasattr(x, "tolist"):  # numpy arrays and scalars
        return x.tolist()
    return repr(x)


def sidecar_to_dict(sc: Sidecar) -> dict:
    """The sidecar as a ``scan.yaml`` mapping with absolute paths (what was used).

    A mesh-file scan (:class:`flatscan.general.MeshSource`) gives its batch
    entry instead: ``{name, path, mesh_options: {...}}``.
    """
    from flatscan.config.mesh_options import mesh_options_to_dict
    from flatscan.general import MeshSource

    if isinstance(sc, MeshSource):
        return {"name": sc.name, "path": str(sc.path), "mesh_options": mesh_options_to_dict(sc.options)}
    d: dict[str, Any] = {"name": sc.name, "range": str(sc.range)}
    if sc.texture is not None:
        d["texture"] = str(sc.texture)
    if sc.channel is not None:
        d["channel"] = sc.channel
    if sc.depth_scale is not None:
        d["depth_scale"] = sc.depth_scale
    d["depth_is"] = sc.depth_is
    if isinstance(sc.camera, Pinhole):
        d["camera"] = {"fx": sc.camera.fx, "fy": sc.camera.fy, "cx": sc.camera.cx, "cy": sc.camera.cy}
    elif isinstance(sc.camera, Orthographic):
        d["camera"] = {"pixel_pitch": [sc.camera.dx, sc.camera.dy]}
    inv = {"zero": sc.invalid.zero}
    if sc.invalid.min_depth is not None:
        inv["min_depth"] = sc.invalid.min_depth
    if sc.invalid.max_depth is not None:
        inv["max_depth"] = sc.invalid.max_depth
    d["invalid"] = inv
    if sc.roi is not None:
        d["roi"] = {"rows": [sc.roi.row0, sc.roi.row1], "cols": [sc.roi.col0, sc.roi.col1]}
    for k, v in sc.extra.items():
        d[k] = _plain(v)
    return d


def scan_inputs(job: ScanJob) -> dict[str, Path]:
    """The files a scan reads: ``{role: path}`` (range or mesh, texture, chessboard image, sidecar extras)."""
    from flatscan.general import MeshSource

    if isinstance(job.sidecar, MeshSource):
        files = {"mesh": job.sidecar.path}
        tex = job.sidecar.options.texture
        if tex is not None:
            files["texture"] = tex if tex.is_absolute() else job.sidecar.path.parent / tex
        if job.settings.chessboard.image is not None:
            files["chessboard_image"] = job.settings.chessboard.image
        return files
    files: dict[str, Path] = {"range": job.sidecar.range}
    if job.sidecar.texture is not None:
        files["texture"] = job.sidecar.texture
    if job.settings.chessboard.image is not None:
        files["chessboard_image"] = job.settings.chessboard.image
    extra: dict[str, Path] = {}
    _plain(job.sidecar.extra, extra, "extra")
    files.update(extra)
    return files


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
    swap = {v["path"]: "sha256:" + v["sha256"] for role, v in inputs.items() if role.startswith("extra")}
    sc = _swap({k: v for k, v in sidecar.items() if k not in ("name", "range", "texture")}, swap)
    st = json.loads(json.dumps(settings))
    st.get("chessboard", {}).pop("image", None)
    doc = {"flatscan": __version__, "sidecar": sc, "settings": st,
           "inputs": {role: v["sha256"] for role, v in sorted(inputs.items())}}
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


# --- the per-scan function (runs in workers) ----------------------------------------------------------

@dataclass(frozen=True)
class Task:
    """Everything a worker needs to run one scan (picklable)."""

    name: str
    sidecar: Sidecar
    settings: Settings
    out: str
    key: str
    inputs: dict
    config: dict
    batch_config: str
    process: Callable | None = None


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _record(name: str, status: str, *, stage: str = "", error: str = "", seconds: float = 0.0,
            folder: str = "", key: str = "", metrics: dict | None = None, **more) -> dict:
    rec = {"scan": name, "status": status, "stage": stage, "error": error, "seconds": seconds,
           "folder": folder, "key": key, "metrics": metrics or {}}
    rec.update(more)
    return rec


def _default_process() -> Callable:
    import flatscan.general  # resolved at call time (tests and plugins may replace it)

    return flatscan.general.process_source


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
    t0 = time.perf_counter()
    started = _now()
    final = Path(task.out) / task.name
    process = task.process or _default_process()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        try:
            with atomic_output_dir(final) as tmp:
                metrics = process(task.sidecar, tmp, task.settings)
                metrics = _plain(dict(metrics or {}))
                outputs = _list_outputs(tmp)
                seconds = time.perf_counter() - t0
                write_text(tmp / CONFIG_YAML, _config_text(task))
                from flatscan import __version__

                write_json(tmp / RUN_JSON, {
                    "scan": task.name, "status": "ok", "key": task.key, "flatscan": __version__,
                    "batch_config": task.batch_config, "started": started, "finished": _now(),
                    "seconds": seconds, "host": socket.gethostname(), "pid": os.getpid(),
                    "inputs": task.inputs, "outputs": outputs, "metrics": metrics,
                    "warnings": _warning_lines(caught)})
        except ScanError as exc:
            return _record(task.name, "failed", stage=exc.stage, error=str(exc.cause),
                           seconds=time.perf_counter() - t0, key=task.key, warnings=_warning_lines(caught))
        except Exception as exc:  # noqa: BLE001 -- a batch reports a scan's failure and goes on
            return _record(task.name, "failed", stage="", error=f"{type(exc).__name__}: {exc}",
                           seconds=time.perf_counter() - t0, key=task.key, warnings=_warning_lines(caught),
                           traceback=traceback.format_exc())
    return _record(task.name, "ok", seconds=seconds, folder=str(final), key=task.key, metrics=metrics,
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


def _up_to_date(final: Path, key: str) -> dict | None:
    """The stored run.json when ``final`` holds complete results for ``key``."""
    try:
        run = json.loads((final / RUN_JSON).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(run, dict) or run.get("status") != "ok" or run.get("key") != key:
        return None
    if not (final / CONFIG_YAML).is_file():
        return None
    for o in run.get("outputs") or []:
        try:
            if (final / o["path"]).stat().st_size != o["bytes"]:
                return None
        except (OSError, KeyError, TypeError):
            return None
    return run


_TMP_RE = r"^{prefix}{name}\.(?:[a-z0-9_]{{8}}|old\.\d+)$"


def _remove_tmp(out: str | Path, name: str) -> None:
    """Remove the temporary folders of scan ``name`` (its worker died or was stopped)."""
    rx = re.compile(_TMP_RE.format(prefix=re.escape(TMP_PREFIX), name=re.escape(name)))
    root = Path(out)
    try:
        for p in root.iterdir():
            if rx.match(p.name) and p.is_dir():
                shutil.rmtree(p, ignore_errors=True)
    except OSError:
        pass


# --- executors ---------------------------------------------------------------------------------------

def _run_serial(tasks: list[Task], ex: ExecutorConfig, done: Callable[[dict], None]) -> None:
    for t in tasks:
        done(run_task(t))


_SIGNALLED: list[int] = []


def _worker_signal(signum, frame):
    # First SIGINT/SIGTERM: stop the scan (atomic_output_dir removes its folder); ignore repeats,
    # so the clean-up itself is not interrupted.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    _SIGNALLED.append(signum)
    raise KeyboardInterrupt


def _worker_main(conn) -> None:
    """Worker process: run tasks received on ``conn`` one at a time until told to stop."""
    signal.signal(signal.SIGINT, _worker_signal)
    signal.signal(signal.SIGTERM, _worker_signal)
    try:
        while True:
            try:
                task = conn.recv()
            except (EOFError, OSError):
                return
            except Exception as exc:  # noqa: BLE001 -- e.g. the process function does not import here
                conn.send({"worker_error": f"{type(exc).__name__}: {exc}"})
                continue
            if task is None:
                return
            conn.send(run_task(task))
    except KeyboardInterrupt:
        try:
            conn.send({"interrupted": True, "signal": _SIGNALLED[0] if _SIGNALLED else signal.SIGINT})
        except Exception:  # noqa: BLE001 -- the parent may be gone
            pass


THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")


def worker_threads(n_workers: int) -> int:
    """Threads each worker's BLAS/OpenMP/Numba pools get: the cores shared out, at least 1."""
    from flatscan.batch.config import default_workers

    return max(1, default_workers() // max(1, n_workers))


class _Worker:
    def __init__(self, ctx, threads: int):
        self.conn, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(target=_worker_main, args=(child,), name="flatscan-batch-worker")
        # Thread pools sized for the whole machine in every worker oversubscribe the cores
        # (OpenBLAS threads spin while waiting): share the cores out, unless the user set them.
        saved = {k: os.environ.get(k) for k in THREAD_VARS}
        try:
            for k in THREAD_VARS:
                os.environ.setdefault(k, str(threads))
            self.proc.start()
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
        child.close()
        self.task: Task | None = None


def _died(task: Task, code: int | None) -> dict:
    if code is not None and code < 0:
        try:
            how = f"killed by {signal.Signals(-code).name}"
        except ValueError:
            how = f"killed by signal {-code}"
    else:
        how = f"exit code {code}"
    return _record(task.name, "failed", stage="worker", key=task.key,
                   error=f"the worker process running this scan died ({how}); no output was kept")


def _run_processes(tasks: list[Task], ex: ExecutorConfig, done: Callable[[dict], None]) -> None:
    import multiprocessing as mp
    from multiprocessing.connection import wait

    ctx = mp.get_context("spawn")
    pending = deque(tasks)
    idle: list[_Worker] = []
    busy: list[_Worker] = []
    interrupted = False
    try:
        while pending or busy:
            while pending and len(busy) < ex.n_workers:
                w = idle.pop() if idle else _Worker(ctx, worker_threads(ex.n_workers))
                w.task = pending.popleft()
                try:
                    w.conn.send(w.task)
                except OSError:  # died while idle: put the task back, start another worker
                    pending.appendleft(w.task)
                    w.proc.join()
                    continue
                busy.append(w)
            ready = set(wait([w.conn for w in busy] + [w.proc.sentinel for w in busy]))
            for w in list(busy):
                if w.conn not in ready and w.proc.sentinel not in ready:
                    continue
                msg = None
                try:
                    if w.conn.poll():
                        msg = w.conn.recv()
                except (EOFError, OSError):
                    msg = None
                if msg is None and w.proc.is_alive():
                    continue  # pipe closed, process still exiting: its sentinel follows
                busy.remove(w)
                task, w.task = w.task, None
                if isinstance(msg, dict) and msg.get("interrupted"):
                    w.proc.join(5)
                    _remove_tmp(task.out, task.name)
                    if msg.get("signal") == signal.SIGINT:
                        done(_record(task.name, "interrupted", key=task.key, error="interrupted (SIGINT)"))
                        raise KeyboardInterrupt  # Ctrl-C reached the workers: stop the batch
                    done(_record(task.name, "failed", stage="worker", key=task.key,
                                 error=f"the worker process was stopped ({signal.Signals(msg['signal']).name})"))
                    continue
                if isinstance(msg, dict) and "worker_error" in msg:
                    idle.append(w)
                    done(_record(task.name, "failed", stage="worker", key=task.key,
                                 error=f"the worker process could not load the scan's task ({msg['worker_error']})"))
                    continue
                if msg is None:
                    w.proc.join()
                    _remove_tmp(task.out, task.name)
                    done(_died(task, w.proc.exitcode))
                    continue
                if w.proc.is_alive():
                    idle.append(w)
                done(msg)
    except BaseException:
        interrupted = True
        raise
    finally:
        _shutdown(idle, busy, interrupted)


def _shutdown(idle: list[_Worker], busy: list[_Worker], interrupted: bool) -> None:
    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None  # finish the clean-up
    try:
        for w in idle:
            try:
                w.conn.send(None)
            except OSError:
                pass
        for w in busy:
            if w.proc.is_alive():
                try:
                    os.kill(w.proc.pid, signal.SIGINT)
                except OSError:
                    pass
        deadline = time.monotonic() + GRACE_SECONDS
        for w in idle + busy:
            w.proc.join(max(0.0, deadline - time.monotonic()))
            if w.proc.is_alive():
                w.proc.kill()
                w.proc.join()
            w.conn.close()
        for w in busy:
            if w.task is not None:
                _remove_tmp(w.task.out, w.task.name)
    finally:
        if main:
            signal.signal(signal.SIGINT, old)


def _run_dask(tasks: list[Task], ex: ExecutorConfig, done: Callable[[dict], None]) -> None:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise BatchError("executor: dask needs the optional extra: pip install 'flatscan[dask]'") from None
    import uuid

    cluster = None
    if ex.address:
        try:
            client = Client(ex.address, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise BatchError(f"executor.address: cannot reach the Dask scheduler at {ex.address} ({exc})") from None
    else:
        cluster = LocalCluster(n_workers=ex.n_workers, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None)
        client = Client(cluster)
    run = uuid.uuid4().hex[:8]
    futures = {}
    try:
        for t in tasks:
            futures[client.submit(run_task, t, key=f"flatscan-{t.name}-{run}", pure=False)] = t
        for fut in as_completed(list(futures)):
            t = futures[fut]
            try:
                rec = fut.result()
            except Exception as exc:  # noqa: BLE001 -- KilledWorker, lost connection ...
                _remove_tmp(t.out, t.name)
                rec = _record(t.name, "failed", stage="worker", key=t.key,
                              error=f"the Dask task failed ({type(exc).__name__}: {exc}); no output was kept")
            done(rec)
    except BaseException:
        client.cancel(list(futures))
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
            for t in tasks:  # workers stopped mid-scan leave temporary folders
                _remove_tmp(t.out, t.name)


EXECUTORS: dict[str, Callable] = {"serial": _run_serial, "processes": _run_processes, "dask": _run_dask}


# --- logging and progress -------------------------------------------------------------------------------

class _TqdmHandler(logging.Handler):
    """Log lines on stderr that leave a tqdm bar intact."""

    def emit(self, record):
        try:
            from tqdm import tqdm

            tqdm.write(self.format(record), file=sys.stderr)
        except Exception:  # noqa: BLE001
            self.handleError(record)


@dataclass
class _Logging:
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


# --- the batch -----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class BatchResult:
    """Outcome of :func:`run_batch`.

    Attributes
    ----------
    rows : tuple of dict
        One record per scan in config order (``scan, status, stage, error,
        seconds, folder, key, metrics``), as in ``summary.json``.
    exit_code : int
        0 all ok or skipped, 1 some scan failed, 130 interrupted.
    """

    rows: tuple
    exit_code: int
    interrupted: bool
    out: Path

    @property
    def counts(self) -> dict[str, int]:
        return {s: sum(r["status"] == s for r in self.rows) for s in STATUSES}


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


def _prepare(config: BatchConfig, force: bool, process: Callable | None):
    """Per scan: a Task to run, or a finished record (skipped, or failed reading inputs)."""
    out = []
    for job in config.scans:
        final = config.out / job.name
        sc_dict = sidecar_to_dict(job.sidecar)
        st_dict = settings_to_dict(job.settings)
        inputs = {}
        try:
            for role, p in scan_inputs(job).items():
                inputs[role] = {"path": str(p), "sha256": file_sha256(p), "bytes": p.stat().st_size}
        except FileNotFoundError as exc:
            out.append(_record(job.name, "failed", stage="read", error=f"{exc.filename}: file not found"))
            continue
        except OSError as exc:
            out.append(_record(job.name, "failed", stage="read",
                               error=f"{exc.filename}: cannot read ({exc.strerror or exc})"))
            continue
        key = scan_key(sc_dict, st_dict, inputs)
        stored = None if force else _up_to_date(final, key)
        if stored is not None:
            out.append(_record(job.name, "skipped", seconds=float(stored.get("seconds") or 0.0),
                               folder=str(final), key=key, metrics=stored.get("metrics") or {}))
            continue
        out.append(Task(name=job.name, sidecar=job.sidecar, settings=job.settings, out=str(config.out), key=key,
                        inputs=inputs, config={"scan": job.name, "sidecar": sc_dict, "settings": st_dict},
                        batch_config=str(config.path), process=process))
    return out


def _fmt_metric(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _log_record(rec: dict) -> None:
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


def run_batch(config: BatchConfig, *, force: bool = False, progress: bool | None = None,
              process: Callable | None = None, log_to_stderr: bool = True) -> BatchResult:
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
        ``process(sidecar, out_dir, settings) -> dict`` run per scan (must be
        importable by name in worker processes); default
        :func:`flatscan.pipeline.process_scan`.
    log_to_stderr : bool
        Also print the log lines (``OUT/flatscan.log`` always gets them).

    Returns
    -------
    BatchResult
        ``exit_code`` 0, 1 (some scan failed) or 130 (interrupted: the scans
        not finished are ``interrupted`` and leave no folder; rerun to finish).

    Raises
    ------
    BatchError
        The output root cannot be used (locked by another run, not writable),
        or the executor cannot start.
    """
    from tqdm import tqdm

    t0 = time.perf_counter()
    started = _now()
    out = config.out
    try:
        out.mkdir(parents=True, exist_ok=True)
        lock = _lock(out)
    except OSError as exc:
        raise BatchError(f"{out}: cannot use the output root ({exc.strerror or exc})") from None
    logs = _Logging()
    logs.start(out, log_to_stderr)
    bar = None
    try:
        ex = config.executor
        for p in remove_stale(out):
            log.info("removed the temporary folder %s left by an interrupted run", p.name)
        prepared = _prepare(config, force, process)
        tasks = [p for p in prepared if isinstance(p, Task)]
        rows: dict[str, dict] = {p["scan"]: p for p in prepared if isinstance(p, dict)}
        workers = "" if ex.type == "serial" else (
            f", {ex.address}" if ex.address else f", {min(ex.n_workers, max(1, len(tasks)))} workers")
        log.info("flatscan run %s: %d scans (%d to run), executor %s%s, out %s", config.path, len(config.scans),
                 len(tasks), ex.type, workers, out)
        for rec in prepared:
            if isinstance(rec, dict):
                _log_record(rec)
        show = sys.stderr.isatty() if progress is None else progress
        bar = tqdm(total=len(config.scans), initial=len(rows), unit="scan", desc="flatscan", disable=not show,
                   file=sys.stderr, dynamic_ncols=True)

        def done(rec: dict) -> None:
            rows[rec["scan"]] = rec
            _log_record(rec)
            bar.set_postfix_str(rec["scan"], refresh=False)
            bar.update(1)

        interrupted = False
        if tasks:
            run = EXECUTORS[ex.type]
            try:
                run(tasks, dataclasses.replace(ex, workers=min(ex.n_workers, len(tasks))), done)
            except KeyboardInterrupt:
                interrupted = True
                log.warning("interrupted: finished scans are kept, the others left no folder; "
                            "rerun the same command to complete the batch")
        ordered = []
        for job in config.scans:
            rec = rows.get(job.name) or _record(job.name, "interrupted", error="not run (interrupted)")
            ordered.append(rec)
        result = BatchResult(rows=tuple(ordered), interrupted=interrupted, out=out,
                             exit_code=130 if interrupted else (1 if any(r["status"] == "failed" for r in ordered)
                                                               else 0))
        _write_summary(config, result, started, time.perf_counter() - t0)
        try:  # the page over all scans; a failure here must not cost the batch its results
            from flatscan.report.html import write_report

            write_report(out)
        except Exception as exc:  # noqa: BLE001
            log.warning("report.html not written: %s", exc)
        c = result.counts
        log.info("done in %.1f s: %d ok, %d failed, %d skipped%s; summary in %s", time.perf_counter() - t0,
                 c["ok"], c["failed"], c["skipped"], f", {c['interrupted']} interrupted" if interrupted else "",
                 out / "summary.csv")
        return result
    finally:
        if bar is not None:
            bar.close()
        logs.stop()
        lock.close()


def _flat(metrics: dict, prefix: str = "") -> dict:
    flat = {}
    for k, v in metrics.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            flat.update(_flat(v, name + "."))
        elif isinstance(v, (list, tuple)):
            flat[name] = "x".join(str(x) for x in v) if all(isinstance(x, (int, float)) for x in v) \
                else json.dumps(_plain(v))
        else:
            flat[name] = v
    return flat


def _write_summary(config: BatchConfig, result: BatchResult, started: str, seconds: float) -> None:
    from flatscan import __version__

    rows = [{k: v for k, v in r.items() if k != "traceback"} for r in result.rows]
    write_json(config.out / "summary.json", {
        "config": str(config.path), "out": str(config.out), "flatscan": __version__, "started": started,
        "finished": _now(), "seconds": seconds, "executor": dataclasses.asdict(config.executor),
        "interrupted": result.interrupted, "exit_code": result.exit_code, "counts": result.counts, "scans": rows})
    metric_cols: list[str] = []
    flats = []
    for r in result.rows:
        f = {(f"metric_{k}" if k in SUMMARY_COLUMNS else k): v for k, v in _flat(r.get("metrics") or {}).items()
             if k != "scan"}
        flats.append(f)
        metric_cols += [k for k in f if k not in metric_cols]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(SUMMARY_COLUMNS + metric_cols)
    for r, f in zip(result.rows, flats):
        row = [r["scan"], r["status"], r.get("stage", ""), r.get("error", ""), f"{r.get('seconds', 0.0):.3f}",
               r.get("folder", "")]
        row += ["" if f.get(k) is None else (repr(f[k]) if isinstance(f[k], float) else f[k]) for k in metric_cols]
        w.writerow(row)
    write_text(config.out / "summary.csv", buf.getvalue())
