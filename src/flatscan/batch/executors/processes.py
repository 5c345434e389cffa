"""The ``processes`` executor: a small pool of spawned worker processes, one scan each at a time.

Memory is bounded by the number of workers. The pool is ours, not
``concurrent.futures``: it knows which scan each worker runs, so a worker that
dies (``os._exit``, SIGKILL, out of memory) fails exactly that scan and is
replaced, while a ``ProcessPoolExecutor`` would break every pending future.

Compile once, then fan out: the pipeline's numba kernels are cached on disk
(``cache=True``). When that cache holds none of them (a fresh machine, an empty
``NUMBA_CACHE_DIR``), every worker would compile the same kernels at once; so
the first scan then runs on one worker alone, which compiles and caches them,
and the other workers start when it is done and load the compiled code.
"""

from __future__ import annotations

import importlib
import os
import signal
import threading
import time
from collections import deque
from pathlib import Path
from typing import Callable

from flatscan.batch.executors import Executor
from flatscan.batch.task import Task, record, remove_tmp, run_task

__all__ = ["ProcessExecutor", "worker_threads", "kernel_cache_state", "THREAD_VARS", "GRACE_SECONDS"]

GRACE_SECONDS = 10.0  # for interrupted workers to remove their temporary folders
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")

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




def worker_threads(n_workers: int) -> int:
    """Threads each worker's BLAS/OpenMP/Numba pools get: the cores shared out, at least 1."""
    from flatscan.batch.config import default_workers  # noqa: PLC0415 -- tests replace it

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
    return record(task.name, "failed", stage="worker", key=task.key,
                  error=f"the worker process running this scan died ({how}); no output was kept")


def kernel_cache_state() -> tuple[int, int]:
    """``(kernels, cached)``: flatscan's on-disk-cached numba kernels, and how many have a cache index.

    Imports the modules that define such kernels (the workers import them
    anyway) and asks each dispatcher where numba keeps its index file.
    """
    import flatscan
    from numba.core.dispatcher import Dispatcher

    root = Path(flatscan.__file__).parent
    kernels = cached = 0
    for py in sorted(root.rglob("*.py")):
        try:
            if "cache=True" not in py.read_text(encoding="utf-8"):
                continue
            parts = py.relative_to(root).with_suffix("").parts
            module = importlib.import_module(".".join(("flatscan", *parts[:len(parts) - (parts[-1] == "__init__")])))
        except (OSError, ImportError, UnicodeDecodeError):
            continue
        for value in vars(module).values():
            cache_file = getattr(getattr(value, "_cache", None), "_cache_file", None)
            if isinstance(value, Dispatcher) and cache_file is not None:
                kernels += 1
                cached += os.path.exists(cache_file._index_path)
    return kernels, cached


def _needs_warm_up(tasks: list[Task], n_workers: int) -> bool:
    """Whether the first scan should run alone: several workers, the real pipeline, a cold cache."""
    if n_workers < 2 or len(tasks) < 2 or any(t.process is not None for t in tasks):
        return False
    kernels, cached = kernel_cache_state()
    return kernels > 0 and cached == 0


class ProcessExecutor(Executor):
    """Spawned worker processes, at most ``config.n_workers`` at once."""

    def run(self, tasks: list[Task], done: Callable[[dict], None]) -> None:
        import multiprocessing as mp

        self.ctx = mp.get_context("spawn")
        self.done = done
        self.pending = deque(tasks)
        self.idle: list[_Worker] = []
        self.busy: list[_Worker] = []
        n = self.config.n_workers
        # compile once, then fan out: one worker until the first scan has cached the kernels
        self.limit = 1 if _needs_warm_up(tasks, n) else n
        interrupted = False
        try:
            while self.pending or self.busy:
                self._fill()
                self._collect()
                self.limit = n
        except BaseException:
            interrupted = True
            raise
        finally:
            _shutdown(self.idle, self.busy, interrupted)

    def _fill(self) -> None:
        """Give pending tasks to idle or new workers, up to the limit."""
        n = self.config.n_workers
        while self.pending and len(self.busy) < self.limit:
            w = self.idle.pop() if self.idle else _Worker(self.ctx, worker_threads(n))
            w.task = self.pending.popleft()
            try:
                w.conn.send(w.task)
            except OSError:  # died while idle: put the task back, start another worker
                self.pending.appendleft(w.task)
                w.proc.join()
                continue
            self.busy.append(w)

    def _collect(self) -> None:
        """Wait for at least one busy worker to answer or die, and record what it did."""
        from multiprocessing.connection import wait

        ready = set(wait([w.conn for w in self.busy] + [w.proc.sentinel for w in self.busy]))
        for w in list(self.busy):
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
            self.busy.remove(w)
            task, w.task = w.task, None
            self._answer(w, task, msg)

    def _answer(self, w: _Worker, task: Task, msg) -> None:
        done = self.done
        if isinstance(msg, dict) and msg.get("interrupted"):
            w.proc.join(5)
            remove_tmp(task.out, task.name)
            if msg.get("signal") == signal.SIGINT:
                done(record(task.name, "interrupted", key=task.key, error="interrupted (SIGINT)"))
                raise KeyboardInterrupt  # Ctrl-C reached the workers: stop the batch
            done(record(task.name, "failed", stage="worker", key=task.key,
                        error=f"the worker process was stopped ({signal.Signals(msg['signal']).name})"))
            return
        if isinstance(msg, dict) and "worker_error" in msg:
            self.idle.append(w)
            done(record(task.name, "failed", stage="worker", key=task.key,
                        error=f"the worker process could not load the scan's task ({msg['worker_error']})"))
            return
        if msg is None:
            w.proc.join()
            remove_tmp(task.out, task.name)
            done(_died(task, w.proc.exitcode))
            return
        if w.proc.is_alive():
            self.idle.append(w)
        done(msg)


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
                remove_tmp(w.task.out, w.task.name)
    finally:
        if main:
            signal.signal(signal.SIGINT, old)

