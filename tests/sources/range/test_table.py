"""The range-format table and the typed sidecar extras: explicit, complete without import side effects."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flatscan.sources.range import Sidecar, read_sidecar
from flatscan.sources.range.formats import depthimage, exr, objgrid, pcd, ply
from flatscan.sources.range.formats import RANGE_READERS, RangeFormat, range_format
from flatscan.sources.range.sidecar_keys import (
    EXTRA_KEYS, Cleanup, DepthWindow, FillHoles, SidecarExtras, TextureCamera,
)

SRC = Path(__file__).resolve().parents[3] / "src"


def test_every_suffix_has_one_module():
    assert {k: v.read for k, v in RANGE_READERS.items()} == {
        ".exr": exr.read_exr_range, ".png": depthimage.read_depth_image, ".tif": depthimage.read_depth_image,
        ".tiff": depthimage.read_depth_image, ".ply": ply.read_range_grid_ply, ".pcd": pcd.read_organized_pcd,
        ".obj": objgrid.read_obj_grid}
    assert all(isinstance(f, RangeFormat) and callable(f.check) for f in RANGE_READERS.values())
    assert [k for k, f in RANGE_READERS.items() if f.has_texture] == [".obj"]
    assert range_format("a/B.PLY") is RANGE_READERS[".ply"]
    with pytest.raises(ValueError, match=r"^x.jpg: unknown range file type '.jpg' \(expected one of .exr, .obj, "
                                         r".pcd, .ply, .png, .tif, .tiff\)$"):
        range_format("x.jpg")


def test_the_tables_are_full_in_a_fresh_interpreter():
    """Nothing registers on import: the modules that define the tables hold them whole."""
    code = ("from flatscan.sources.range.formats import RANGE_READERS\n"
            "from flatscan.sources.range.sidecar_keys import EXTRA_KEYS\n"
            "print(sorted(RANGE_READERS), sorted(EXTRA_KEYS))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={"PYTHONPATH": str(SRC), "PATH": "/usr/bin:/bin"}).stdout.split("] ")
    assert out[0] == "['.exr', '.obj', '.pcd', '.ply', '.png', '.tif', '.tiff'"
    assert out[1].strip() == "['cleanup', 'depth_window', 'texture_camera']"


def test_extras_are_typed_fields(tmp_path):
    (tmp_path / "scan.yaml").write_text(
        "range: d.png\ndepth_window: {width: 0.2}\ncleanup: {fill_holes: true}\n"
        "texture_camera: {fx: 5, fy: 5, cx: 1, cy: 1, R: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], T: [10, 0, 0], "
        "units: mm}\n")
    sc = read_sidecar(tmp_path)
    assert isinstance(sc.extra, SidecarExtras)
    assert sc.extra.depth_window == DepthWindow(width=0.2)
    assert sc.extra.cleanup == Cleanup(fill_holes=FillHoles(max_area=30))
    assert isinstance(sc.extra.texture_camera, TextureCamera)
    np.testing.assert_allclose(sc.extra.texture_camera.T_m, [0.01, 0, 0])  # T as given, in mm
    assert sc.extra.keys() == ["texture_camera", "depth_window", "cleanup"] == list(EXTRA_KEYS)
    assert [v for _, v in sc.extra.items()] == [sc.extra.texture_camera, sc.extra.depth_window, sc.extra.cleanup]
    (tmp_path / "scan.yaml").write_text("range: d.png\n")
    sc = read_sidecar(tmp_path)
    assert sc.extra == SidecarExtras() and sc.extra.items() == [] and sc.max_pixels == 100_000_000
    assert Sidecar(path=Path("s.yaml"), name="s", range=Path("d.png")).extra == SidecarExtras()
