"""Batch runs over tiny synthetic scans: faults stay local, resume, --force, interrupts, Dask.

The tests that start worker processes, Dask clusters or send signals are marked ``slow``
(``pytest -m "not slow"`` leaves them out; ``.ci/run`` runs them all).
"""

from __future__ import annotations

import csv
import dataclasses
import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from flatscan.batch import run_batch
from flatscan.cli.run import main_run
from flatscan.batch.config import load_batch_config
from flatscan.batch.runner import CONFIG_YAML, RUN_JSON, file_sha256
from flatscan.cli import main as cli_main
from flatscan.config.loader import load_yaml
from flatscan.sources.range.sidecar import parse_sidecar
from tests.batch import fakes

REPO = Path(__file__).resolve().parents[2]


def make_batch(root: Path, good=("a", "b"), *, corrupt=(), empty=(), extra="", executor="serial") -> Path:
    for name in good:
        fakes.write_tiny_scan(root / "scans" / name, amplitude=0.002 + 0.001 * len(name))
    for name in corrupt:
        fakes.write_corrupt_scan(root / "scans" / name)
    for name in empty:
        fakes.write_empty_scan(root / "scans" / name)
    cfg = root / "batch.yaml"
    cfg.write_text(f"scans: [scans/*/]\nout: out\nexecutor: {executor}\n" + fakes.TINY_DEFAULTS + extra)
    return cfg


def summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


def statuses(out: Path) -> dict:
    return {r["scan"]: r["status"] for r in summary(out)["scans"]}


def assert_no_partial_folders(out: Path) -> None:
    """Every folder in the output root is a complete scan result; no temporary folder is left."""
    for p in out.iterdir():
        assert not p.name.startswith(".tmp-"), p
        if p.is_dir():
            run = json.loads((p / RUN_JSON).read_text())
            assert run["status"] == "ok" and (p / CONFIG_YAML).is_file()
            for o in run["outputs"]:
                assert (p / o["path"]).stat().st_size == o["bytes"]
            assert not (p / "partial.txt").exists()


def run(cfg: Path, *, executor: str | None = None, **kw):
    """Run a batch config; ``executor`` overrides its type (reruns go serial: no worker start-up)."""
    config = load_batch_config(cfg)
    if executor is not None:
        config = dataclasses.replace(config, executor=dataclasses.replace(config.executor, type=executor))
    return run_batch(config, log_to_stderr=False, **kw)


@pytest.fixture(scope="module")
def mixed_batch(tmp_path_factory):
    """Three good scans, a corrupt and an empty one, run once with two worker processes."""
    root = tmp_path_factory.mktemp("mixed")
    cfg = make_batch(root, good=("a", "b", "c"), corrupt=("corrupt",), empty=("empty",),
                     executor="{type: processes, workers: 2}")
    return root, cfg, run(cfg)


# --- faults stay local; outputs you can trust -------------------------------------------------------------

@pytest.mark.slow
def test_corrupt_and_empty_scans_fail_alone(mixed_batch):
    tmp_path, cfg, res = mixed_batch
    out = tmp_path / "out"
    assert res.exit_code == 1
    assert statuses(out) == {"a": "ok", "b": "ok", "c": "ok", "corrupt": "failed", "empty": "failed"}
    rows = {r["scan"]: r for r in summary(out)["scans"]}
    rng = tmp_path / "scans" / "corrupt" / "range.exr"
    assert rows["corrupt"]["stage"] == "read"
    assert rows["corrupt"]["error"] == f"{rng}: not a readable OpenEXR file (corrupt or wrong format)"
    assert rows["empty"]["stage"] == "read"
    assert rows["empty"]["error"] == (f"{tmp_path / 'scans' / 'empty' / 'range.exr'}: no valid pixels after the "
                                      "invalid rules (non-finite, zero)")
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["a", "b", "c"]
    assert_no_partial_folders(out)
    # the CSV has the same rows, the key metrics and the errors
    with open(out / "summary.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert [r["scan"] for r in table] == ["a", "b", "c", "corrupt", "empty"]
    assert {r["scan"]: r["status"] for r in table} == statuses(out)
    assert table[3]["error"] == rows["corrupt"]["error"]
    assert int(table[0]["n_vertices"]) == fakes.N * fakes.N and table[0]["n_landmarks"] == "36"
    assert float(table[0]["stress1_pairs"]) == rows["a"]["metrics"]["stress1_pairs"]
    # the log names every scan's outcome
    text = (out / "flatscan.log").read_text()
    assert "ok       a (" in text and f"FAILED   corrupt: read: {rng}: not a readable OpenEXR" in text
    # the resolved config and the input hashes sit beside the results
    a = out / "a"
    saved = load_yaml(a / CONFIG_YAML)
    sc = parse_sidecar(saved["sidecar"], a / CONFIG_YAML, allow_outside_paths=True)  # absolute, as recorded
    assert sc.range == tmp_path / "scans" / "a" / "range.exr" and sc.camera.dx == fakes.PITCH
    assert saved["settings"]["landmarks"] == {"grid": [6, 6], "count": 625}
    runj = json.loads((a / RUN_JSON).read_text())
    assert runj["inputs"]["range"]["sha256"] == file_sha256(tmp_path / "scans" / "a" / "range.exr")
    assert runj["inputs"]["texture"]["sha256"] == file_sha256(tmp_path / "scans" / "a" / "texture.png")
    assert runj["resolved_paths"] == {"range": os.path.realpath(tmp_path / "scans" / "a" / "range.exr"),
                                      "texture": os.path.realpath(tmp_path / "scans" / "a" / "texture.png")}
    assert {o["path"] for o in runj["outputs"]} >= {"flat_texture.png", "st_map.exr", "metrics.json"}


def test_rerun_skips_force_redoes_and_a_changed_setting_redoes_its_scan(tmp_path):
    cfg = make_batch(tmp_path, good=("a", "b"), corrupt=("corrupt",))
    out = tmp_path / "out"
    assert run(cfg).exit_code == 1
    first = (out / "a" / RUN_JSON).read_text()
    res = run(cfg)  # failed scans are tried again, done ones skipped
    assert res.exit_code == 1 and statuses(out) == {"a": "skipped", "b": "skipped", "corrupt": "failed"}
    assert (out / "a" / RUN_JSON).read_text() == first
    rows = {r["scan"]: r for r in summary(out)["scans"]}
    assert rows["a"]["metrics"]["n_vertices"] == fakes.N * fakes.N  # the stored metrics
    res = run(cfg, force=True)
    assert statuses(out) == {"a": "ok", "b": "ok", "corrupt": "failed"}
    assert json.loads((out / "a" / RUN_JSON).read_text())["key"] == json.loads(first)["key"]
    # a per-scan setting changes only that scan's key
    cfg.write_text(cfg.read_text().replace("scans: [scans/*/]", "scans:\n  - scans/a\n  - path: scans/b\n"
                                           "    landmarks: {grid: 5}\n  - scans/corrupt"))
    assert statuses(out) and run(cfg).exit_code == 1
    assert statuses(out) == {"a": "skipped", "b": "ok", "corrupt": "failed"}
    assert json.loads((out / "b" / RUN_JSON).read_text())["metrics"]["n_landmarks"] == 25
    # so does a changed input file; a removed output makes the result incomplete
    fakes.write_tiny_scan(tmp_path / "scans" / "a", amplitude=0.01)
    (out / "b" / "flat_texture.png").unlink()
    (tmp_path / "scans" / "corrupt" / "range.exr").unlink()
    res = run(cfg)
    assert statuses(out) == {"a": "ok", "b": "ok", "corrupt": "failed"}
    rows = {r["scan"]: r for r in summary(out)["scans"]}
    assert rows["corrupt"]["error"] == f"{tmp_path / 'scans' / 'corrupt' / 'range.exr'}: file not found"


def test_a_rerun_with_nothing_to_do_leaves_every_file_of_the_output_root_as_it_was(tmp_path, capsys):
    """Summary, report and log included (the lock file, which names the running process, aside)."""
    cfg = make_batch(tmp_path, good=("a", "b"))
    out = tmp_path / "out"
    assert run(cfg, process=fakes.fixed_metrics).exit_code == 0

    def files():
        return {p.relative_to(out).as_posix(): (p.read_bytes(), p.stat().st_mtime_ns) for p in out.rglob("*")
                if p.is_file() and p.name != ".flatscan.lock"}

    before = files()
    assert {"summary.json", "summary.csv", "flatscan.log", "report.html", "a/run.json"} <= set(before)
    capsys.readouterr()
    again = run_batch(load_batch_config(cfg), process=fakes.fixed_metrics, progress=False)
    assert [r["status"] for r in again.rows] == ["skipped", "skipped"] and again.exit_code == 0
    assert f"nothing to do: 2 scans up to date; {out} left as it was" in capsys.readouterr().err
    assert files() == before
    (out / "report.html").unlink()  # a batch file missing: the summary, report and log are written again
    assert run(cfg, process=fakes.fixed_metrics).exit_code == 0
    assert statuses(out) == {"a": "skipped", "b": "skipped"} and (out / "report.html").is_file()
    assert (out / "flatscan.log").read_text().count("flatscan run ") == 2


def test_a_failing_scan_keeps_an_earlier_result_untouched(tmp_path):
    cfg = make_batch(tmp_path, good=("a",))
    out = tmp_path / "out"
    run(cfg, process=fakes.fixed_metrics)
    before = (out / "a" / RUN_JSON).read_text()
    res = run(cfg, force=True, process=fakes.raises_value_error)
    assert res.exit_code == 1
    row = summary(out)["scans"][0]
    assert (row["status"], row["stage"], row["error"]) == ("failed", "", "ValueError: boom")
    assert (out / "a" / RUN_JSON).read_text() == before
    assert_no_partial_folders(out)
    assert "Traceback (most recent call last)" in (out / "flatscan.log").read_text()


def test_a_full_disk_is_recorded_plainly_and_keeps_the_earlier_result(tmp_path):
    cfg = make_batch(tmp_path, good=("a",))
    out = tmp_path / "out"
    run(cfg, process=fakes.fixed_metrics)
    before = (out / "a" / RUN_JSON).read_text()
    assert run(cfg, force=True, process=fakes.disk_full).exit_code == 1
    row = summary(out)["scans"][0]
    assert row["status"] == "failed" and row["error"].startswith(
        f"the disk is full: no space left on the device holding {out / 'a'} (")
    assert "MB free once the partial result was removed); free some space and run again" in row["error"]
    assert (out / "a" / RUN_JSON).read_text() == before
    assert_no_partial_folders(out)


def test_cli_exit_codes(tmp_path, capsys):
    cfg = make_batch(tmp_path, good=("a",))
    assert cli_main(["run", str(cfg)]) == 0
    assert cli_main(["run", str(cfg), "--out", str(tmp_path / "o2"), "--executor", "serial"]) == 0
    assert statuses(tmp_path / "o2") == {"a": "ok"}
    assert cli_main(["run", str(cfg), "--force"]) == 0
    assert statuses(tmp_path / "out") == {"a": "ok"}
    fakes.write_empty_scan(tmp_path / "scans" / "empty")
    assert cli_main(["run", str(cfg)]) == 1
    bad = tmp_path / "bad.yaml"
    bad.write_text("scans: [scans/a]\nout: out\ndefaults: {landmark: 5}\nexecutor: {workers: -1}\n")
    capsys.readouterr()
    assert cli_main(["run", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.splitlines() == [
        f"flatscan run: {bad}: 2 problems:",
        f"{bad}:3: defaults.landmark: unknown key (did you mean `landmarks`?)",
        f"{bad}:4: executor.workers: expected an integer >= 1, got -1"]
    bad.write_text("scans: [a]\nscans: [b]\n")
    assert cli_main(["run", str(bad)]) == 2
    assert "duplicate key 'scans'" in capsys.readouterr().err
    assert cli_main(["run", str(cfg), "--workers", "0"]) == 2


def test_validate_checks_inputs_without_computing(tmp_path, capsys):
    cfg = make_batch(tmp_path, good=("a",), corrupt=("corrupt",))
    (tmp_path / "scans" / "b").mkdir()
    (tmp_path / "scans" / "b" / "scan.yaml").write_text(
        "range: none.exr\ntexture: t.png\ncamera: {pixel_pitch: [1, 1]}\n")
    (tmp_path / "scans" / "c").mkdir()
    fakes.write_tiny_scan(tmp_path / "scans" / "c")
    (tmp_path / "scans" / "c" / "scan.yaml").write_text("range: range.exr\ntexture: texture.png\n"
                                                        "roi: {rows: [0, 50], cols: [0, 10]}\n")
    (tmp_path / "scans" / "c" / "texture.png").write_bytes(b"not a png")
    fakes.write_tiny_scan(tmp_path / "scans" / "d")
    (tmp_path / "scans" / "d" / "scan.yaml").write_text("range: range.exr\nchannel: D\n"
                                                        "camera: {pixel_pitch: [1, 1]}\n")
    assert cli_main(["validate", str(cfg)]) == 1
    lines = capsys.readouterr().out.replace(str(tmp_path) + "/", "").splitlines()
    assert lines[1].split()[:2] == ["ok", "a"]
    assert [ln.strip() for ln in lines if not ln.startswith("  ")] == [
        lines[0]]  # one header line; the rest is per scan
    problems = [ln.strip() for ln in lines[2:] if ln.startswith("    ")]
    assert problems == [
        "scans/b/none.exr: file not found",
        "scans/b/t.png: file not found",
        "scans/c/scan.yaml: `camera:` is needed to back-project the depth image range.exr "
        "(pinhole {fx, fy, cx, cy} or {pixel_pitch: [dx, dy]})",
        "scans/c/texture.png: not a readable image (corrupt or unsupported format)",
        "scans/c/scan.yaml: roi rows 0:50, cols 0:10 lies outside the 40x40 range grid of range.exr",
        "scans/corrupt/range.exr: not a readable OpenEXR file (corrupt or wrong format)",
        "scans/d/range.exr: missing channel D (the file has Z)"]
    assert not (tmp_path / "out").exists()  # nothing computed, nothing written
    (tmp_path / "scans" / "b" / "scan.yaml").unlink()
    assert cli_main(["validate", str(cfg)]) == 2


def test_validate_texture_size_mismatch(tmp_path, capsys):
    cfg = make_batch(tmp_path, good=("a",))
    from flatscan.formats.images import write_png
    import numpy as np

    write_png(tmp_path / "scans" / "a" / "texture.png", np.zeros((30, 20, 3), np.uint8))
    assert cli_main(["validate", str(cfg)]) == 1
    out = capsys.readouterr().out
    assert (f"{tmp_path}/scans/a/texture.png: texture is 20x30 (width x height) but the range grid range.exr is "
            "40x40; they must be registered on the same grid") in out


def test_validate_reference_config(capsys):
    assert cli_main(["validate", str(REPO / "configs" / "reference.yaml")]) == 0
    assert "valid: the config, and every input file exists and its header reads" in capsys.readouterr().out


# --- killed workers and interrupts ---------------------------------------------------------------------------

@pytest.mark.slow
def test_a_killed_worker_fails_only_its_scan(tmp_path):
    cfg = make_batch(tmp_path, good=("a", "crash", "d"), executor="{type: processes, workers: 2}")
    out = tmp_path / "out"
    res = run(cfg, process=fakes.kill_crash_scans)
    assert res.exit_code == 1
    assert statuses(out) == {"a": "ok", "crash": "failed", "d": "ok"}
    row = next(r for r in summary(out)["scans"] if r["scan"] == "crash")
    assert row["stage"] == "worker"
    assert row["error"] == "the worker process running this scan died (killed by SIGKILL); no output was kept"
    assert_no_partial_folders(out)
    assert not (out / "crash").exists()
    # the next run completes the rest
    res = run(cfg, executor="serial")
    assert res.exit_code == 0
    assert statuses(out) == {"a": "skipped", "crash": "ok", "d": "skipped"}
    assert_no_partial_folders(out)


def test_worker_thread_pools_share_the_cores():
    from flatscan.batch.config import default_workers
    from flatscan.batch.executors.processes import worker_threads

    assert worker_threads(1) == default_workers()
    assert worker_threads(10 ** 6) == 1


def test_worker_exit_codes_are_reported():
    from flatscan.batch.executors.processes import _died
    from flatscan.batch.task import Task

    t = Task(name="s", source=None, settings=None, out="", key="k", inputs={}, config={}, batch_config="")
    assert _died(t, 3)["error"] == "the worker process running this scan died (exit code 3); no output was kept"
    assert _died(t, -9)["error"] == ("the worker process running this scan died (killed by SIGKILL); "
                                     "no output was kept")
    assert _died(t, -200)["error"] == ("the worker process running this scan died (killed by signal 200); "
                                       "no output was kept")


def _wait_for(cond, timeout=60.0):
    t = time.monotonic()
    while not cond():
        if time.monotonic() - t > timeout:
            raise AssertionError("timed out")
        time.sleep(0.05)


@pytest.mark.slow
@pytest.mark.parametrize("executor, group", [("processes", True), ("processes", False), ("serial", True)],
                         ids=["ctrl-c-to-the-group", "sigint-to-flatscan", "serial-ctrl-c"])
def test_sigint_leaves_no_partial_folder_and_the_next_run_completes(tmp_path, executor, group):
    cfg = make_batch(tmp_path, good=("a", "slow1", "slow2"), executor=f"{{type: {executor}, workers: 2}}")
    running = 2 if executor == "processes" else 1
    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(fakes.SITECUSTOMIZE)
    started = tmp_path / "started"
    started.mkdir()
    env = dict(os.environ, FLATSCAN_TEST_SLOW=str(started),
               PYTHONPATH=os.pathsep.join([str(hook), str(REPO / "src"), os.environ.get("PYTHONPATH", "")]))
    # SIGINT at its default in the child, as in a terminal: a shell's background job (`cmd &` without job control)
    # passes SIGINT on ignored, and Python then never installs its KeyboardInterrupt handler
    p = subprocess.Popen([sys.executable, "-m", "flatscan.cli", "run", str(cfg)], env=env, cwd=tmp_path,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    out = tmp_path / "out"
    try:
        # a finishes; slow1 (and slow2 with two workers) are mid-scan, each with a temporary folder
        # holding a partial file
        _wait_for(lambda: (out / "a" / RUN_JSON).exists() and len(list(started.iterdir())) == running)
        assert len(list(out.glob(".tmp-slow*"))) == running
        if group:
            os.killpg(p.pid, signal.SIGINT)  # what Ctrl-C in a terminal does
        else:
            os.kill(p.pid, signal.SIGINT)  # the flatscan process only: it stops its workers
        _, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
        p.stdout.close()  # (left open, a failure here would fail a later test with a ResourceWarning)
        p.stderr.close()
    assert p.returncode == 130, err.decode()
    assert statuses(out) == {"a": "ok", "slow1": "interrupted", "slow2": "interrupted"}
    assert summary(out)["interrupted"] is True
    assert "interrupted: finished scans are kept" in err.decode()
    assert sorted(q.name for q in out.iterdir() if q.is_dir()) == ["a"]
    assert_no_partial_folders(out)
    # the next run (without the slow hook) completes the rest
    res = run(cfg, executor="serial")
    assert res.exit_code == 0
    assert statuses(out) == {"a": "skipped", "slow1": "ok", "slow2": "ok"}
    assert_no_partial_folders(out)


def test_progress_bar_and_log_lines_share_stderr(tmp_path, capsys):
    cfg = make_batch(tmp_path, good=("a", "b"))
    run_batch(load_batch_config(cfg), progress=True, process=fakes.fixed_metrics)
    err = capsys.readouterr().err
    assert "ok       a (" in err and "ok       b (" in err
    assert "flatscan: 100%" in err and "2/2" in err
    run_batch(load_batch_config(cfg), progress=False, process=fakes.fixed_metrics)
    err = capsys.readouterr().err
    assert "skipped  a (up to date)" in err and "%" not in err


def test_warnings_of_a_scan_are_logged_and_saved(tmp_path):
    cfg = make_batch(tmp_path, good=("a",))
    res = run(cfg, process=fakes.warns)
    assert res.exit_code == 0
    line = "UserWarning: texture has no alpha (fakes.py:"
    assert json.loads((tmp_path / "out" / "a" / RUN_JSON).read_text())["warnings"][0].startswith(line)
    assert f"warning  a: {line}" in (tmp_path / "out" / "flatscan.log").read_text()


def test_inline_sidecar_describes_a_folder_without_scan_yaml(tmp_path):
    folder = fakes.write_tiny_scan(tmp_path / "capture")
    (folder / "scan.yaml").rename(folder / "notes.txt")  # a read-only capture has no sidecar
    cfg = tmp_path / "batch.yaml"
    cfg.write_text("scans:\n  - path: capture\n    name: cap\n    sidecar:\n      range: range.exr\n"
                   f"      texture: texture.png\n      camera: {{pixel_pitch: [{fakes.PITCH}, {fakes.PITCH}]}}\n"
                   "    landmarks: {grid: 5}\nout: out\nexecutor: serial\n" + fakes.TINY_DEFAULTS)
    res = run(cfg)
    assert res.exit_code == 0 and statuses(tmp_path / "out") == {"cap": "ok"}
    saved = load_yaml(tmp_path / "out" / "cap" / CONFIG_YAML)
    assert saved["sidecar"]["range"] == str(folder / "range.exr")
    assert saved["settings"]["landmarks"]["grid"] == [5, 5]
    assert not (folder / "scan.yaml").exists()  # nothing written into the capture


@pytest.mark.slow
def test_existing_dask_cluster_by_address(tmp_path):
    if importlib.util.find_spec("distributed") is None:
        pytest.skip("dask[distributed] is not installed (pip install 'flatscan[dask]')")
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=":0") as cluster:  # (None still listens on 8787)
        cfg = make_batch(tmp_path, good=("a", "b"), executor=f"{{type: dask, address: '{cluster.scheduler_address}'}}")
        res = run(cfg, process=fakes.fixed_metrics)
    assert res.exit_code == 0 and statuses(tmp_path / "out") == {"a": "ok", "b": "ok"}
    assert summary(tmp_path / "out")["executor"]["address"] == cluster.scheduler_address
    assert_no_partial_folders(tmp_path / "out")


def test_stale_temporary_folders_are_removed(tmp_path):
    cfg = make_batch(tmp_path, good=("a",))
    out = tmp_path / "out"
    (out / ".tmp-a.k1llz9x_").mkdir(parents=True)
    (out / ".tmp-a.k1llz9x_" / "half.png").write_bytes(b"x")
    (out / "flatscan.log").write_text("interrupted\n")  # what a killed run leaves beside its temporary folders
    run(cfg, process=fakes.fixed_metrics)
    assert_no_partial_folders(out)
    assert "removed the temporary folder .tmp-a.k1llz9x_" in (out / "flatscan.log").read_text()


def test_a_second_run_on_the_same_output_root_is_refused(tmp_path):
    import fcntl

    from flatscan.batch import BatchError

    cfg = make_batch(tmp_path, good=("a",))
    (tmp_path / "out").mkdir()
    with open(tmp_path / "out" / ".flatscan.lock", "w") as f:
        f.write("pid 1 on elsewhere\n")
        f.flush()
        fcntl.flock(f.fileno(), fcntl.LOCK_EX)
        with pytest.raises(BatchError, match=r"out: another flatscan run is writing here \(pid 1 on elsewhere\)"):
            run(cfg)


# --- Dask ------------------------------------------------------------------------------------------------------

@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_summary_as_processes(mixed_batch):
    if importlib.util.find_spec("distributed") is None:
        pytest.skip("dask[distributed] is not installed (pip install 'flatscan[dask]')")
    tmp_path, cfg, a = mixed_batch
    dask_cfg = tmp_path / "dask.yaml"
    dask_cfg.write_text(cfg.read_text().replace("out: out", "out: dask-out").replace("type: processes", "type: dask"))
    b = run(dask_cfg)
    assert a.exit_code == b.exit_code == 1

    def comparable(res, approx=False):
        # floats to roundoff: the BLAS thread count of a worker may change the summation order
        def value(v):
            return pytest.approx(v, rel=1e-9, abs=1e-12) if approx and isinstance(v, float) else v

        return [{k: v for k, v in r.items() if k not in ("seconds", "folder", "warnings")} | {
                 "metrics": {k: value(v) for k, v in r["metrics"].items() if k != "seconds"}} for r in res.rows]

    assert comparable(b) == comparable(a, approx=True)
    assert [r["metrics"].get("n_vertices") for r in a.rows] == [fakes.N * fakes.N] * 3 + [None, None]
    assert statuses(tmp_path / "dask-out") == statuses(tmp_path / "out")
    assert summary(tmp_path / "dask-out")["executor"] == {"type": "dask", "workers": 2, "address": None}
    assert_no_partial_folders(tmp_path / "dask-out")


def test_main_run_reports_a_batch_error(tmp_path, capsys):
    cfg = make_batch(tmp_path, good=("a",))
    (tmp_path / "out").write_text("a file where the output root should be")

    class Args:
        config, out, force, executor, workers = cfg, None, False, None, None

    assert main_run(Args) == 2
    assert "cannot use the output root" in capsys.readouterr().err


@pytest.mark.slow
def test_a_task_the_worker_cannot_load_fails_cleanly(tmp_path):
    import tests.batch.fakes as module

    cfg = make_batch(tmp_path, good=("a",), executor="{type: processes, workers: 1}")
    module.defined_only_here = lambda *a: {}  # not importable by a spawned worker
    module.defined_only_here.__qualname__ = "defined_only_here"
    module.defined_only_here.__module__ = module.__name__
    try:
        res = run(cfg, process=module.defined_only_here)
    finally:
        del module.defined_only_here
    row = res.rows[0]
    assert (row["status"], row["stage"]) == ("failed", "worker")
    assert row["error"].startswith("the worker process could not load the scan's task (AttributeError: Can't get "
                                   "attribute 'defined_only_here' on <module 'tests.batch.fakes'")


def test_validate_checks_each_header_against_its_sidecar(tmp_path, capsys):
    """8-bit depth, RGB depth and integer depth without depth_scale are found from the headers (issue 13, item 8)."""
    import numpy as np

    from flatscan.formats.images import write_png

    cfg = make_batch(tmp_path, good=("a",))
    for name, img, extra in (("u8", np.ones((8, 8), np.uint8), "depth_scale: 0.001\n"),
                             ("rgb", np.ones((8, 8, 3), np.uint16), "depth_scale: 0.001\n"),
                             ("noscale", np.ones((8, 8), np.uint16), "")):
        folder = tmp_path / "scans" / name
        folder.mkdir()
        write_png(folder / "d.png", img)
        (folder / "scan.yaml").write_text("range: d.png\ncamera: {fx: 5, fy: 5, cx: 4, cy: 4}\n" + extra)
    assert cli_main(["validate", str(cfg)]) == 1
    out = capsys.readouterr().out.replace(str(tmp_path) + "/", "")
    failed = {ln.split()[1] for ln in out.splitlines() if ln.strip().startswith("FAILED")}
    assert failed == {"u8", "rgb", "noscale"}
    assert "scans/noscale/d.png" in out and "depth_scale" in out
