"""Several views of one object, with their poses (a Stanford .conf) or registered: one surface, one texture."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from flatscan import synthetic
from flatscan.config.settings import Settings
from flatscan.sequence.poses import PosesError, frame_poses, read_conf
from flatscan.sequence.register import Rigid3
from flatscan.sequence.rewrite import read_rgba
from flatscan.sequence.run import SequenceError, flatten_sequence
from flatscan.synthetic.sequences import _rotation, _skin_texture

YAW = (-35, 0, 35)
POSES = [(0, a, 0, 0.0, 0.0, 0.0) for a in YAW]
SETTINGS = dataclasses.replace(Settings(), outputs=("flat_texture", "st_map", "metrics"))
Z0 = 0.6


def _conf_line(name: str, pose) -> str:
    """The view -> head-frame pose of a synthetic view: Q = R^T (x - T)."""
    R, T = _rotation(*pose[:3]), np.array([pose[3], pose[4], Z0 + pose[5]])
    q = Rotation.from_matrix(R.T).as_quat()  # (i, j, k, r)
    t = -R.T @ T
    return f"bmesh {name} {' '.join(f'{x:.9g}' for x in (*t, *q))}\n"


@pytest.fixture(scope="module")
def views(tmp_path_factory):
    root = tmp_path_factory.mktemp("views")
    frames = synthetic.face_sequence(POSES, rows=130, cols=117, head=True)
    folders = synthetic.write_sequence_folder(frames, root / "in")
    conf = root / "in" / "head.conf"
    conf.write_text("camera 0 0 0 0 0 0 1\n" + "".join(_conf_line(f.name, p) for f, p in zip(folders, POSES)))
    return folders, conf, root


@pytest.fixture(scope="module")
def with_poses(views):
    folders, conf, root = views
    return flatten_sequence(folders, root / "posed", SETTINGS, reference=1, poses=conf), root / "posed"


def test_read_conf_and_frame_poses(views, tmp_path):
    folders, conf, _ = views
    poses = read_conf(conf)
    assert sorted(poses) == [f.name for f in folders]
    rel = frame_poses(poses, folders, [f.name for f in folders], 1)
    # frame 2 (turned +35 degrees) into the frontal reference: a turn of 35 degrees about the vertical
    assert rel[2].angle_deg == pytest.approx(35.0, abs=1e-6) and abs(rel[2].axis[1]) == pytest.approx(1.0)
    bad = tmp_path / "bad.conf"
    bad.write_text("bmesh a.ply 0 0 0 0 0 0\n")
    with pytest.raises(PosesError, match=r"bad.conf:1: expected 'bmesh FILE tx ty tz qi qj qk qr', got 7 fields"):
        read_conf(bad)
    bad.write_text("camera 0 0 0 0 0 0 1\n")
    with pytest.raises(PosesError, match="bad.conf: no 'bmesh FILE"):
        read_conf(bad)
    with pytest.raises(PosesError, match="no pose for frame.s. frame_002"):
        frame_poses({k: v for k, v in poses.items() if k != "frame_002"}, folders, [f.name for f in folders], 1)


def test_a_missing_pose_stops_the_sequence_before_anything_runs(views, tmp_path):
    folders, conf, _ = views
    part = tmp_path / "part.conf"
    part.write_text("".join(ln for ln in conf.read_text().splitlines(True) if "frame_002" not in ln))
    with pytest.raises(SequenceError, match="no pose for frame.s. frame_002"):
        flatten_sequence(folders, tmp_path / "out", SETTINGS, reference=1, poses=part)
    assert not (tmp_path / "out" / "frame_000").exists()


def _check_one_surface(out, truth_pose):
    """surface.obj's vertices, looked up in mean.png at their vt, show the colour painted on the head there."""
    seq = out / "sequence"
    lines = (seq / "surface.obj").read_text().splitlines()
    V = np.array([ln.split()[1:4] for ln in lines if ln.startswith("v ")], float)
    VT = np.array([ln.split()[1:3] for ln in lines if ln.startswith("vt ")], float)
    assert "map_Kd mean.png" in (seq / "surface.mtl").read_text()
    mean = read_rgba(seq / "mean.png")
    h, w = mean.shape[:2]
    c = np.clip(np.round(VT[:, 0] * w - 0.5).astype(int), 0, w - 1)
    r = np.clip(np.round((1 - VT[:, 1]) * h - 0.5).astype(int), 0, h - 1)
    got = mean[r, c]
    R, T = _rotation(*truth_pose[:3]), np.array([0.0, 0.0, Z0])
    Q = (V - T) @ R  # R^T (x - T): head coordinates
    want = _skin_texture(Q[:, 0], Q[:, 1], fine=0.35) * 255
    ok = got[:, 3] > 0
    err = np.median(np.abs(got[ok, :3] - want[ok]))
    return V, ok.mean(), err


def test_views_with_poses_make_one_textured_surface(with_poses, views):
    result, out = with_poses
    rows = result["rows"]
    assert [r["status"] for r in rows] == ["ok", "reference", "ok"]
    assert all(r["coarse"] == "given" for r in rows if r["status"] == "ok")
    assert min(r["ecc_after"] for r in rows) > 0.9
    V, covered, err = _check_one_surface(out, POSES[1])
    import json

    ref_vertices = json.loads((out / "frame_001" / "metrics.json").read_text())["surface"]["vertices"]
    print(f"\nsurface.obj: {len(V)} vertices (the reference alone: {ref_vertices}); {covered:.3f} of them "
          f"textured, median colour error {err:.1f} / 255")
    assert len(V) > 1.25 * ref_vertices  # the sides only the turned views see
    assert covered > 0.9 and err < 12  # (the uncovered: texels at the rim of mean.png's coverage)


def test_views_without_poses_are_registered_alike(views, with_poses):
    folders, _, root = views
    result = flatten_sequence(folders, root / "free", SETTINGS, reference=1)
    posed = {r["frame"]: r for r in with_poses[0]["rows"]}
    for r in result["rows"]:
        if r["status"] == "reference":
            continue
        assert r["status"] == "ok" and r["coarse"] in ("features", "centroids")
        p = posed[r["frame"]]
        a, b = (Rigid3.from_rotvec(np.radians(x["rot_angle_deg"]) * np.array([x["rot_axis_x"], x["rot_axis_y"],
                                                                               x["rot_axis_z"]]),
                                   [x["tx_m"], x["ty_m"], x["tz_m"]]) for x in (r, p))
        e = a.compose(b.inverse())
        assert e.angle_deg < 0.05 and np.linalg.norm(e.apply([[0, 0, 0.55]]) - [0, 0, 0.55]) < 1e-4
