"""One writer per result prefix: the lock's conditional create, heartbeat, stale take-over and release (moto)."""

from __future__ import annotations

import json
import time

import pytest

from flatscan.storage import StorageError
from flatscan.storage.lock import LOCK, acquire


def test_a_second_run_is_refused_while_the_first_holds_the_lock_and_may_take_it_after(s3_bucket):
    fs, bucket = s3_bucket
    url = f"s3://{bucket}/out"
    first = acquire(url)
    held = json.loads(fs.cat(f"{bucket}/out/{LOCK}"))
    assert held["kind"] == "lock" and held["pid"] > 0 and held["started"] == held["alive"]
    with pytest.raises(StorageError, match=rf"^s3://{bucket}/out: another flatscan run is writing here "
                                           rf"\(pid {held['pid']} on .+, started .+; last seen \d+ s ago\): wait "
                                           rf"for it to finish; a run that was stopped leaves s3://{bucket}/out/"
                                           rf"\{LOCK}, taken over once it is 600 s old$"):
        acquire(url)
    first.release()
    fs.invalidate_cache()
    assert not fs.exists(f"{bucket}/out/{LOCK}")
    acquire(url).release()


def test_the_heartbeat_rewrites_the_lock_and_a_stale_lock_is_taken_over_by_one_run_only(s3_bucket):
    fs, bucket = s3_bucket
    url = f"s3://{bucket}/out"
    lock = acquire(url, beat=0.1)
    etag = lock.etag
    time.sleep(1.2)  # the lock's "alive" is written to the second
    assert lock.etag != etag and json.loads(fs.cat(f"{bucket}/out/{LOCK}"))["alive"] > lock.body["started"]
    lock._stop.set()  # the run is killed: no heartbeat, no release
    lock._thread.join()
    time.sleep(1.1)
    taker = acquire(url, stale=1.0)  # older than `stale`: replaced on its ETag
    assert json.loads(fs.cat(f"{bucket}/out/{LOCK}"))["started"] >= lock.body["started"]
    with pytest.raises(StorageError, match="another flatscan run is writing here"):
        acquire(url, stale=30.0)  # the new holder's lock is fresh (LastModified counts whole seconds)
    lock.release()  # the killed run's release leaves the new holder's lock alone
    fs.invalidate_cache()
    assert fs.exists(f"{bucket}/out/{LOCK}")
    taker.release()
    fs.invalidate_cache()
    assert not fs.exists(f"{bucket}/out/{LOCK}")


def test_a_lock_on_a_missing_bucket_names_it(s3_bucket):
    fs, bucket = s3_bucket
    with pytest.raises(StorageError, match=rf"^s3://gone-{bucket}/out/\{LOCK}: the bucket 'gone-{bucket}' does "
                                           "not exist$"):
        acquire(f"s3://gone-{bucket}/out")


def test_the_lock_of_an_ended_process_on_this_host_is_taken_over_at_once(s3_bucket):
    import os
    import socket
    import subprocess
    import sys

    fs, bucket = s3_bucket
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(dead.stdout)
    body = {"flatscan": "0", "kind": "lock", "host": socket.gethostname(), "pid": pid, "started": "x", "alive": "x"}
    fs.pipe(f"{bucket}/out/{LOCK}", json.dumps(body).encode())
    lock = acquire(f"s3://{bucket}/out")
    assert json.loads(fs.cat(f"{bucket}/out/{LOCK}"))["pid"] == os.getpid()
    lock.release()
    fs.pipe(f"{bucket}/out/{LOCK}", json.dumps({**body, "host": "another-machine"}).encode())
    with pytest.raises(StorageError, match=rf"\(pid {pid} on another-machine, started x; last seen"):
        acquire(f"s3://{bucket}/out")  # on another machine: only its age tells


def test_a_store_that_rejects_conditional_writes_gets_a_lock_checked_by_a_read(s3_bucket, monkeypatch):
    """An S3 API without If-None-Match / If-Match (it answers 501): the lock still works, checked by a read."""
    import s3fs

    fs, bucket = s3_bucket
    real = s3fs.S3FileSystem.pipe_file

    def no_conditions(self, path, value, **kw):
        if kw.get("mode") == "create" or "IfMatch" in kw:
            raise OSError("NotImplemented: A header you provided implies functionality that is not implemented")
        return real(self, path, value, **kw)

    monkeypatch.setattr(s3fs.S3FileSystem, "pipe_file", no_conditions)
    lock = acquire(f"s3://{bucket}/out")
    assert json.loads(fs.cat(f"{bucket}/out/{LOCK}"))["pid"] == lock.body["pid"]
    with pytest.raises(StorageError, match="another flatscan run is writing here"):
        acquire(f"s3://{bucket}/out")
    lock.release()
    fs.invalidate_cache()
    assert not fs.exists(f"{bucket}/out/{LOCK}")
