"""``flatscan report`` over a flatten output folder."""

from __future__ import annotations

from flatscan.cli import main
from tests.cli.conftest import tree


def test_report_over_a_flatten_output_and_reflatten_keeps_working(cyl, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["flatten", str(cyl), "--out", str(out), "--landmarks", "4"]) == 0
    assert main(["report", str(out)]) == 0
    assert (out / "report.html").is_file()
    assert f"wrote {out / 'report.html'}" in capsys.readouterr().out
    # report.html is flatscan's: the folder may still be replaced by a new run
    assert main(["flatten", str(cyl), "--out", str(out), "--landmarks", "4"]) == 0
    assert not (out / "report.html").exists()


def test_report_never_replaces_a_report_html_flatscan_did_not_write(cyl, tmp_path, fast_cfg, capsys):
    out = tmp_path / "out"
    assert main(["flatten", str(cyl), "--out", str(out), "--landmarks", "4", "--config", str(fast_cfg)]) == 0
    mine = tmp_path / "site"
    mine.mkdir()
    (mine / "report.html").write_text("<html>my notes</html>")
    before = tree(tmp_path)
    assert main(["report", str(mine)]) == 2
    err = capsys.readouterr().err
    assert (f"flatscan report: error: {mine / 'report.html'}: exists in a folder that holds no flatscan results"
            in err)
    assert tree(tmp_path) == before
    (out / "run.json").unlink()  # an output of an older flatscan: its metrics.json shows what it is
    assert main(["report", str(out)]) == 0


def test_report_refuses_a_capture_folder_and_an_empty_folder(cyl, tmp_path, capsys):
    """Issue 25 item 12: an empty report.html was written there with exit 0."""
    from tests.cli.hostile import changed, snapshot

    (tmp_path / "empty").mkdir()
    before = snapshot(tmp_path)
    assert main(["report", str(cyl)]) == 2
    assert capsys.readouterr().err.strip() == (
        f"flatscan report: error: {cyl}: holds a scan folder (its scan.yaml), not an output (no run.json, "
        "metrics.json, summary.json or scan folders with metrics.json); name the output folder of flatscan "
        "flatten or of a batch; nothing was written")
    assert main(["report", str(tmp_path / "empty")]) == 2
    assert f"{tmp_path / 'empty'}: holds no flatscan results" in capsys.readouterr().err
    assert main(["report", str(tmp_path / "nowhere")]) == 2
    assert f"{tmp_path / 'nowhere'}: folder not found" in capsys.readouterr().err
    assert changed(before, snapshot(tmp_path)) == []
