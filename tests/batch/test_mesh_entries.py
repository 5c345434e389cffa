"""Mesh files (.obj, .ply) as scans of a batch: the general-mesh pipeline from YAML."""

from __future__ import annotations

import json

import numpy as np
import pytest

from flatscan.batch.config import BatchConfigError, load_batch_config
from flatscan.batch.runner import run_batch
from flatscan.sources.mesh.surface import MeshSource


def write_patch(path):
    """A cylinder patch (R 0.1 m, 115 degrees x 0.1 m) as an OBJ, faces front-facing."""
    th, y = np.meshgrid(np.linspace(-1, 1, 15), np.linspace(0, 0.1, 12))
    V = np.stack([0.1 * np.sin(th), y, 0.1 * np.cos(th)], -1).reshape(-1, 3)
    idx = np.arange(15 * 12).reshape(12, 15)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    F = np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)])
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(f"v {p[0]} {p[1]} {p[2]}\n" for p in V)
                    + "".join(f"f {i + 1} {j + 1} {k + 1}\n" for i, j, k in F))
    return path


def load(tmp_path, text):
    (tmp_path / "batch.yaml").write_text(text)
    return load_batch_config(tmp_path / "batch.yaml")


def test_mesh_entry_becomes_a_mesh_source(tmp_path):
    write_patch(tmp_path / "m" / "patch.obj")
    cfg = load(tmp_path, "scans:\n  - path: m/patch.obj\n    mesh_options: {units: mm}\n    landmarks: {count: 30}\n"
                         "    refine: smacof\nout: out\n")
    (job,) = cfg.scans
    assert isinstance(job.source, MeshSource) and job.name == "patch"
    assert job.settings.landmarks.count == 30 and job.source.options.units == 0.001
    assert job.settings.refine == "smacof"


def test_mesh_entry_validation_messages(tmp_path):
    write_patch(tmp_path / "m" / "patch.obj")
    (tmp_path / "scan").mkdir()
    (tmp_path / "scan" / "scan.yaml").write_text("range: r.exr\ncamera: {pixel_pitch: [0.001, 0.001]}\n")
    with pytest.raises(BatchConfigError) as info:
        load(tmp_path, "scans:\n  - path: m/patch.obj\n    mesh_options: {textur: x}\n    camera: {fx: 1}\n"
                       "  - path: scan\n    mesh_options: {units: mm}\nout: out\n")
    text = str(info.value).replace(str(tmp_path) + "/", "")
    assert "batch.yaml:3: scans[0].mesh_options.textur: unknown key (did you mean `texture`?)" in text
    assert ("batch.yaml:4: scans[0].camera: `camera` is a range-capture key; a mesh file takes its options "
            "under `mesh_options:`") in text
    assert "batch.yaml:6: scans[1].mesh_options: mesh options need `path:` to name a mesh file (.obj, .ply, .off, .stl), not scan" in text


def test_three_problem_mesh_options_give_three_lines(tmp_path):
    """Mesh options are parsed like the settings: one line per problem, with its key path and line."""
    write_patch(tmp_path / "m" / "patch.obj")
    write_patch(tmp_path / "m" / "other.obj")
    with pytest.raises(BatchConfigError) as info:
        load(tmp_path, "out: out\nscans:\n  - m/patch.obj\n  - path: m/other.obj\n    name: again\n"
                       "    mesh_options:\n      units: furlong\n      landmarks: 2\n      orientaton: uv\n    landmarks: {count: 2}\n")
    lines = str(info.value).replace(str(tmp_path) + "/", "").splitlines()
    assert lines == [
        "batch.yaml:7: scans[1].mesh_options.units: expected one of m, cm, mm, um, in, ft or a positive number "
        "of metres, got 'furlong'",
        "batch.yaml:8: scans[1].mesh_options.landmarks: the farthest-point landmark count is a setting now: give "
        "`landmarks: {count: N}` beside `mesh_options:` (or in `defaults:`)",
        "batch.yaml:9: scans[1].mesh_options.orientaton: unknown key (did you mean `orientation`?)",
        "batch.yaml:10: scans[1].landmarks.count: expected an integer >= 3, got 2",
    ]


@pytest.mark.parametrize("options, line", [
    ("{cut_plane: [0, 0, 0, 1]}", "scans[0].mesh_options.cut_plane: the normal (nx, ny, nz) is zero (0, 0, 0, 1); "
                                  "it points to the side that is kept"),
    ("{cut_plane: {normal: [0, 1], offset: 0}}", "scans[0].mesh_options.cut_plane: expected {normal: [nx, ny, nz], "
                                                 "offset: d} or [nx, ny, nz, d], got a mapping"),
    ("{units: -1}", "scans[0].mesh_options.units: expected one of m, cm, mm, um, in, ft or a positive number of "
                    "metres, got -1"),
    ("{nonmanifold: keep}", "scans[0].mesh_options.nonmanifold: expected one of `error`, `remove`, got 'keep'"),
    ("{start_vertex: -1}", "scans[0].mesh_options.start_vertex: expected an integer >= 0, got -1"),
    ("{texture: 3}", "scans[0].mesh_options.texture: expected a non-empty string, got 3"),
    ("[1]", "scans[0].mesh_options: expected a mapping, got a list"),
])
def test_mesh_option_messages(tmp_path, options, line):
    write_patch(tmp_path / "m" / "patch.obj")
    with pytest.raises(BatchConfigError) as info:
        load(tmp_path, f"out: out\nscans:\n  - path: m/patch.obj\n    mesh_options: {options}\n")
    assert str(info.value).replace(str(tmp_path) + "/", "") == f"batch.yaml:4: {line}"


def test_mesh_options_resolve_and_read_back(tmp_path):
    write_patch(tmp_path / "m" / "patch.obj")
    cfg = load(tmp_path, "out: out\nscans:\n  - path: m/patch.obj\n    mesh_options:\n      texture: t.png\n"
                         "      cut_plane: {normal: [0, 0, 1], offset: 0.5}\n      start_vertex: 4\n"
                         "      units: 0.5\n")
    o = cfg.scans[0].source.options
    assert o.texture == tmp_path / "m" / "t.png"  # relative to the mesh file's folder
    assert (o.cut_plane, o.start_vertex, o.units) == (((0.0, 0.0, 1.0), 0.5), 4, 0.5)
    from flatscan.config.mesh_options import mesh_options_to_dict, parse_mesh_options

    assert parse_mesh_options(mesh_options_to_dict(o)) == o


def test_batch_runs_a_mesh_file_and_resumes(tmp_path):
    write_patch(tmp_path / "m" / "patch.obj")
    cfg = load(tmp_path, "scans:\n  - path: m/patch.obj\n    landmarks: {count: 30}\n"
                         "out: out\nexecutor: serial\ndefaults:\n  metrics: {pair_samples: 500}\n")
    res = run_batch(cfg, progress=False, log_to_stderr=False)
    assert res.exit_code == 0 and [r["status"] for r in res.rows] == ["ok"]
    out = tmp_path / "out" / "patch"
    m = json.loads((out / "metrics.json").read_text())
    assert m["summary"]["n_vertices"] == 180 and m["summary"]["stress1_pairs"] < 0.01
    assert (out / "mesh.ply").is_file() and (out / "run.json").is_file()
    again = run_batch(cfg, progress=False, log_to_stderr=False)
    assert [r["status"] for r in again.rows] == ["skipped"]
