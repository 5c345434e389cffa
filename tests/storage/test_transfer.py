"""Listings, progress on slow ones, and result prefixes whose marker goes last (moto's S3 server)."""

from __future__ import annotations

import hashlib
import json
import threading
import time

import pytest

from flatscan.storage import StorageError
from flatscan.storage.transfer import CLAIM, foreign_objects, listing, slow, upload_result


def test_a_slow_call_reports_progress_and_a_quick_one_says_nothing():
    lines = []
    assert slow("listing s3://b/scans", lambda: time.sleep(0.35) or 7, every=0.1, say=lines.append) == 7
    assert len(lines) >= 2 and lines[0].startswith("flatscan: listing s3://b/scans ... ")
    quiet = []
    slow("listing", lambda: None, every=5.0, say=quiet.append)
    assert quiet == [] and not any(t.name == "flatscan-progress" for t in threading.enumerate())


def test_a_listing_gives_sizes_and_etags_and_reports_when_slow(s3_bucket):
    fs, bucket = s3_bucket
    for i in range(30):
        fs.pipe(f"{bucket}/scans/s{i:02d}/range.exr", b"x" * i)
    said = []
    found = listing(f"s3://{bucket}/scans", every=0.0, say=said.append)
    assert len(found) == 30 and found[f"s3://{bucket}/scans/s07/range.exr"]["bytes"] == 7
    assert found[f"s3://{bucket}/scans/s07/range.exr"]["etag"] == hashlib.md5(b"x" * 7).hexdigest()  # one part
    assert said[-1].startswith(f"flatscan: listed 30 objects below s3://{bucket}/scans in ")
    assert listing(f"s3://{bucket}/nothing-here") == {}
    with pytest.raises(StorageError, match=rf"^s3://nob-{bucket}/x: the bucket 'nob-{bucket}' does not exist$"):
        listing(f"s3://nob-{bucket}/x")


def test_foreign_objects():
    marker = {"flatscan": "0.1", "outputs": [{"path": "a.png", "bytes": 3}]}
    assert foreign_objects(set(), None, None) == []
    assert foreign_objects({"a.png"}, None, None) is None
    assert foreign_objects({"a.png", "run.json", "config.yaml", "notes.txt"}, marker, None) == ["notes.txt"]
    assert foreign_objects({"a.png", CLAIM}, None, {"flatscan": "0.1", "outputs": marker["outputs"]}) == []


def test_upload_puts_the_marker_last_and_replaces_only_what_flatscan_wrote(s3_bucket, tmp_path):
    fs, bucket = s3_bucket
    url = f"s3://{bucket}/out/scan"
    res = tmp_path / "res"
    (res / "sub").mkdir(parents=True)
    (res / "a.png").write_bytes(b"aaa")
    (res / "old.txt").write_bytes(b"old")
    (res / "sub" / "b.exr").write_bytes(b"bbbb")
    (res / "run.json").write_text(json.dumps({"flatscan": "0.1", "outputs": [
        {"path": "a.png", "bytes": 3}, {"path": "old.txt", "bytes": 3}, {"path": "sub/b.exr", "bytes": 4}]}))
    order = []

    def put(files, urls):
        order.extend(u.rsplit("/", 1)[1] for u in urls)
        assert not fs.exists(f"{bucket}/out/scan/run.json") and fs.exists(f"{bucket}/out/scan/{CLAIM}")
        fs.put([str(f) for f in files], [u.partition("://")[2] for u in urls])

    upload_result(res, url, put=put)
    assert sorted(order) == ["a.png", "b.exr", "old.txt"]
    fs.invalidate_cache()
    assert sorted(p.split("/out/scan/")[1] for p in fs.find(f"{bucket}/out/scan")) == \
        ["a.png", "old.txt", "run.json", "sub/b.exr"]
    (res / "old.txt").unlink()  # the next result lacks old.txt: flatscan's own object is removed
    (res / "run.json").write_text(json.dumps({"flatscan": "0.1", "outputs": [{"path": "a.png", "bytes": 3},
                                                                             {"path": "sub/b.exr", "bytes": 4}]}))
    upload_result(res, url)
    fs.invalidate_cache()
    assert sorted(p.split("/out/scan/")[1] for p in fs.find(f"{bucket}/out/scan")) == ["a.png", "run.json", "sub/b.exr"]
    fs.pipe(f"{bucket}/out/scan/mine.txt", b"a user's")
    with pytest.raises(StorageError, match=rf"^{url}: is a flatscan output, but holds 1 object flatscan did not "
                                           r"write \(mine.txt\); left untouched$"):
        upload_result(res, url)
    fs.pipe(f"{bucket}/out/theirs/x.bin", b"?")
    with pytest.raises(StorageError, match=r"holds 1 object without a flatscan run.json \(x.bin\)"):
        upload_result(res, f"s3://{bucket}/out/theirs")
    assert fs.cat(f"{bucket}/out/theirs/x.bin") == b"?" and fs.cat(f"{bucket}/out/scan/mine.txt") == b"a user's"
