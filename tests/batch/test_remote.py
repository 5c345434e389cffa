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


def test_a_rerun_skips_both_scans_and_rewrites_no_object_force_redoes(s3_bucket, tmp_path, capsys):
    fs, bucket = s3_bucket
    put_scans(fs, bucket, tmp_path)
    cfg = write_config(tmp_path, bucket)
    assert cli_main(["run", str(cfg)]) == 0
    before = {p: (i["ETag"], i["LastModified"]) for p, i in fs.find(f"{bucket}/out", detail=True).items()}
    fs.invalidate_cache()
    capsys.readouterr()
    assert cli_main(["run", str(cfg)]) == 0
    err = capsys.readouterr().err
    assert "skipped  a (up to date)" in err and "skipped  b (up to date)" in err
    assert f"nothing to do: 2 scans up to date; s3://{bucket}/out left as it was" in err
    fs.invalidate_cache()
    after = {p: (i["ETag"], i["LastModified"]) for p, i in fs.find(f"{bucket}/out", detail=True).items()}
    assert len(before) >= 14 and after == before  # the scans, the summary, the report and the log: not written
    assert [r["status"] for r in json.loads(fs.cat(f"{bucket}/out/summary.json"))["scans"]] == ["ok", "ok"]
    assert fs.cat(f"{bucket}/out/flatscan.log").decode().count("flatscan run ") == 1

    # a changed input (new ETag) redoes its scan only; --force redoes both
    fakes.write_tiny_scan(tmp_path / "scans" / "b", amplitude=0.009)
    fs.put_file(str(tmp_path / "scans" / "b" / "range.exr"), f"{bucket}/scans/b/range.exr")
    assert cli_main(["run", str(cfg)]) == 0
    summary = json.loads(fs.cat(f"{bucket}/out/summary.json"))
    assert [r["status"] for r in summary["scans"]] == ["skipped", "ok"]
    log = fs.cat(f"{bucket}/out/flatscan.log").decode()
    assert log.count("flatscan run ") == 2 and "skipped  a (up to date)" in log  # appended, not replaced
    fs.invalidate_cache()
    a_run = fs.info(f"{bucket}/out/a/run.json")["LastModified"]
    assert cli_main(["run", str(cfg), "--force"]) == 0
    fs.invalidate_cache()
    assert fs.info(f"{bucket}/out/a/run.json")["LastModified"] >= a_run
    assert [r["status"] for r in json.loads(fs.cat(f"{bucket}/out/summary.json"))["scans"]] == ["ok", "ok"]
    assert not fs.exists(f"{bucket}/out/a/.flatscan-upload.json")


@pytest.mark.parametrize("where", ["foreign.txt", "a/notes.txt", "other/thing.bin"])
def test_an_out_prefix_holding_a_foreign_object_is_refused_with_exit_2_and_left_unchanged(
        s3_bucket, tmp_path, capsys, where):
    fs, bucket = s3_bucket
    put_scans(fs, bucket, tmp_path)
    cfg = write_config(tmp_path, bucket)
    if where.startswith("a/"):  # a user's file inside a scan's finished result
        assert cli_main(["run", str(cfg)]) == 0
    fs.pipe(f"{bucket}/out/{where}", b"not flatscan's")
    fs.invalidate_cache()
    before = etags(fs, f"{bucket}/out")
    capsys.readouterr()
    assert cli_main(["run", str(cfg), "--force"]) == 2
    err = capsys.readouterr().err
    assert f"s3://{bucket}/out: holds 1 object flatscan did not write ({where})" in err
    assert "nothing was written" in err
    fs.invalidate_cache()
    assert etags(fs, f"{bucket}/out") == before
    assert cli_main(["validate", str(cfg)]) == 2


def test_an_out_prefix_inside_or_holding_an_input_is_refused(s3_bucket, tmp_path, capsys):
    fs, bucket = s3_bucket
    put_scans(fs, bucket, tmp_path)
    cfg = write_config(tmp_path, bucket, out="scans/a/out")
    assert cli_main(["run", str(cfg)]) == 2
    assert f"s3://{bucket}/scans/a/out: lies inside the input s3://{bucket}/scans/a" in capsys.readouterr().err
    cfg = write_config(tmp_path, bucket, out="scans")  # the glob's folders are in the output root: no scans
    assert cli_main(["run", str(cfg)]) == 2
    assert f"'s3://{bucket}/scans/*/' matches only 2 paths inside the output root s3://{bucket}/scans " \
           f"(s3://{bucket}/scans/a ...)" in capsys.readouterr().err
    cfg.write_text(f"scans: ['s3://{bucket}/scans/a']\nout: s3://{bucket}/scans\n")
    assert cli_main(["run", str(cfg)]) == 2
    assert f"s3://{bucket}/scans: holds the input s3://{bucket}/scans/a" in capsys.readouterr().err
    fs.invalidate_cache()
    assert not fs.exists(f"{bucket}/scans/a/out") and not fs.exists(f"{bucket}/scans/summary.json")


def test_a_missing_bucket_is_named_for_scans_and_for_out(s3_bucket, tmp_path, capsys):
    fs, bucket = s3_bucket
    put_scans(fs, bucket, tmp_path, names=("a",))
    cfg = tmp_path / "batch.yaml"
    cfg.write_text(f"scans: ['s3://no-such-bucket-{bucket}/scans/*/']\nout: s3://{bucket}/out\n")
    assert cli_main(["validate", str(cfg)]) == 2
    assert f"s3://no-such-bucket-{bucket}/scans: the bucket 'no-such-bucket-{bucket}' does not exist" in \
        capsys.readouterr().err
    cfg = write_config(tmp_path, bucket)
    assert cli_main(["run", str(cfg), "--out", f"s3://gone-{bucket}/out"]) == 2
    assert f"s3://gone-{bucket}/out: the bucket 'gone-{bucket}' does not exist; nothing was written" in \
        capsys.readouterr().err


def test_permission_denied_is_named(s3_bucket, tmp_path, capsys, monkeypatch):
    import moto.settings

    fs, bucket = s3_bucket
    put_scans(fs, bucket, tmp_path, names=("a",))
    cfg = write_config(tmp_path, bucket)
    monkeypatch.setattr(moto.settings, "INITIAL_NO_AUTH_ACTION_COUNT", 0)  # the server now checks credentials
    assert cli_main(["run", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert f"s3://{bucket}/scans: permission denied listing it" in err and "check the credentials" in err


def test_credentials_in_storage_options_are_never_printed_logged_or_written(s3_bucket, tmp_path, capsys,
                                                                            monkeypatch):
    fs, bucket = s3_bucket
    put_scans(fs, bucket, tmp_path, names=("a",))
    secret = "S3cr3t-0f-the-lab-7f1d"
    monkeypatch.delenv("AWS_SECRET_ACCESS_KEY")  # the only way in is the config's
    cfg = write_config(tmp_path, bucket, extra=f"storage_options: {{key: testing, secret: {secret}}}\n")
    assert cli_main(["validate", str(cfg)]) == 0
    assert cli_main(["run", str(cfg)]) == 0
    (tmp_path / "scans" / "a" / "range.exr").write_bytes(b"broken")  # a failing scan's record too
    fs.put_file(str(tmp_path / "scans" / "a" / "range.exr"), f"{bucket}/scans/a/range.exr")
    assert cli_main(["run", str(cfg)]) == 1
    printed = capsys.readouterr()
    assert secret not in printed.out + printed.err
    objects = fs.find(f"{bucket}/out")
    assert any(p.endswith("/a/run.json") for p in objects) and any(p.endswith("metrics.json") for p in objects)
    for p in objects:
        assert secret.encode() not in fs.cat(p), p
    assert b"FAILED   a" in fs.cat(f"{bucket}/out/flatscan.log")


def test_validate_checks_every_url_without_reading_the_captures(s3_bucket, tmp_path, capsys):
    fs, bucket = s3_bucket
    put_scans(fs, bucket, tmp_path)
    cfg = write_config(tmp_path, bucket)
    assert cli_main(["validate", str(cfg)]) == 0
    out = capsys.readouterr().out
    assert f"s3://{bucket}/scans/a/range.exr" in out and f"out s3://{bucket}/out" in out
    fs.rm_file(f"{bucket}/scans/b/texture.png")
    fs.pipe(f"{bucket}/scans/a/range.exr", b"GIF89a not an EXR at all")
    assert cli_main(["validate", str(cfg)]) == 1
    out = capsys.readouterr().out
    assert f"s3://{bucket}/scans/a/range.exr: does not start like a .exr file (range)" in out
    assert f"s3://{bucket}/scans/b/texture.png: not found (texture)" in out
    fs.invalidate_cache()
    assert not fs.exists(f"{bucket}/out")  # validate writes nothing


def test_an_upload_cut_by_the_network_leaves_no_marker_and_a_rerun_completes(s3_bucket, tmp_path, monkeypatch,
                                                                            capsys):
    """The S3 server goes away after the first output object: no run.json, the scan failed at stage upload."""
    import socket

    from moto.server import ThreadedMotoServer

    import flatscan.storage.transfer as transfer

    fs, bucket = s3_bucket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = ThreadedMotoServer(ip_address="127.0.0.1", port=port, verbose=False)  # moto's state is shared
    server.start()
    monkeypatch.setenv("AWS_ENDPOINT_URL", f"http://127.0.0.1:{port}")
    put_scans(fs, bucket, tmp_path, names=("a",))
    cfg = write_config(tmp_path, bucket, extra="storage_options: {config_kwargs: "
                                               "{retries: {max_attempts: 1}, connect_timeout: 2}}\n")
    real = transfer.upload_result

    def cut(local, url, options=None, *, put=None):
        def one_then_down(files, urls):
            fs1, _ = transfer.filesystem(urls[0], options)
            fs1.put_file(str(files[0]), urls[0].partition("://")[2])
            server.stop()  # the network is gone for the rest
            fs1.put([str(f) for f in files[1:]], [u.partition("://")[2] for u in urls[1:]])
        return real(local, url, options, put=one_then_down)

    monkeypatch.setattr(transfer, "upload_result", cut)
    import flatscan.batch.remote as remote

    monkeypatch.setattr(remote, "upload_result", cut)
    assert cli_main(["run", str(cfg)]) == 1
    server.start()
    fs.invalidate_cache()
    left = [p.rsplit("/", 1)[1] for p in fs.find(f"{bucket}/out/a")]
    assert "run.json" not in left and ".flatscan-upload.json" in left and len(left) >= 2
    err = capsys.readouterr().err  # the summary could not be uploaded either: the console has the record
    assert f"FAILED   a: upload: s3://{bucket}/out/a: cannot reach the storage endpoint uploading to it" in err
    assert "the result was not marked done (no run.json): rerun to upload it again" in err
    assert f"summary not uploaded: s3://{bucket}/out/summary.json: cannot reach the storage endpoint" in err
    monkeypatch.setattr(remote, "upload_result", real)
    assert cli_main(["run", str(cfg)]) == 0  # the half-upload is flatscan's: replaced, now complete
    fs.invalidate_cache()
    left = {p.rsplit("/", 1)[1] for p in fs.find(f"{bucket}/out/a")}
    assert "run.json" in left and ".flatscan-upload.json" not in left
    server.stop()


def test_memory_urls_in_and_out_with_hashes_instead_of_etags(tmp_path):
    import fsspec

    mem = fsspec.filesystem("memory")
    root = f"/flatscan-test-{tmp_path.name}"
    fakes.write_tiny_scan(tmp_path / "scans" / "a")
    mem.put(str(tmp_path / "scans" / "a") + "/", f"{root}/scans/a/", recursive=True)
    cfg = tmp_path / "batch.yaml"
    cfg.write_text(f"scans: ['memory://{root}/scans/*/']\nout: memory://{root}/out\nexecutor: serial\n"
                   + fakes.TINY_DEFAULTS)
    try:
        assert cli_main(["run", str(cfg)]) == 0
        run = json.loads(mem.cat(f"{root}/out/a/run.json"))
        assert len(run["inputs"]["range"]["sha256"]) == 64  # no ETags on this store: the bytes' hash
        stamps = {p: mem.info(p)["created"] for p in mem.find(f"{root}/out")}
        assert len(stamps) >= 8 and {f"{root}/out/summary.json", f"{root}/out/flatscan.log"} <= set(stamps)
        assert cli_main(["run", str(cfg)]) == 0  # skipped: no object written again, the summary's included
        assert {p: mem.info(p)["created"] for p in mem.find(f"{root}/out")} == stamps
        mem.rm_file(f"{root}/out/summary.csv")  # a summary to write: the scan's row says skipped
        assert cli_main(["run", str(cfg)]) == 0
        assert json.loads(mem.cat(f"{root}/out/summary.json"))["scans"][0]["status"] == "skipped"
        assert mem.info(f"{root}/out/a/run.json")["created"] == stamps[f"{root}/out/a/run.json"]
    finally:
        mem.rm(root, recursive=True)


def test_config_problems_name_the_url_not_the_local_mirror(s3_bucket, tmp_path, capsys):
    fs, bucket = s3_bucket
    put_scans(fs, bucket, tmp_path, names=("a",))
    fs.pipe(f"{bucket}/scans/c/range.exr", b"no sidecar beside me")
    fs.pipe(f"{bucket}/scans/d/scan.yaml", b"range: range.exr\ncamera: {fx: -1}\n")
    cfg = write_config(tmp_path, bucket)
    assert cli_main(["validate", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert f"scans[0]: s3://{bucket}/scans/c has no scan.yaml (a glob's folders must all be scans" in err
    assert f"s3://{bucket}/scans/d/scan.yaml:2: camera: pinhole intrinsics need fx, fy, cx, cy" in err
    assert "flatscan-mirror-" not in err


def _cluster(tmp_path, n=2):
    """A Dask cluster of ``n`` worker processes on 127.0.0.1, each with its own temporary folder."""
    from distributed import Nanny, Scheduler, SpecCluster

    temps = [tmp_path / f"worker{i}-tmp" for i in range(n)]
    for t in temps:
        t.mkdir()
    workers = {f"w{i}": {"cls": Nanny, "options": {"nthreads": 1, "host": "127.0.0.1",
                                                   "env": {"TMPDIR": str(t)}}} for i, t in enumerate(temps)}
    scheduler = {"cls": Scheduler, "options": {"host": "127.0.0.1", "dashboard_address": ":0"}}  # (None still listens on 8787)
    return SpecCluster(workers=workers, scheduler=scheduler), temps


@pytest.mark.slow
def test_dask_workers_without_a_shared_disk_read_from_and_upload_to_the_bucket(s3_bucket, tmp_path):
    pytest.importorskip("distributed")
    fs, bucket = s3_bucket
    names = ("a", "b", "c", "d")
    put_scans(fs, bucket, tmp_path, names=names)
    cluster, temps = _cluster(tmp_path)
    with cluster:
        cfg = write_config(tmp_path, bucket, executor=f"{{type: dask, address: '{cluster.scheduler_address}'}}")
        assert cli_main(["run", str(cfg)]) == 0
    summary = json.loads(fs.cat(f"{bucket}/out/summary.json"))
    assert {r["scan"]: r["status"] for r in summary["scans"]} == dict.fromkeys(names, "ok")
    read_in = {}
    for name in names:
        metrics = json.loads(fs.cat(f"{bucket}/out/{name}/metrics.json"))
        where = metrics["grid"]["capture"]["resolved_paths"]["range"]  # the copy the worker read
        read_in[name] = next(i for i, t in enumerate(temps) if where.startswith(str(t) + "/"))
        assert json.loads(fs.cat(f"{bucket}/out/{name}/run.json"))["status"] == "ok"
    assert set(read_in.values()) == {0, 1}  # both workers took scans, each into its own folder
    for t in temps:  # and removed its copies when done
        assert not list(t.glob("flatscan-scan-*"))


def test_a_mesh_file_and_a_sidecar_naming_a_file_beside_its_folder(s3_bucket, tmp_path):
    """Mesh files are scans too; ``../`` in a sidecar resolves against the URL (allow_outside_paths)."""
    from tests.batch.test_mesh_entries import write_patch

    fs, bucket = s3_bucket
    fs.put_file(str(write_patch(tmp_path / "m" / "patch.obj")), f"{bucket}/meshes/patch.obj")
    fakes.write_tiny_scan(tmp_path / "cap")
    fs.put_file(str(tmp_path / "cap" / "range.exr"), f"{bucket}/shared/range.exr")
    fs.pipe(f"{bucket}/scans/up/scan.yaml", b"range: ../../shared/range.exr\ncamera: {pixel_pitch: [0.002, 0.002]}\n")
    cfg = tmp_path / "batch.yaml"
    cfg.write_text(f"scans:\n  - {{path: 's3://{bucket}/meshes/patch.obj', landmarks: {{count: 20}}}}\n"
                   f"  - s3://{bucket}/scans/up\nout: s3://{bucket}/out\nexecutor: serial\n"
                   "allow_outside_paths: true\n" + fakes.TINY_DEFAULTS)
    assert cli_main(["run", str(cfg)]) == 0
    assert json.loads(fs.cat(f"{bucket}/out/patch/run.json"))["inputs"]["mesh"]["path"] == \
        f"s3://{bucket}/meshes/patch.obj"
    run = json.loads(fs.cat(f"{bucket}/out/up/run.json"))
    assert run["inputs"]["range"]["path"] == f"s3://{bucket}/shared/range.exr" and run["status"] == "ok"
    config = fs.cat(f"{bucket}/out/patch/config.yaml").decode()
    assert f"path: s3://{bucket}/meshes/patch.obj" in config and "flatscan-mirror" not in config


@pytest.mark.slow
def test_the_default_processes_executor_on_s3(s3_bucket, tmp_path):
    fs, bucket = s3_bucket
    put_scans(fs, bucket, tmp_path)
    cfg = write_config(tmp_path, bucket, executor="{type: processes, workers: 2}")
    assert cli_main(["run", str(cfg)]) == 0
    assert [r["status"] for r in json.loads(fs.cat(f"{bucket}/out/summary.json"))["scans"]] == ["ok", "ok"]
    before = {p: (i["ETag"], i["LastModified"]) for p, i in fs.find(f"{bucket}/out", detail=True).items()}
    fs.invalidate_cache()
    assert cli_main(["run", str(cfg)]) == 0  # both up to date: no worker started, no object written
    fs.invalidate_cache()
    assert {p: (i["ETag"], i["LastModified"]) for p, i in fs.find(f"{bucket}/out", detail=True).items()} == before
