"""flatscan.run on range captures: every output written, read back, errors naming the stage."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from flatscan.errors import ScanError
from flatscan.formats.images import read_color, read_exr_channels
from flatscan.core.mesh import triangulate_grid
from flatscan.run import process_scan
from tests.conftest import write_scan
from tests.core.test_flatten import SMALL


def small_scan(tmp_path, name="s", N=50):
    r, c = np.mgrid[0:N, 0:N].astype(float)
    x = (c - N / 2) * 0.002
    depth = (0.5 - np.sqrt(0.06 ** 2 - np.clip(x, -0.059, 0.059) ** 2)).astype(np.float32)
    tex = np.stack([c * 5, r * 5, 255 - c * 5], -1).clip(0, 255).astype(np.uint8)
    return write_scan(tmp_path / name, depth=depth, texture=tex, sidecar=(
        "range: range.exr\ntexture: texture.png\ncamera: {pixel_pitch: [0.002, 0.002]}\n"))


def test_process_scan_writes_every_output(tmp_path):
    scan = small_scan(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    summary = process_scan(scan, out, SMALL)
    names = {p.name for p in out.iterdir()}
    assert {"flat_texture.png", "chessboard_overlay.png", "flat_chessboard.png", "st_map.exr", "mesh.obj",
            "mesh.mtl", "landmarks.json", "metrics.json", "geodesic_vs_flat.png", "distortion.png"} <= names
    m = json.loads((out / "metrics.json").read_text())
    assert m["summary"]["n_vertices"] == 2500 == summary["n_vertices"]
    assert 0 <= m["stress1"]["landmark_pairs"] < 0.01
    assert set(m["seconds"]) >= {"read", "mesh", "geodesic", "mds", "interpolate", "refine", "texture", "outputs"}
    ref = m["mds"]["refinement"]  # the default, refine: injective
    assert m["mds"]["refine"] == "injective" and ref["method"] == "injective" and ref["fold_free"] is True
    assert ref["folded_triangles"] == 0 == m["distortion"]["foldovers"] and ref["seconds"] == m["seconds"]["refine"]
    # a cylinder: exact, up to the float32 stencil geometry of the fast marching (1e-7 relative)
    assert ref["stress1_after"] <= ref["stress1_before"] + 1e-7 and m["quality"]["verdict"] == "ok"
    st = read_exr_channels(out / "st_map.exr")
    assert st["S"].shape == (50, 50) and np.isfinite(st["S"]).all()
    lm = json.loads((out / "landmarks.json").read_text())
    assert len(lm["landmarks"]) == 81 and lm["missing_nodes"] == []
    flat_tex = read_color(out / "flat_texture.png")
    assert flat_tex.shape[0] > 10


def test_textured_obj_round_trip_in_trimesh(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    scan = small_scan(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    process_scan(scan, out, dataclasses.replace(SMALL, outputs=("mesh",)))
    tm = trimesh.load(out / "mesh.obj", process=False, maintain_order=True)
    uv = tm.visual.uv
    assert uv.shape == (2500, 2) and (uv >= 0).all() and (uv <= 1).all()
    img = np.asarray(tm.visual.material.image.convert("RGB"), dtype=float)
    h, w = img.shape[:2]
    # sample the texture at each vertex's uv (v = 0 at the bottom row) and compare with the capture
    cols = np.clip(np.round(uv[:, 0] * w - 0.5).astype(int), 0, w - 1)
    rows = np.clip(np.round((1 - uv[:, 1]) * h - 0.5).astype(int), 0, h - 1)
    got = img[rows, cols]
    cap_tex = read_color(scan / "texture.png") * 255
    from flatscan.sources.range import read_capture

    cap = read_capture(scan)
    mesh = triangulate_grid(cap.points, cap.mask, footprint=cap.footprint)
    want = cap_tex[mesh.vertex_pixel[:, 0], mesh.vertex_pixel[:, 1]]
    np.testing.assert_allclose(tm.vertices, mesh.V, atol=1e-6)
    interior = (mesh.vertex_pixel > 2).all(1) & (mesh.vertex_pixel < 47).all(1)
    assert np.median(np.abs(got - want)[interior]) <= 3
    assert np.percentile(np.abs(got - want)[interior], 95) <= 12


def test_scan_errors_name_the_stage(tmp_path):
    scan = write_scan(tmp_path / "empty", depth=np.zeros((10, 10), np.float32),
                      sidecar="range: range.exr\ncamera: {pixel_pitch: [0.001, 0.001]}\n")
    with pytest.raises(ScanError, match=r"empty: read: .*no valid pixels"):
        process_scan(scan, tmp_path, SMALL)
