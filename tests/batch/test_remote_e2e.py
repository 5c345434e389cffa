"""``flatscan run`` as a user runs it, in a subprocess, against moto's S3 server: the endpoint and the
credentials only in the standard ``AWS_*`` variables; every object of the bucket listed with its ETag."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.batch import fakes
from tests.batch.test_remote import put_scans, write_config

REPO = Path(__file__).resolve().parents[2]


def flatscan(*args: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items()}  # the AWS_* variables the fixture set, nothing else
    env["PYTHONPATH"] = str(REPO / "src") + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "flatscan.cli", *args], capture_output=True, text=True, env=env,
                          timeout=300)


def objects(fs, bucket: str) -> dict[str, tuple]:
    """Every object of the bucket -> (ETag, LastModified, size), from a fresh listing."""
    fs.invalidate_cache()
    return {p: (i["ETag"], i["LastModified"], i["size"]) for p, i in fs.find(bucket, detail=True).items()}


def test_flatscan_run_s3_to_s3_then_a_rerun_rewrites_no_object_then_a_foreign_object_is_refused(s3_bucket, tmp_path):
    fs, bucket = s3_bucket
    put_scans(fs, bucket, tmp_path)
    cfg = write_config(tmp_path, bucket)
    first = flatscan("run", str(cfg))
    assert first.returncode == 0, first.stderr
    done = objects(fs, bucket)
    out = {p[len(f"{bucket}/out/"):] for p in done if p.startswith(f"{bucket}/out/")}
    assert {"summary.csv", "summary.json", "flatscan.log", "report.html"} <= out and ".flatscan.lock" not in out
    for name in ("a", "b"):
        run = json.loads(fs.cat(f"{bucket}/out/{name}/run.json"))
        assert run["status"] == "ok"
        assert {f"{name}/{o['path']}" for o in run["outputs"]} | {f"{name}/run.json", f"{name}/config.yaml"} == \
            {n for n in out if n.startswith(f"{name}/")}
        assert f"{name}/flat_texture.png" in out and f"{name}/metrics.json" in out
    summary = json.loads(fs.cat(f"{bucket}/out/summary.json"))
    assert [(r["scan"], r["status"]) for r in summary["scans"]] == [("a", "ok"), ("b", "ok")]
    assert summary["out"] == f"s3://{bucket}/out"
    page = fs.cat(f"{bucket}/out/report.html").decode()  # the page over both scans, links relative to it
    assert "2 of 2 scan(s) flattened" in page and 'src="a/flat_texture.png"' in page and "flatscan-mirror" not in page

    again = flatscan("run", str(cfg))
    assert again.returncode == 0, again.stderr
    assert "skipped  a (up to date)" in again.stderr and "skipped  b (up to date)" in again.stderr
    assert f"nothing to do: 2 scans up to date; s3://{bucket}/out left as it was" in again.stderr
    assert objects(fs, bucket) == done  # same ETags, not one object written again (summary and log included)

    fs.pipe(f"{bucket}/out/notes.txt", b"a user's notes")
    theirs = fs.info(f"{bucket}/out/notes.txt")["ETag"]
    before = objects(fs, bucket)
    refused = flatscan("run", str(cfg), "--force")
    assert refused.returncode == 2
    assert f"s3://{bucket}/out: holds 1 object flatscan did not write (notes.txt)" in refused.stderr
    assert objects(fs, bucket) == before and fs.info(f"{bucket}/out/notes.txt")["ETag"] == theirs
    assert fs.cat(f"{bucket}/out/notes.txt") == b"a user's notes"


def test_a_second_flatscan_run_on_the_same_prefix_is_refused_while_the_first_holds_its_lock(s3_bucket, tmp_path):
    from flatscan.storage.lock import acquire

    fs, bucket = s3_bucket
    put_scans(fs, bucket, tmp_path, names=("a",))
    cfg = write_config(tmp_path, bucket)
    first = acquire(f"s3://{bucket}/out")  # a run in progress (this process) holds the prefix
    try:
        before = objects(fs, bucket)
        second = flatscan("run", str(cfg))
        assert second.returncode == 2
        assert f"s3://{bucket}/out: another flatscan run is writing here (pid {os.getpid()} on " in second.stderr
        assert second.stderr.rstrip().endswith("; nothing was written")
        assert objects(fs, bucket) == before
    finally:
        first.release()
    assert flatscan("run", str(cfg)).returncode == 0
    assert not fs.exists(f"{bucket}/out/.flatscan.lock")


def test_past_the_report_limit_no_page_is_written_and_a_rerun_still_writes_nothing(s3_bucket, tmp_path, monkeypatch,
                                                                                   capsys):
    import flatscan.batch.runner as runner
    from flatscan.cli import main as cli_main

    fs, bucket = s3_bucket
    put_scans(fs, bucket, tmp_path)
    cfg = write_config(tmp_path, bucket)
    monkeypatch.setattr(runner, "REPORT_LIMIT", 1)
    assert cli_main(["run", str(cfg)]) == 0
    assert "report.html not written: 2 scans (a page on object storage shows at most 1;" in capsys.readouterr().err
    done = objects(fs, bucket)
    assert f"{bucket}/out/summary.json" in done and f"{bucket}/out/report.html" not in done
    assert cli_main(["run", str(cfg)]) == 0
    assert "nothing to do: 2 scans up to date" in capsys.readouterr().err
    assert objects(fs, bucket) == done


@pytest.mark.slow
def test_the_same_with_the_default_executor_and_no_executor_key(s3_bucket, tmp_path):
    """The config a user writes first: scans and out only (worker processes, the default)."""
    fs, bucket = s3_bucket
    put_scans(fs, bucket, tmp_path)
    cfg = tmp_path / "batch.yaml"
    cfg.write_text(f"scans: ['s3://{bucket}/scans/*/']\nout: s3://{bucket}/out\n" + fakes.TINY_DEFAULTS)
    first = flatscan("run", str(cfg))
    assert first.returncode == 0, first.stderr
    assert "executor processes, 2 workers" in first.stderr
    done = objects(fs, bucket)
    assert sum(p.endswith("/run.json") for p in done) == 2 and f"{bucket}/out/summary.json" in done
    again = flatscan("run", str(cfg))
    assert again.returncode == 0 and "nothing to do: 2 scans up to date" in again.stderr
    assert objects(fs, bucket) == done
