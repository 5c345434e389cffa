"""Commands on s3:// URLs (moto's S3 server): flatten, report, and a batch config read from the bucket."""

from __future__ import annotations

import json

from flatscan.cli import main as cli_main
from tests.batch import fakes


def test_flatten_a_scan_on_s3_into_an_s3_prefix_with_the_marker_naming_urls(s3_bucket, tmp_path, capsys):
    fs, bucket = s3_bucket
    fakes.write_tiny_scan(tmp_path / "face")
    fs.put(str(tmp_path / "face") + "/", f"{bucket}/scans/face/", recursive=True)
    out = f"s3://{bucket}/flat/face"
    assert cli_main(["flatten", f"s3://{bucket}/scans/face", "--out", out, "--landmarks", "6"]) == 0
    printed = capsys.readouterr()
    assert f"flattened face -> {out}" in printed.out and "flatscan-flatten-" not in printed.out + printed.err
    run = json.loads(fs.cat(f"{bucket}/flat/face/run.json"))
    assert run["kind"] == "scan" and run["input"] == f"s3://{bucket}/scans/face"
    assert run["resolved_paths"]["range"] == f"s3://{bucket}/scans/face/range.exr"
    names = {p.rsplit("/", 1)[1] for p in fs.find(f"{bucket}/flat/face")}
    assert {o["path"] for o in run["outputs"]} | {"run.json"} == names and "flat_texture.png" in names
    # the input's prefix, or a prefix holding someone's object, is refused with exit 2
    assert cli_main(["flatten", f"s3://{bucket}/scans/face", "--out", f"s3://{bucket}/scans/face/flat"]) == 2
    fs.pipe(f"{bucket}/other/x.txt", b"theirs")
    assert cli_main(["flatten", f"s3://{bucket}/scans/face", "--out", f"s3://{bucket}/other"]) == 2
    assert "holds objects flatscan did not write (x.txt)" in capsys.readouterr().err
    assert fs.cat(f"{bucket}/other/x.txt") == b"theirs"
    # report on the prefix: report.html uploaded beside the outputs
    assert cli_main(["report", out]) == 0
    assert f"wrote {out}/report.html" in capsys.readouterr().out
    assert b"<html" in fs.cat(f"{bucket}/flat/face/report.html").lower()


def test_a_batch_config_on_s3_resolves_its_relative_paths_against_its_url(s3_bucket, tmp_path):
    fs, bucket = s3_bucket
    fakes.write_tiny_scan(tmp_path / "scans" / "a")
    fs.put(str(tmp_path / "scans") + "/", f"{bucket}/lab/scans/", recursive=True)
    fs.pipe(f"{bucket}/lab/configs/batch.yaml",
            ("scans: [../scans/*/]\nout: ../out\nexecutor: serial\n" + fakes.TINY_DEFAULTS).encode())
    assert cli_main(["run", f"s3://{bucket}/lab/configs/batch.yaml"]) == 0
    assert json.loads(fs.cat(f"{bucket}/lab/out/a/run.json"))["status"] == "ok"
    assert cli_main(["validate", f"s3://{bucket}/lab/configs/batch.yaml"]) == 0
