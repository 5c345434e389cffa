"""flatten_scan: one entry for both inputs, typed sources, the stages timed, failures naming the stage."""

from __future__ import annotations

import json
import os

import pytest

from flatscan import synthetic
from flatscan.config.settings import settings_from
from flatscan.errors import ScanError
from flatscan.run import STAGES, MeshSource, RangeSource, flatten_scan, process_source
from flatscan.sources.mesh.meshfile import write_ply
from tests.test_run_range import SMALL, small_scan

FAST = settings_from({"landmarks": {"grid": [6, 6]}, "metrics": {"pair_samples": 500},
                      "outputs": ["metrics", "landmarks"]})


@pytest.fixture(scope="module")
def ply(tmp_path_factory):
    surf = synthetic.mesh_cylinder(h=0.01)
    V, F = surf.V, surf.F
    path = tmp_path_factory.mktemp("ply") / "cyl.ply"
    write_ply(path, V, F[:, [0, 2, 1]])  # the file's winding: the package's reversed
    return path


def test_a_range_folder_and_a_range_source_give_the_same_summary(tmp_path):
    scan = small_scan(tmp_path, N=30)
    stages = []
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    a = flatten_scan(scan, tmp_path / "a", FAST, progress=stages.append)
    b = flatten_scan(RangeSource(scan), tmp_path / "b", FAST)
    assert tuple(stages) == STAGES
    assert a["input"] == "range" and a["geodesic_step"] == 1
    drop = lambda d: {k: v for k, v in d.items() if k != "seconds"}  # noqa: E731
    assert drop(a) == drop(b)
    m = json.loads((tmp_path / "a" / "metrics.json").read_text())
    assert {"depth_jump_triangles", "filters"} <= set(m["cleaning"]) and m["grid"]["capture"]["grid"] == [30, 30]
    assert m["grid"]["capture"]["invalid_counts"] == {"non_finite": 0, "zero": 0}  # the sidecar's default rules
    assert m["grid"]["capture"]["resolved_paths"] == {"range": os.path.realpath(scan / "range.exr"),
                                                      "texture": os.path.realpath(scan / "texture.png")}
    assert m["stress1"]["landmark_pairs_best_scale"] <= m["stress1"]["landmark_pairs"]
    assert {"read", "mesh", "coarse_mesh", "geodesic_setup", "geodesic", "mds", "interpolate", "metrics",
            "texture", "outputs", "total"} <= set(m["seconds"])


class Recorder(list):
    """A progress object with the stage calls and the geodesic stage's source counts."""

    def __call__(self, name):
        self.append(name)

    def advance(self, n, total):
        self.append((self[-1], n, total))


def test_the_geodesic_stage_counts_its_landmarks_through_progress_advance(tmp_path):
    scan = small_scan(tmp_path, N=30)
    rec = Recorder()
    (tmp_path / "a").mkdir()
    summary = flatten_scan(scan, tmp_path / "a", FAST, progress=rec)
    counts = [c for c in rec if isinstance(c, tuple)]
    assert [c for c in rec if isinstance(c, str)] == list(STAGES)
    assert counts == [("geodesic", 36, 36)] and summary["n_landmarks"] == 36  # 6 x 6: one chunk


def test_a_mesh_file_by_path_or_by_source(ply, tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    a = flatten_scan(ply, tmp_path / "a", FAST)  # a path: default mesh options, 36 landmarks from the grid
    b = process_source(MeshSource(ply, "cyl", {"landmarks": 40}), tmp_path / "b", FAST)
    assert a["input"] == b["input"] == "mesh" and a["scan"] == "cyl.ply" and b["scan"] == "cyl"
    assert b["n_landmarks"] == 40 and "geodesic_step" not in b
    assert a["stress1_landmarks"] < 0.01 and b["stress1_pairs"] < 0.01  # a cylinder unrolls
    lm = json.loads((tmp_path / "b" / "landmarks.json").read_text())
    assert len(lm["landmarks"]) == 40


def test_failures_name_the_scan_and_the_stage(tmp_path, ply):
    with pytest.raises(ScanError, match=r"^nowhere: read: ") as e:
        flatten_scan(tmp_path / "nowhere", tmp_path, FAST)
    assert e.value.stage == "read"
    with pytest.raises(ScanError) as e:
        flatten_scan(MeshSource(ply, "cyl", {"landmarks": 2}), tmp_path, FAST)
    assert e.value.stage == "read" and e.value.scan == "cyl" and "landmarks" in str(e.value)
    with pytest.raises(ScanError) as e:
        flatten_scan(42, tmp_path, SMALL)
    assert e.value.stage == "read" and "source: expected a RangeSource, MeshSource, Sidecar or path, got int" in str(e.value)
