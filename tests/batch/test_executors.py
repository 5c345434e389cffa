"""The executors behind one interface, and the processes pool's compile-once start."""

from __future__ import annotations

import dataclasses

import pytest

from flatscan.batch.config import ExecutorConfig, load_batch_config
from flatscan.batch.executors import Executor, make_executor
from flatscan.batch.executors import processes
from flatscan.batch.executors.serial import SerialExecutor
from flatscan.batch.runner import _prepare
from tests.batch import fakes


def tasks_of(tmp_path, names, process):
    for n in names:
        fakes.write_tiny_scan(tmp_path / "scans" / n)
    (tmp_path / "batch.yaml").write_text("scans: [scans/*/]\nout: out\n")
    cfg = load_batch_config(tmp_path / "batch.yaml")
    (tmp_path / "out").mkdir()
    return [t for t in _prepare(cfg, False, process)]


def test_make_executor_gives_each_type():
    for kind in ("serial", "processes", "dask"):
        ex = make_executor(ExecutorConfig(type=kind, workers=2))
        assert isinstance(ex, Executor) and ex.config.type == kind
    assert isinstance(make_executor(ExecutorConfig(type="serial")), SerialExecutor)
    with pytest.raises(ValueError, match="executor.type: expected one of serial, processes, dask, got 'ray'"):
        make_executor(dataclasses.replace(ExecutorConfig(), type="ray"))


def test_serial_executor_reports_each_task_in_order(tmp_path):
    tasks = tasks_of(tmp_path, ("a", "b"), fakes.fixed_metrics)
    seen = []
    SerialExecutor(ExecutorConfig(type="serial")).run(tasks, seen.append)
    assert [r["scan"] for r in seen] == ["a", "b"] and all(r["status"] == "ok" for r in seen)


def test_kernel_cache_state_counts_the_cached_kernels():
    kernels, cached = processes.kernel_cache_state()
    assert kernels >= 1 and 0 <= cached <= kernels


def test_warm_up_only_for_the_real_pipeline_with_several_workers(tmp_path, monkeypatch):
    tasks = tasks_of(tmp_path, ("a", "b"), None)
    monkeypatch.setattr(processes, "kernel_cache_state", lambda: (10, 0))
    assert processes._needs_warm_up(tasks, 2)
    assert not processes._needs_warm_up(tasks, 1)  # one worker compiles once anyway
    assert not processes._needs_warm_up(tasks[:1], 2)
    monkeypatch.setattr(processes, "kernel_cache_state", lambda: (10, 3))
    assert not processes._needs_warm_up(tasks, 2)  # a cache in use: fan out at once
    faked = [dataclasses.replace(t, process=fakes.fixed_metrics) for t in tasks]
    monkeypatch.setattr(processes, "kernel_cache_state", lambda: (10, 0))
    assert not processes._needs_warm_up(faked, 2)


@pytest.mark.slow
def test_a_cold_cache_runs_the_first_scan_alone_then_fans_out(tmp_path, monkeypatch):
    times = tmp_path / "times"
    times.mkdir()
    monkeypatch.setenv("FLATSCAN_TEST_TIMES", str(times))
    tasks = tasks_of(tmp_path, ("a", "b", "c"), fakes.timed)
    monkeypatch.setattr(processes, "_needs_warm_up", lambda tasks, n: True)
    seen = []
    processes.ProcessExecutor(ExecutorConfig(type="processes", workers=2)).run(tasks, seen.append)
    assert sorted(r["scan"] for r in seen) == ["a", "b", "c"] and all(r["status"] == "ok" for r in seen)
    span = {p.name: [float(x) for x in p.read_text().split()] for p in times.iterdir()}
    first = seen[0]["scan"]
    assert first == "a"
    assert all(span[n][0] >= span["a"][1] for n in ("b", "c"))  # the others start once the first is done
