"""The sidecar's dataclass tree: read by the generic parser, written back by it, every key round-tripping."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flatscan.config.loader import loads_yaml
from flatscan.config.schema import ConfigError
from flatscan.sources.range.camera import Orthographic, Pinhole
from flatscan.sources.range.sidecar import KEYS, InvalidRules, Roi, Sidecar, parse_sidecar, sidecar_to_yaml
from flatscan.sources.range.sidecar_keys import EXTRA_KEYS, Cleanup, FillHoles, MedianOutlier

FULL = """\
name: bust
range: depth.png
texture: colour.png
channel: Z
depth_scale: 0.001
max_pixels: 5000000
depth_is: ray
camera: {fx: 525, fy: 520, cx: 319.5, cy: 239.5}
invalid: {zero: false, min_depth: 0.3, max_depth: 2.0}
roi: {rows: [10, 400], cols: [20, 600]}
texture_camera: {fx: 517.7, fy: 517.7, cx: 320, cy: 240.5, R: [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
                 T: [-24.0, 5.9, -13.2], units: mm, occlusion_tolerance: 0.02}
depth_window: {width: 0.25, near_percentile: 2}
cleanup: {median_outlier: true, min_island: true, fill_holes: {max_area: 12}, smooth: false}
"""


def test_every_key_is_read_into_its_field(tmp_path):
    sc = parse_sidecar(loads_yaml(FULL), tmp_path / "scan.yaml", allow_outside_paths=True)
    assert (sc.path, sc.name, sc.range, sc.texture) == (tmp_path / "scan.yaml", "bust", tmp_path / "depth.png",
                                                        tmp_path / "colour.png")
    assert (sc.channel, sc.depth_scale, sc.max_pixels, sc.depth_is) == ("Z", 0.001, 5_000_000, "ray")
    assert sc.camera == Pinhole(525.0, 520.0, 319.5, 239.5)
    assert sc.invalid == InvalidRules(zero=False, min_depth=0.3, max_depth=2.0)
    assert sc.roi == Roi(10, 400, 20, 600)
    cam = sc.extra.texture_camera
    assert cam.T == (-24.0, 5.9, -13.2) and cam.units == "mm" and cam.occlusion_tolerance == 0.02
    np.testing.assert_allclose(cam.T_m, [-0.024, 0.0059, -0.0132])
    assert (sc.extra.depth_window.width, sc.extra.depth_window.near_percentile) == (0.25, 2.0)
    assert sc.extra.cleanup == Cleanup(median_outlier=MedianOutlier(), min_island=200, fill_holes=FillHoles(12))
    assert KEYS + list(EXTRA_KEYS) == list(sidecar_to_yaml(sc))  # every key, in the file's order


def test_the_written_sidecar_reads_back_to_the_same_one(tmp_path):
    sc = parse_sidecar(loads_yaml(FULL), tmp_path / "scan.yaml", allow_outside_paths=True)
    back = parse_sidecar(sidecar_to_yaml(sc), tmp_path / "scan.yaml", allow_outside_paths=True)
    assert back == sc  # T stays in its units: written in mm, read in mm (not converted twice)
    plain = parse_sidecar({"range": "r.exr", "camera": {"pixel_pitch": [0.001, 0.002]}}, tmp_path / "scan.yaml")
    d = sidecar_to_yaml(plain)
    assert d == {"name": tmp_path.name, "range": str(tmp_path / "r.exr"), "max_pixels": 100_000_000,
                 "depth_is": "z", "camera": {"pixel_pitch": [0.001, 0.002]},
                 "invalid": {"zero": True}}  # only what it sets
    assert plain.camera == Orthographic(0.001, 0.002)
    assert parse_sidecar(d, tmp_path / "scan.yaml", allow_outside_paths=True) == plain


@pytest.mark.parametrize("text, message", [
    ("range: r.exr\ninvalid: {min_depth: 2, max_depth: 1}\n",
     "scan.yaml:2: invalid: min_depth (2) must be smaller than max_depth (1)"),
    ("range: r.exr\ninvalid: {min_depth: -1}\n", "scan.yaml:2: invalid.min_depth: expected a number >= 0, got -1"),
    ("range: r.exr\nmax_pixels: 0\n", "scan.yaml:2: max_pixels: expected an integer >= 1, got 0"),
    ("range: r.exr\nname: 5\n", "scan.yaml:2: name: expected a non-empty string, got 5"),
    ("range: 5\n", "scan.yaml:1: range: expected a non-empty string, got 5"),
    ("texture: t.png\n", "scan.yaml:1: range: required key is missing"),
    ("range: r.exr\ncleanup: {median_outlier: {size: 4}}\n",
     "scan.yaml:2: cleanup.median_outlier.size: expected an odd window size, got 4"),
    ("range: r.exr\nrange_file: x\n", "scan.yaml:2: range_file: unknown key (did you mean `range`?)"),
])
def test_problems_name_the_file_the_line_and_the_key(tmp_path, text, message):
    with pytest.raises(ConfigError) as info:
        parse_sidecar(loads_yaml(text, source="scan.yaml"), tmp_path / "scan.yaml")
    assert str(info.value).replace(str(tmp_path) + "/", "") == message


def test_a_sidecar_in_code_needs_its_path_name_and_range():
    sc = Sidecar(path=Path("s.yaml"), name="s", range=Path("d.png"))
    assert sc.depth_is == "z" and sc.invalid == InvalidRules() and sc.camera is None
    with pytest.raises(TypeError):
        Sidecar(Path("s.yaml"), "s", Path("d.png"))  # keyword-only: the fields follow the file's key order
