"""Image writers: every EXR compression is lossless, PNG round trips and compresses."""

from __future__ import annotations

import re

import cv2
import numpy as np
import pytest

from flatscan.formats.images import EXR_COMPRESSIONS, read_exr_channels, read_image, write_exr, write_png


@pytest.mark.parametrize("compression", sorted(EXR_COMPRESSIONS))
def test_exr_round_trip_is_exact_for_every_compression(tmp_path, compression):
    rng = np.random.default_rng(3)
    S = rng.standard_normal((37, 53)).astype(np.float32)
    S[rng.random(S.shape) < 0.4] = np.nan
    T = np.linspace(-1, 1, 37 * 53, dtype=np.float32).reshape(37, 53)
    write_exr(tmp_path / "st.exr", {"S": S, "T": T}, compression=compression)
    back = read_exr_channels(tmp_path / "st.exr")
    np.testing.assert_array_equal(back["S"], S.astype(np.float64))
    np.testing.assert_array_equal(back["T"], T.astype(np.float64))


def test_exr_default_is_uncompressed_and_smallest_is_not(tmp_path):
    T = np.tile(np.float32([0.0, 1.0]), (64, 32))  # compresses to almost nothing
    write_exr(tmp_path / "a.exr", {"T": T})
    write_exr(tmp_path / "b.exr", {"T": T}, compression="zip")
    assert (tmp_path / "a.exr").stat().st_size > T.nbytes > 10 * (tmp_path / "b.exr").stat().st_size


def test_exr_compression_validated(tmp_path):
    with pytest.raises(ValueError, match=re.escape("compression: expected one of none, zip, zips, piz, rle, got 'b44'")):
        write_exr(tmp_path / "a.exr", {"T": np.zeros((2, 2))}, compression="b44")


def test_png_round_trip_and_encoding(tmp_path):
    rng = np.random.default_rng(4)
    img = (rng.random((40, 30, 4)) * 255).astype(np.uint8)
    write_png(tmp_path / "a.png", img)
    back = read_image(tmp_path / "a.png")
    np.testing.assert_array_equal(cv2.cvtColor(back, cv2.COLOR_BGRA2RGBA), img)
    flat = np.zeros((400, 300, 3), np.uint8)  # runs compress
    write_png(tmp_path / "b.png", flat)
    assert (tmp_path / "b.png").stat().st_size < flat.nbytes / 100
