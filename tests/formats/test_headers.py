"""Image headers read without decoding: sizes, channels and sample types of PNG, TIFF, JPEG and EXR."""

from __future__ import annotations

import os
import struct

import cv2
import numpy as np
import pytest

from flatscan.formats.headers import (
    DEFAULT_MAX_PIXELS, ImageHeader, ImageTooLarge, excerpt, exr_header, image_header, require_regular_file,
)
from flatscan.formats.images import read_color, read_exr_channels, read_image, write_exr
from flatscan.formats.units import UNITS, metres_per_unit
from tests.sources.range.test_headers import bomb_png


@pytest.mark.parametrize("name, image, channels, dtype", [
    ("g8.png", np.zeros((5, 7), np.uint8), ("Y",), "uint8"),
    ("g16.png", np.zeros((5, 7), np.uint16), ("Y",), "uint16"),
    ("c8.png", np.zeros((5, 7, 3), np.uint8), ("R", "G", "B"), "uint8"),
    ("c16a.png", np.zeros((5, 7, 4), np.uint16), ("R", "G", "B", "A"), "uint16"),
    ("g16.tif", np.zeros((5, 7), np.uint16), ("Y",), "uint16"),
    ("f32.tif", np.zeros((5, 7), np.float32), ("Y",), "float32"),
    ("c16.tif", np.zeros((5, 7, 3), np.uint16), ("R", "G", "B"), "uint16"),
    ("c8.jpg", np.zeros((5, 7, 3), np.uint8), ("R", "G", "B"), "uint8"),
])
def test_header_matches_what_the_decoder_returns(tmp_path, name, image, channels, dtype):
    p = tmp_path / name
    assert cv2.imwrite(str(p), image)
    hdr = image_header(p)
    assert (hdr.height, hdr.width, hdr.channels, hdr.dtype) == (5, 7, channels, dtype)
    full = read_image(p)
    assert full.shape[:2] == hdr.shape and str(full.dtype) == dtype
    assert (1 if full.ndim == 2 else full.shape[2]) == len(channels)


def test_exr_header_channels_and_types(tmp_path):
    p = tmp_path / "a.exr"
    write_exr(p, {"Z": np.ones((6, 9)), "A": np.zeros((6, 9))})
    assert exr_header(p) == ImageHeader(6, 9, ("A", "Z"), "float32", "exr", ("float32", "float32"))
    write_exr(p, {"Z": np.ones((6, 9))}, half=True)
    assert image_header(p).channel_types == ("float16",)


def test_every_cut_of_an_exr_is_refused_by_its_header(tmp_path):
    """No prefix of a valid EXR passes the header check, and none reaches OpenEXR's decoder."""
    p = tmp_path / "a.exr"
    write_exr(p, {"Z": np.random.default_rng(1).random((40, 30))})
    data = p.read_bytes()
    cut = tmp_path / "cut.exr"
    for n in list(range(0, 400, 7)) + list(range(400, len(data), max(len(data) // 40, 1))):
        cut.write_bytes(data[:n])
        with pytest.raises(ValueError, match=r"cut.exr: (truncated or corrupt|not a readable) OpenEXR file"):
            read_exr_channels(cut)
    cut.write_bytes(data)
    assert read_exr_channels(cut)["Z"].shape == (40, 30)


def test_limits_refuse_before_decoding(tmp_path):
    p = tmp_path / "bomb.png"
    bomb_png(p, 20000, 10001)
    with pytest.raises(ImageTooLarge, match=r"bomb.png: the image declares 20000x10001 pixels \(width x height\), "
                                            r"200,020,000 in all, above the limit of 100,000,000"):
        image_header(p)
    with pytest.raises(ImageTooLarge):
        read_color(p)
    assert image_header(p, max_pixels=300_000_000).shape == (10001, 20000)
    assert DEFAULT_MAX_PIXELS == 100_000_000


def test_only_regular_files(tmp_path):
    os.mkfifo(tmp_path / "f.png")
    with pytest.raises(ValueError, match=r"f.png: not a regular file \(a FIFO\); only regular files are read$"):
        read_image(tmp_path / "f.png")
    with pytest.raises(ValueError, match=r": not a regular file \(a folder\)"):
        require_regular_file(tmp_path)
    with pytest.raises(FileNotFoundError, match=r"nope.png: file not found$"):
        image_header(tmp_path / "nope.png")
    (tmp_path / "x.png").write_bytes(b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + b"IHDX" + b"\0" * 20)
    with pytest.raises(ValueError, match=r"x.png: not a readable PNG file \(truncated or corrupt header\)$"):
        image_header(tmp_path / "x.png")


def test_excerpt_and_units():
    assert excerpt("a\n  b\tc") == "a b c"
    assert excerpt("x" * 500, 20) == "x" * 17 + "..."
    assert UNITS["mm"] == 1e-3 and metres_per_unit("in") == 0.0254
    from flatscan.config import mesh_options
    from flatscan.sources.range import sidecar_keys

    assert mesh_options.UNITS is UNITS and sidecar_keys.UNITS is UNITS  # one table
    with pytest.raises(ValueError, match=r"^units: expected one of m, cm, mm, um, in, ft, got 'yd'$"):
        metres_per_unit("yd")


def test_a_multi_part_exr_is_refused_naming_its_parts(tmp_path):
    """Issue 25 item 12: the depth in part 2 was read from part 0, and the message said nothing of parts."""
    import OpenEXR
    import numpy as np
    import pytest

    from flatscan.formats.headers import exr_header

    def part(name, chans):
        h = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
        return OpenEXR.Part(h, {c: np.zeros((4, 5), np.float32) for c in chans}, name)

    p = tmp_path / "multi.exr"
    with OpenEXR.File([part("rgb", "RGB"), part("normals", "N"), part("depth", "Z")]) as f:
        f.write(str(p))
    with pytest.raises(ValueError) as info:
        exr_header(p)
    assert str(info.value) == (f"{p}: a multi-part OpenEXR file (3 parts: rgb [B, G, R]; normals [N]; depth [Z]); "
                               "flatscan reads single-part files: save the part with the depth (or X, Y, Z) as its "
                               "own EXR")
    one = tmp_path / "one.exr"
    with OpenEXR.File([part("depth", "Z")]) as f:
        f.write(str(one))
    assert exr_header(one).channels == ("Z",)
