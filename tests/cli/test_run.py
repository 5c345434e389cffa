"""``flatscan run``: the output root rules, --strict handed to the batch, and flag errors."""

from __future__ import annotations

import json

from flatscan.cli import main
from tests.batch import fakes
from tests.cli.conftest import tree


def _batch(root, *, scans="[scans/a, scans/b]", out="out"):
    for name in ("a", "b"):
        fakes.write_tiny_scan(root / "scans" / name)
    (root / "scans" / "a" / "notes.txt").write_text("calibration: ok\n")
    cfg = root / "batch.yaml"
    cfg.write_text(f"scans: {scans}\nout: {out}\nexecutor: serial\n" + fakes.TINY_DEFAULTS)
    return cfg


def _refused(root, capsys, argv, *messages):
    before = tree(root)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"flatscan {argv[0]}: error: cannot use the output root"), err
    for m in messages:
        assert m in err, err
    assert tree(root) == before


def test_a_batch_out_that_holds_or_is_an_input_is_refused(tmp_path, capsys):
    cfg = _batch(tmp_path, out="scans")
    _refused(tmp_path, capsys, ["run", str(cfg)], "holds the input")
    _refused(tmp_path, capsys, ["run", str(cfg), "--out", str(tmp_path / "scans" / "a")], "is the input")
    _refused(tmp_path, capsys, ["run", str(cfg), "--out", str(tmp_path / "scans" / "b" / "o")],
             "lies inside the input")


def test_a_batch_out_that_is_a_file_or_a_foreign_folder_is_refused(tmp_path, capsys):
    cfg = _batch(tmp_path)
    (tmp_path / "f").write_text("x")
    _refused(tmp_path, capsys, ["run", str(cfg), "--out", str(tmp_path / "f")], "is an existing file")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "summary.csv").write_text("my own table\n")
    (tmp_path / "mine" / "thesis.tex").write_text("\\begin{document}")
    _refused(tmp_path, capsys, ["run", str(cfg), "--out", str(tmp_path / "mine")],
             "is a folder that flatscan did not write", "summary.csv, thesis.tex")


def test_a_batch_root_is_reused_and_a_users_folder_in_it_is_left_alone(tmp_path, capsys):
    cfg = _batch(tmp_path)
    assert main(["run", str(cfg)]) == 0
    assert main(["run", str(cfg), "--force"]) == 0  # its own root (no marker of its own): reused
    (tmp_path / "out" / "b").rename(tmp_path / "out" / "b-old")
    (tmp_path / "out" / "b").mkdir()
    (tmp_path / "out" / "b" / "draft.txt").write_text("mine")
    before = tree(tmp_path)
    assert main(["run", str(cfg), "--force"]) == 2  # the root now holds a folder that is not flatscan's
    assert "is a folder that flatscan did not write" in capsys.readouterr().err
    assert tree(tmp_path) == before


def test_strict_is_handed_to_the_batch_runner(tmp_path, monkeypatch):
    import flatscan.batch

    cfg = _batch(tmp_path)
    seen = {}

    class Result:
        exit_code = 1

    def fake_run_batch(config, *, force=False, strict=False):
        seen.update(force=force, strict=strict, out=config.out)
        return Result()

    monkeypatch.setattr(flatscan.batch, "run_batch", fake_run_batch)
    assert main(["run", str(cfg), "--strict"]) == 1
    assert seen == {"force": False, "strict": True, "out": tmp_path / "out"}
    assert main(["run", str(cfg), "--force"]) == 1
    assert seen["strict"] is False and seen["force"] is True


def test_strict_without_verdicts_in_the_runner_is_a_clear_error(tmp_path, capsys, monkeypatch):
    import flatscan.batch

    monkeypatch.setattr(flatscan.batch, "run_batch", lambda config, *, force=False: None)
    assert main(["run", str(_batch(tmp_path)), "--strict"]) == 2
    assert "--strict: this flatscan's batch runner gives no quality verdicts" in capsys.readouterr().err


def test_workers_zero_names_the_flag(tmp_path, capsys):
    assert main(["run", str(_batch(tmp_path)), "--workers", "0"]) == 2
    assert "flatscan run: error: --workers: expected an integer >= 1, got 0" in capsys.readouterr().err


def test_run_writes_scan_folders_that_flatten_may_replace(tmp_path, fast_cfg):
    cfg = _batch(tmp_path)
    assert main(["run", str(cfg)]) == 0
    a = tmp_path / "out" / "a"
    assert json.loads((a / "run.json").read_text())["status"] == "ok"
    assert main(["flatten", str(tmp_path / "scans" / "a"), "--out", str(a), "--landmarks", "4",
                 "--config", str(fast_cfg)]) == 0
    assert json.loads((a / "run.json").read_text())["command"] == "flatten"
