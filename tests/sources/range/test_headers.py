"""check_capture_headers: every fault a run finds in a file, found from the headers, same words.

Issue 13, items 7 (sizes refused before decoding), 8 (header checks), 10 (truncated EXR named).
"""

from __future__ import annotations

import re
import struct
import zlib

import cv2
import numpy as np
import pytest

from flatscan.formats.headers import DEFAULT_MAX_PIXELS
from flatscan.sources.range import check_capture_headers, read_capture, read_sidecar
from tests.conftest import plane_depth

PINHOLE = "camera: {fx: 500, fy: 500, cx: 20, cy: 15}\n"


def run_error(scan) -> str:
    with pytest.raises(ValueError) as info:
        read_capture(scan)
    return str(info.value)


def bomb_png(path, width=30000, height=30000):
    """A valid PNG header declaring width x height grey pixels, with a tiny (wrong) payload."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    ihdr = struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64))
                     + chunk(b"IEND", b""))


def test_a_good_scan_has_no_problem(make_scan):
    scan = make_scan(depth=plane_depth(30, 40).astype(np.float32), texture=np.zeros((30, 40, 3), np.uint8),
                     sidecar="range: range.exr\ntexture: texture.png\n" + PINHOLE)
    assert check_capture_headers(read_sidecar(scan)) == []


def test_truncated_exr_is_named_and_called_truncated(make_scan):
    scan = make_scan(depth=np.random.default_rng(0).random((64, 40)).astype(np.float32),
                     sidecar="range: range.exr\n" + PINHOLE)
    rng = scan / "range.exr"
    data = rng.read_bytes()
    rng.write_bytes(data[:len(data) // 2])
    expected = (f"{rng}: truncated or corrupt OpenEXR file (a chunk lies beyond the end of the file "
                f"({len(data) // 2} bytes))")
    assert check_capture_headers(read_sidecar(scan)) == [expected]
    assert run_error(scan) == expected  # not "Invalid part index '0': file has 0 parts"


def test_bogus_exr_data_window(make_scan):
    scan = make_scan(depth=plane_depth(30, 40).astype(np.float32), sidecar="range: range.exr\n" + PINHOLE)
    rng = scan / "range.exr"
    data = bytearray(rng.read_bytes())
    at = data.index(b"dataWindow\0box2i\0") + len(b"dataWindow\0box2i\0") + 4
    data[at:at + 16] = struct.pack("<iiii", 0, 0, -5, 29)  # xMax < xMin
    rng.write_bytes(bytes(data))
    expected = f"{rng}: truncated or corrupt OpenEXR file (bogus data window (0, 0) - (-5, 29))"
    assert check_capture_headers(read_sidecar(scan)) == [expected]
    assert run_error(scan) == expected


@pytest.mark.parametrize("image, sidecar, message", [
    (np.full((20, 30), 100, np.uint8), "depth_scale: 0.001\n",
     "expected 16-bit depth, got 8-bit (uint8): 8 bits cannot hold scanner depth; export the raw 16-bit depth"),
    (np.full((20, 30, 3), 100, np.uint16), "depth_scale: 0.001\n",
     "expected a single-channel depth image, got 3 channels (is this the colour image?)"),
    (np.full((20, 30), 1000, np.uint16), "",
     "integer depth needs `depth_scale:` in the sidecar (file units to metres, e.g. 0.001 for mm, "
     "0.0002 for 5000 per metre)"),
])
@pytest.mark.parametrize("suffix", [".png", ".tif"])
def test_depth_image_kind_problems(make_scan, image, sidecar, message, suffix):
    scan = make_scan(sidecar=f"range: depth{suffix}\n" + sidecar + PINHOLE)
    cv2.imwrite(str(scan / f"depth{suffix}"), image)
    expected = f"{scan / f'depth{suffix}'}: {message}"
    assert check_capture_headers(read_sidecar(scan)) == [expected]
    assert run_error(scan) == expected


def test_texture_size_and_roi_against_the_range_grid(make_scan):
    scan = make_scan(depth=plane_depth(30, 40).astype(np.float32), texture=np.zeros((31, 40, 3), np.uint8),
                     sidecar="range: range.exr\ntexture: texture.png\nroi: {rows: [0, 35], cols: [0, 10]}\n"
                             + PINHOLE)
    sc = read_sidecar(scan)
    assert check_capture_headers(sc) == [
        f"{scan / 'texture.png'}: texture is 40x31 (width x height) but the range grid range.exr is 40x30; "
        "they must be registered on the same grid",
        f"{scan / 'scan.yaml'}: roi rows 0:35, cols 0:10 lies outside the 30x40 range grid of range.exr"]
    assert run_error(scan) == check_capture_headers(sc)[1]  # the run stops at the first


def test_missing_camera_and_exr_channels(make_scan):
    scan = make_scan(channels={"A": np.ones((5, 6), np.float32), "B": np.ones((5, 6), np.float32)},
                     sidecar="range: range.exr\n")
    rng = scan / "range.exr"
    expected = (f"{rng}: cannot tell the depth channel among A, B; name it with `channel:` in the sidecar "
                "(or give X, Y, Z channels)")
    assert check_capture_headers(read_sidecar(scan)) == [expected] and run_error(scan) == expected
    (scan / "scan.yaml").write_text("range: range.exr\nchannel: B\n")
    expected = (f"{scan / 'scan.yaml'}: `camera:` is needed to back-project the depth image range.exr "
                "(pinhole {fx, fy, cx, cy} or {pixel_pitch: [dx, dy]})")
    assert check_capture_headers(read_sidecar(scan)) == [expected] and run_error(scan) == expected


def test_bomb_png_refused_before_decoding(make_scan):
    """Item 7: a few bytes declaring 30000x30000 16-bit pixels (1.8 GB) never reach the decoder."""
    scan = make_scan(sidecar="range: depth.png\ndepth_scale: 0.001\n" + PINHOLE)
    bomb_png(scan / "depth.png")
    assert (scan / "depth.png").stat().st_size < 200
    expected = (f"{scan / 'depth.png'}: the image declares 30000x30000 pixels (width x height), 900,000,000 "
                f"in all, above the limit of {DEFAULT_MAX_PIXELS:,} (the sidecar key max_pixels); refused "
                "before decoding")
    assert check_capture_headers(read_sidecar(scan)) == [expected]
    assert run_error(scan) == expected
    # as a texture too, and the limit is the sidecar's setting
    scan2 = make_scan("s2", depth=plane_depth(30, 40).astype(np.float32),
                      sidecar="range: range.exr\ntexture: t.png\nmax_pixels: 1000\n" + PINHOLE)
    bomb_png(scan2 / "t.png", 40, 30)
    problems = check_capture_headers(read_sidecar(scan2))
    assert problems == [f"{scan2 / 'range.exr'}: the image declares 40x30 pixels (width x height), 1,200 in all, "
                        "above the limit of 1,000 (the sidecar key max_pixels); refused before decoding",
                        f"{scan2 / 't.png'}: the image declares 40x30 pixels (width x height), 1,200 in all, "
                        "above the limit of 1,000 (the sidecar key max_pixels); refused before decoding"]


def test_bomb_tiff_texture_no_decompression_bomb_error(make_scan, tmp_path):
    """Pillow's DecompressionBombError (TIFF, JPEG headers) never escapes: it is a clean refusal."""
    scan = make_scan(depth=plane_depth(30, 40).astype(np.float32),
                     sidecar="range: range.exr\ntexture: t.tif\n" + PINHOLE)
    tif = np.zeros((30, 40), np.uint8)
    cv2.imwrite(str(scan / "t.tif"), tif)
    data = bytearray((scan / "t.tif").read_bytes())
    # patch ImageWidth/ImageLength (tags 256, 257) of the first IFD to 30000 x 30000
    (ifd,) = struct.unpack("<I", data[4:8])
    (n,) = struct.unpack("<H", data[ifd:ifd + 2])
    for k in range(n):
        e = ifd + 2 + 12 * k
        tag, typ = struct.unpack("<HH", data[e:e + 4])
        if tag in (256, 257):
            data[e + 8:e + 12] = struct.pack("<I", 30000) if typ == 4 else struct.pack("<HH", 30000, 0)
    (scan / "t.tif").write_bytes(bytes(data))
    problems = check_capture_headers(read_sidecar(scan))
    assert len(problems) == 1 and re.match(
        re.escape(f"{scan / 't.tif'}: the image declares ") + r".* refused before decoding$", problems[0])
    assert run_error(scan) == problems[0]


def test_missing_and_unknown_files(make_scan):
    scan = make_scan(sidecar="range: range.exr\ntexture: nope.png\n" + PINHOLE)
    assert check_capture_headers(read_sidecar(scan)) == [f"{scan / 'range.exr'}: file not found",
                                                         f"{scan / 'nope.png'}: file not found"]
    (scan / "scan.yaml").write_text("range: range.xyz\n")
    assert check_capture_headers(read_sidecar(scan)) == [
        f"{scan / 'range.xyz'}: unknown range file type '.xyz' (expected one of .exr, .obj, .pcd, .ply, .png, "
        ".tif, .tiff)"]


def test_type_of_the_argument():
    with pytest.raises(TypeError, match=r"^sidecar: expected a Sidecar, got str$"):
        check_capture_headers("scan.yaml")
