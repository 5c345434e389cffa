"""Batches on object storage against a real S3 API (moto's server on 127.0.0.1): s3:// in and out."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from flatscan.cli import main as cli_main
from tests.batch import fakes


def put_scans(fs, bucket: str, root: Path, names=("a", "b")) -> None:
    for name in names:
        fakes.write_tiny_scan(root / "scans" / name, amplitude=0.002 + 0.001 * len(name))
        fs.put(str(root / "scans" / name) + "/", f"{bucket}/scans/{name}/", recursive=True)


def write_config(root: Path, bucket: str, *, out: str = "out", executor: str = "serial", extra: str = "") -> Path:
    cfg = root / "batch.yaml"
    cfg.write_text(f"scans: ['s3://{bucket}/scans/*/']\nout: s3://{bucket}/{out}\nexecutor: {executor}\n"
                   + fakes.TINY_DEFAULTS + extra)
    return cfg


def etags(fs, prefix: str) -> dict:
    return {p: i["ETag"] for p, i in fs.find(prefix, detail=True).items()}


def test_s3_to_s3_batch_writes_every_output_and_the_summary(s3_bucket, tmp_path):
    fs, bucket = s3_bucket
    put_scans(fs, bucket, tmp_path)
    cfg = write_config(tmp_path, bucket)
    assert cli_main(["run", str(cfg)]) == 0
    for name in ("a", "b"):
        run = json.loads(fs.cat(f"{bucket}/out/{name}/run.json"))
        assert run["status"] == "ok"
        listed = {o["path"]: o["bytes"] for o in run["outputs"]}
        sizes = {p.split(f"/out/{name}/", 1)[1]: i["size"] for p, i in fs.find(f"{bucket}/out/{name}", detail=True).items()}
        assert {k: sizes[k] for k in listed} == listed
        assert set(sizes) == set(listed) | {"run.json", "config.yaml"}
        assert run["inputs"]["range"]["path"] == f"s3://{bucket}/scans/{name}/range.exr"
    summary = json.loads(fs.cat(f"{bucket}/out/summary.json"))
    assert {r["scan"]: (r["status"], r["folder"]) for r in summary["scans"]} == {
        "a": ("ok", f"s3://{bucket}/out/a"), "b": ("ok", f"s3://{bucket}/out/b")}
    assert summary["out"] == f"s3://{bucket}/out"
    assert fs.exists(f"{bucket}/out/summary.csv") and fs.exists(f"{bucket}/out/flatscan.log")
