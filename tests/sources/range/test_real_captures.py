"""Real captures from ../shared/scans load through sidecars written to a temporary folder."""

from __future__ import annotations

import cv2
import numpy as np

from flatscan.sources.range import read_capture
from flatscan.core.mesh import triangulate_grid


def _raw(path):
    return cv2.imread(str(path), cv2.IMREAD_UNCHANGED)


def _sidecar(tmp_path, text):  # absolute paths into ../shared/scans, read with allow_outside_paths
    (tmp_path / "scan.yaml").write_text(text)
    return tmp_path


def _check(cap, raw, scale):
    valid = raw > 0
    assert cap.mask.sum() == valid.sum()
    np.testing.assert_allclose(np.nanmin(cap.depth), raw[valid].min() * scale)
    np.testing.assert_allclose(np.nanmax(cap.depth), raw[valid].max() * scale)
    mesh = triangulate_grid(cap.points, cap.mask, footprint=cap.footprint)
    # every vertex is a valid pixel, and the mesh keeps most of a real frame's valid pixels
    assert mesh.n_vertices <= valid.sum()
    assert cap.mask[tuple(mesh.vertex_pixel.T)].all()
    return mesh


def test_tum_frame_5000_per_metre(shared_scans, tmp_path):
    src = shared_scans / "tum-rgbd-frame"
    scan = _sidecar(tmp_path, f"range: {src / 'TUM_depth.png'}\ndepth_scale: 0.0002\n"
                              f"texture: {src / 'TUM_color.png'}\n"
                              "camera: {fx: 525, fy: 525, cx: 319.5, cy: 239.5}\n")
    cap = read_capture(scan, allow_outside_paths=True)  # the shared captures lie elsewhere
    raw = _raw(src / "TUM_depth.png")
    assert raw.dtype == np.uint16 and cap.shape == (480, 640)
    mesh = _check(cap, raw, 0.0002)
    assert mesh.n_vertices > 0.3 * (raw > 0).sum()


def test_openni_tiff_frame_mm(shared_scans, tmp_path):
    src = shared_scans / "pcl-openni-rgbd"
    stem = "frame_20121214T142255.814212"
    scan = _sidecar(tmp_path, f"range: {src / (stem + '_depth.tiff')}\ndepth_scale: 0.001\n"
                              f"texture: {src / (stem + '_rgb.tiff')}\n"
                              "camera: {fx: 525, fy: 525, cx: 320, cy: 240}\n")
    cap = read_capture(scan, allow_outside_paths=True)  # the shared captures lie elsewhere
    raw = _raw(src / (stem + "_depth.tiff"))
    _check(cap, raw, 0.001)
    assert 0.85 < cap.mask.mean() < 0.9  # SOURCE.md: ~88 % valid
    assert np.nanmax(cap.depth) == 1.713


def test_biwi_face_depth_mm(shared_scans, tmp_path):
    src = shared_scans / "biwi-kinect-face"
    fx, fy, cx, cy = map(float, (src / "intrinsics.txt").read_text().split())
    scan = _sidecar(tmp_path, f"range: {src / 'depth' / 'frame_00000.png'}\ndepth_scale: 0.001\n"
                              f"camera: {{fx: {fx}, fy: {fy}, cx: {cx}, cy: {cy}}}\n")
    cap = read_capture(scan, allow_outside_paths=True)  # the shared captures lie elsewhere
    raw = _raw(src / "depth" / "frame_00000.png")
    mesh = _check(cap, raw, 0.001)
    assert 0.15 < cap.mask.mean() < 0.21  # ~18 % valid: only the person
    assert 0.7 < np.nanmedian(cap.depth) < 1.0
    # Kinect at ~0.87 m: a pixel is ~1.5 mm on the surface
    assert 1.2e-3 < np.nanmedian(cap.footprint) < 1.8e-3
    assert mesh.component_sizes[0] == mesh.n_vertices
