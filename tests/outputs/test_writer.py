"""Tests of the output catalog and the one writer: names, needs, implied outputs, the chessboard MTL."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from flatscan.core.settings import OUTPUTS, Settings
from flatscan.outputs.catalog import CATALOG, FIGURES, MATERIAL, files_for, selected
from flatscan.outputs.data import OutputData, fig5_pairs, grid_landmarks_document
from flatscan.outputs import MetricsSchemaError
from flatscan.outputs.writer import read_metrics, write_metrics, write_outputs
from tests.outputs.test_metrics import example
from flatscan.sources.mesh.meshfile import read_mesh


def data(**over) -> OutputData:
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float) * 0.01
    F = np.array([[0, 1, 2], [0, 2, 3]])
    img = np.zeros((6, 8, 4), np.uint8)
    img[..., 3] = 255
    board = img.copy()
    board[::2, ::2, :3] = 255
    D = np.array([[0, 1, 1.4], [1, 0, 1], [1.4, 1, 0]]) * 0.01
    X = np.array([[0, 0], [1, 0], [1, 1]]) * 0.01
    delta, d = fig5_pairs(D, X)
    kw = dict(V=V, F=F, VT=V[:, :2] * 100, flat_rgba=img, board_rgba=board,
              landmarks=grid_landmarks_document((2, 2), np.array([[0, 0], [0, 1], [1, 1]]), np.array([0, 1, 2]),
                                                np.array([[0, 0], [0, 1], [1, 1]]), X,
                                                np.array([[0, 1], [-1, 2]])),
              fig5_geodesic=delta, fig5_flat=d, distortion_map=np.full((6, 8), 0.1), distortion_label="x")
    kw.update(over)
    return OutputData(**kw)


def test_the_catalog_names_every_output_once_in_the_settings_order():
    assert tuple(e.name for e in CATALOG) == OUTPUTS
    files = [f for e in CATALOG for f in e.files]
    assert len(files) == len(set(files))
    assert [f for f, _ in FIGURES] == ["flat_texture.png", "chessboard_overlay.png", "geodesic_vs_flat.png",
                                       "distortion.png", "atlas_seams.png"]
    assert [e.name for e in selected(["mesh"])] == ["flat_texture", "flat_chessboard", "mesh"]
    assert files_for(["landmarks", "st_map"]) == ("st_map.exr", "landmarks.json")
    with pytest.raises(ValueError, match="^outputs: unknown output 'meshes'; expected one of flat_texture, "):
        selected(["meshes"])


def test_writer_writes_what_is_asked_and_skips_what_is_missing(tmp_path):
    written = write_outputs(tmp_path, data(), Settings())
    # no overlay and no st map in this data: those two outputs are skipped; no PLY without properties
    assert written == ["flat_texture.png", "flat_chessboard.png", "mesh.obj", "mesh.mtl", "mesh_chessboard.mtl",
                       "landmarks.json", "geodesic_vs_flat.png", "distortion.png"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(written)
    lm = json.loads((tmp_path / "landmarks.json").read_text())
    assert lm["missing_nodes"] == [[1, 0]] and lm["landmarks"][2]["st"] == [0.01, 0.01]
    only = tmp_path / "only"
    only.mkdir()
    st = np.zeros((5, 5, 2))
    settings = dataclasses.replace(Settings(), outputs=("st_map", "chessboard_overlay", "metrics"))
    assert write_outputs(only, data(st_map=st, overlay=np.zeros((5, 5, 3))), settings) == [
        "chessboard_overlay.png", "st_map.exr"]
    m = example("range")
    assert write_metrics(only, m, settings) == ["metrics.json"]
    assert read_metrics(only) == m
    assert write_metrics(tmp_path / "none", m, dataclasses.replace(settings, outputs=("st_map",))) == []


def test_metrics_are_written_only_through_the_schema(tmp_path):
    with pytest.raises(TypeError, match="^metrics: expected a Metrics, got dict$"):
        write_metrics(tmp_path, {"schema_version": 3}, Settings())
    assert not (tmp_path / "metrics.json").exists()
    (tmp_path / "metrics.json").write_text(json.dumps({**example("mesh").to_dict(), "extra": 1}))
    with pytest.raises(MetricsSchemaError, match=r"metrics.json: metrics.json: unknown key 'extra'"):
        read_metrics(tmp_path)


def test_the_chessboard_mesh_is_a_second_material_library_over_one_obj(tmp_path):
    write_outputs(tmp_path, data(ply_properties={"s": np.zeros(4)}, ply_comment="c"),
                  dataclasses.replace(Settings(), outputs=("mesh",)))
    assert not (tmp_path / "mesh_chessboard.obj").exists() and (tmp_path / "mesh.ply").is_file()
    a, b = (tmp_path / "mesh.mtl").read_text(), (tmp_path / "mesh_chessboard.mtl").read_text()
    assert a.splitlines()[0] == b.splitlines()[0] == f"newmtl {MATERIAL}"
    assert a.replace("flat_texture.png", "flat_chessboard.png") == b
    assert read_mesh(tmp_path / "mesh.obj").texture_path == tmp_path / "flat_texture.png"
    # The same OBJ naming the other library shows the chessboard, with nothing else changed.
    text = (tmp_path / "mesh.obj").read_text()
    assert text.count("mtllib mesh.mtl\n") == 1
    (tmp_path / "swapped.obj").write_text(text.replace("mtllib mesh.mtl\n", "mtllib mesh_chessboard.mtl\n"))
    res = read_mesh(tmp_path / "swapped.obj")
    assert res.texture_path == tmp_path / "flat_chessboard.png" and res.n_triangles == 2


def test_output_data_validation():
    with pytest.raises(ValueError, match=r"^VT: expected shape \(4, 2\), got \(3, 2\)$"):
        data(VT=np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"^F: vertex indices outside \[0, 4\)$"):
        data(F=np.array([[0, 1, 4]]))
    with pytest.raises(ValueError, match=r"^board_rgba: expected an \(h, w, 4\) uint8 image, got shape \(6, 8, 4\) "
                                         r"dtype float64$"):
        data(board_rgba=np.zeros((6, 8, 4)))
    with pytest.raises(ValueError, match=r"^fig5_flat: expected shape \(3,\), got \(2,\)$"):
        data(fig5_flat=np.zeros(2))
    with pytest.raises(TypeError, match="^landmarks: expected a mapping"):
        data(landmarks=[1])
    with pytest.raises(ValueError, match=r"^ply_properties\['s'\]: expected shape \(4,\), got \(3,\)$"):
        data(ply_properties={"s": np.zeros(3)})
    with pytest.raises(TypeError, match="^data: expected an OutputData, got dict$"):
        write_outputs(".", {}, Settings())
    with pytest.raises(ValueError, match=r"^distortion_map: expected shape \(H, W\), got \(6,\)$"):
        data(distortion_map=np.zeros(6))
    with pytest.raises(ValueError, match=r"^V: expected shape \(n, 3\), got \(4, 2\)$"):
        data(V=np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"^fig5_geodesic: expected shape \(p,\), got \(3, 1\)$"):
        data(fig5_geodesic=np.zeros((3, 1)))


def test_the_obj_written_beside_the_figures_is_the_one_written_alone(tmp_path, monkeypatch):
    import flatscan.outputs.writer as writer

    assert [e.name for e in CATALOG if e.beside] == ["mesh"]
    (tmp_path / "beside").mkdir()
    write_outputs(tmp_path / "beside", data(), Settings())
    alone = tmp_path / "alone"
    alone.mkdir()
    write_outputs(alone, data(), dataclasses.replace(Settings(), outputs=("mesh",)))
    for name in ("mesh.obj", "mesh.mtl", "mesh_chessboard.mtl"):
        assert (tmp_path / "beside" / name).read_bytes() == (alone / name).read_bytes()

    # An error of the thread's writer reaches the caller; an error of a figure waits for the thread,
    # so nothing is still being written when it propagates.
    def broken(out, d):
        raise OSError(28, "No space left on device")

    rows = [dataclasses.replace(e, writer=broken) if e.name == "mesh" else e for e in CATALOG]
    monkeypatch.setattr(writer, "selected", lambda names: tuple(rows))
    with pytest.raises(OSError, match="No space left on device"):
        write_outputs(tmp_path / "beside", data(), Settings())

    done = []

    def slow_mesh(out, d):
        import time

        time.sleep(0.2)
        done.append("mesh")
        return []

    def failing_figure(out, d):
        raise ValueError("figure failed")

    rows = [dataclasses.replace(e, writer=slow_mesh) if e.name == "mesh" else
            dataclasses.replace(e, writer=failing_figure) if e.name == "distortion" else e for e in CATALOG]
    with pytest.raises(ValueError, match="figure failed"):
        write_outputs(tmp_path / "beside", data(), Settings())
    assert done == ["mesh"]
