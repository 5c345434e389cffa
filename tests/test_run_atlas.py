"""flatten_scan on surfaces that are no disk: an atlas by default, read back from mesh.obj and checked."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from flatscan import synthetic
from flatscan.config.settings import settings_from
from flatscan.core.atlas.overlap import texel_cover_counts
from flatscan.core.geometry import signed_areas
from flatscan.formats.images import read_color, read_image, write_png
from flatscan.run import process_mesh_file
from flatscan.sources.mesh.meshfile import write_ply

FAST = settings_from({"metrics": {"pair_samples": 2000}})


def _read_obj(path):
    """v, vt and f (v/vt indices, 0-based) of an OBJ written by flatscan."""
    V, VT, Fv, Ft = [], [], [], []
    for line in path.read_text().splitlines():
        p = line.split()
        if not p:
            continue
        if p[0] == "v":
            V.append([float(x) for x in p[1:4]])
        elif p[0] == "vt":
            VT.append([float(x) for x in p[1:3]])
        elif p[0] == "f":
            Fv.append([int(c.split("/")[0]) - 1 for c in p[1:4]])
            Ft.append([int(c.split("/")[1]) - 1 for c in p[1:4]])
    return np.array(V), np.array(VT), np.array(Fv), np.array(Ft)


def _judge(out):
    """What a user's check reads: the OBJ's v/vt/f and the texture's size; flips and texels covered twice."""
    V, VT, Fv, Ft = _read_obj(out / "mesh.obj")
    h, w = read_image(out / "flat_texture.png").shape[:2]
    XY = np.stack([VT[:, 0] * w, (1 - VT[:, 1]) * h], axis=1)  # texels, row 0 at the top
    Fp = Ft[:, [0, 2, 1]]  # the package winding: positive areas with rows down
    return V, VT, Fv, Ft, signed_areas(XY, Fp), texel_cover_counts(XY, Fp, (h, w))


def _ball(tmp_path, n=400):
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    phi = np.pi * (1 + 5**0.5) * k
    P = 0.05 * np.stack([np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z], axis=1)
    m = trimesh.convex.convex_hull(P)
    write_ply(tmp_path / "ball.ply", np.asarray(m.vertices), np.asarray(m.faces))
    return tmp_path / "ball.ply"


def test_a_closed_mesh_gets_a_fold_free_atlas_read_back_from_its_obj(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    s = process_mesh_file(_ball(tmp_path), out, FAST)
    m = json.loads((out / "metrics.json").read_text())
    a = m["atlas"]
    assert s["quality"] == "atlas" and m["quality"]["verdict"] == "atlas"
    assert m["quality"]["reasons"][0]== f"atlas of {a['charts']} charts: a closed surface of genus 0 (no boundary): no one disk"
    assert a["charts"] >= 2 and a["flips"] == 0 and a["overlap_texels"] == 0 and a["area_kept"] == 1.0
    assert len(a["per_chart"]) == a["charts"] and sum(c["triangles"] for c in a["per_chart"]) == s["n_triangles"]
    assert 0 < a["seam_length_share"] < 1 and 0 < a["utilization"] <= 1
    V, VT, Fv, Ft, area, cover = _judge(out)
    assert len(V) == len(VT) and np.array_equal(Fv, Ft)  # a vt per vertex: vertices split at seams
    assert len(np.unique(np.round(V, 6), axis=0)) == 400 and len(V) > 400  # the ball's 400 points, seams doubled
    assert (area > 0).all() and cover.max() == 1  # no flipped triangle, no texel twice
    ids = read_image(out / "chart_ids.png")
    assert ids.dtype == np.uint16 and set(np.unique(ids)) == set(range(a["charts"] + 1))
    assert (out / "atlas_seams.png").is_file()


def test_a_torus_genus_one_gets_an_atlas(tmp_path):
    m = trimesh.creation.torus(0.1, 0.035, major_sections=40, minor_sections=14)
    write_ply(tmp_path / "torus.ply", np.asarray(m.vertices), np.asarray(m.faces))
    out = tmp_path / "out"
    out.mkdir()
    s = process_mesh_file(tmp_path / "torus.ply", out, FAST)
    m = json.loads((out / "metrics.json").read_text())
    assert s["quality"] == "atlas" and m["atlas"]["reason"] == "a closed surface of genus 1 (no boundary): no one disk"
    _, _, _, _, area, cover = _judge(out)
    assert (area > 0).all() and cover.max() == 1


def test_a_disk_stays_one_chart_exactly_as_without_atlases(tmp_path):
    cap = synthetic.mesh_sphere_cap(h=0.02)
    write_ply(tmp_path / "cap.ply", cap.V, cap.F[:, [0, 2, 1]])
    outs = []
    for mode in ("auto", "never"):
        out = tmp_path / mode
        out.mkdir()
        process_mesh_file(tmp_path / "cap.ply", out, settings_from({"metrics": {"pair_samples": 2000},
                                                                    "atlas": {"mode": mode}}))
        outs.append(out)
    a, b = (json.loads((o / "metrics.json").read_text()) for o in outs)
    assert a["atlas"] is None and a["quality"]["verdict"] == "ok"
    for name in ("mesh.obj", "flat_texture.png", "flat_chessboard.png"):
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes()
    assert a["distortion"] == b["distortion"] and a["stress1"] == b["stress1"]


def test_a_textured_closed_mesh_is_baked_through_its_own_uvs(tmp_path):
    """A cube whose texture is a smooth ramp of its old UVs: the atlas shows, at each vertex, the colour there."""
    m = trimesh.creation.box()
    for _ in range(2):
        m = m.subdivide()
    V = np.asarray(m.vertices)
    UV = 0.1 + 0.8 * (V[:, :2] + 0.5)  # any per-vertex UV layout will do (it folds: a projection)
    yy, xx = np.mgrid[0:256, 0:256] / 255.0
    write_png(tmp_path / "ramp.png", np.round(np.stack([xx, 1 - yy, 0.5 + 0 * xx], -1) * 255).astype(np.uint8))
    lines = ["mtllib cube.mtl", "usemtl m"] + [f"v {a:.6f} {b:.6f} {c:.6f}" for a, b, c in V] + \
        [f"vt {u:.6f} {v:.6f}" for u, v in UV] + [f"f {a}/{a} {b}/{b} {c}/{c}" for a, b, c in np.asarray(m.faces) + 1]
    (tmp_path / "cube.obj").write_text("\n".join(lines) + "\n")
    (tmp_path / "cube.mtl").write_text("newmtl m\nmap_Kd ramp.png\n")
    out = tmp_path / "out"
    out.mkdir()
    s = process_mesh_file(tmp_path / "cube.obj", out, FAST)
    m2 = json.loads((out / "metrics.json").read_text())
    assert s["quality"] == "atlas" and m2["atlas"]["charts"] == 6 and m2["texture"]["source"] == "texture"
    assert m2["atlas"]["stretch_l2"] == pytest.approx(1.0, abs=1e-9)
    Vo, VT, _, _, _, _ = _judge(out)
    tex = read_color(out / "flat_texture.png")
    h, w = tex.shape[:2]
    # the vertex's old UV, from its position (the file's v = 1 - row)
    uv = 0.1 + 0.8 * (Vo[:, :2] + 0.5)
    want = np.stack([uv[:, 0], uv[:, 1]], 1)
    px = np.clip((VT[:, 0] * w).astype(int), 0, w - 1), np.clip(((1 - VT[:, 1]) * h).astype(int), 0, h - 1)
    got = tex[px[1], px[0]][:, :2]
    assert np.abs(got - want).max() < 0.03  # to a texel of either image


def test_a_range_capture_gets_an_atlas_when_asked_its_texture_from_the_capture(tmp_path):
    from flatscan.run import process_scan

    scan = synthetic.write_scan_folder(synthetic.sinsin(40, amplitude=0.05), tmp_path / "sinsin")
    out = tmp_path / "out"
    out.mkdir()
    s = process_scan(scan, out, settings_from({"metrics": {"pair_samples": 2000}, "atlas": {"mode": "always"},
                                               "landmarks": {"grid": [5, 5]}}))
    m = json.loads((out / "metrics.json").read_text())
    assert s["quality"] == "atlas" and m["atlas"]["reason"] == "atlas.mode: always"
    assert m["texture"]["source"] == "capture" and m["grid"]["capture"]["grid"] == [40, 40]
    assert m["atlas"]["flips"] == 0 and m["atlas"]["overlap_texels"] == 0 and m["atlas"]["area_kept"] == 1.0
    _, _, _, _, area, cover = _judge(out)
    assert (area > 0).all() and cover.max() == 1
    assert (out / "chessboard_overlay.png").is_file()  # the chessboard mapped back onto the capture
