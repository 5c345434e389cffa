"""Helpers of the command-line tests: tiny synthetic scans, fast settings, and tree fingerprints."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pytest

from flatscan import synthetic

# Only metrics.json (plus run.json): a run takes about a second.
FAST = "outputs: [metrics]\nmetrics: {pair_samples: 200}\n"


def tree(root: Path) -> dict[str, str]:
    """Every file and symlink below ``root`` (hidden ones too) -> sha256 of its bytes (or its link target)."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in filenames + [d for d in dirnames if os.path.islink(os.path.join(dirpath, d))]:
            p = Path(dirpath) / name
            rel = p.relative_to(root).as_posix()
            out[rel] = ("link:" + os.readlink(p)) if p.is_symlink() else hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def assert_kept(before: dict[str, str], after: dict[str, str]) -> None:
    """Every file of ``before`` is still there with the same bytes."""
    lost = sorted(k for k in before if k not in after)
    changed = sorted(k for k in before if k in after and after[k] != before[k])
    assert not lost and not changed, f"lost {lost}, changed {changed}"


@pytest.fixture
def fast_cfg(tmp_path) -> Path:
    p = tmp_path / "fast.yaml"
    p.write_text(FAST)
    return p


@pytest.fixture
def cyl(tmp_path) -> Path:
    """A 20 x 20 cylinder scan folder with a user's notes beside the capture."""
    scan = synthetic.write_scan_folder(synthetic.cylinder(20), tmp_path / "cyl")
    (scan / "notes.txt").write_text("taken on Tuesday\n")
    return scan
