"""A batch's ``sequence:`` entries: parsed by the sequence parser, checked by validate, run by run."""

from __future__ import annotations

import csv
import io
import json
import textwrap

import pytest

from flatscan import synthetic
from flatscan.batch.config import BatchConfigError, load_batch_config
from flatscan.cli import main
from flatscan.outputs.files import read_marker

SETTINGS = "defaults:\n  landmarks: {grid: 12}\n  outputs: [flat_texture, st_map, metrics]\n"


@pytest.fixture
def tree(tmp_path):
    synthetic.write_sequence_folder(synthetic.face_sequence([(0, 0, 0, 0, 0, 0), (0, 0, 8, 0, 0, 0)], rows=100,
                                                            cols=90), tmp_path / "caps" / "turn")
    synthetic.write_scan_folder(synthetic.cylinder(16), tmp_path / "data" / "cyl")
    return tmp_path


def _write(root, text: str):
    path = root / "b.yaml"
    path.write_text(textwrap.dedent(text) + SETTINGS)
    return path


def test_problems_name_file_line_and_key(tree):
    cfg = _write(tree, """\
        scans:
          - data/cyl
          - {sequence: caps/none/frame_*}
          - {sequence: caps/turn, reference: 5}
          - {sequence: caps/turn/frame_*, name: cyl}
          - {sequence: [caps/turn/frame_000]}
          - {sequence: caps/turn, name: turn2, align: {min_ecc: 2}}
        out: out
        """)
    with pytest.raises(BatchConfigError) as info:
        load_batch_config(cfg)
    assert str(info.value).splitlines() == [
        f"{cfg}:3: scans[1].sequence: 'caps/none/frame_*' matches no scan folder (a folder with scan.yaml)",
        f"{cfg}:4: scans[2].reference: 5 is outside the 2 frame(s) (0..1)",
        f"{cfg}:5: scans[3].name: sequence name 'cyl' is already taken by scan 'cyl' (scans[0])",
        f"{cfg}:6: scans[4].name: required: the output folder OUT/<name>/ (no folder name in `sequence:` to "
        "default to)",
        f"{cfg}:7: scans[5].align.min_ecc: expected a number <= 1, got 2",
    ]


def test_entry_defaults_and_overrides(tree):
    cfg = load_batch_config(_write(tree, """\
        scans:
          - {sequence: caps/turn/frame_*, reference: frame_001, landmarks: {grid: 9}, align: {residual: false}}
        out: out
        """))
    assert cfg.scans == ()
    (q,) = cfg.sequences
    assert q.name == "turn" and q.reference == "frame_001" and [f.name for f in q.frames] == ["frame_000",
                                                                                              "frame_001"]
    assert q.settings.landmarks.grid == (9, 9) and cfg.defaults.landmarks.grid == (12, 12)
    assert q.align["residual"] is False and q.align["min_ecc"] == 0.5


def test_run_validate_and_sequence_command(tree, capsys):
    cfg = _write(tree, """\
        scans:
          - data/cyl
          - {sequence: caps/turn/frame_*, reference: 1, align: {residual: false}}
        out: out
        executor: serial
        """)
    assert main(["validate", str(cfg)]) == 0
    assert "turn  sequence of 2 frame(s), reference 1 -> " in capsys.readouterr().out
    assert main(["run", str(cfg)]) == 0
    out = tree / "out"
    rows = (out / "turn" / "sequence" / "alignment.csv").read_text().splitlines()
    assert rows[1].startswith("frame_000,ok,yes,") and rows[2].startswith("frame_001,reference,yes,")
    assert read_marker(out / "turn")["kind"] == "sequence" and (out / "cyl" / "metrics.json").is_file()
    summary = json.loads((out / "summary.json").read_text())
    assert [r["scan"] for r in summary["scans"]] == ["cyl"]
    (seq,) = summary["sequences"]
    assert (seq["name"], seq["status"], seq["frames"], seq["in_mean"], seq["error"]) == ("turn", "ok", 2, 2, "")
    assert seq["folder"] == str(out / "turn") and seq["seconds"] > 0
    table = list(csv.DictReader(io.StringIO((out / "summary.csv").read_text())))
    assert [(r["scan"], r["status"], r["stage"]) for r in table] == [("cyl", "ok", ""), ("turn", "ok", "sequence")]
    assert (table[1]["sequence_frames"], table[1]["sequence_in_mean"], table[0]["sequence_frames"]) == ("2", "2", "")
    assert "; sequences: 1 ok; summary in" in (out / "flatscan.log").read_text()
    page = (out / "report.html").read_text()
    assert "<h2>Sequence turn</h2>" in page and '"turn/sequence/mean.png"' in page
    assert main(["run", str(cfg)]) == 0  # a rerun replaces what flatscan wrote
    (out / "turn" / "mine.txt").write_text("mine")
    capsys.readouterr()
    assert main(["sequence", str(cfg)]) == 2  # the same entries through flatscan sequence: a user's file stops it
    assert "mine.txt" in capsys.readouterr().err and (out / "turn" / "mine.txt").read_text() == "mine"
    (out / "turn" / "mine.txt").unlink()
    assert main(["sequence", str(cfg)]) == 0
    assert "frame_000                ok" in capsys.readouterr().out


def test_a_batch_without_sequences_is_refused_by_the_sequence_command(tree, capsys):
    cfg = _write(tree, "scans: [data/cyl]\nout: out\n")
    assert main(["sequence", str(cfg)]) == 2
    assert "a batch config without `sequence:` entries" in capsys.readouterr().err


def test_a_failed_sequence_is_in_the_summary_and_fails_the_batch(tree, monkeypatch):
    import flatscan.sequence.run as seqrun

    def broken(frames, folder, settings, **kw):
        raise seqrun.SequenceError("reference frame_001: read: file not found")

    monkeypatch.setattr(seqrun, "flatten_sequence", broken)
    cfg = _write(tree, """\
        scans:
          - data/cyl
          - {sequence: caps/turn/frame_*, reference: 1}
        out: out
        executor: serial
        """)
    assert main(["run", str(cfg)]) == 1
    out = tree / "out"
    (seq,) = json.loads((out / "summary.json").read_text())["sequences"]
    assert (seq["status"], seq["error"], seq["in_mean"], seq["folder"]) == (
        "failed", "reference frame_001: read: file not found", 0, "")
    row = list(csv.DictReader(io.StringIO((out / "summary.csv").read_text())))[1]
    assert (row["scan"], row["status"], row["stage"], row["error"]) == (
        "turn", "failed", "sequence", "reference frame_001: read: file not found")
    assert (out / "cyl" / "metrics.json").is_file()  # the scans' results stand


def test_a_rerun_skips_a_complete_sequence_and_redoes_a_changed_one(tree):
    cfg = _write(tree, """\
        scans:
          - {sequence: caps/turn/frame_*, reference: 1, align: {residual: false}}
        out: out
        executor: serial
        """)
    out = tree / "out"

    def status():
        return json.loads((out / "summary.json").read_text())["sequences"][0]["status"]

    def stamp():
        return {p.relative_to(out).as_posix(): p.stat().st_mtime_ns for p in (out / "turn").rglob("*") if p.is_file()}

    assert main(["run", str(cfg)]) == 0 and status() == "ok"
    marker = read_marker(out / "turn")
    assert marker["complete"] is True and len(marker["key"]) == 64
    before = stamp()
    root_files = {n: (out / n).read_bytes() for n in ("summary.json", "summary.csv", "flatscan.log", "report.html")}
    assert main(["run", str(cfg)]) == 0 and status() == "ok"
    assert stamp() == before  # nothing rewritten: the sequence, and the summary, log and report of the first run
    assert {n: (out / n).read_bytes() for n in root_files} == root_files
    (out / "summary.csv").unlink()  # a summary to write again: the sequence's row says skipped
    assert main(["run", str(cfg)]) == 0 and status() == "skipped" and stamp() == before
    assert "sequence turn: skipped, up to date" in (out / "flatscan.log").read_text()
    row = list(csv.DictReader(io.StringIO((out / "summary.csv").read_text())))[0]
    assert (row["scan"], row["status"], row["stage"], row["sequence_in_mean"]) == ("turn", "skipped", "sequence", "2")
    # --force redoes it; so does a changed input, a missing output, or a run that left a frame out
    assert main(["run", str(cfg), "--force"]) == 0 and status() == "ok" and stamp() != before
    tex = tree / "caps" / "turn" / "frame_000" / "texture.png"
    tex.write_bytes(tex.read_bytes())  # the same bytes: the same key
    before = stamp()
    assert main(["run", str(cfg)]) == 0 and stamp() == before
    (out / "turn" / "sequence" / "mean.png").unlink()
    assert main(["run", str(cfg)]) == 0 and status() == "ok" and (out / "turn" / "sequence" / "mean.png").is_file()
    marker = json.loads((out / "turn" / "run.json").read_text())
    (out / "turn" / "run.json").write_text(json.dumps({**marker, "complete": False}))
    assert main(["run", str(cfg)]) == 0 and status() == "ok"
    import numpy as np

    from flatscan.formats.images import read_color, write_png

    write_png(tex, (read_color(tex) * 0.9 * 255).round().astype(np.uint8))  # other bytes: redone
    assert main(["run", str(cfg)]) == 0 and status() == "ok"
    before = stamp()
    assert main(["run", str(cfg)]) == 0 and stamp() == before
