"""``flatscan validate``: a valid config, and an output root it would refuse to run into."""

from __future__ import annotations

from flatscan.cli import main
from tests.cli.conftest import tree
from tests.cli.test_run import _batch


def test_validate_lists_the_scans_and_computes_nothing(tmp_path, capsys):
    cfg = _batch(tmp_path)
    before = tree(tmp_path)
    assert main(["validate", str(cfg)]) == 0
    out = capsys.readouterr().out
    assert "2 scans, executor serial" in out and "valid: the config, and every input file exists and its header reads" in out
    assert tree(tmp_path) == before and not (tmp_path / "out").exists()


def test_validate_refuses_an_output_root_over_the_inputs(tmp_path, capsys):
    cfg = _batch(tmp_path, out="scans")
    before = tree(tmp_path)
    assert main(["validate", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("flatscan validate: error: cannot use the output root") and "holds the input" in err
    assert main(["validate", str(cfg), "--out", str(tmp_path / "o")]) == 0
    assert tree(tmp_path) == before


def test_validate_says_what_it_checked_and_refuses_a_one_pixel_grid(tmp_path, capsys):
    """Issue 25 item 11: a 1x1 grid is refused from its header; the last line says pixels are not read."""
    import numpy as np

    from flatscan.formats.images import write_exr

    for name, shape in (("one", (1, 1)), ("row", (1, 40)), ("allnan", (6, 6))):
        (tmp_path / name).mkdir()
        depth = np.full(shape, np.nan if name == "allnan" else 1.0, np.float32)
        write_exr(tmp_path / name / "depth.exr", {"Z": depth})
        (tmp_path / name / "scan.yaml").write_text("range: depth.exr\nchannel: Z\ncamera: {fx: 500, fy: 500, cx: 0, cy: 0}\n")
    cfg = tmp_path / "b.yaml"
    cfg.write_text("scans: [one, row]\nout: o\n")
    before = tree(tmp_path)
    assert main(["validate", str(cfg)]) == 1
    out = capsys.readouterr().out
    assert (f"{tmp_path / 'one' / 'depth.exr'}: the range grid is 1x1 (width x height): a surface needs at least a "
            "2x2 block of valid, connected pixels") in out
    assert f"{tmp_path / 'row' / 'depth.exr'}: the range grid is 40x1" in out
    cfg.write_text("scans: [allnan]\nout: o\n")
    assert main(["validate", str(cfg)]) == 0
    assert capsys.readouterr().out.strip().endswith(
        "valid: the config, and every input file exists and its header reads (format, size, channels); "
        "the pixels (which depths are valid, the mesh) are first read by run")
    assert {k: v for k, v in tree(tmp_path).items() if k != "b.yaml"} == {k: v for k, v in before.items() if k != "b.yaml"}
