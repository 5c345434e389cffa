"""``flatscan compare``: its run.json, a missing libigl, --landmarks and what --out may be."""

from __future__ import annotations

import json
import sys

from flatscan.cli import main
from tests.cli.conftest import tree

FLATSCAN_ONLY = ["--methods", "classical+landmark"]


def test_compare_writes_a_compare_marker_and_replaces_only_its_own_kind(cyl, tmp_path, fast_cfg, capsys):
    out = tmp_path / "cmp"
    argv = ["compare", str(cyl), "--out", str(out), "--landmarks", "4", *FLATSCAN_ONLY]
    assert main(argv) == 0
    run = json.loads((out / "run.json").read_text())
    assert run["kind"] == "compare" and run["methods"] == ["classical+landmark"]
    assert {o["path"] for o in run["outputs"]} == {"compare.csv", "compare.json", "compare.png"}
    assert main(argv) == 0  # its own output: replaced
    flat = tmp_path / "flat"
    assert main(["flatten", str(cyl), "--out", str(flat), "--landmarks", "4", "--config", str(fast_cfg)]) == 0
    capsys.readouterr()
    before = tree(tmp_path)
    assert main(["compare", str(cyl), "--out", str(flat), *FLATSCAN_ONLY]) == 2
    assert "holds a flatscan scan output (run.json), not a compare output" in capsys.readouterr().err
    assert tree(tmp_path) == before


def test_compare_out_rules_are_those_of_flatten(cyl, tmp_path, capsys):
    (tmp_path / "X").write_text("mine")
    for where, message in (("X", "X: is an existing file"), ("cyl", "is the input"), (".", "holds the input"),
                           ("cyl/c", "lies inside the input")):
        before = tree(tmp_path)
        assert main(["compare", str(cyl), "--out", str(tmp_path / where), *FLATSCAN_ONLY]) == 2
        err = capsys.readouterr().err
        assert message in err and err.startswith("flatscan compare: error: --out")
        assert tree(tmp_path) == before


def test_missing_libigl_says_what_to_install(cyl, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "igl", None)  # import igl raises ImportError
    before = tree(tmp_path)
    assert main(["compare", str(cyl), "--out", str(tmp_path / "o"), "--methods", "classical+landmark", "lscm"]) == 2
    err = capsys.readouterr().err
    assert "the baseline methods (lscm) need libigl: install flatscan[compare]" in err
    assert "--methods classical+landmark" in err and "Traceback" not in err
    assert tree(tmp_path) == before
    # flatscan's own methods need no libigl
    assert main(["compare", str(cyl), "--out", str(tmp_path / "o"), "--landmarks", "4", *FLATSCAN_ONLY]) == 0


def test_compare_landmarks_zero_is_refused(cyl, tmp_path, capsys):
    assert main(["compare", str(cyl), "--out", str(tmp_path / "o"), "--landmarks", "0"]) == 2
    assert "--landmarks: expected an integer from 2 to 200" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_the_command_lines_method_names_are_the_comparisons():
    from flatscan.cli.compare import METHOD_NAMES
    from flatscan.compare.run import METHODS

    assert METHOD_NAMES == METHODS
