"""The range front end: a capture becomes a grid Surface with its texture, clean-up and description."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.sources.range.capture import Capture
from flatscan.core import CaptureInfo, Settings
from flatscan.sources.range.surface import RangeSource, capture_info, surface_from_capture
from tests.conftest import write_scan


def capture(H=12, W=15, pitch=0.002, step_at=None):
    r, c = np.mgrid[0:H, 0:W].astype(float)
    z = np.ones((H, W))
    if step_at is not None:
        z[:, step_at:] += 0.5  # a depth jump: the grid is cut there, the smaller side dropped
    P = np.stack([c * pitch, r * pitch, z], -1)
    tex = np.stack([c / W, r / H, np.zeros_like(r)], -1).astype(np.float32)
    mask = np.ones((H, W), bool)
    tmask = mask.copy()
    tmask[0, 0] = False
    return Capture(name="cap", points=P, mask=mask, texture=tex, footprint=np.full((H, W), pitch),
                   meta={"range_kind": "exr", "cleanup": {"fill_holes": 0}}, texture_mask=tmask)


def test_capture_to_grid_surface():
    cap = capture(step_at=11)
    s = surface_from_capture(cap, jump_factor=5.0)
    assert s.name == "cap" and s.grid is not None and s.grid.shape == (12, 15)
    assert s.n_vertices == 12 * 11  # the 4 columns behind the jump are another component
    assert s.cleaning.dropped_component_sizes == (12 * 4,) and s.cleaning.depth_jump_triangles > 0
    assert s.cleaning.details == {"filters": {"fill_holes": 0}}
    assert s.colors.kind == "texture" and not s.colors.texture_mask[0, 0]
    np.testing.assert_array_equal(s.colors.vertex_rc, s.grid.vertex_pixel)
    np.testing.assert_array_equal(s.grid.footprint, cap.footprint)
    assert s.info == capture_info(cap) == CaptureInfo(grid=(12, 15), valid_pixels=180, depth_range_m=(1.0, 1.5),
                                                   footprint_median_m=0.002, range_kind="exr", texture_kind="image")
    assert s.vertex_file is None and s.V_file is None  # a capture's vertex map is its grid


def test_too_small_a_capture_is_refused():
    with pytest.raises(ValueError, match=r"^the kept component has only 4 vertices$"):
        surface_from_capture(capture(H=2, W=2))


def test_range_source_reads_a_folder_or_a_sidecar(tmp_path):
    r, c = np.mgrid[0:10, 0:12].astype(float)
    folder = write_scan(tmp_path / "s", "range: range.exr\ncamera: {pixel_pitch: [0.002, 0.002]}\n",
                        depth=np.ones((10, 12), np.float32))
    from flatscan.sources import read_sidecar

    src = RangeSource(folder)
    assert src.name == "s" and RangeSource(read_sidecar(folder)).name == "s"
    a, b = src.read(), RangeSource(read_sidecar(folder)).read()
    assert a.shape == b.shape == (10, 12) and np.array_equal(a.points, b.points, equal_nan=True)
    s = src.surface(a, Settings())
    assert s.grid.shape == (10, 12) and s.info.grid == (10, 12) and s.info.valid_pixels == 120
