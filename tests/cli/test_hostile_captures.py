"""Issue 25, items 9 and 10b: cameras no scanner has, refused like depths beyond 10 km (exit, message, tree kept)."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan import synthetic
from flatscan.cli import main
from flatscan.formats.images import write_exr
from tests.cli.hostile import changed, snapshot


def _depth_scan(folder, camera: str, depth_is: str = "z"):
    """A 24 x 32 depth image of a plane 1 m away, with the given camera line."""
    folder.mkdir()
    write_exr(folder / "depth.exr", {"Z": np.full((24, 32), 1.0, np.float32)})
    (folder / "scan.yaml").write_text(f"range: depth.exr\nchannel: Z\ndepth_is: {depth_is}\ncamera: {camera}\n")
    return folder


@pytest.mark.parametrize("camera, span", [
    ("{fx: 1.0e-9, fy: 1.0e-9, cx: 16, cy: 12}", "3.1e+10"),
    ("{pixel_pitch: [1000, 1000]}", "3.1e+04"),
])
def test_a_surface_wider_than_10_km_is_refused(tmp_path, capsys, camera, span):
    scan = _depth_scan(tmp_path / "s", camera)
    before = snapshot(tmp_path)
    assert main(["flatten", str(scan), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err.strip().splitlines()[-1]  # after the progress line of the read stage
    assert err.startswith(f"flatscan flatten: error: s: read: {scan / 'scan.yaml'}: the surface is {span} m across, "
                          "beyond the 10000 m no range sensor sees; check camera: {"), err
    assert err.endswith("(fx, fy in pixels; pixel_pitch in metres) and depth_scale"), err
    assert changed(before, snapshot(tmp_path)) == []


def test_a_plausible_camera_still_reads(tmp_path):
    scan = _depth_scan(tmp_path / "s", "{fx: 500, fy: 500, cx: 16, cy: 12}")
    from flatscan.sources.range.capture import read_capture

    cap = read_capture(scan)
    assert np.nanmax(np.abs(cap.points[..., 0])) < 0.05


def test_depth_is_ray_with_an_orthographic_camera_does_not_validate(tmp_path, capsys):
    scan = _depth_scan(tmp_path / "s", "{pixel_pitch: [0.001, 0.001]}", depth_is="ray")
    cfg = tmp_path / "batch.yaml"
    cfg.write_text("scans: [s]\nout: o\n")
    before = snapshot(tmp_path)
    assert main(["validate", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert (f"{scan / 'scan.yaml'}:3: depth_is: `ray` needs a pinhole camera {{fx, fy, cx, cy}}; an orthographic "
            "camera's rays are parallel to z (use `depth_is: z`)") in err, err
    assert changed(before, snapshot(tmp_path)) == []


def test_an_anisotropic_camera_is_told_the_depth_jump_cut_removed_everything(tmp_path, capsys):
    scan = _depth_scan(tmp_path / "s", "{fx: 5, fy: 500, cx: 16, cy: 12}")
    before = snapshot(tmp_path)
    assert main(["flatten", str(scan), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err == ("flatscan flatten: error: s: mesh: no triangle survives the depth-jump cut: each of the 1426 "
                   "triangles of valid pixels has an edge longer than 5 pixel footprints (mesh.jump_factor); pixels "
                   "much longer one way than the other (a camera with fx and fy far apart) or a wrong footprint make "
                   "every edge a jump: check the camera, or raise mesh.jump_factor"), err
    assert changed(before, snapshot(tmp_path)) == []


def test_a_grey_and_alpha_png_depth_is_told_as_two_channels(tmp_path, capsys):
    import cv2

    folder = tmp_path / "s"
    folder.mkdir()
    img = np.zeros((24, 32, 4), np.uint16)
    img[..., :3] = 1000
    img[..., 3] = 65535
    la = np.stack([img[..., 0], img[..., 3]], axis=-1).astype(">u2")  # a 16-bit grey + alpha PNG, by hand
    import struct
    import zlib

    raw = b"".join(b"\0" + la[r].tobytes() for r in range(24))
    chunk = lambda t, d: struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 32, 24, 16, 4, 0, 0, 0)) + \
        chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
    (folder / "depth.png").write_bytes(png)
    assert cv2.imread(str(folder / "depth.png"), cv2.IMREAD_UNCHANGED).shape[2] == 4  # what a decoder makes of it
    (folder / "scan.yaml").write_text("range: depth.png\ndepth_scale: 0.001\ncamera: {fx: 500, fy: 500, cx: 16, cy: 12}\n")
    before = snapshot(tmp_path)
    assert main(["flatten", str(folder), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err == (f"flatscan flatten: error: s: read: {folder / 'depth.png'}: expected a single-channel depth image, "
                   "got 2 channels (Y, A) (grey and alpha: save the depth without an alpha channel)"), err
    assert changed(before, snapshot(tmp_path)) == []
