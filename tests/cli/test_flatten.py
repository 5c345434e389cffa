"""The command line: help, inspect, flatten (scan folders and mesh files), errors and exit codes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from flatscan import synthetic
from flatscan.cli import main


def test_help_lists_commands(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    for cmd in ("inspect", "flatten", "run", "validate", "compare", "report"):
        assert cmd in out


def test_inspect_prints_grid_and_mesh(tmp_path, capsys):
    scan = synthetic.write_scan_folder(synthetic.face(60), tmp_path / "f")
    assert main(["inspect", str(scan)]) == 0
    out = capsys.readouterr().out
    assert "grid        60 x 60 (rows x cols)" in out
    assert "components  1" in out


def test_flatten_scan_folder(tmp_path, capsys):
    scan = synthetic.write_scan_folder(synthetic.cylinder(40), tmp_path / "cyl")
    out = tmp_path / "out"
    assert main(["flatten", str(scan), "--out", str(out), "--landmarks", "6"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["landmarks"]["count"] == 36 and m["stress1"]["landmark_pairs"] < 1e-3
    assert "stress1_pairs" in capsys.readouterr().out


def test_flatten_mesh_file(tmp_path):
    # a cylinder patch as an OBJ: flattened through the general-mesh path
    th, y = np.meshgrid(np.linspace(-1, 1, 15), np.linspace(0, 0.1, 12))
    V = np.stack([0.1 * np.sin(th), y, 0.1 * np.cos(th)], -1).reshape(-1, 3)
    idx = np.arange(15 * 12).reshape(12, 15)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    F = np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)])
    obj = tmp_path / "patch.obj"
    obj.write_text("".join(f"v {p[0]} {p[1]} {p[2]}\n" for p in V) + "".join(f"f {i + 1} {j + 1} {k + 1}\n" for i, j, k in F))
    out = tmp_path / "out"
    assert main(["flatten", str(obj), "--out", str(out), "--landmarks", "20"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["summary"]["n_vertices"] == 180
    assert m["summary"]["stress1_pairs"] < 0.01
    assert (out / "mesh.ply").exists()


def test_flatten_errors_exit_1_and_leave_no_output(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["flatten", str(tmp_path / "missing"), "--out", str(out)]) == 1
    assert "scan folder not found" in capsys.readouterr().err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_texture_option_is_for_meshes(tmp_path, capsys):
    scan = synthetic.write_scan_folder(synthetic.cylinder(20), tmp_path / "cyl")
    assert main(["flatten", str(scan), "--out", str(tmp_path / "o"), "--texture", "x.png"]) == 2
    assert "--texture and --units are for mesh files" in capsys.readouterr().err
