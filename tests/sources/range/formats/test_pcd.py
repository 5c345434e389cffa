"""Organized PCL point clouds: round trip through pypcd4, colour unpacking and the errors."""

from __future__ import annotations

import numpy as np
import pytest
from pypcd4 import Encoding, PointCloud

from flatscan.sources.range import read_capture
from flatscan.sources.range.formats.pcd import read_organized_pcd, unpack_rgb


def write_pcd(path, pts, rgb=None, *, organized=True, encoding=Encoding.BINARY, float_rgb=False):
    """pts (H, W, 3) float32 with NaN; rgb (H, W, 3) uint8 packed as PCL's 0x00RRGGBB."""
    H, W = pts.shape[:2]
    cols = [pts[..., k].ravel().astype(np.float32) for k in range(3)]
    fields, types = ["x", "y", "z"], [np.float32] * 3
    if rgb is not None:
        packed = (rgb[..., 0].astype(np.uint32) << 16 | rgb[..., 1].astype(np.uint32) << 8
                  | rgb[..., 2].astype(np.uint32)).ravel()
        cols.append(packed.view(np.float32) if float_rgb else packed)
        fields.append("rgb" if float_rgb else "rgba")
        types.append(np.float32 if float_rgb else np.uint32)
    pc = PointCloud.from_points(cols, fields, types)
    if organized:
        pc = PointCloud(pc.metadata.model_copy(update={"width": W, "height": H}), pc.pc_data)
    pc.save(str(path), encoding=encoding)


def _cloud(H=6, W=9):
    r, c = np.mgrid[0:H, 0:W].astype(np.float64)
    z = 1.0 + 0.01 * r
    pts = np.stack([(c - 4) * z / 500, (r - 3) * z / 500, z], -1).astype(np.float32)
    pts[2, 3] = np.nan
    pts[5, 8] = np.nan
    rgb = np.stack([r * 40, c * 25, np.full_like(r, 7)], -1).astype(np.uint8)
    return pts, rgb


# (float-packed rgb in ASCII is left out: pypcd4 prints the denormal floats with too few digits)
@pytest.mark.parametrize("encoding, float_rgb", [(Encoding.ASCII, False), (Encoding.BINARY, False),
                                                 (Encoding.BINARY, True)])
def test_pcd_round_trip(tmp_path, encoding, float_rgb):
    pts, rgb = _cloud()
    write_pcd(tmp_path / "c.pcd", pts, rgb, encoding=encoding, float_rgb=float_rgb)
    data = read_organized_pcd(tmp_path / "c.pcd")
    assert data.shape == (6, 9) and data.meta["range_kind"] == "pcd_organized"
    ok = np.isfinite(data.points).all(-1)
    assert ok.sum() == 6 * 9 - 2 and not ok[2, 3] and not ok[5, 8]
    np.testing.assert_allclose(data.points[ok], pts[ok].astype(np.float64), rtol=1e-6)
    np.testing.assert_array_equal(np.round(data.color * 255).astype(np.uint8), rgb)


def test_pcd_capture_colour_and_texture_optional(make_scan):
    pts, rgb = _cloud()
    scan = make_scan(sidecar="range: c.pcd\n")
    write_pcd(scan / "c.pcd", pts, rgb)
    cap = read_capture(scan)
    assert cap.mask.sum() == 52 and cap.texture_mask is None
    np.testing.assert_allclose(cap.texture[4, 5], rgb[4, 5] / 255.0, atol=1e-6)
    np.testing.assert_allclose(np.nanmedian(cap.footprint), 1.0 / 500, rtol=0.05)
    scan = make_scan("grey", sidecar="range: c.pcd\n")
    write_pcd(scan / "c.pcd", pts)
    grey = read_capture(scan)  # no colour anywhere: a shaded rendering of the surface
    assert grey.meta["texture_kind"] == "shading" and grey.texture.shape == (6, 9, 3)
    assert np.all(grey.texture[~grey.mask] == np.float32(0.5))


def test_unpack_rgb_ignores_alpha():
    np.testing.assert_array_equal(unpack_rgb(np.array([0xFF102030], np.uint32)) * 255,
                                  [[0x10, 0x20, 0x30]])


def test_pcd_errors(tmp_path):
    pts, _ = _cloud()
    write_pcd(tmp_path / "u.pcd", pts, organized=False)
    with pytest.raises(ValueError, match=r"u.pcd: unorganized point cloud \(WIDTH 54, HEIGHT 1\); flatscan needs "
                                         r"an organized cloud that keeps the sensor's WIDTH x HEIGHT pixel grid$"):
        read_organized_pcd(tmp_path / "u.pcd")
    pc = PointCloud.from_points([pts[..., 0].ravel(), pts[..., 1].ravel()], ["x", "y"], [np.float32] * 2)
    pc = PointCloud(pc.metadata.model_copy(update={"width": 9, "height": 6}), pc.pc_data)
    pc.save(str(tmp_path / "xy.pcd"))
    with pytest.raises(ValueError, match=r"xy.pcd: PCD needs fields x, y, z \(missing z; the file has x, y\)$"):
        read_organized_pcd(tmp_path / "xy.pcd")
    (tmp_path / "bad.pcd").write_text("hello\n")
    with pytest.raises(ValueError, match=r"bad.pcd: not a readable PCD file"):
        read_organized_pcd(tmp_path / "bad.pcd")


def test_real_pcd(shared_scans):
    data = read_organized_pcd(shared_scans / "pcl-openni-rgbd" / "table_scene_mug_stereo_textured.pcd")
    assert data.shape == (480, 640) and data.meta["pcd_encoding"] == "binary_compressed"
    ok = np.isfinite(data.points).all(-1)
    assert 0.67 < ok.mean() < 0.69  # SOURCE.md: 68 % finite
    z = data.points[..., 2][ok]
    assert 0.68 < z.min() and z.max() < 2.6
    assert data.color.shape == (480, 640, 3)
