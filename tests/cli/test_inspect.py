"""``flatscan inspect``."""

from __future__ import annotations

from flatscan import synthetic
from flatscan.cli import main


def test_inspect_prints_grid_and_mesh(tmp_path, capsys):
    scan = synthetic.write_scan_folder(synthetic.face(60), tmp_path / "f")
    assert main(["inspect", str(scan)]) == 0
    out = capsys.readouterr().out
    assert "grid        60 x 60 (rows x cols)" in out
    assert "components  1" in out


def test_inspect_missing_folder_exits_1(tmp_path, capsys):
    assert main(["inspect", str(tmp_path / "nope")]) == 1
    assert "flatscan inspect: error:" in capsys.readouterr().err
