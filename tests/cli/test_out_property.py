"""Property: whatever --out / out: names, no run removes or changes a file that flatscan did not create.

The places tried are existing files, input folders and files, their parents and children, a folder of
someone else's, a symlink to the input, the current folder, a flatscan output (its files are flatscan's
and may be replaced) and fresh paths; the commands are ``flatten``, ``compare``, ``run`` and ``sequence``.
"""

from __future__ import annotations

import os
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flatscan import synthetic
from flatscan.cli import main
from flatscan.outputs.files import write_marker
from tests.cli.conftest import FAST, tree

PLACES = ("data/cyl", "data/cyl/range.exr", "data/cyl/scan.yaml", "data/cyl/notes.txt", "data/cyl/sub",
          "data/cyl/notes.txt/x", "link/sub", "data", ".", "data/other.txt", "data/theirs", "data/theirs/inner", "link",
          "prev", "prev/flat_texture.png", "fresh", "fresh/deeper/still")
COMMANDS = ("flatten", "compare", "run", "sequence")


def _setup(root: Path) -> None:
    scan = synthetic.write_scan_folder(synthetic.cylinder(16), root / "data" / "cyl")
    (scan / "notes.txt").write_text("taken on Tuesday\n")
    (root / "data" / "other.txt").write_text("other\n")
    (root / "data" / "theirs").mkdir()
    (root / "data" / "theirs" / "inner").mkdir()
    (root / "data" / "theirs" / "inner" / "a.bin").write_bytes(b"\0\1\2")
    (root / "link").symlink_to(scan, target_is_directory=True)
    (root / "prev").mkdir()
    (root / "prev" / "flat_texture.png").write_bytes(b"an old result")
    write_marker(root / "prev", "scan")
    (root / "fast.yaml").write_text(FAST)
    (root / "batch.yaml").write_text("scans: [data/cyl]\nout: unused\nexecutor: serial\ndefaults:\n"
                                     "  landmarks: {grid: 3}\n  metrics: {pair_samples: 200}\n  outputs: [metrics]\n")


def _argv(command: str, out: str) -> list[str]:
    if command == "flatten":
        return ["flatten", "data/cyl", "--out", out, "--landmarks", "3", "--config", "fast.yaml"]
    if command == "compare":
        return ["compare", "data/cyl", "--out", out, "--landmarks", "3", "--methods", "classical+landmark"]
    if command == "sequence":  # `data` is a sequence of one frame (cyl)
        return ["sequence", "data", "--out", out, "--config", "fast.yaml", "--no-residual"]
    return ["run", "batch.yaml", "--out", out]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(command=st.sampled_from(COMMANDS), place=st.sampled_from(PLACES), relative=st.booleans())
def test_no_run_loses_a_file_it_did_not_create(tmp_path_factory, capsys, command, place, relative):
    root = tmp_path_factory.mktemp("prop")
    _setup(root)
    before = tree(root)
    ours = {k for k in before if k.startswith("prev/")}  # flatscan's own earlier result
    here = os.getcwd()
    os.chdir(root)
    try:
        out = place if relative else str(root / place)
        code = main(_argv(command, out))
    finally:
        os.chdir(here)
    err = capsys.readouterr().err
    after = tree(root)
    assert "Traceback" not in err
    writable = place.startswith("fresh") or (place == "prev" and command == "flatten")
    assert code == (0 if writable else 2), err
    for k, h in before.items():
        if k not in ours:
            assert after.get(k) == h, f"{command} --out {out}: {k} lost or changed ({err})"
    if code == 2:
        assert after == before and "error:" in err  # refused: nothing written at all
    else:
        assert (root / place / "run.json").is_file() or (root / place / "summary.json").is_file()
        assert not [k for k in after if "/.tmp-" in "/" + k]
