"""``flatscan report`` over a flatten output folder."""

from __future__ import annotations

from flatscan.cli import main


def test_report_over_a_flatten_output_and_reflatten_keeps_working(cyl, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["flatten", str(cyl), "--out", str(out), "--landmarks", "4"]) == 0
    assert main(["report", str(out)]) == 0
    assert (out / "report.html").is_file()
    assert f"wrote {out / 'report.html'}" in capsys.readouterr().out
    # report.html is flatscan's: the folder may still be replaced by a new run
    assert main(["flatten", str(cyl), "--out", str(out), "--landmarks", "4"]) == 0
    assert not (out / "report.html").exists()
