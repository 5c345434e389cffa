"""flatten_scan: one entry for both inputs, typed sources, the stages timed, failures naming the stage."""

from __future__ import annotations

import json
import os

import pytest

from flatscan import synthetic
from flatscan.config.settings import settings_from
from flatscan.errors import ScanError
from flatscan.run import STAGES, MeshSource, RangeSource, flatten_scan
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
    a = flatten_scan(ply, tmp_path / "a", FAST)  # a path: default mesh options, landmarks.count 625
    b = flatten_scan(MeshSource(ply, "cyl"), tmp_path / "b", settings_from({"landmarks": {"count": 40}}, base=FAST))
    assert a["n_landmarks"] == a["n_vertices"] < 625  # landmarks.count 625, at most every vertex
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
    assert e.value.stage == "read" and e.value.scan == "cyl"
    assert str(e.value.cause) == ("mesh_options.landmarks: the farthest-point landmark count is a setting now: "
                                  "give `landmarks: {count: N}` beside `mesh_options:` (or in `defaults:`)")
    with pytest.raises(ScanError) as e:
        flatten_scan(42, tmp_path, SMALL)
    assert e.value.stage == "read" and "source: expected a RangeSource, MeshSource, Sidecar or path, got int" in str(e.value)


@pytest.mark.parametrize("stage", ["metrics", "texture"])
def test_the_side_by_side_stages_each_report_their_own_failure(tmp_path, monkeypatch, stage):
    # metrics and texture run concurrently (texture on a thread): a failure in either names its own
    # stage, and the other one has finished before the error propagates (no thread left writing).
    import threading

    import flatscan.run as run

    done = []

    def fail(*args, **kwargs):
        raise RuntimeError(f"broken {stage}")

    def texture_then_note(*args, **kwargs):
        out = real_texture(*args, **kwargs)
        done.append(threading.current_thread().name)
        return out

    real_texture = run.texture_stage
    monkeypatch.setattr(run, "compute_threads", lambda: 2)  # side by side whatever NUMBA_NUM_THREADS says
    if stage == "metrics":
        monkeypatch.setattr(run, "_measure", fail)
        monkeypatch.setattr(run, "texture_stage", texture_then_note)
    else:
        monkeypatch.setattr(run, "texture_stage", fail)
    scan = small_scan(tmp_path, N=30)
    (tmp_path / "a").mkdir()
    with pytest.raises(ScanError, match=rf"^{scan.name}: {stage}: broken {stage}$") as e:
        flatten_scan(scan, tmp_path / "a", FAST)
    assert e.value.stage == stage
    if stage == "metrics":
        assert len(done) == 1 and done[0].startswith("flatscan-texture")
    assert not any(t.name.startswith("flatscan-texture") for t in threading.enumerate())


def test_the_side_by_side_stages_keep_their_own_seconds(tmp_path):
    scan = small_scan(tmp_path, N=30)
    (tmp_path / "a").mkdir()
    flatten_scan(scan, tmp_path / "a", FAST)
    s = json.loads((tmp_path / "a" / "metrics.json").read_text())["seconds"]
    assert s["metrics"] > 0 and s["texture"] > 0
    # they overlap, so each is below the total but their sum need not be below what is left of it
    others = sum(v for k, v in s.items() if k not in ("metrics", "texture", "total"))
    assert others + max(s["metrics"], s["texture"]) <= s["total"] * 1.01 + 1e-3


@pytest.mark.parametrize("cores", [1, 2])
def test_one_core_runs_texture_after_metrics_on_the_calling_thread(tmp_path, monkeypatch, cores):
    # a batch worker whose share is one core (NUMBA_NUM_THREADS=1) must not start a second busy thread
    import threading

    import flatscan.run as run

    where = []
    real_texture = run.texture_stage

    def noting(*args, **kwargs):
        where.append(threading.current_thread() is threading.main_thread())
        return real_texture(*args, **kwargs)

    monkeypatch.setattr(run, "compute_threads", lambda: cores)
    monkeypatch.setattr(run, "texture_stage", noting)
    scan = small_scan(tmp_path, N=30)
    (tmp_path / "a").mkdir()
    summary = flatten_scan(scan, tmp_path / "a", FAST)
    assert where == [cores == 1] and summary["foldovers"] == 0
