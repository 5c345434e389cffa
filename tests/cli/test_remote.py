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


def test_compare_a_scan_on_s3_into_an_s3_prefix_with_a_settings_yaml_on_s3(s3_bucket, tmp_path, capsys):
    from flatscan import synthetic

    fs, bucket = s3_bucket
    synthetic.write_scan_folder(synthetic.cylinder(20), tmp_path / "cyl")
    fs.put(str(tmp_path / "cyl") + "/", f"{bucket}/scans/cyl/", recursive=True)
    fs.pipe(f"{bucket}/cfg/fast.yaml", b"metrics: {pair_samples: 200}\n")
    out = f"s3://{bucket}/cmp/cyl"
    argv = ["compare", f"s3://{bucket}/scans/cyl", "--out", out, "--landmarks", "4", "--config",
            f"s3://{bucket}/cfg/fast.yaml", "--methods", "classical+landmark"]
    assert cli_main(argv) == 0
    printed = capsys.readouterr()
    assert f"on s3://{bucket}/scans/cyl -> {out}/compare.csv" in printed.out
    assert "flatscan-compare-" not in printed.out + printed.err
    run = json.loads(fs.cat(f"{bucket}/cmp/cyl/run.json"))
    assert run["kind"] == "compare" and run["input"] == f"s3://{bucket}/scans/cyl"
    names = {p.rsplit("/", 1)[1] for p in fs.find(f"{bucket}/cmp/cyl")}
    assert names == {"compare.csv", "compare.json", "compare.png", "run.json"}
    assert cli_main(argv) == 0  # its own output: replaced
    # a scan output is not a compare output: refused with exit 2, untouched
    assert cli_main(["flatten", f"s3://{bucket}/scans/cyl", "--out", f"s3://{bucket}/flat/cyl", "--landmarks", "4",
                     "--config", f"s3://{bucket}/cfg/fast.yaml"]) == 0
    before = {p: i["ETag"] for p, i in fs.find(f"{bucket}/flat", detail=True).items()}
    capsys.readouterr()
    assert cli_main([*argv[:3], f"s3://{bucket}/flat/cyl", *argv[4:]]) == 2
    assert f"--out s3://{bucket}/flat/cyl: holds objects flatscan did not write" in capsys.readouterr().err
    fs.invalidate_cache()
    assert {p: i["ETag"] for p, i in fs.find(f"{bucket}/flat", detail=True).items()} == before


def test_sequence_of_a_folder_and_of_a_yaml_on_s3_into_s3_prefixes(s3_bucket, tmp_path, capsys):
    from flatscan import synthetic

    fs, bucket = s3_bucket
    synthetic.write_sequence_folder(synthetic.face_sequence([(0, 0, 0, 0, 0, 0), (0, 0, 8, 0, 0, 0)], rows=60,
                                                            cols=54), tmp_path / "turn")
    fs.put(str(tmp_path / "turn") + "/", f"{bucket}/caps/turn/", recursive=True)
    fs.pipe(f"{bucket}/cfg/fast.yaml", b"landmarks: {grid: 8}\noutputs: [flat_texture, st_map, metrics]\n")
    out = f"s3://{bucket}/seq/turn"
    assert cli_main(["sequence", f"s3://{bucket}/caps/turn", "--out", out, "--no-residual",
                     "--config", f"s3://{bucket}/cfg/fast.yaml"]) == 0
    printed = capsys.readouterr()
    assert f"-> {out}" in printed.out and "flatscan-sequence-" not in printed.out + printed.err
    run = json.loads(fs.cat(f"{bucket}/seq/turn/run.json"))
    assert run["kind"] == "sequence" and run["frames"] == ["frame_000", "frame_001"]
    names = {p[len(f"{bucket}/seq/turn/"):] for p in fs.find(f"{bucket}/seq/turn")}
    assert {o["path"] for o in run["outputs"]} | {"run.json", "report.html"} == names
    assert {"frame_000/run.json", "frame_001/st_map.exr", "sequence/mean.png", "report.html"} <= names
    assert cli_main(["sequence", f"s3://{bucket}/caps/turn", "--out", out, "--no-residual", "--reference", "1",
                     "--config", f"s3://{bucket}/cfg/fast.yaml"]) == 0  # its own output: replaced
    again = json.loads(fs.cat(f"{bucket}/seq/turn/run.json"))
    assert again["reference"] == "frame_001"
    fs.invalidate_cache()  # the first result's objects the second lacks are gone (frame_001's registration)
    now = {p[len(f"{bucket}/seq/turn/"):] for p in fs.find(f"{bucket}/seq/turn")}
    assert now == {o["path"] for o in again["outputs"]} | {"run.json", "report.html"} and now != names
    # a sequence YAML on the bucket: its frames and its out: relative to its URL
    fs.pipe(f"{bucket}/cfg/seq.yaml", b"sequence: ../caps/turn/frame_*\nreference: 1\nout: ../seq/yaml\n"
                                      b"defaults: {landmarks: {grid: 8}, outputs: [flat_texture, st_map, metrics]}\n"
                                      b"align: {residual: false}\n")
    assert cli_main(["sequence", f"s3://{bucket}/cfg/seq.yaml"]) == 0
    run = json.loads(fs.cat(f"{bucket}/seq/yaml/run.json"))
    assert run["reference"] == "frame_001" and "flatscan-" not in json.dumps(run)
    # the input, or a prefix holding someone's object: refused with exit 2
    fs.pipe(f"{bucket}/seq/theirs/x.txt", b"theirs")
    capsys.readouterr()
    assert cli_main(["sequence", f"s3://{bucket}/caps/turn", "--out", f"s3://{bucket}/seq/theirs"]) == 2
    assert f"--out s3://{bucket}/seq/theirs: holds objects flatscan did not write (x.txt)" in capsys.readouterr().err
    assert cli_main(["sequence", f"s3://{bucket}/caps/turn", "--out", f"s3://{bucket}/caps/turn/out"]) == 2
    assert f"lies inside or holds the input s3://{bucket}/caps/turn; nothing was written" in capsys.readouterr().err
    assert fs.cat(f"{bucket}/seq/theirs/x.txt") == b"theirs" and not fs.exists(f"{bucket}/caps/turn/out")


def test_each_command_names_a_missing_bucket_and_a_missing_extra(s3_bucket, tmp_path, capsys):
    import importlib.util

    fs, bucket = s3_bucket
    gone = f"s3://gone-{bucket}"
    for argv in (["flatten", f"{gone}/scans/a", "--out", str(tmp_path / "o")],
                 ["compare", f"{gone}/scans/a", "--out", str(tmp_path / "o")],
                 ["sequence", f"{gone}/caps/turn", "--out", str(tmp_path / "o")],
                 ["sequence", f"{gone}/cfg/seq.yaml"],
                 ["report", f"{gone}/out"],
                 ["validate", f"{gone}/batch.yaml"],
                 ["run", f"{gone}/batch.yaml"]):
        assert cli_main(argv) == 2, argv
        assert f"{gone}/" in (err := capsys.readouterr().err) and f"the bucket 'gone-{bucket}' does not exist" in err
    assert not (tmp_path / "o").exists()
    if importlib.util.find_spec("gcsfs") is None:
        assert cli_main(["compare", "gs://lab/scans/a", "--out", str(tmp_path / "o")]) == 2
        assert "gs://lab/scans/a: reading gs:// URLs needs gcsfs: pip install 'flatscan[gcs]'" in \
            capsys.readouterr().err


def test_permission_denied_is_named_by_compare_and_report(s3_bucket, tmp_path, capsys, monkeypatch):
    import moto.settings

    fs, bucket = s3_bucket
    fakes.write_tiny_scan(tmp_path / "a")
    fs.put(str(tmp_path / "a") + "/", f"{bucket}/scans/a/", recursive=True)
    monkeypatch.setattr(moto.settings, "INITIAL_NO_AUTH_ACTION_COUNT", 0)  # the server now checks credentials
    assert cli_main(["compare", f"s3://{bucket}/scans/a", "--out", str(tmp_path / "o")]) == 2
    assert f"s3://{bucket}/scans/a: permission denied listing it" in capsys.readouterr().err
    assert cli_main(["report", f"s3://{bucket}/scans"]) == 2
    assert f"s3://{bucket}/scans: permission denied listing it" in capsys.readouterr().err
