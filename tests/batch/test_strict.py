"""``flatscan run --strict``: a scan whose quality verdict is ``warning`` counts as failed (issue 13, item 5)."""

from __future__ import annotations

import csv
from pathlib import Path

from flatscan.batch import run_batch
from flatscan.batch.config import load_batch_config
from flatscan.batch.runner import quality_warning
from tests.batch import fakes


def batch(tmp_path: Path) -> Path:
    for name in ("good", "folded"):
        fakes.write_tiny_scan(tmp_path / "scans" / name)
    cfg = tmp_path / "batch.yaml"
    cfg.write_text("scans: [scans/*/]\nout: out\nexecutor: serial\n")
    return cfg


def rows(out: Path) -> dict:
    with open(out / "summary.csv", newline="") as f:
        return {r["scan"]: r for r in csv.DictReader(f)}


def test_quality_warning_forms():
    assert quality_warning({"quality": "ok"}) is None
    assert quality_warning({}) is None
    assert quality_warning({"quality": "warning", "quality_reasons": ["a", "b"]}) == "a; b"
    assert quality_warning({"quality": {"verdict": "warning", "reasons": "folds"}}) == "folds"
    assert quality_warning({"quality": "warning"}) == "no reason given"


def test_strict_fails_a_warned_scan_and_keeps_its_folder(tmp_path):
    cfg = load_batch_config(batch(tmp_path))
    out = tmp_path / "out"
    lax = run_batch(cfg, process=fakes.quality_by_name, log_to_stderr=False, progress=False)
    assert lax.exit_code == 0 and {r["scan"]: r["status"] for r in lax.rows} == {"folded": "ok", "good": "ok"}

    strict = run_batch(cfg, process=fakes.quality_by_name, log_to_stderr=False, progress=False, strict=True,
                       force=True)
    assert strict.exit_code == 1
    r = rows(out)
    assert (r["good"]["status"], r["folded"]["status"], r["folded"]["stage"]) == ("ok", "failed", "quality")
    assert r["folded"]["error"] == "quality warning (--strict): foldovers 12.0 % > 1 %; 2 boundary loops"
    assert (out / "folded" / "result.txt").is_file()  # the results stay for a look
    assert "FAILED   folded: quality: quality warning (--strict)" in (out / "flatscan.log").read_text()

    # up to date on the rerun, and still failed under --strict
    again = run_batch(cfg, process=fakes.quality_by_name, log_to_stderr=False, progress=False, strict=True)
    assert again.exit_code == 1 and rows(out)["folded"]["status"] == "failed"
    assert run_batch(cfg, process=fakes.quality_by_name, log_to_stderr=False, progress=False).exit_code == 0
    assert rows(out)["folded"]["status"] == "skipped"


def test_run_has_a_strict_flag(capsys):
    from flatscan.cli import main

    try:
        main(["run", "--help"])
    except SystemExit:
        pass
    assert "--strict" in capsys.readouterr().out
