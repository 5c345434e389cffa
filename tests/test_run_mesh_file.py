"""process_mesh_file end to end: textured OBJ and coloured PLY round trips, errors, the real face mesh."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from flatscan import synthetic
from flatscan.config.settings import settings_from
from flatscan.errors import ScanError
from flatscan.config.mesh_options import MeshOptions, parse_mesh_options
from flatscan.run import process_mesh_file
from flatscan.formats.images import read_color, read_image, write_png
from flatscan.sources.mesh.meshfile import read_mesh, uv_to_pixel, write_ply
from flatscan.core.texture import sample_image

FAST = settings_from({"metrics": {"pair_samples": 2000}})
FACE = Path(__file__).resolve().parents[1].parent / "shared" / "scans" / "realsense-face-mesh"


def gradient_texture(H=96, W=128):
    r, c = np.mgrid[0:H, 0:W].astype(np.float64)
    return np.stack([c / (W - 1), r / (H - 1), 0.5 + 0.4 * np.sin(c / 15.0) * np.cos(r / 11.0)], axis=-1)


def write_textured_obj(folder: Path, V, F_file, UV, texture) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    write_png(folder / "skin.png", np.round(texture * 255).astype(np.uint8))
    (folder / "m.mtl").write_text("newmtl skin\nmap_Kd skin.png\n")
    lines = ["mtllib m.mtl", "usemtl skin"]
    lines += ["v %.9f %.9f %.9f" % tuple(p) for p in V]
    lines += ["vt %.9f %.9f" % tuple(t) for t in UV]
    lines += ["f %d/%d %d/%d %d/%d" % (a, a, b, b, c, c) for a, b, c in F_file + 1]
    (folder / "m.obj").write_text("\n".join(lines) + "\n")
    return folder / "m.obj"



def count(settings, n: int):
    """``settings`` with ``landmarks.count = n`` (the farthest-point landmarks of a mesh file)."""
    return dataclasses.replace(settings, landmarks=dataclasses.replace(settings.landmarks, count=n))

@pytest.fixture(scope="module")
def textured_cylinder(tmp_path_factory):
    surf = synthetic.mesh_cylinder(h=0.005)
    V, F, P = surf.V, surf.F, surf.params
    # UV (v up): the unrolled parameters (a, y) swapped, u = y and v = a, scaled into [0.1, 0.9],
    # so the file's faces (reversed package winding) are counter-clockwise in UV as in any
    # texture that is not mirrored on the surface.
    Q = np.stack([P[:, 1], P[:, 0]], axis=1)
    UV = 0.1 + 0.8 * (Q - Q.min(axis=0)) / np.ptp(Q, axis=0).max()
    folder = tmp_path_factory.mktemp("cyl")
    # File winding: counter-clockwise seen from the front = reversed package winding.
    path = write_textured_obj(folder, V, F[:, [0, 2, 1]], UV, gradient_texture())
    out = folder / "out"
    out.mkdir()
    summary = process_mesh_file(path, out, count(FAST, 80))
    return V, F, UV, path, out, summary


def test_textured_obj_round_trip_carries_the_colours(textured_cylinder):
    V, F, UV, path, out, summary = textured_cylinder
    assert sorted(p.name for p in out.iterdir()) == sorted([
        "flat_texture.png", "chessboard_overlay.png", "flat_chessboard.png", "st_map.exr", "mesh.obj", "mesh.mtl",
        "mesh_chessboard.mtl", "mesh.ply", "landmarks.json", "metrics.json",
        "geodesic_vs_flat.png", "distortion.png"])
    assert summary["stress1_pairs"] <= 0.005 and summary["foldovers"] == 0
    assert summary["n_vertices"] == len(V) and summary["n_landmarks"] == 80
    res = read_mesh(out / "mesh.obj")
    np.testing.assert_allclose(res.V, V, atol=1e-6)  # file order and coordinates kept
    np.testing.assert_array_equal(res.F, F[:, [0, 2, 1]])  # the file's winding
    assert res.texture_path == out / "flat_texture.png"
    flat = read_image(out / "flat_texture.png")
    assert flat.shape[2] == 4
    # Every vertex's colour in the flat texture (at its new UV) is the input texture's colour at
    # its old UV.
    new = sample_image(res.texture, uv_to_pixel(res.UV[res.F_uv[:, 0]], res.texture.shape))
    tex = gradient_texture()
    old = sample_image(tex, uv_to_pixel(UV[F[:, 0]], tex.shape))
    assert np.median(np.abs(new - old)) < 0.01
    assert np.percentile(np.abs(new - old), 99) < 0.06
    # The flat texture is the mesh's texture turned by 90 degrees (s along x = a), not mirrored.
    A, *_ = np.linalg.lstsq(np.hstack([UV, np.ones((len(UV), 1))]), res.UV, rcond=None)
    assert np.linalg.det(A[:2]) > 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["texture"]["source"] == "texture"
    assert metrics["mesh_file"]["orientation"]["positive_area_fraction"] == 1.0
    assert metrics["mesh_file"]["texture"].endswith("skin.png")
    ply = read_mesh(out / "mesh.ply")
    np.testing.assert_allclose(ply.UV, res.UV, atol=1e-6)
    assert ply.texture_path == out / "flat_texture.png"


def test_uv_orientation_lines_the_flat_texture_up_with_the_mesh_texture(textured_cylinder, tmp_path):
    V, F, UV, path, _, _ = textured_cylinder
    out = tmp_path / "uv"
    out.mkdir()
    process_mesh_file(path, out, settings_from({"metrics": {"pair_samples": 2000}, "landmarks": {"count": 40},
                                                "outputs": ["mesh",]}), mesh_options={"orientation": "uv"})
    res = read_mesh(out / "mesh.obj")
    # The map from old to new texture coordinates is a scaling (the two images' aspect ratios
    # differ), without rotation or mirror.
    A, *_ = np.linalg.lstsq(np.hstack([UV, np.ones((len(UV), 1))]), res.UV, rcond=None)
    J = A[:2]
    assert J[0, 1] == pytest.approx(0, abs=0.02 * J[0, 0]) and J[1, 0] == pytest.approx(0, abs=0.02 * J[0, 0])
    assert J[0, 0] > 0 and J[1, 1] > 0


def test_ply_with_vertex_colours(tmp_path):
    surf = synthetic.mesh_plane(h=0.005)
    V, F, P = surf.V, surf.F, surf.params
    colors = np.stack([P[:, 0] / P[:, 0].max(), P[:, 1] / P[:, 1].max(), np.full(len(P), 0.25)], axis=1)
    from plyfile import PlyData, PlyElement

    vert = np.empty(len(V), dtype=[("x", "f8"), ("y", "f8"), ("z", "f8"), ("red", "u1"), ("green", "u1"),
                                   ("blue", "u1")])
    for k, name in enumerate("xyz"):
        vert[name] = V[:, k]
    for k, name in enumerate(("red", "green", "blue")):
        vert[name] = np.round(colors[:, k] * 255)
    face = np.empty(len(F), dtype=[("vertex_indices", "i4", (3,))])
    face["vertex_indices"] = F[:, [0, 2, 1]]
    PlyData([PlyElement.describe(vert, "vertex"), PlyElement.describe(face, "face")]).write(str(tmp_path / "p.ply"))
    out = tmp_path / "out"
    out.mkdir()
    process_mesh_file(tmp_path / "p.ply", out, count(FAST, 30))
    names = {p.name for p in out.iterdir()}
    assert "chessboard_overlay.png" not in names and "st_map.exr" not in names  # no texture to overlay
    res = read_mesh(out / "mesh.ply")
    flat = read_color(out / "flat_texture.png")
    got = sample_image(flat, uv_to_pixel(res.UV, flat.shape))
    inner = np.isfinite(got).all(axis=1)
    assert inner.mean() > 0.9
    assert np.median(np.abs(got[inner] - np.round(colors[inner] * 255) / 255)) < 0.01
    # The plane comes out as itself: s along x, unmirrored (t along y).
    from plyfile import PlyData as _P

    st = np.stack([_P.read(str(out / "mesh.ply"))["vertex"][k] for k in ("flat_s", "flat_t")], axis=1)
    np.testing.assert_allclose(st - st.mean(axis=0), P - P.mean(axis=0), atol=2e-4)


def test_closed_mesh_without_atlas_error_names_file_and_stage_and_a_cut_opens_it(tmp_path):
    from scipy.spatial import ConvexHull

    k = np.arange(200) + 0.5
    z = 1 - 2 * k / 200
    phi = np.pi * (1 + 5**0.5) * k
    P = 0.05 * np.stack([np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z], axis=1)
    F = ConvexHull(P).simplices
    write_ply(tmp_path / "ball.ply", P, F)
    out = tmp_path / "out"
    out.mkdir()
    never = settings_from({"metrics": {"pair_samples": 2000}, "atlas": {"mode": "never"}})
    with pytest.raises(ScanError, match=(
            r"^ball\.ply: mesh: F: the mesh is a closed surface \(no boundary edge; Euler characteristic 2\); "
            r"it cannot be flattened without a cut: pass cut_plane=\(normal, offset\) to cut it open$")) as info:
        process_mesh_file(tmp_path / "ball.ply", out, never)
    assert info.value.stage == "mesh"
    s = process_mesh_file(tmp_path / "ball.ply", out, settings_from({"metrics": {"pair_samples": 2000}, "outputs": ["metrics",],
                                                                      "landmarks": {"count": 20}}),
                          mesh_options={"cut_plane": {"normal": [0, 0, 1], "offset": 0.01}})
    m = json.loads((out / "metrics.json").read_text())
    assert m["surface"]["boundary_loops"] == 1 and s["n_vertices"] < 200


def test_mesh_options_are_validated_together():
    assert parse_mesh_options(None) == MeshOptions()
    o = parse_mesh_options({"units": "mm", "cut_plane": [0, 0, 1, 2], "texture": "t.png"}, base_dir=Path("/data"))
    assert (o.units, o.cut_plane, o.texture) == (0.001, ((0.0, 0.0, 1.0), 2.0), Path("/data/t.png"))
    # one line per problem, each with its key path (parsed like the settings)
    with pytest.raises(ValueError, match=(
            r"^mesh_options\.textur: unknown key \(did you mean `texture`\?\)\n"
            r"mesh_options\.units: expected one of m, cm, mm, um, in, ft or a positive number of metres, got "
            r"'furlong'\nmesh_options\.orientation: expected one of `x`, `uv`, got 'z'$")):
        parse_mesh_options({"textur": "t.png", "units": "furlong", "orientation": "z"})
    with pytest.raises(ValueError, match=r"cut_plane: expected \{normal: \[nx, ny, nz\], offset: d\} or "
                                         r"\[nx, ny, nz, d\], got a list of 3 items"):
        parse_mesh_options({"cut_plane": [0, 0, 1]})
    with pytest.raises(ValueError, match=r"cut_plane: the normal \(nx, ny, nz\) is zero \(0, 0, 0, 1\)"):
        parse_mesh_options({"cut_plane": [0, 0, 0, 1]})
    # the landmark count moved into the settings: the old key says where it went
    with pytest.raises(ValueError, match=r"^mesh_options\.landmarks: the farthest-point landmark count is a setting "
                                         r"now: give `landmarks: \{count: N\}` beside `mesh_options:` \(or in "
                                         r"`defaults:`\)$"):
        parse_mesh_options({"landmarks": 2})
    with pytest.raises(ValueError, match=r"^mesh_options: expected a mapping, got a list$"):
        parse_mesh_options([1])


def test_real_face_mesh_through_its_obj(tmp_path):
    if not FACE.is_dir():
        pytest.skip("../shared/scans is not present")
    settings = settings_from({"metrics": {"pair_samples": 2000}, "outputs": ["flat_texture", "mesh", "metrics"]})
    s = process_mesh_file(FACE / "realsense_face3_sf2_deep_input.obj", tmp_path, count(settings, 100),
                          mesh_options={"texture": "realsense_face3_sf2_deep.png", "units": "mm"})
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["cleaning"]["unreferenced_vertices"] == 7 and m["surface"]["vertices"] == s["n_vertices"] == 18708
    assert m["mesh_file"]["texture"].endswith("realsense_face3_sf2_deep.png")
    assert 0.02 < s["stress1_pairs"] < 0.06  # a face is not developable (the grid path gives ~0.043)
    assert m["mesh_file"]["orientation"]["positive_area_fraction"] > 0.99
    # The face's own texture is carried to the flat texture: each vertex's colour there (at its
    # new UV) is the texture's colour at its old UV (the .mtl's blank map would give white).
    from plyfile import PlyData

    res = read_mesh(tmp_path / "mesh.obj")
    source = np.asarray(PlyData.read(str(tmp_path / "mesh.ply"))["vertex"]["source_vertex"]).astype(np.int64)
    src = read_mesh(FACE / "realsense_face3_sf2_deep_input.obj", texture="realsense_face3_sf2_deep.png")
    np.testing.assert_allclose(res.V, src.V[source], atol=1e-4)
    new = sample_image(res.texture, uv_to_pixel(res.UV, res.texture.shape))  # vt i belongs to vertex i
    old = sample_image(src.texture, uv_to_pixel(src.UV[source], src.texture.shape))  # the file's vt = v index
    assert old.std() > 0.05  # a real picture, not a blank
    assert np.median(np.abs(new - old)) < 0.01
    assert np.percentile(np.abs(new - old), 95) < 0.05


def test_dijkstra_geodesics_show_their_metrication_error(textured_cylinder, tmp_path):
    # The paper's Fig. 1: edge-graph distances zig-zag along the irregular edges (metrication
    # error), so even a developable cylinder's distances no longer fit any flat layout.
    _, _, _, path, _, fmm = textured_cylinder
    out = tmp_path / "dij"
    out.mkdir()
    s = process_mesh_file(path, out, settings_from({"metrics": {"pair_samples": 2000}, "geodesic": {"method": "dijkstra"},
                                                    "landmarks": {"count": 80}, "outputs": ["metrics",]}))
    assert s["stress1_pairs"] > 5 * fmm["stress1_pairs"]


def test_texture_seams_are_sampled_per_corner(tmp_path):
    # Two UV charts: triangles left of x = 0.03 use the texture's left half, the others the right
    # half, which holds the same picture. A vertex on the seam has two UVs; sampling per corner
    # gives a seamless flat texture (per vertex it would smear across the whole texture).
    surf = synthetic.mesh_plane(width=0.06, height=0.04, h=0.004)
    V, F, P = surf.V, surf.F, surf.params
    left = V[F].mean(axis=1)[:, 0] < 0.03
    base = np.stack([P[:, 0] / 0.06 * 0.5, P[:, 1] / 0.04], axis=1) * 0.98 + 0.01  # u in [0, 0.5]
    UV = np.vstack([base, base + [0.5, 0.0]])  # vt i: left chart, vt n + i: right chart
    n = len(V)
    Fuv = np.where(left[:, None], F, F + n)
    half = gradient_texture(64, 64)
    tex = np.concatenate([half, half], axis=1)
    (tmp_path / "m.mtl").write_text("newmtl a\nmap_Kd t.png\n")
    write_png(tmp_path / "t.png", np.round(tex * 255).astype(np.uint8))
    lines = ["mtllib m.mtl", "usemtl a"] + ["v %.9f %.9f %.9f" % tuple(p) for p in V]
    lines += ["vt %.9f %.9f" % tuple(t) for t in UV]
    lines += ["f " + " ".join(f"{v + 1}/{t + 1}" for v, t in zip(fv[[0, 2, 1]], ft[[0, 2, 1]])) for fv, ft in zip(F, Fuv)]
    (tmp_path / "m.obj").write_text("\n".join(lines) + "\n")
    out = tmp_path / "out"
    out.mkdir()
    process_mesh_file(tmp_path / "m.obj", out, settings_from({"metrics": {"pair_samples": 2000},
                                                              "landmarks": {"count": 20}, "outputs": ["mesh",]}))
    res = read_mesh(out / "mesh.obj")
    c = res.UV[res.F_uv].mean(axis=1)  # triangle centroids in the new UVs
    got = sample_image(res.texture, uv_to_pixel(c, res.texture.shape))
    want = sample_image(half, uv_to_pixel(base[F].mean(axis=1) * [2, 1], half.shape))
    assert np.abs(got - want).max() < 0.03


def test_shading_start_vertex_and_option_errors(tmp_path):
    surf = synthetic.mesh_plane(h=0.006)
    V, F = surf.V, surf.F
    write_ply(tmp_path / "p.ply", np.vstack([V, [[1.0, 1.0, 1.0]]]), F[:, [0, 2, 1]])  # + an unreferenced vertex
    out = tmp_path / "out"
    out.mkdir()
    st = settings_from({"metrics": {"pair_samples": 2000}, "outputs": ["metrics", "flat_texture"]})
    process_mesh_file(tmp_path / "p.ply", out, count(st, 10), mesh_options={"start_vertex": 3})
    m = json.loads((out / "metrics.json").read_text())
    assert m["texture"]["source"] == "shading" and m["mesh_file"]["clean_report"]["messages"] == ["1 unreferenced vertices dropped"]
    assert read_image(out / "flat_texture.png")[..., 3].max() == 255
    with pytest.raises(ScanError, match=rf"^p\.ply: mesh: start_vertex: file vertex {len(V)} is not in the kept "
                                        r"component$"):
        process_mesh_file(tmp_path / "p.ply", out, st, mesh_options={"start_vertex": len(V)})
    with pytest.raises(ScanError, match=r"^plane: mesh: orientation: 'uv' needs texture coordinates, and the "
                                        r"mesh has none$"):
        process_mesh_file(tmp_path / "p.ply", out, st, mesh_options={"orientation": "uv"}, name="plane")
    with pytest.raises(ScanError, match=r"^p\.ply: read: mesh_options\.foo: unknown key"):
        process_mesh_file(tmp_path / "p.ply", out, st, mesh_options={"foo": 1})
    with pytest.raises(ValueError, match=r"^vertex_properties\['s'\]: expected shape \(\d+,\), got \(2,\)$"):
        write_ply(tmp_path / "q.ply", V, F, vertex_properties={"s": [1.0, 2.0]})


def test_an_off_mesh_runs_end_to_end_like_its_ply(tmp_path):
    import trimesh

    r, c = np.mgrid[0:20, 0:22]  # a disk-like height field, written as OFF and as PLY
    V = np.stack([c * 0.01, r * 0.01, 0.02 * np.sin(c / 5.0) * np.cos(r / 7.0)], -1).reshape(-1, 3)
    q = (r[:-1, :-1] * 22 + c[:-1, :-1]).ravel()
    F = np.r_[np.stack([q, q + 1, q + 23], 1), np.stack([q, q + 23, q + 22], 1)]
    trimesh.Trimesh(V, F, process=False).export(tmp_path / "sheet.off")
    write_ply(tmp_path / "sheet.ply", V, F)
    outs = {}
    for name in ("sheet.off", "sheet.ply"):
        out = tmp_path / f"out-{name}"
        out.mkdir()
        process_mesh_file(tmp_path / name, out, settings_from({"metrics": {"pair_samples": 2000}, "outputs": ["metrics"]}))
        outs[name] = json.loads((out / "metrics.json").read_text())
    off, ply = outs["sheet.off"], outs["sheet.ply"]
    assert off["summary"]["n_vertices"] == ply["summary"]["n_vertices"] == 440
    assert off["summary"]["foldovers"] == 0
    # (the OFF text keeps 10 decimals of each coordinate)
    assert off["summary"]["stress1_pairs"] == pytest.approx(ply["summary"]["stress1_pairs"], rel=1e-6)
