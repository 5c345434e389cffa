"""The output root never overlaps an input: validate and run refuse it, naming both (issue 13, item 2).

The check is the one of every output (:func:`flatscan.outputs.files.check_output_target`), given
every path the batch reads (:meth:`flatscan.batch.config.BatchConfig.inputs`).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from flatscan.batch import BatchError, run_batch
from flatscan.batch.config import BatchConfigError, load_batch_config
from flatscan.outputs.files import OutputTargetError
from tests.batch import fakes


def snapshot(root: Path) -> dict:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def write(root: Path, text: str) -> Path:
    cfg = root / "batch.yaml"
    cfg.write_text(text)
    return cfg


def test_out_holding_a_listed_scan_is_refused_by_validate_and_run(tmp_path, capsys):
    from flatscan.cli import main

    fakes.write_tiny_scan(tmp_path / "in" / "scanA")
    cfg = write(tmp_path, "scans: [in/scanA]\nout: in\nexecutor: serial\n")
    before = snapshot(tmp_path / "in")
    for command in ("validate", "run"):
        assert main([command, str(cfg)]) == 2
        err = capsys.readouterr().err
        assert f"holds the input {tmp_path / 'in' / 'scanA'}; nothing was written" in err
        assert str(tmp_path / "in") in err
    assert snapshot(tmp_path / "in") == before  # not a byte lost
    assert not (tmp_path / "in" / "summary.csv").exists()


@pytest.mark.parametrize("out, how", [
    ("in/scanA", "is the input"),
    ("in/scanA/results", "lies inside the input"),
    ("in", "holds the input"),
])
def test_out_overlapping_a_scan_folder_names_both(tmp_path, out, how):
    fakes.write_tiny_scan(tmp_path / "in" / "scanA")
    cfg = load_batch_config(write(tmp_path, f"scans: [in/scanA]\nout: {out}\n"))
    with pytest.raises(OutputTargetError) as info:
        cfg.check_out()
    assert str(info.value) == (f"{tmp_path / 'batch.yaml'}:2: out: {tmp_path / out}: {how} "
                               f"{tmp_path / 'in' / 'scanA'}; nothing was written")


def test_inputs_are_every_file_a_scan_reads(tmp_path):
    from tests.batch.test_mesh_entries import write_patch

    fakes.write_tiny_scan(tmp_path / "scan")
    write_patch(tmp_path / "m" / "patch.obj")
    cfg = load_batch_config(write(tmp_path, "scans: [scan, m/patch.obj]\nout: out\n"))
    assert cfg.inputs() == [tmp_path / "scan", tmp_path / "scan" / "scan.yaml", tmp_path / "scan" / "range.exr",
                            tmp_path / "scan" / "texture.png", tmp_path / "m" / "patch.obj"]


def test_a_file_the_sidecar_names_outside_the_folder(tmp_path):
    scan = fakes.write_tiny_scan(tmp_path / "scan")
    (tmp_path / "shared").mkdir()
    (scan / "texture.png").rename(tmp_path / "shared" / "texture.png")
    (scan / "scan.yaml").write_text((scan / "scan.yaml").read_text().replace("texture.png", "../shared/texture.png"))
    cfg = load_batch_config(write(tmp_path, "scans: [scan]\nout: shared\nallow_outside_paths: true\n"))
    with pytest.raises(OutputTargetError, match=r"out: .*shared.*: holds the input .*shared/texture\.png"):
        cfg.check_out()


def test_a_mesh_file_inside_out(tmp_path):
    from tests.batch.test_mesh_entries import write_patch

    write_patch(tmp_path / "m" / "patch.obj")
    cfg = load_batch_config(write(tmp_path, "scans: [m/patch.obj]\nout: m\n"))
    with pytest.raises(OutputTargetError, match=r"holds the input .*m/patch\.obj"):
        cfg.check_out()


def test_out_option_overlapping_is_named_as_the_option(tmp_path):
    fakes.write_tiny_scan(tmp_path / "in" / "scanA")
    cfg = load_batch_config(write(tmp_path, "scans: [in/scanA]\nout: elsewhere\n"), out=tmp_path / "in")
    with pytest.raises(OutputTargetError, match=r"^--out .*in: holds the input"):
        cfg.check_out()


def test_run_batch_refuses_too(tmp_path):
    fakes.write_tiny_scan(tmp_path / "in" / "scanA")
    cfg = load_batch_config(write(tmp_path, "scans: [in/scanA]\nout: out\n"))
    cfg = dataclasses.replace(cfg, out=tmp_path / "in")
    before = snapshot(tmp_path / "in")
    with pytest.raises(BatchError, match="holds the input"):
        run_batch(cfg, log_to_stderr=False)
    assert snapshot(tmp_path / "in") == before


def test_outside_paths_need_the_batch_key(tmp_path):
    scan = fakes.write_tiny_scan(tmp_path / "scan")
    (scan / "scan.yaml").write_text((scan / "scan.yaml").read_text().replace("texture.png", "../texture.png"))
    (scan / "texture.png").rename(tmp_path / "texture.png")
    with pytest.raises(BatchConfigError, match=r"scan\.yaml:2: texture: \.\./texture\.png leaves the scan folder"):
        load_batch_config(write(tmp_path, "scans: [scan]\nout: out\n"))
    with pytest.raises(BatchConfigError,
                       match=r"batch\.yaml:3: allow_outside_paths: expected true or false, got 'yes'"):
        load_batch_config(write(tmp_path, "scans: [scan]\nout: out\nallow_outside_paths: 'yes'\n"))
    cfg = load_batch_config(write(tmp_path, "scans: [scan]\nout: out\nallow_outside_paths: true\n"))
    assert cfg.scans[0].source.texture.resolve() == tmp_path / "texture.png"


def test_apart_is_fine(tmp_path):
    fakes.write_tiny_scan(tmp_path / "in" / "scanA")
    load_batch_config(write(tmp_path, "scans: [in/scanA]\nout: out\n")).check_out()


def test_a_glob_inside_out_says_so(tmp_path):
    """A glob whose only matches lie inside the output root says that, not 'matches no scan folder'."""
    fakes.write_tiny_scan(tmp_path / "out" / "old")
    with pytest.raises(BatchConfigError) as info:
        load_batch_config(write(tmp_path, "scans: [out/*/]\nout: out\n"))
    assert str(info.value).replace(str(tmp_path) + "/", "") == (
        "batch.yaml:1: scans[0]: 'out/*/' matches only 1 path inside the output root out (old ...), "
        "which the batch never reads as scans; move `out:` away from the scans or narrow the glob")
