"""Hostile and impossible inputs (issue 13, items 6, 9, 10): clean errors, short excerpts, no hang."""

from __future__ import annotations

import os
import warnings

import numpy as np
import pytest
import yaml

from flatscan.config.schema import ConfigError
from flatscan.sources.range import check_capture_headers, read_capture, read_sidecar
from flatscan.sources.range.sidecar import parse_sidecar
from tests.conftest import plane_depth

PINHOLE = "camera: {fx: 500, fy: 500, cx: 20, cy: 15}\n"


def test_mixed_sign_depth_is_an_error_with_the_count(make_scan):
    d = plane_depth(30, 40, z0=0.8).astype(np.float32)
    d[:, :20] *= -1  # half the surface behind the camera
    scan = make_scan(depth=d, sidecar="range: range.exr\n" + PINHOLE)
    with pytest.raises(ValueError) as info:
        read_capture(scan)
    assert str(info.value) == (
        f"{scan / 'range.exr'}: 600 of 1200 valid pixels have negative depth (down to -0.8 m), which a pinhole "
        "camera cannot see; check the export and depth_scale, or drop them with `invalid: {min_depth: ...}` "
        "in the sidecar")
    # an explicit rule drops them, and says how many
    (scan / "scan.yaml").write_text("range: range.exr\ninvalid: {min_depth: 0.1}\n" + PINHOLE)
    cap = read_capture(scan)
    assert cap.mask.sum() == 600 and not cap.mask[:, :20].any()
    assert cap.meta["invalid_counts"] == {"non_finite": 0, "zero": 0, "below_min_depth": 600}


def test_negative_depth_all_over_is_named_not_a_triangulation_failure(make_scan):
    scan = make_scan(depth=-plane_depth(30, 40).astype(np.float32), sidecar="range: range.exr\n" + PINHOLE)
    with pytest.raises(ValueError, match=r"1200 of 1200 valid pixels have negative depth \(down to -1 m\)"):
        read_capture(scan)


def test_absurd_depth_is_an_error_and_no_runtime_warning_leaks(make_scan):
    d = plane_depth(30, 40).astype(np.float32)
    d[3, 4] = 1e30
    scan = make_scan(depth=d, sidecar="range: range.exr\n" + PINHOLE)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError) as info:
            read_capture(scan)
    assert str(info.value) == (
        f"{scan / 'range.exr'}: 1 of 1200 valid pixels have a depth beyond 10000 m (up to 1e+30 m); check "
        "depth_scale, or drop them with `invalid: {max_depth: ...}` in the sidecar")
    (scan / "scan.yaml").write_text("range: range.exr\ninvalid: {max_depth: 5}\n" + PINHOLE)
    cap = read_capture(scan)
    assert not cap.mask[3, 4] and cap.meta["invalid_counts"]["above_max_depth"] == 1


def test_orthographic_grids_may_have_negative_z(make_scan):
    scan = make_scan(depth=plane_depth(10, 12, z0=-0.5).astype(np.float32),
                     sidecar="range: range.exr\ncamera: {pixel_pitch: [0.001, 0.001]}\n")
    assert read_capture(scan).mask.all()


def test_fifo_sidecar_and_fifo_range_do_not_hang(tmp_path):
    os.mkfifo(tmp_path / "scan.yaml")
    with pytest.raises(ValueError, match=r"scan.yaml: not a regular file \(a FIFO\); only regular files are read$"):
        read_sidecar(tmp_path)
    scan = tmp_path / "s"
    scan.mkdir()
    (scan / "scan.yaml").write_text("range: depth.png\ndepth_scale: 0.001\n" + PINHOLE)
    os.mkfifo(scan / "depth.png")
    msg = f"{scan / 'depth.png'}: not a regular file (a FIFO); only regular files are read"
    assert check_capture_headers(read_sidecar(scan)) == [msg]
    with pytest.raises(ValueError, match="^" + msg.replace("(", r"\(").replace(")", r"\)") + "$"):
        read_capture(scan)


def test_sidecar_linked_out_of_the_folder_is_not_echoed(tmp_path):
    secret = tmp_path / "elsewhere" / "passwd"
    secret.parent.mkdir()
    text = "".join(f"user{i}:x:{i}:{i}::/home/user{i}:/bin/sh\n" for i in range(5000))
    secret.write_text(text)
    scan = tmp_path / "scan"
    scan.mkdir()
    (scan / "scan.yaml").symlink_to(secret)
    with pytest.raises(ValueError) as info:
        read_sidecar(scan)
    assert str(info.value) == (f"{scan / 'scan.yaml'}: the sidecar is a link to a file outside its scan folder; "
                               "copy the file into the scan folder, or run the scan from a batch config with "
                               "`allow_outside_paths: true` (the command line has no such flag)")
    # allowed, or a plain file of text: the message quotes a short excerpt, never the whole file
    for target in (scan, secret):
        with pytest.raises(ValueError) as info:  # refused where every YAML file is read (issue 25)
            read_sidecar(target, allow_outside_paths=True)
        assert len(str(info.value)) < 250 and "user4999" not in str(info.value)
        assert f"expected a mapping of keys (a YAML config), got a text of {len(text)} characters" in str(info.value)


@pytest.mark.parametrize("where", ["dotdot", "absolute", "symlink"])
def test_range_and_texture_must_stay_in_the_scan_folder(tmp_path, where):
    outside = tmp_path / "outside"
    outside.mkdir()
    from flatscan.formats.images import write_exr, write_png

    write_exr(outside / "range.exr", {"Z": plane_depth(30, 40).astype(np.float32)})
    write_png(outside / "tex.png", np.zeros((30, 40, 3), np.uint8))
    scan = tmp_path / "scan"
    scan.mkdir()
    if where == "dotdot":
        rng, tex = "../outside/range.exr", "../outside/tex.png"
    elif where == "absolute":
        rng, tex = str(outside / "range.exr"), str(outside / "tex.png")
    else:
        (scan / "r.exr").symlink_to(outside / "range.exr")
        (scan / "t.png").symlink_to(outside / "tex.png")
        rng, tex = "r.exr", "t.png"
    (scan / "scan.yaml").write_text(f"range: {rng}\ntexture: {tex}\n" + PINHOLE)
    with pytest.raises(ConfigError) as info:
        read_sidecar(scan)  # a folder read on its own (flatten, inspect): no batch switch to name
    hint = ("copy the file into the scan folder, or run the scan from a batch config with "
            "`allow_outside_paths: true` (the command line has no such flag)")
    assert str(info.value) == (
        f"{scan / 'scan.yaml'}:1: range: {rng} leaves the scan folder {scan} (it resolves to "
        f"{outside / 'range.exr'}); {hint}\n"
        f"{scan / 'scan.yaml'}:2: texture: {tex} leaves the scan folder {scan} (it resolves to "
        f"{outside / 'tex.png'}); {hint}")
    with pytest.raises(ConfigError) as info:  # read for a batch config: its switch is named
        parse_sidecar(yaml.safe_load((scan / "scan.yaml").read_text()), scan / "scan.yaml")
    assert str(info.value).count("; set `allow_outside_paths: true` in the batch config to read it") == 2
    cap = read_capture(scan, allow_outside_paths=True)
    assert cap.mask.all()
    assert cap.meta["resolved_paths"] == {"range": str(outside / "range.exr"), "texture": str(outside / "tex.png")}


def test_a_symlink_inside_the_folder_is_fine(make_scan):
    scan = make_scan(depth=plane_depth(30, 40).astype(np.float32), sidecar="range: r.exr\n" + PINHOLE)
    (scan / "r.exr").symlink_to(scan / "range.exr")
    cap = read_capture(scan)
    assert cap.meta["resolved_paths"] == {"range": str(scan / "range.exr")}
