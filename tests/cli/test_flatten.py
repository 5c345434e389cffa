"""``flatscan flatten``: scan folders and mesh files, flags, errors and exit codes, and what --out may be."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from flatscan import synthetic
from flatscan.cli import main
from tests.cli.conftest import assert_kept, tree


def _write_obj(path, V, F):
    path.write_text("".join(f"v {p[0]} {p[1]} {p[2]}\n" for p in V) + "".join(f"f {i + 1} {j + 1} {k + 1}\n" for i, j, k in F))
    return path


def _patch_obj(path):
    # a cylinder patch as an OBJ: flattened through the general-mesh path
    th, y = np.meshgrid(np.linspace(-1, 1, 15), np.linspace(0, 0.1, 12))
    V = np.stack([0.1 * np.sin(th), y, 0.1 * np.cos(th)], -1).reshape(-1, 3)
    idx = np.arange(15 * 12).reshape(12, 15)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    return _write_obj(path, V, np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)]))


def _sphere_obj(path, n=200):
    """A closed unit sphere (convex hull of a Fibonacci point set), faces wound outwards."""
    from scipy.spatial import ConvexHull

    i = np.arange(n) + 0.5
    phi, theta = np.arccos(1 - 2 * i / n), np.pi * (1 + 5 ** 0.5) * i
    V = np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], 1)
    F = ConvexHull(V).simplices
    normal = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    inward = (normal * V[F].mean(1)).sum(1) < 0
    F[inward] = F[inward][:, ::-1]
    return _write_obj(path, V, F)


def test_flatten_scan_folder(tmp_path, capsys):
    scan = synthetic.write_scan_folder(synthetic.cylinder(40), tmp_path / "cyl")
    out = tmp_path / "out"
    assert main(["flatten", str(scan), "--out", str(out), "--landmarks", "6"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["landmarks"]["count"] == 36 and m["stress1"]["landmark_pairs"] < 1e-3
    assert "stress1_pairs" in capsys.readouterr().out
    run = json.loads((out / "run.json").read_text())
    assert run["kind"] == "scan" and run["command"] == "flatten" and run["input"] == str(scan.resolve())
    listed = {o["path"] for o in run["outputs"]}
    assert listed == {p.name for p in out.iterdir()} - {"run.json"}


def test_flatten_mesh_file(tmp_path):
    obj = _patch_obj(tmp_path / "patch.obj")
    out = tmp_path / "out"
    assert main(["flatten", str(obj), "--out", str(out), "--landmarks", "20"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["summary"]["n_vertices"] == 180
    assert m["summary"]["stress1_pairs"] < 0.01
    assert (out / "mesh.ply").exists() and json.loads((out / "run.json").read_text())["kind"] == "scan"


def test_flatten_errors_exit_1_and_leave_no_output(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["flatten", str(tmp_path / "missing"), "--out", str(out)]) == 1
    assert "scan folder not found" in capsys.readouterr().err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_texture_option_is_for_meshes(tmp_path, capsys):
    scan = synthetic.write_scan_folder(synthetic.cylinder(20), tmp_path / "cyl")
    assert main(["flatten", str(scan), "--out", str(tmp_path / "o"), "--texture", "x.png"]) == 2
    assert "--texture and --units are for mesh files" in capsys.readouterr().err
    assert main(["flatten", str(scan), "--out", str(tmp_path / "o"), "--cut-plane", "0", "0", "1", "0"]) == 2
    assert "--texture, --units and --cut-plane are for mesh files" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("value, mesh, message", [
    ("0", False, "--landmarks: expected an integer from 2 to 200 (an N x N landmark sub-grid), got 0"),
    ("1", False, "--landmarks: expected an integer from 2 to 200 (an N x N landmark sub-grid), got 1"),
    ("0", True, "--landmarks: expected an integer >= 3 (farthest-point landmarks of a mesh file), got 0"),
])
def test_landmarks_zero_is_refused_naming_the_flag(cyl, tmp_path, capsys, value, mesh, message):
    src = _patch_obj(tmp_path / "patch.obj") if mesh else cyl
    before = tree(tmp_path)
    assert main(["flatten", str(src), "--out", str(tmp_path / "o"), "--landmarks", value]) == 2
    assert message in capsys.readouterr().err
    assert tree(tmp_path) == before


def test_closed_mesh_gets_an_atlas_or_without_atlases_a_hint_naming_the_flag(tmp_path, capsys):
    obj = _sphere_obj(tmp_path / "ball.obj")
    (tmp_path / "never.yaml").write_text("atlas: {mode: never}\n")
    assert main(["flatten", str(obj), "--out", str(tmp_path / "o"), "--landmarks", "20",
                 "--config", str(tmp_path / "never.yaml")]) == 1
    err = capsys.readouterr().err
    assert "the mesh is a closed surface" in err and "--cut-plane NX NY NZ D" in err and "cut_plane=" not in err
    assert not (tmp_path / "o").exists()
    assert main(["flatten", str(obj), "--out", str(tmp_path / "a")]) == 0
    m = json.loads((tmp_path / "a" / "metrics.json").read_text())
    assert m["quality"]["verdict"] == "atlas" and m["atlas"]["flips"] == 0 and m["atlas"]["overlap_texels"] == 0
    assert main(["flatten", str(obj), "--out", str(tmp_path / "o"), "--landmarks", "20",
                 "--cut-plane", "0", "0", "1", "0"]) == 0
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert 80 <= m["summary"]["n_vertices"] <= 120  # the upper hemisphere of 200 points


# --- item 1: --out never loses data ---------------------------------------------------------------------

def _refused(tmp_path, capsys, argv, *messages):
    before = tree(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    for m in messages:
        assert m in err, err
    assert "Traceback" not in err
    assert tree(tmp_path) == before  # nothing changed, nothing added
    return err


def test_out_an_existing_file_is_refused(cyl, tmp_path, capsys):
    (tmp_path / "X").write_text("my thesis\n")
    _refused(tmp_path, capsys, ["flatten", str(cyl), "--out", str(tmp_path / "X")],
             "flatscan flatten: error: --out", "X: is an existing file", "nothing was written")


def test_out_a_populated_folder_not_written_by_flatscan_is_refused(cyl, tmp_path, capsys):
    (tmp_path / "X").mkdir()
    (tmp_path / "X" / "a.txt").write_text("a")
    (tmp_path / "X" / "sub").mkdir()
    _refused(tmp_path, capsys, ["flatten", str(cyl), "--out", str(tmp_path / "X")],
             "is a folder that flatscan did not write (no flatscan run.json), holding 2 entries (a.txt, sub/)")


def test_out_a_folder_with_someone_elses_run_json_is_refused(cyl, tmp_path, capsys):
    (tmp_path / "X").mkdir()
    (tmp_path / "X" / "run.json").write_text('{"tool": "other"}')
    _refused(tmp_path, capsys, ["flatten", str(cyl), "--out", str(tmp_path / "X")], "flatscan did not write")


@pytest.mark.parametrize("where, message", [
    ("cyl", "is the input"), ("cyl/out", "lies inside the input"), (".", "holds the input"),
    ("cyl/range.exr", "is the input"), ("cyl/scan.yaml", "is the input")])
def test_out_equal_inside_or_above_the_input_is_refused(cyl, tmp_path, capsys, where, message):
    _refused(tmp_path, capsys, ["flatten", str(cyl), "--out", str(tmp_path / where)], message)


def test_out_the_mesh_file_or_its_texture_is_refused(tmp_path, capsys):
    obj = _patch_obj(tmp_path / "patch.obj")
    synthetic.write_scan_folder(synthetic.cylinder(12), tmp_path / "t")
    _refused(tmp_path, capsys, ["flatten", str(obj), "--out", str(obj)], "is the input")
    tex = tmp_path / "t" / "texture.png"
    _refused(tmp_path, capsys, ["flatten", str(obj), "--out", str(tex), "--texture", str(tex)], "is the input")


def test_out_dot_names_the_current_folder(cyl, tmp_path, capsys, monkeypatch):
    here = tmp_path / "empty"
    here.mkdir()
    monkeypatch.chdir(here)
    err = _refused(tmp_path, capsys, ["flatten", str(cyl), "--out", "."],
                   f"--out . ({here}): is the current folder, which flatscan cannot replace")
    assert "empty name" not in err


def test_a_flatscan_output_is_replaced_atomically_but_not_with_a_users_files(cyl, tmp_path, fast_cfg, capsys):
    out = tmp_path / "out"
    argv = ["flatten", str(cyl), "--out", str(out), "--landmarks", "4", "--config", str(fast_cfg)]
    assert main(argv) == 0
    first = json.loads((out / "run.json").read_text())
    assert main(argv + ["--landmarks", "5"]) == 0  # flatscan's own folder: replaced
    assert json.loads((out / "metrics.json").read_text())["landmarks"]["count"] == 25
    assert json.loads((out / "run.json").read_text())["seconds"] != first["seconds"]
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".tmp-")] == []
    (out / "my_notes.txt").write_text("keep me")
    _refused(tmp_path, capsys, argv, "is a flatscan output, but holds 1 file flatscan did not write (my_notes.txt)")


def test_a_full_disk_is_said_plainly_and_the_old_result_stays(cyl, tmp_path, fast_cfg, capsys, monkeypatch):
    out = tmp_path / "out"
    argv = ["flatten", str(cyl), "--out", str(out), "--landmarks", "4", "--config", str(fast_cfg)]
    assert main(argv) == 0
    before = tree(tmp_path)
    import flatscan.outputs.files as files

    def full(path, data):
        raise OSError("4728 requested and 0 written")  # numpy's short write: no errno

    monkeypatch.setattr(files, "write_json", full)
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert f"the disk is full: no space left on the device holding {out}" in err and "MB free" in err
    assert_kept(before, tree(tmp_path))
    assert set(tree(tmp_path)) == set(before)  # the temporary folder is gone


def test_progress_off_a_terminal_is_one_line_per_stage_with_seconds(cyl, tmp_path, fast_cfg, capsys):
    assert main(["flatten", str(cyl), "--out", str(tmp_path / "o"), "--landmarks", "4",
                 "--config", str(fast_cfg)]) == 0
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("flatscan flatten: ")]
    stages = [ln.split(": ")[2].split()[0] for ln in lines]
    assert stages == ["read", "mesh", "geodesic", "metrics", "texture", "outputs"]
    assert all(ln.endswith(" s") and float(ln.split()[-2]) >= 0 for ln in lines)
    run = json.loads((tmp_path / "o" / "run.json").read_text())
    assert list(run["stages"]) == stages
    assert run["resolved_paths"] == {"range": os.path.realpath(cyl / "range.exr"),
                                     "texture": os.path.realpath(cyl / "texture.png")}


def test_a_range_file_outside_the_scan_folder_is_refused_with_the_command_lines_advice(cyl, tmp_path, capsys):
    (tmp_path / "elsewhere").mkdir()
    os.replace(cyl / "range.exr", tmp_path / "elsewhere" / "range.exr")
    sidecar = cyl / "scan.yaml"
    sidecar.write_text(sidecar.read_text().replace("range: range.exr", "range: ../elsewhere/range.exr"))
    before = tree(tmp_path)
    assert main(["flatten", str(cyl), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert "range: ../elsewhere/range.exr leaves the scan folder" in err
    assert ("copy the file into the scan folder, or run the scan from a batch config with "
            "`allow_outside_paths: true` (the command line has no such flag)") in err
    assert "set `allow_outside_paths: true` in the batch config" not in err and "Traceback" not in err
    assert tree(tmp_path) == before


@pytest.mark.parametrize("plane, message", [
    (["nan", "0", "1", "0"], "expected four finite numbers nx, ny, nz, d, got nan, 0, 1, 0"),
    (["0", "0", "0", "0"], "the normal (nx, ny, nz) is zero (0, 0, 0, 0); it points to the side that is kept"),
])
def test_a_cut_plane_that_is_no_plane_says_why(tmp_path, capsys, plane, message):
    """Issue 25 item 12: not 'expected ... [nx, ny, nz, d], got a list'."""
    obj = _patch_obj(tmp_path / "p.obj")
    assert main(["flatten", str(obj), "--out", str(tmp_path / "o"), "--cut-plane", *plane]) == 2
    assert capsys.readouterr().err.strip() == f"flatscan flatten: error: mesh_options.cut_plane: {message}"
    assert not (tmp_path / "o").exists()
