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
    from flatscan.cli.compare import ATLAS_METHOD_NAMES
    from flatscan.compare.atlas import ATLAS_METHODS

    assert ATLAS_METHOD_NAMES == ATLAS_METHODS


def _closed_obj(path):
    """A closed box (a unit cube, each face two triangles, outward counter-clockwise) as an OBJ file."""
    import trimesh

    trimesh.creation.box().subdivide().export(path)
    return path


def test_compare_on_a_closed_mesh_gives_flatscans_atlas_and_xatlas_rows(tmp_path, capsys):
    import csv

    mesh = _closed_obj(tmp_path / "box.obj")
    out = tmp_path / "cmp"
    assert main(["compare", str(mesh), "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "compare.csv").read_text().splitlines()))
    assert [r["method"] for r in rows] == ["flatscan", "xatlas"]
    fs = rows[0]
    assert int(fs["charts"]) == 6 and float(fs["stretch_l2"]) == 1.0  # the cube's six faces, exactly flat
    assert int(fs["flips"]) == 0 and int(fs["texels_twice"]) == 0 and 0 < float(fs["utilization"]) <= 1
    info = json.loads((out / "compare.json").read_text())
    assert info["atlas_reason"].startswith("a closed surface of genus 0") and info["mesh"]["triangles"] == 48
    assert json.loads((out / "run.json").read_text())["methods"] == ["flatscan", "xatlas"]
    assert "flatscan" in capsys.readouterr().out


def test_compare_on_a_mesh_refuses_the_one_disk_baselines(tmp_path, capsys):
    mesh = _closed_obj(tmp_path / "box.obj")
    before = tree(tmp_path)
    assert main(["compare", str(mesh), "--out", str(tmp_path / "o"), "--methods", "lscm"]) == 2
    assert "--methods lscm: a mesh file is compared by flatscan and xatlas" in capsys.readouterr().err
    assert tree(tmp_path) == before
