"""``flatscan validate``: a valid config, and an output root it would refuse to run into."""

from __future__ import annotations

from flatscan.cli import main
from tests.cli.conftest import tree
from tests.cli.test_run import _batch


def test_validate_lists_the_scans_and_computes_nothing(tmp_path, capsys):
    cfg = _batch(tmp_path)
    before = tree(tmp_path)
    assert main(["validate", str(cfg)]) == 0
    out = capsys.readouterr().out
    assert "2 scans, executor serial" in out and "valid: every input exists and opens" in out
    assert tree(tmp_path) == before and not (tmp_path / "out").exists()


def test_validate_refuses_an_output_root_over_the_inputs(tmp_path, capsys):
    cfg = _batch(tmp_path, out="scans")
    before = tree(tmp_path)
    assert main(["validate", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("flatscan validate: error: cannot use the output root") and "holds the input" in err
    assert main(["validate", str(cfg), "--out", str(tmp_path / "o")]) == 0
    assert tree(tmp_path) == before
