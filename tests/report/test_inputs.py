"""The report of a range capture and of a mesh file: each shows its counts and its own clean-up rows."""

from __future__ import annotations

import dataclasses
import json
import re

import numpy as np

from flatscan import synthetic
from flatscan.config.settings import settings_from
from flatscan.run import process_mesh_file
from flatscan.outputs.metrics import Metrics
from flatscan.run import process_scan
from flatscan.report.html import write_report
from flatscan.synthetic import face, write_scan_folder

SMALL = settings_from({"landmarks": {"grid": [8, 8]}, "metrics": {"pair_samples": 1000}})


def table_rows(html_text: str) -> dict[str, list[str]]:
    """Label -> values of the two-column rows of every metrics table."""
    rows: dict[str, list[str]] = {}
    for label, value in re.findall(r"<tr><td>([^<]*)</td><td>([^<]*)</td></tr>", html_text):
        rows.setdefault(label, []).append(value)
    return rows


RANGE_ONLY = ("cut triangles (depth jumps)",)
MESH_ONLY = ("triangles removed by the cut plane", "non-manifold edges", "input vertices (as stored in the file)")


def test_report_of_a_range_capture_shows_its_counts_and_cleanup(tmp_path):
    scan = write_scan_folder(face(40), tmp_path / "scan")
    with open(scan / "scan.yaml", "a") as f:
        f.write("cleanup: {min_island: 5}\n")
    out = tmp_path / "out"
    out.mkdir()
    process_scan(scan, out, SMALL)
    m = Metrics.from_dict(json.loads((out / "metrics.json").read_text()))
    assert m.input == "range" and m.mesh_file is None and m.grid is not None
    rows = table_rows(write_report(out).read_text())
    assert rows["vertices"] == [str(m.surface.vertices)] and m.surface.vertices == m.summary.n_vertices > 100
    assert rows["triangles"] == [str(m.surface.triangles)]
    assert rows["cut triangles (depth jumps)"] == [str(m.cleaning.depth_jump_triangles)]
    assert rows["clean-up min_island: min size"] == ["5"]
    assert "clean-up min_island: pixels removed" in rows
    assert rows["quality"] == [m.quality.verdict]
    for label in MESH_ONLY:
        assert label not in rows


def write_obj(path, V, F):
    path.write_text("".join("v %.9f %.9f %.9f\n" % tuple(p) for p in V)
                    + "".join("f %d %d %d\n" % tuple(f) for f in np.asarray(F) + 1))
    return path


def test_report_of_a_mesh_file_shows_its_counts_and_its_own_cleanup(tmp_path):
    surf = synthetic.mesh_plane()  # x in [0, 0.06], y in [0, 0.04], z = 0, package winding
    V, F = surf.V, surf.F
    F = F[:, [0, 2, 1]]  # the file's winding
    far = np.array([[1.0, 1.0, 0.0], [1.01, 1.0, 0.0], [1.0, 1.01, 0.0]])  # a second component
    V2 = np.vstack([V, far])
    F2 = np.vstack([F, [[len(V), len(V) + 1, len(V) + 2]]])
    path = write_obj(tmp_path / "patch.obj", V2, F2)
    out = tmp_path / "out"
    out.mkdir()
    # Keep x >= 0.01: the triangles with centroids left of it go.
    settings = dataclasses.replace(SMALL, landmarks=dataclasses.replace(SMALL.landmarks, count=30))
    summary = process_mesh_file(path, out, settings, mesh_options={"cut_plane": {"normal": [1, 0, 0], "offset": 0.01}})
    m = Metrics.from_dict(json.loads((out / "metrics.json").read_text()))
    assert m.input == "mesh" and m.grid is None and m.mesh_file.cut_plane == (1.0, 0.0, 0.0, 0.01)
    centroid_x = V[F].mean(axis=1)[:, 0]
    assert m.cleaning.cut_plane_triangles == int((centroid_x < 0.01).sum()) > 0
    assert m.cleaning.dropped_components == 1 and m.surface.dropped_component_sizes == (3,)
    rows = table_rows(write_report(out).read_text())
    assert rows["vertices"] == [str(summary["n_vertices"])] and rows["triangles"] == [str(summary["n_triangles"])]
    assert rows["input vertices (as stored in the file)"] == [str(len(V2))]
    assert rows["input triangles (as stored in the file)"] == [str(len(F2))]
    assert rows["triangles removed by the cut plane"] == [str(m.cleaning.cut_plane_triangles)]
    assert rows["non-manifold edges"] == ["0"] and rows["dropped components"] == ["1"]
    assert rows["quality"] == ["ok"] and "quality warning" not in rows
    for label in RANGE_ONLY:
        assert label not in rows
    # The summary row says which input it is.
    assert summary["input"] == "mesh" and summary["quality"] == "ok" and summary["quality_reasons"] == ""


def test_flagged_stretch_and_the_quality_warning_are_shown_as_such(tmp_path):
    from flatscan.outputs.files import write_json
    from tests.outputs.test_metrics import example

    m = example("mesh")  # stretch nulled: "not finite (3 collapsed triangles)"; quality: warning ("x")
    write_json(tmp_path / "metrics.json", m.to_dict())
    text = write_report(tmp_path).read_text()
    rows = table_rows(text)
    assert rows["Sander L2 stretch"] == rows["Sander L-inf stretch"] == ["not finite (3 collapsed triangles)"]
    assert rows["quality"] == ["warning"] and rows["quality warning"] == ["x"]
    assert rows["triangles removed by the cut plane"] == ["1"] and "cut triangles (depth jumps)" not in rows
    assert '<tr class="warning">' in text and "<td>flagged</td>" in text


def test_a_metrics_file_of_another_schema_is_a_failed_entry_with_the_reason(tmp_path):
    (tmp_path / "metrics.json").write_text(json.dumps({"summary": {"scan": "old"}, "mesh": {"vertices": 3}}))
    text = write_report(tmp_path).read_text()
    assert "metrics.json: no schema_version: written by a flatscan older than the metrics schema" in text
    assert "0 of 1 scan(s)" in text
