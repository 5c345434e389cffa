"""Reading captures: round trips, back-projection and every validation branch."""

from __future__ import annotations

import re

import numpy as np
import pytest

from flatscan.config.loader import YamlError
from flatscan.config.schema import ConfigError
from flatscan.sources.range import Orthographic, Pinhole, backproject, read_capture, read_sidecar
from tests.conftest import plane_depth


def rgb_ramp(H, W):
    r, c = np.mgrid[0:H, 0:W]
    return np.stack([r * 5 % 256, c * 5 % 256, (r + c) % 256], -1).astype(np.uint8)


def test_exr_depth_round_trip_pinhole(make_scan):
    depth = plane_depth(30, 40, z0=0.8, slope=(0.001, 0.002)).astype(np.float32)
    tex = rgb_ramp(30, 40)
    scan = make_scan(depth=depth, texture=tex, sidecar=(
        "range: range.exr\ntexture: texture.png\ncamera: {fx: 500, fy: 510, cx: 20, cy: 15}\n"))
    cap = read_capture(scan)
    assert cap.shape == (30, 40) and cap.mask.all()
    np.testing.assert_allclose(cap.depth, depth.astype(np.float64), rtol=0, atol=0)
    # x = (col - cx) z / fx, y = (row - cy) z / fy
    r, c = 7, 33
    z = float(depth[r, c])
    np.testing.assert_allclose(cap.points[r, c], [(c - 20) * z / 500, (r - 15) * z / 510, z])
    np.testing.assert_allclose(cap.footprint[r, c], z / np.sqrt(500 * 510))
    np.testing.assert_array_equal(np.round(cap.texture * 255).astype(np.uint8), tex)
    assert cap.texture.dtype == np.float32 and cap.name == "scan"


def test_exr_point_grid_round_trip(make_scan):
    r, c = np.mgrid[0:20, 0:25].astype(np.float32)
    X, Y, Z = c * 0.01, r * 0.01, 1 + 0 * r
    Z[3, 4] = np.nan
    scan = make_scan(channels={"X": X, "Y": Y, "Z": Z}, sidecar="range: range.exr\n")
    cap = read_capture(scan)
    assert cap.meta["range_kind"] == "exr_points"
    assert not cap.mask[3, 4] and cap.mask.sum() == 20 * 25 - 1
    np.testing.assert_allclose(cap.points[5, 6], [0.06, 0.05, 1.0], rtol=1e-6)
    np.testing.assert_allclose(np.nanmedian(cap.footprint), 0.01, rtol=1e-5)
    # no texture: a shaded rendering; the plane faces the scanner, so one brightness (not the hole)
    assert cap.meta["texture_kind"] == "shading"
    lit = cap.texture[cap.mask]
    assert np.ptp(lit) < 1e-6 and 0.8 < lit[0, 0] < 1.0
    assert np.allclose(cap.texture[3, 4], 0.5)


def test_png_depth_mm_and_16bit_texture(make_scan):
    d = np.full((20, 30), 1234, np.uint16)
    d[0, 0] = 0
    tex16 = (rgb_ramp(20, 30).astype(np.uint16) * 257)
    scan = make_scan(png_depth=d, texture=tex16, sidecar=(
        "range: depth.png\ndepth_scale: 1e-3\ntexture: texture.png\n"
        "camera: {fx: 525, fy: 525, cx: 15, cy: 10}\n"))
    cap = read_capture(scan)
    assert not cap.mask[0, 0] and cap.mask.sum() == 599
    assert np.nanmax(cap.depth) == pytest.approx(1.234)
    np.testing.assert_allclose(cap.texture, tex16 / 65535.0, atol=1e-6)


def test_backprojected_plane_is_a_plane(make_scan):
    # A tilted plane n.x = d seen by a pinhole camera: depth z = d / (n . ray).
    H, W, f, cx, cy = 40, 60, 300.0, 29.5, 19.5
    n = np.array([0.2, -0.1, 1.0]); n /= np.linalg.norm(n)
    r, c = np.mgrid[0:H, 0:W].astype(np.float64)
    ray = np.stack([(c - cx) / f, (r - cy) / f, np.ones_like(r)], -1)
    z = 0.9 / (ray @ n)
    pts, _ = backproject(z, Pinhole(f, f, cx, cy))
    np.testing.assert_allclose(pts.reshape(-1, 3) @ n, 0.9, rtol=0, atol=1e-12)
    pts, fp = backproject(np.full((4, 5), 2.0), Orthographic(0.001, 0.002))
    np.testing.assert_allclose(pts[3, 4], [0.004, 0.006, 2.0])
    np.testing.assert_allclose(fp, np.sqrt(2e-6))


def test_ray_depth_is_converted_to_z():
    f = 100.0
    d = np.full((11, 11), 2.0)
    pts, _ = backproject(d, Pinhole(f, f, 5, 5), depth_is="ray")
    np.testing.assert_allclose(np.linalg.norm(pts, axis=-1), 2.0)



@pytest.mark.parametrize("camera, depth_is, origin", [
    (Pinhole(301.3, 299.7, 29.5, 19.25), "z", (0, 0)), (Pinhole(301.3, 299.7, 29.5, 19.25), "ray", (7, 11)),
    (Orthographic(0.0011, 0.0023), "z", (3, 5))])
def test_backproject_is_the_full_grid_formula_bit_for_bit(camera, depth_is, origin):
    # the broadcast rows/columns against the (H, W) pixel grids of the version before (same bits)
    rng = np.random.default_rng(1)
    depth = rng.uniform(0.3, 2.0, (40, 60))
    depth[rng.random(depth.shape) < 0.2] = np.nan
    rows, cols = np.mgrid[0:40, 0:60].astype(np.float64)
    rows += origin[0]
    cols += origin[1]
    if isinstance(camera, Pinhole):
        a, b = (cols - camera.cx) / camera.fx, (rows - camera.cy) / camera.fy
        z = depth / np.sqrt(1.0 + a * a + b * b) if depth_is == "ray" else depth
        want, want_fp = np.stack([a * z, b * z, z], axis=-1), z / np.sqrt(camera.fx * camera.fy)
    else:
        want = np.stack([cols * camera.dx, rows * camera.dy, depth], axis=-1)
        want_fp = np.where(np.isfinite(depth), np.sqrt(camera.dx * camera.dy), np.nan)
    pts, fp = backproject(depth, camera, origin=origin, depth_is=depth_is)
    np.testing.assert_array_equal(pts, want)
    np.testing.assert_array_equal(fp, want_fp)

def test_roi_crop_keeps_full_frame_intrinsics(make_scan):
    depth = plane_depth(30, 40).astype(np.float32)
    scan = make_scan(depth=depth, texture=rgb_ramp(30, 40), sidecar=(
        "range: range.exr\ntexture: texture.png\ncamera: {fx: 100, fy: 100, cx: 20, cy: 15}\n"
        "roi: {rows: [5, 25], cols: [10, 30]}\n"))
    cap = read_capture(scan)
    assert cap.shape == (20, 20) and cap.meta["roi_origin"] == [5, 10]
    # pixel (0, 0) of the crop is (5, 10) of the frame
    np.testing.assert_allclose(cap.points[0, 0], [(10 - 20) / 100, (5 - 15) / 100, 1.0])
    np.testing.assert_array_equal(np.round(cap.texture[0, 0] * 255), rgb_ramp(30, 40)[5, 10])


def test_invalid_rules_min_max_depth(make_scan):
    d = np.array([[0, 500, 1000, 1500, 2000]] * 4, np.uint16)
    scan = make_scan(png_depth=d, sidecar=(
        "range: depth.png\ndepth_scale: 0.001\ncamera: {pixel_pitch: [0.001, 0.001]}\n"
        "invalid: {min_depth: 0.6, max_depth: 1.5}\n"))
    cap = read_capture(scan)
    np.testing.assert_array_equal(cap.mask[0], [False, False, True, True, False])
    assert np.isnan(cap.points[0, 0]).all()


# --- every validation branch, with its message -------------------------------------------------

def _msg(path, text):
    return re.escape(f"{path}: {text}")


def test_missing_scan_folder(tmp_path):
    with pytest.raises(FileNotFoundError, match=_msg(tmp_path / "nope", "scan folder not found")):
        read_capture(tmp_path / "nope")


def test_missing_sidecar(tmp_path):
    (tmp_path / "s").mkdir()
    with pytest.raises(FileNotFoundError, match=re.escape("sidecar not found (a scan folder needs a scan.yaml)")):
        read_capture(tmp_path / "s")


def test_missing_range_file(make_scan):
    scan = make_scan(sidecar="range: nothere.exr\n")
    with pytest.raises(FileNotFoundError, match=_msg(scan / "nothere.exr", "file not found")):
        read_capture(scan)


def test_corrupt_exr(make_scan):
    scan = make_scan(sidecar="range: range.exr\n")
    (scan / "range.exr").write_bytes(b"not an exr at all" * 20)
    with pytest.raises(ValueError, match=_msg(scan / "range.exr", "not a readable OpenEXR file (corrupt or wrong format)")):
        read_capture(scan)


def test_corrupt_png_depth(make_scan):
    scan = make_scan(sidecar="range: depth.png\ndepth_scale: 0.001\ncamera: {fx: 1, fy: 1, cx: 0, cy: 0}\n")
    (scan / "depth.png").write_bytes(b"\x89PNG garbage")
    with pytest.raises(ValueError, match=_msg(scan / "depth.png", "not a readable image (corrupt or unsupported format)")):
        read_capture(scan)


def test_missing_channel(make_scan):
    scan = make_scan(channels={"R": np.ones((4, 4)), "G": np.ones((4, 4))},
                     sidecar="range: range.exr\nchannel: depth\ncamera: {fx: 1, fy: 1, cx: 0, cy: 0}\n")
    with pytest.raises(ValueError, match=_msg(scan / "range.exr", "missing channel depth (the file has G, R)")):
        read_capture(scan)


def test_ambiguous_channels(make_scan):
    scan = make_scan(channels={"R": np.ones((4, 4)), "G": np.ones((4, 4))},
                     sidecar="range: range.exr\ncamera: {fx: 1, fy: 1, cx: 0, cy: 0}\n")
    with pytest.raises(ValueError, match=_msg(scan / "range.exr", "cannot tell the depth channel among G, R")):
        read_capture(scan)


def test_8bit_depth_is_refused(make_scan):
    scan = make_scan(png_depth=np.full((5, 5), 9, np.uint8),
                     sidecar="range: depth.png\ndepth_scale: 0.001\ncamera: {fx: 1, fy: 1, cx: 0, cy: 0}\n")
    with pytest.raises(ValueError, match=_msg(scan / "depth.png", "expected 16-bit depth, got 8-bit (uint8)")):
        read_capture(scan)


def test_colour_image_as_depth_is_refused(make_scan):
    scan = make_scan(png_depth=np.full((5, 5, 3), 9, np.uint16),
                     sidecar="range: depth.png\ndepth_scale: 0.001\ncamera: {fx: 1, fy: 1, cx: 0, cy: 0}\n")
    with pytest.raises(ValueError, match=_msg(scan / "depth.png", "expected a single-channel depth image, got 3 channels")):
        read_capture(scan)


def test_integer_depth_needs_scale(make_scan):
    scan = make_scan(png_depth=np.full((5, 5), 9, np.uint16), sidecar="range: depth.png\ncamera: {fx: 1, fy: 1, cx: 0, cy: 0}\n")
    with pytest.raises(ValueError, match=_msg(scan / "depth.png", "integer depth needs `depth_scale:` in the sidecar")):
        read_capture(scan)


def test_depth_needs_camera(make_scan):
    scan = make_scan(depth=np.ones((5, 5)), sidecar="range: range.exr\n")
    with pytest.raises(ValueError, match=re.escape("`camera:` is needed to back-project the depth image range.exr")):
        read_capture(scan)


def test_texture_size_mismatch(make_scan):
    scan = make_scan(depth=np.ones((5, 6)), texture=rgb_ramp(6, 5),
                     sidecar="range: range.exr\ntexture: texture.png\ncamera: {fx: 1, fy: 1, cx: 0, cy: 0}\n")
    with pytest.raises(ValueError, match=_msg(scan / "texture.png", "texture is 5x6 (width x height) but the range grid range.exr is 6x5")):
        read_capture(scan)


def test_missing_texture_file(make_scan):
    scan = make_scan(depth=np.ones((5, 6)), sidecar="range: range.exr\ntexture: t.png\ncamera: {fx: 1, fy: 1, cx: 0, cy: 0}\n")
    with pytest.raises(FileNotFoundError, match=_msg(scan / "t.png", "file not found")):
        read_capture(scan)


def test_empty_mask(make_scan):
    scan = make_scan(depth=np.zeros((5, 6)), sidecar="range: range.exr\ncamera: {fx: 1, fy: 1, cx: 0, cy: 0}\n")
    with pytest.raises(ValueError, match=_msg(scan / "range.exr", "no valid pixels after the invalid rules (non-finite, zero)")):
        read_capture(scan)


def test_unknown_range_type(make_scan):
    scan = make_scan(sidecar="range: range.xyz\n")
    with pytest.raises(ValueError, match=re.escape("unknown range file type '.xyz'")):
        read_capture(scan)


def test_roi_outside_grid(make_scan):
    scan = make_scan(depth=np.ones((5, 6)), sidecar=(
        "range: range.exr\ncamera: {fx: 1, fy: 1, cx: 0, cy: 0}\nroi: {rows: [0, 9], cols: [0, 3]}\n"))
    with pytest.raises(ValueError, match=re.escape("roi rows 0:9, cols 0:3 lies outside the 5x6 range grid of range.exr")):
        read_capture(scan)


@pytest.mark.parametrize("text, message", [
    ("texture: t.png\n", ":1: range: required key is missing"),
    ("range: r.exr\nrnage: 1\n", ":2: rnage: unknown key (did you mean `range`?)"),
    ("range: r.exr\ncamera: {fx: abc, fy: 1, cx: 0, cy: 0}\n", ":2: camera.fx: expected a positive number, got 'abc'"),
    ("range: r.exr\ncamera: {fx: -5, fy: 1, cx: 0, cy: 0}\n", ":2: camera.fx: expected a positive number, got -5"),
    ("range: r.exr\ncamera: {fx: 5, fy: 1}\n", ":2: camera: pinhole intrinsics need fx, fy, cx, cy (missing cx, cy)"),
    ("range: r.exr\ncamera: {fx: 5, pixel_pitch: [1, 1]}\n", ":2: camera: give either pinhole intrinsics"),
    ("range: r.exr\ncamera: {pixel_pitch: [1]}\n", ":2: camera.pixel_pitch: expected a list of 2 numbers, got a list"),
    ("range: r.exr\ncamera: {pixel_pitch: [1, 0]}\n", ":2: camera.pixel_pitch[1]: expected a positive number, got 0"),
    ("range: r.exr\ncamera: 5\n", ":2: camera: expected a mapping, got 5"),
    ("range: r.exr\ndepth_scale: '0.001'\n", ":2: depth_scale: expected a positive number, got '0.001'"),
    ("range: r.exr\ndepth_scale: 0\n", ":2: depth_scale: expected a positive number, got 0"),
    ("range: r.exr\ndepth_is: radial\n", ":2: depth_is: expected one of `z`, `ray`, got 'radial'"),
    ("range: r.exr\ninvalid: {zero: no}\n", ":2: invalid.zero: expected true or false, got 'no'"),
    ("range: r.exr\ninvalid: {min_depth: 2, max_depth: 1}\n", ":2: invalid: min_depth (2) must be smaller than max_depth (1)"),
    ("range: r.exr\ninvalid: {max_depht: 1}\n", ":2: invalid.max_depht: unknown key (did you mean `max_depth`?)"),
    ("range: r.exr\nroi: {rows: [5, 2], cols: [0, 3]}\n", ":2: roi.rows: stop (2) must be larger than start (5)"),
    ("range: r.exr\nroi: {rows: [0, 2]}\n", ":2: roi.cols: required key is missing"),
    ("range: r.exr\nroi: {rows: [0, 2], cols: 3}\n", ":2: roi.cols: expected [start, stop], got 3"),
    ("range: 5\n", ":1: range: expected a non-empty string, got 5"),
    ("- a\n- b\n", ":1: expected a mapping, got a list"),
])
def test_sidecar_validation_messages(tmp_path, text, message):
    (tmp_path / "scan.yaml").write_text(text)
    with pytest.raises(ConfigError, match=re.escape(f"{tmp_path / 'scan.yaml'}{message}")):
        read_sidecar(tmp_path)


def test_sidecar_reports_all_problems_together(tmp_path):
    (tmp_path / "scan.yaml").write_text("range: r.exr\ndepth_scale: x\ncamera: {fx: 0, fy: 1, cx: 0, cy: 0}\n")
    with pytest.raises(ConfigError) as info:
        read_sidecar(tmp_path)
    assert [p.path for p in info.value.problems] == ["depth_scale", "camera.fx"]
    assert [p.line for p in info.value.problems] == [2, 3]


def test_sidecar_yaml_traps(tmp_path):
    (tmp_path / "scan.yaml").write_text("range: r.png\ndepth_scale: 1e-3\nname: no\n")
    sc = read_sidecar(tmp_path)
    assert sc.depth_scale == 0.001 and sc.name == "no"
    (tmp_path / "scan.yaml").write_text("range: r.png\nrange: s.png\n")
    with pytest.raises(YamlError, match=re.escape("line 2: duplicate key 'range' (first given on line 1)")):
        read_sidecar(tmp_path)
    (tmp_path / "scan.yaml").write_text("range: [unclosed\n")
    with pytest.raises(YamlError, match="invalid YAML"):
        read_sidecar(tmp_path)
