"""Issue 25, items 1 and 3: a config that is a FIFO or not a mapping, for every command that reads one.

Each case exits 2 with a short message naming the file, and leaves every byte
of the tree as it was (no output folder either).
"""

from __future__ import annotations

import os

import pytest

from flatscan.cli import main
from tests.cli.hostile import changed, snapshot


def _argv(command, cfg, scan, out):
    return {
        "validate": ["validate", str(cfg)],
        "run": ["run", str(cfg)],
        "flatten": ["flatten", str(scan), "--out", str(out), "--config", str(cfg)],
        "sequence": ["sequence", str(cfg), "--out", str(out)],
    }[command]


COMMANDS = ["validate", "run", "flatten", "sequence"]


@pytest.mark.parametrize("command", COMMANDS)
def test_a_fifo_config_is_refused_not_waited_on(cyl, tmp_path, capsys, command):
    fifo = tmp_path / "cfg.yaml"
    os.mkfifo(fifo)
    before = snapshot(tmp_path)
    assert main(_argv(command, fifo, cyl, tmp_path / "out")) == 2
    err = capsys.readouterr().err
    assert err.strip().endswith(f"{fifo}: not a regular file (a FIFO); only regular files are read"), err
    assert changed(before, snapshot(tmp_path)) == []


@pytest.mark.parametrize("command", COMMANDS)
def test_a_text_that_is_not_a_mapping_is_summarised_not_echoed(cyl, tmp_path, capsys, command):
    secret = tmp_path / "secrets.txt"
    line = "root:x:0:0:root:/root:/bin/bash token=hunter2-0123456789abcdef\n"
    secret.write_text(line * 50_000)  # 3.2 MB
    before = snapshot(tmp_path)
    assert main(_argv(command, secret, cyl, tmp_path / "out")) == 2
    err = capsys.readouterr().err
    assert err.strip().endswith(
        f"{secret}: expected a mapping of keys (a YAML config), got a text of {len(line) * 50_000} characters "
        "starting 'root:x:0:0:root:/root:/bin/bash token...'"), err
    assert len(err) < 300 and "hunter2" not in err
    assert changed(before, snapshot(tmp_path)) == []


def test_a_symlink_to_a_text_file_is_summarised(tmp_path, capsys):
    text = tmp_path / "passwd"
    text.write_text("".join(f"user{i}:x:{i}:{i}::/home/user{i}:/bin/sh\n" for i in range(40)))
    cfg = tmp_path / "batch.yaml"
    cfg.symlink_to(text)
    assert main(["validate", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert "got a text of" in err and "user39" not in err and len(err) < 300


def test_a_long_text_as_a_key_is_summarised(tmp_path, capsys):
    cfg = tmp_path / "batch.yaml"
    cfg.write_text("scans: [a]\nout: o\nexecutor: '" + "x" * 5000 + "'\n")
    assert main(["validate", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert "got a text of 5000 characters starting 'xxxxx" in err and max(map(len, err.splitlines())) < 300, err


def test_a_huge_config_is_refused_from_its_size(tmp_path, capsys):
    from flatscan.config.loader import MAX_BYTES

    cfg = tmp_path / "batch.yaml"
    with open(cfg, "wb") as f:
        f.truncate(MAX_BYTES + 1)  # sparse: nothing is written to disk
    assert main(["validate", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert err.strip().endswith(f"{cfg}: {MAX_BYTES + 1:,} bytes, more than a YAML config or sidecar holds "
                                f"(at most {MAX_BYTES:,}); is it the right file?"), err
