"""After ``flatscan sequence FOLDER --out OUT``: every frame reads back through the schema, and the report shows it.

The frames' files are rewritten in the reference's plane (``sequence/rewrite.py``);
the report (``OUT/report.html``) reads each frame's ``metrics.json`` through
:class:`flatscan.outputs.metrics.Metrics`. Three synthetic head poses, through the
CLI as a user runs it, then the page in headless Chromium.
"""

from __future__ import annotations

import pytest

from flatscan import synthetic
from flatscan.cli import main
from flatscan.outputs import METRICS_JSON, read_metrics
from flatscan.outputs.catalog import files_for
from flatscan.core import OUTPUTS
from tests.report.test_html import chromium

POSES = [(0, 0, 0, 0, 0, 0), (8, -10, 12, 0.01, -0.01, 0.02), (0, 0, -15, 0, 0, 0)]
FAST = "landmarks: {grid: 6}\nmetrics: {pair_samples: 500}\noutputs: [all]\n"


@pytest.fixture(scope="module")
def sequence_out(tmp_path_factory):
    root = tmp_path_factory.mktemp("seqreport")
    frames = synthetic.face_sequence(POSES, rows=100, cols=90)
    synthetic.write_sequence_folder(frames, root / "in")
    (root / "fast.yaml").write_text(FAST)
    out = root / "out"
    assert main(["sequence", str(root / "in"), "--out", str(out), "--config", str(root / "fast.yaml")]) == 0
    return out


def test_every_frame_reads_back_through_the_schema(sequence_out):
    names = [f"frame_{i:03d}" for i in range(len(POSES))]
    canvas = {(tuple(m.texture.bounds_st_m), m.texture.size) for m in map(read_metrics, (sequence_out / n for n in names))}
    assert len(canvas) == 1  # one common canvas
    for n in names:
        m = read_metrics(sequence_out / n)
        assert m.schema_version == 3 and m.sequence is not None
        assert m.sequence.reference == "frame_000"
        assert m.sequence.status == ("reference" if n == "frame_000" else "ok")
        assert m.sequence.ecc_after > 0.9
        assert len(m.sequence.own_bounds_st_m) == 4 and len(m.sequence.own_size) == 2
        if n == "frame_000":  # the reference's own canvas is inside the common one, turned by nothing
            assert m.sequence.angle_deg == 0.0 and m.sequence.shift_st_m == (0.0, 0.0)
        # only the catalog's files (and the residual, the marker) are in the folder
        present = {p.name for p in (sequence_out / n).iterdir()}
        assert present <= set(files_for(OUTPUTS)) | {"residual_st.exr", "run.json"}, present
        assert METRICS_JSON in present


def test_the_report_shows_every_frame_flattened_with_its_metrics(sequence_out, tmp_path):
    text = (sequence_out / "report.html").read_text(encoding="utf-8")
    assert "3 of 3 scan(s) flattened" in text and "unknown key" not in text
    dom = chromium(tmp_path, "--virtual-time-budget=5000", "--dump-dom", (sequence_out / "report.html").as_uri()).stdout
    assert "3 of 3 scan(s) flattened" in dom
    assert dom.count('<tr class="failed">') == 0
    for i in range(len(POSES)):
        m = read_metrics(sequence_out / f"frame_{i:03d}")
        # the frame's section: its metrics table, with its Stress-1 and its turn into the reference
        assert f"<td>Stress-1, landmark pairs</td><td>{m.stress1.landmark_pairs:.5f}</td>" in dom
        assert f"<td>sequence: turn into the reference [deg]</td><td>{m.sequence.angle_deg:.3f}</td>" in dom
