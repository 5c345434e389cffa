"""Bad or odd input: each a clear message or a documented result."""

from __future__ import annotations

import dataclasses
import textwrap

import numpy as np
import pytest

from flatscan import synthetic
from flatscan.cli import main
from flatscan.config.schema import ConfigError
from flatscan.config.settings import LandmarkSettings, Settings
from flatscan.outputs.files import read_marker
from flatscan.sequence.config import frames_in_folder, load_sequence_config
from flatscan.sequence.rewrite import read_rgba
from flatscan.sequence.run import SequenceError, flatten_sequence, resolve_reference

FAST = dataclasses.replace(Settings(), outputs=("flat_texture", "st_map", "metrics"), landmarks=LandmarkSettings(grid=(12, 12)))


def _frames(root, poses, rows=100, cols=90, **kw):
    return synthetic.write_sequence_folder(synthetic.face_sequence(poses, rows=rows, cols=cols, **kw), root)


def test_reference_outside_the_list():
    names = ["a", "b", "c"]
    assert resolve_reference(-1, names) == 2 and resolve_reference("b", names) == 1
    with pytest.raises(SequenceError, match=r"^reference: 3 is outside the 3 frame\(s\) \(0\.\.2\)$"):
        resolve_reference(3, names)
    with pytest.raises(SequenceError, match=r"^reference: 'z' is not one of the frames \(a, b, c\)$"):
        resolve_reference("z", names)
    with pytest.raises(SequenceError, match=r"^reference: expected a frame index or name, got 1\.5$"):
        resolve_reference(1.5, names)


def test_reference_outside_the_list_from_the_cli(tmp_path, capsys):
    _frames(tmp_path / "seq", [(0, 0, 0, 0, 0, 0), (0, 0, 5, 0, 0, 0)])
    assert main(["sequence", str(tmp_path / "seq"), "--out", str(tmp_path / "out"), "--reference", "7"]) == 2
    assert "flatscan sequence: error: reference: 7 is outside the 2 frame(s) (0..1)" in capsys.readouterr().err
    assert not (tmp_path / "out" / "frame_000").exists()  # checked before anything runs


def test_no_frames_and_repeated_names(tmp_path):
    with pytest.raises(SequenceError, match=r"^frames: expected at least one frame$"):
        flatten_sequence([], tmp_path / "out")
    a = _frames(tmp_path / "a", [(0, 0, 0, 0, 0, 0)])[0]
    b = _frames(tmp_path / "b", [(0, 0, 0, 0, 0, 0)])[0]
    with pytest.raises(SequenceError, match=r"^frames: names must be unique \(repeated: frame_000\)$"):
        flatten_sequence([a, b], tmp_path / "out")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match=r"empty: no scan sub-folders with a scan.yaml$"):
        frames_in_folder(tmp_path / "empty")
    with pytest.raises(ValueError, match=r"no scan sub-folders with a scan.yaml \(it is one scan: a sequence folder "
                                         r"holds one scan folder per frame\)"):
        frames_in_folder(a)


def test_a_frame_that_fails_to_flatten(tmp_path, capsys):
    folders = _frames(tmp_path / "seq", [(0, 0, 0, 0, 0, 0), (0, 0, 8, 0, 0, 0), (0, 0, -8, 0, 0, 0)])
    argv = ["sequence", str(tmp_path / "seq"), "--out", str(tmp_path / "out"), "--no-residual"]
    assert main(argv) == 0  # the first run, all frames ok: the rerun below replaces its results
    assert read_marker(tmp_path / "out")["kind"] == "sequence"
    assert read_marker(tmp_path / "out" / "frame_001")["kind"] == "scan"
    (folders[1] / "range.exr").write_bytes(b"not an exr")
    capsys.readouterr()
    rc = main(argv)
    out = capsys.readouterr().out
    assert rc == 1
    rows = (tmp_path / "out" / "sequence" / "alignment.csv").read_text().splitlines()
    assert rows[2].startswith("frame_001,failed,no,")
    assert "read: " in rows[2] and "range.exr" in rows[2]
    assert rows[1].startswith("frame_000,reference,yes,") and rows[3].startswith("frame_002,ok,yes,")
    assert not (tmp_path / "out" / "frame_001").exists()  # flatscan's stale result of the first run went
    assert "frame_001                failed" in out
    assert main(argv) == 1  # and once more: the root's marker lists what the rerun wrote


def test_only_what_flatscan_wrote_is_replaced(tmp_path, capsys):
    _frames(tmp_path / "seq", [(0, 0, 0, 0, 0, 0), (0, 0, 8, 0, 0, 0)])
    out = tmp_path / "out"
    argv = ["sequence", str(tmp_path / "seq"), "--out", str(out), "--no-residual"]
    assert main(argv) == 0
    page = (out / "report.html").read_text()
    assert "<h2>Sequence</h2>" in page and '<tr class="ok"><td>frame_001</td><td>ok</td><td>yes</td>' in page  # alignment table
    for src in ("sequence/contact_sheet.png", "sequence/mean.png", "sequence/median.png", "sequence/alignment.csv",
                "frame_000/flat_texture.png"):
        assert f'"{src}"' in page and (out / src).is_file()
    assert {o["path"] for o in read_marker(out / "frame_001")["outputs"]} >= {"st_map.exr", "flat_texture.png",
                                                                             "metrics.json"}
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}
    for extra in (out / "notes.txt", out / "frame_001" / "mine.txt", out / "sequence" / "mine.png"):
        extra.write_text("mine")
        capsys.readouterr()
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert "flatscan did not write" in err and extra.relative_to(out).as_posix() in err, err
        assert extra.read_text() == "mine"
        assert {p: p.stat().st_mtime_ns for p in before} == before  # nothing touched
        extra.unlink()
    assert main(argv) == 0


def test_refused_output_places(tmp_path, capsys):
    _frames(tmp_path / "seq", [(0, 0, 0, 0, 0, 0)])
    (tmp_path / "file").write_text("x")
    (tmp_path / "theirs").mkdir()
    (tmp_path / "theirs" / "a.txt").write_text("a")
    for out, msg in ((tmp_path / "file", "is an existing file"), (tmp_path / "theirs", "flatscan did not write"),
                     (tmp_path / "seq", "is the input"), (tmp_path / "seq" / "frame_000" / "o", "lies inside"),
                     (tmp_path, "holds the input")):
        assert main(["sequence", str(tmp_path / "seq"), "--out", str(out)]) == 2
        assert msg in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "seq", "theirs"]
    assert sorted(p.name for p in (tmp_path / "seq" / "frame_000").iterdir()) == ["range.exr", "scan.yaml",
                                                                                 "texture.png"]


def test_a_user_folder_named_like_a_frame_is_never_removed(tmp_path):
    from flatscan.sequence.run import _flatten

    bad = _frames(tmp_path / "seq", [(0, 0, 0, 0, 0, 0)])[0]
    (bad / "range.exr").write_bytes(b"")
    for content in ({"mine.txt": "mine"}, {"run.json": "{}", "mine.txt": "mine"}):
        user = tmp_path / "out" / "frame_000"
        user.mkdir(parents=True, exist_ok=True)
        for k, v in content.items():
            (user / k).write_text(v)
        summary, err = _flatten(bad, "frame_000", tmp_path / "out", FAST)
        assert summary is None and err
        assert all((user / k).read_text() == v for k, v in content.items())


def test_the_reference_failing_stops_the_run(tmp_path):
    folders = _frames(tmp_path / "seq", [(0, 0, 0, 0, 0, 0), (0, 0, 8, 0, 0, 0)])
    (folders[0] / "range.exr").write_bytes(b"")
    with pytest.raises(SequenceError, match=r"^reference frame 'frame_000' failed to flatten: read: "):
        flatten_sequence(folders, tmp_path / "out", FAST)


def test_frames_of_different_sizes_are_aligned_in_metres(tmp_path):
    # The same head, one frame from a 100 x 90 camera, one from 150 x 130 with a longer lens.
    a = synthetic.face_sequence([(0, 0, 0, 0, 0, 0)], rows=100, cols=90)
    b = synthetic.face_sequence([(0, 0, 12, 0.01, 0, 0)], rows=150, cols=130, focal=2.6 * 100 * 1.4)
    folders = synthetic.write_sequence_folder(a + b, tmp_path / "seq")
    res = flatten_sequence(folders, tmp_path / "out", FAST, residual=False)
    r0, r1 = res["rows"]
    assert (r0["grid"], r1["grid"]) == ("100x90", "150x130")
    assert r1["status"] == "ok" and r1["angle_deg"] == pytest.approx(-12.0, abs=1.0)


def test_a_single_frame_is_its_own_reference(tmp_path):
    folders = _frames(tmp_path / "seq", [(0, 0, 0, 0, 0, 0)])
    res = flatten_sequence(folders, tmp_path / "out", FAST)
    (row,) = res["rows"]
    assert row["status"] == "reference" and row["angle_deg"] == 0.0 and row["in_mean"]
    seq = tmp_path / "out" / "sequence"
    np.testing.assert_array_equal(read_rgba(seq / "mean.png"), read_rgba(seq / "aligned" / "frame_000.png"))
    np.testing.assert_array_equal(read_rgba(seq / "median.png"), read_rgba(seq / "mean.png"))


def test_config_problems_name_file_line_and_key(tmp_path):
    cfg = tmp_path / "seq.yaml"
    cfg.write_text(textwrap.dedent("""\
        sequence: nowhere/*
        reference: [1]
        align: {min_ecc: 2, residul: false}
        defaults: {landmarks: {grid: 1}}
        """))
    with pytest.raises(ConfigError) as info:
        load_sequence_config(cfg)
    msg = str(info.value).splitlines()
    src = str(cfg)
    assert f"{src}:1: sequence: 'nowhere/*' matches no scan folder (a folder with scan.yaml)" in msg
    assert f"{src}:2: reference: expected a frame index or name, got a list" in msg
    assert f"{src}:3: align.residul: unknown key (did you mean `residual`?)" in msg
    assert f"{src}:3: align.min_ecc: expected a number <= 1, got 2" in msg
    assert any(m.startswith(f"{src}:4: defaults.landmarks.grid[0]: ") for m in msg)
    cfg.write_text("reference: 0\n")
    with pytest.raises(ConfigError, match=r"sequence: required key is missing"):
        load_sequence_config(cfg)


def test_config_register_and_poses_problems(tmp_path):
    _frames(tmp_path / "cap", [(0, 0, 0, 0, 0, 0), (0, 0, 6, 0, 0, 0)])
    cfg = tmp_path / "seq.yaml"
    cfg.write_text("sequence: cap\nalign: {register: 3D, poses: views.conf}\n")
    with pytest.raises(ConfigError) as info:
        load_sequence_config(cfg)
    msg = str(info.value).splitlines()
    assert f"{cfg}:2: align.register: expected one of `3d`, `2d`, got '3D'" in msg
    assert f"{cfg}:2: align.poses: {tmp_path / 'views.conf'}: poses file not found" in msg
    (tmp_path / "views.conf").write_text("bmesh frame_000 0 0 0 0 0 0 1\nbmesh frame_001 0 0 0 0 0 0 1\n")
    cfg.write_text("sequence: cap\nalign: {register: 2d, poses: views.conf}\n")
    c = load_sequence_config(cfg)
    assert c.align["register"] == "2d" and c.align["poses"] == tmp_path / "views.conf"
    with pytest.raises(SequenceError, match="poses: known poses need register: 3d"):
        flatten_sequence(c.frames, tmp_path / "out", **c.align)
    assert not (tmp_path / "out").exists()


def test_config_list_with_inline_sidecars(tmp_path):
    folders = _frames(tmp_path / "cap", [(0, 0, 0, 0, 0, 0), (0, 0, 6, 0, 0, 0)])
    cfg = tmp_path / "seq.yaml"
    cfg.write_text(textwrap.dedent("""\
        sequence:
          - path: cap/frame_000
            name: first
          - path: cap/frame_001
            name: second
            sidecar: {range: range.exr, texture: texture.png, camera: {fx: 260, fy: 260, cx: 44.5, cy: 49.5},
                       depth_scal: 1}
        reference: second
        out: result
        """))
    with pytest.raises(ConfigError, match=r"seq.yaml:7: sequence\[1\]\.sidecar\.depth_scal: unknown key "
                                          r"\(did you mean `depth_scale`\?\)"):
        load_sequence_config(cfg)
    cfg.write_text(cfg.read_text().replace("depth_scal: 1", "depth_scale: 1"))
    c = load_sequence_config(cfg)
    assert [f.name for f in c.frames] == ["first", "second"] and c.reference == "second"
    assert c.out == tmp_path / "result" and c.frames[1].range == folders[1] / "range.exr"
