"""outputs/files.py: the run.json marker, check_output_target, atomic replacement and a full disk."""

from __future__ import annotations

import errno
import json
import os

import pytest

from flatscan.outputs.files import (
    OutputTargetError, atomic_output_dir, check_output_target, disk_full_message, foreign_files, read_marker,
    remove_stale, write_marker,
)


def test_marker_round_trip_lists_the_outputs(tmp_path):
    (tmp_path / "a.png").write_bytes(b"12345")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b.txt").write_text("x")
    write_marker(tmp_path, "compare", methods=["lscm"])
    m = read_marker(tmp_path)
    assert m["kind"] == "compare" and m["methods"] == ["lscm"]
    assert m["outputs"] == [{"path": "a.png", "bytes": 5}, {"path": "sub/b.txt", "bytes": 1}]
    assert foreign_files(tmp_path, m) == []
    (tmp_path / "mine.txt").write_text("y")
    assert foreign_files(tmp_path, m) == ["mine.txt"]
    with pytest.raises(ValueError, match="kind: expected one of scan, batch, compare, sequence, got 'movie'"):
        write_marker(tmp_path, "movie")


@pytest.mark.parametrize("text", ['{"tool": "x"}', "[1, 2]", "not json", ""])
def test_a_run_json_not_of_flatscan_is_no_marker(tmp_path, text):
    (tmp_path / "run.json").write_text(text)
    assert read_marker(tmp_path) is None


def test_a_batch_scan_run_json_without_kind_is_a_scan_marker(tmp_path):
    (tmp_path / "run.json").write_text(json.dumps({"flatscan": "0.1.0", "status": "ok"}))
    assert read_marker(tmp_path)["kind"] == "scan"


def test_check_output_target_messages(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    scan = tmp_path / "scan"
    scan.mkdir()
    (scan / "range.exr").write_bytes(b"r")
    assert check_output_target("new", [scan]) == tmp_path / "new"
    with pytest.raises(OutputTargetError, match=r"^--out scan/range.exr \(.*\): is the input .*range.exr"):
        check_output_target("scan/range.exr", [scan, scan / "range.exr"])
    with pytest.raises(OutputTargetError, match=r"out: x/y \(.*\): .*/x is a file, not a folder; nothing was written"):
        (tmp_path / "x").write_text("f")
        check_output_target("x/y", [], what="out:")
    with pytest.raises(OutputTargetError, match=r"--out \. \(.*\): holds the input"):
        check_output_target(".", [scan])
    with pytest.raises(OutputTargetError, match="is the current folder, which flatscan cannot replace"):
        check_output_target(".", [])
    empty = tmp_path / "empty"
    empty.mkdir()
    monkeypatch.chdir(empty)
    assert check_output_target(".", [], kind="batch") == empty.resolve()  # a batch root may be the current folder


def test_a_batch_root_is_recognised_without_a_marker(tmp_path):
    root = tmp_path / "out"
    (root / "a").mkdir(parents=True)
    write_marker(root / "a", "scan")
    (root / "flatscan.log").write_text("log")
    (root / ".tmp-b.x1y2z3w4").mkdir()
    assert check_output_target(root, [], kind="batch") == root
    with pytest.raises(OutputTargetError, match="holds a flatscan batch output"):
        write_marker(root, "batch")
        check_output_target(root, [], kind="scan")
    (root / "run.json").unlink()
    (root / "thesis.tex").write_text("t")
    with pytest.raises(OutputTargetError, match="flatscan did not write"):
        check_output_target(root, [], kind="batch")
    only_report = tmp_path / "r"
    only_report.mkdir()
    (only_report / "report.html").write_text("<html>")  # the user's own report.html: not a batch root
    with pytest.raises(OutputTargetError, match="flatscan did not write"):
        check_output_target(only_report, [], kind="batch")


def test_atomic_output_dir_rechecks_at_replacement_and_keeps_what_appeared(tmp_path):
    final = tmp_path / "out"
    with pytest.raises(OutputTargetError, match="is a folder that flatscan did not write"):
        with atomic_output_dir(final) as tmp:
            (tmp / "new.txt").write_text("new")
            final.mkdir()
            (final / "user.txt").write_text("arrived meanwhile")
    assert [p.name for p in tmp_path.iterdir()] == ["out"] and (final / "user.txt").read_text() == "arrived meanwhile"


def test_atomic_output_dir_swaps_a_flatscan_folder(tmp_path):
    final = tmp_path / "out"
    for text in ("one", "two"):
        with atomic_output_dir(final) as tmp:
            (tmp / "r.txt").write_text(text)
            write_marker(tmp, "scan")
    assert (final / "r.txt").read_text() == "two" and sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    with pytest.raises(OutputTargetError, match="the root of the file system"):
        with atomic_output_dir("/"):
            pass


def test_remove_stale_puts_back_an_old_result_left_between_two_renames(tmp_path):
    (tmp_path / ".tmp-scan.old.123").mkdir()
    (tmp_path / ".tmp-scan.old.123" / "r.txt").write_text("old")
    (tmp_path / ".tmp-other.abcdefgh").mkdir()
    gone = remove_stale(tmp_path)
    assert [p.name for p in gone] == [".tmp-other.abcdefgh"]
    assert (tmp_path / "scan" / "r.txt").read_text() == "old"


def test_disk_full_message(tmp_path):
    err = OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    wrapped = RuntimeError("stage outputs")
    wrapped.__cause__ = err
    msg = disk_full_message(wrapped, tmp_path / "out")
    assert msg.startswith(f"the disk is full: no space left on the device holding {tmp_path / 'out'} (")
    assert disk_full_message(OSError("4728 requested and 0 written"), tmp_path) is not None
    assert disk_full_message(ValueError("x"), tmp_path) is None
