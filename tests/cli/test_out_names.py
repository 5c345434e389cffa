"""Issue 25 item 12: long --out names and unwritable parents, told in the user's words (exit, message, tree kept)."""

from __future__ import annotations

import os
import tempfile

from flatscan.cli import main
from flatscan.outputs.files import NAME_MAX, tmp_stem
from tests.cli.conftest import tree


def test_a_250_character_out_name_is_written(cyl, tmp_path, fast_cfg):
    out = tmp_path / ("y" * 250)
    before = tree(tmp_path)
    assert main(["flatten", str(cyl), "--out", str(out), "--config", str(fast_cfg), "--landmarks", "4"]) == 0
    assert (out / "metrics.json").is_file()
    assert main(["flatten", str(cyl), "--out", str(out), "--config", str(fast_cfg), "--landmarks", "5"]) == 0  # replaced
    after = tree(tmp_path)
    assert {k: v for k, v in after.items() if not k.startswith("y" * 250)} == before
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".tmp-")]


def test_an_out_name_longer_than_a_file_name_may_be_is_a_usage_error(cyl, tmp_path, capsys):
    out = tmp_path / ("z" * 300)
    before = tree(tmp_path)
    assert main(["flatten", str(cyl), "--out", str(out)]) == 2
    assert capsys.readouterr().err.strip() == (
        f"flatscan flatten: error: --out: the folder name {'z' * 40}... is 300 bytes long, more than the "
        f"{NAME_MAX} a file name may have; nothing was written")
    assert tree(tmp_path) == before


def test_tmp_stem_keeps_short_names_and_bounds_long_ones():
    assert tmp_stem("face") == "face"
    long = tmp_stem("y" * 250)
    assert len(f".tmp-{long}.old.4194304") <= NAME_MAX and long.startswith("y" * 80 + "~")
    assert tmp_stem("y" * 250) == long != tmp_stem("y" * 249 + "x")


def test_an_unwritable_parent_names_the_users_folder_and_exits_2(cyl, tmp_path, monkeypatch, capsys):
    def refuse(prefix, dir):
        raise PermissionError(13, "Permission denied", os.path.join(dir, prefix + "abcdefgh"))

    monkeypatch.setattr(tempfile, "mkdtemp", refuse)  # root ignores a read-only mode: the refusal is simulated
    before = tree(tmp_path)
    assert main(["flatten", str(cyl), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err == (f"flatscan flatten: error: {tmp_path / 'out'}: cannot be written there (Permission denied in "
                   f"{tmp_path})"), err
    assert tree(tmp_path) == before
