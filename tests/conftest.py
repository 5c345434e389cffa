"""Shared fixtures: synthetic captures written with the same libraries flatscan reads with."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flatscan.formats.images import write_exr, write_png

REPO = Path(__file__).resolve().parents[1]
SHARED_SCANS = REPO.parent / "shared" / "scans"


@pytest.fixture
def shared_scans() -> Path:
    """The real public captures beside the repo; skip when absent (a user's fresh clone)."""
    if not SHARED_SCANS.is_dir():
        pytest.skip("../shared/scans is not present")
    return SHARED_SCANS


def write_scan(folder: Path, sidecar: str, *, depth=None, channels=None, png_depth=None,
               texture=None, texture_name="texture.png", range_name=None) -> Path:
    """Write a scan folder: range file, optional texture and ``scan.yaml``."""
    folder.mkdir(parents=True, exist_ok=True)
    if depth is not None:
        write_exr(folder / (range_name or "range.exr"), {"Z": depth})
    if channels is not None:
        write_exr(folder / (range_name or "range.exr"), channels)
    if png_depth is not None:
        write_png(folder / (range_name or "depth.png"), png_depth)
    if texture is not None:
        write_png(folder / texture_name, texture)
    (folder / "scan.yaml").write_text(sidecar)
    return folder


@pytest.fixture
def make_scan(tmp_path):
    def make(name="scan", **kw):
        return write_scan(tmp_path / name, **kw)
    return make


def plane_depth(H=40, W=50, z0=1.0, slope=(0.0, 0.0)):
    r, c = np.mgrid[0:H, 0:W].astype(np.float64)
    return z0 + slope[0] * r + slope[1] * c
