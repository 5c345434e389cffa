"""Multi-resolution path: coarse geodesic level, (s, t) carried to full resolution, full-size outputs."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from flatscan.config.settings import settings_from
from flatscan.core.geodesic import GeodesicSolver
from flatscan.core.interpolate.multires import upsample_st
from flatscan.formats.images import read_color, read_exr_channels
from flatscan.core.mesh import triangulate_grid
from flatscan.core.mesh.decimate import coarse_level, coarse_step
from flatscan.pipeline import _area_log, _flat_texture_tiled, flatten_mesh, geodesic_level, process_scan
from flatscan.core.metrics import pair_sample, stress1_pairs, triangle_distortion
from tests.conftest import write_scan

SMALL = settings_from({"landmarks": {"grid": [9, 9]}, "metrics": {"pair_samples": 2000}})


def plane_mesh(H=30, W=40, pitch=0.002, mask=None):
    r, c = np.mgrid[0:H, 0:W].astype(float)
    P = np.stack([c * pitch, r * pitch, 1 + 0.3 * c * pitch], -1)
    return triangulate_grid(P, np.ones((H, W), bool) if mask is None else mask)


def sinsin_mesh(N=100, size=0.2, amplitude=0.015):
    c = np.linspace(0, size, N)
    X, Y = np.meshgrid(c, c)
    Z = 0.5 - amplitude * np.sin(2 * np.pi * X / 0.1) * np.sin(2 * np.pi * Y / 0.1)
    mask = (X - size / 2) ** 2 + (Y - size / 2) ** 2 < (0.48 * size) ** 2  # a disc: border cells with missing corners
    return triangulate_grid(np.stack([X, Y, Z], -1), mask)


# --- coarse level --------------------------------------------------------------------------------

def test_coarse_step_is_the_smallest_that_fits():
    mask = np.ones((100, 100), bool)
    assert coarse_step(mask, 10_000) == 1
    assert coarse_step(mask, 2500) == 2  # 50 x 50 nodes
    assert coarse_step(mask, 2499) == 3  # 34 x 34 = 1156
    assert coarse_step(mask, 1156) == 3
    assert coarse_step(mask, 1155) == 4


@pytest.mark.parametrize("kw, msg", [
    ({"max_vertices": 0}, r"max_vertices: expected a positive integer, got 0"),
    ({"max_vertices": 2.5}, r"max_vertices: expected a positive integer, got 2.5"),
    ({"max_vertices": True}, r"max_vertices: expected a positive integer, got True"),
])
def test_coarse_step_validates(kw, msg):
    with pytest.raises(ValueError, match=msg):
        coarse_step(np.ones((5, 5), bool), **kw)
    with pytest.raises(ValueError, match=r"mask: expected a 2-D boolean array with a valid pixel"):
        coarse_step(np.zeros((5, 5), bool), 10)


def test_coarse_level_samples_every_kth_vertex():
    mesh = plane_mesh(31, 41)
    lvl = coarse_level(mesh, step=3)
    assert lvl.step == 3 and lvl.origin == (0, 0)
    assert lvl.mesh.shape == (11, 14) and lvl.mesh.n_vertices == 11 * 14
    assert (lvl.pixel % 3 == 0).all()
    np.testing.assert_array_equal(mesh.vertex_pixel[lvl.fine_vertex], lvl.pixel)
    np.testing.assert_array_equal(lvl.mesh.V, mesh.V[lvl.fine_vertex])
    # the coarse triangles keep the (u, v) orientation of the grid
    P = lvl.mesh.vertex_pixel[:, ::-1].astype(float)
    a, b, c = P[lvl.mesh.F[:, 0]], P[lvl.mesh.F[:, 1]], P[lvl.mesh.F[:, 2]]
    cross = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
    assert (cross > 0).all()
    by_count = coarse_level(mesh, max_vertices=11 * 14)
    assert by_count.step == 3


def test_coarse_level_starts_at_the_kept_bounding_box():
    mask = np.zeros((30, 40), bool)
    mask[5:25, 7:37] = True
    lvl = coarse_level(plane_mesh(mask=mask), step=2)
    assert lvl.origin == (5, 7)
    assert lvl.pixel.min(axis=0).tolist() == [5, 7]


def test_coarse_level_depth_jump_uses_the_scaled_footprint():
    # two planes 5 cm apart in depth: cut at full resolution, and at step 2 with the scaled footprint
    r, c = np.mgrid[0:20, 0:20].astype(float)
    P = np.stack([c * 0.002, r * 0.002, np.where(c < 10, 1.0, 1.05)], -1)
    fp = np.full((20, 20), 0.002)
    mesh = triangulate_grid(P, np.ones((20, 20), bool), footprint=fp, keep="all")
    lvl = coarse_level(mesh, step=2, footprint=fp)
    assert (lvl.mesh.vertex_pixel[:, 1] < 5).all() or (lvl.mesh.vertex_pixel[:, 1] >= 5).all()
    assert lvl.mesh.cut_triangles > 0


@pytest.mark.parametrize("kw, msg", [
    ({}, r"max_vertices, step: give exactly one of them"),
    ({"step": 2, "max_vertices": 10}, r"max_vertices, step: give exactly one of them"),
    ({"step": 0}, r"step: expected a positive integer, got 0"),
    ({"step": 1.5}, r"step: expected a positive integer, got 1.5"),
    ({"step": 40}, r"step: no coarse triangle survives at step 40"),
    ({"step": 2, "footprint": np.ones((3, 3))}, r"footprint: expected shape \(30, 40\), got \(3, 3\)"),
])
def test_coarse_level_validates(kw, msg):
    with pytest.raises(ValueError, match=msg):
        coarse_level(plane_mesh(), **kw)
    with pytest.raises(ValueError, match=r"mesh: expected a GridMesh, got dict"):
        coarse_level({}, step=2)


# --- (s, t) at full resolution ------------------------------------------------------------------

def test_upsample_reproduces_affine_maps_inside_and_outside():
    mask = np.ones((33, 45), bool)
    mask[10:16, 20:27] = False  # a hole: cells with missing corners
    mesh = plane_mesh(33, 45, mask=mask)
    lvl = coarse_level(mesh, step=4)
    A = np.array([[0.7, -0.2], [0.1, 1.3]])
    affine = lambda p: p @ A + [0.05, -0.02]  # noqa: E731
    ST, inside = upsample_st(mesh.vertex_pixel, lvl, affine(lvl.pixel.astype(float)), return_inside=True)
    np.testing.assert_allclose(ST, affine(mesh.vertex_pixel.astype(float)), atol=1e-12)
    assert inside.sum() > 0.8 * len(inside) and not inside.all()  # border rows/cols and the hole extrapolate


def test_upsample_is_exact_on_coarse_vertices_and_continuous():
    mesh = sinsin_mesh(60)
    lvl = coarse_level(mesh, step=3)
    rng = np.random.default_rng(0)
    STc = rng.standard_normal((lvl.mesh.n_vertices, 2))
    ST = upsample_st(mesh.vertex_pixel, lvl, STc)
    np.testing.assert_array_equal(ST[lvl.fine_vertex], STc)
    # a pixel inside a coarse triangle is a convex combination of its corners
    ST_in, inside = upsample_st(mesh.vertex_pixel, lvl, STc, return_inside=True)
    assert (np.abs(ST_in[inside]).max(axis=0) <= np.abs(STc).max(axis=0) + 1e-12).all()


def test_upsample_validates():
    mesh = plane_mesh()
    lvl = coarse_level(mesh, step=2)
    n = lvl.mesh.n_vertices
    with pytest.raises(ValueError, match=r"level: expected a CoarseLevel, got GridMesh"):
        upsample_st(mesh.vertex_pixel, mesh, np.zeros((n, 2)))
    with pytest.raises(ValueError, match=r"pixels: expected shape \(N, 2\), got \(4,\)"):
        upsample_st(np.zeros(4), lvl, np.zeros((n, 2)))
    with pytest.raises(ValueError, match=r"pixels: expected finite values"):
        upsample_st(np.full((2, 2), np.nan), lvl, np.zeros((n, 2)))
    with pytest.raises(ValueError, match=rf"ST: expected shape \({n}, d\), got \(3, 2\)"):
        upsample_st(mesh.vertex_pixel, lvl, np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"ST: expected finite values"):
        upsample_st(mesh.vertex_pixel, lvl, np.full((n, 2), np.inf))


# --- the coarse path agrees with the full path ---------------------------------------------------

def face_mesh(tmp_path, N):
    from flatscan import synthetic
    from flatscan.sources.range import read_capture

    cap = read_capture(synthetic.write_scan_folder(synthetic.face(N, N), tmp_path / f"face{N}"))
    return triangulate_grid(cap.points, cap.mask, footprint=cap.footprint)


def agreement(mesh, settings, max_vertices):
    full = flatten_mesh(mesh, settings_from({"geodesic": {"max_vertices": None}}, base=settings))
    multi = flatten_mesh(mesh, settings_from({"geodesic": {"max_vertices": max_vertices}}, base=settings))
    assert full.level is None and multi.level is not None and multi.level.step >= 2
    assert multi.ST.shape == full.ST.shape == (mesh.n_vertices, 2)
    extent = np.ptp(full.ST, axis=0).max()
    disp = np.linalg.norm(multi.ST - full.ST, axis=1).mean() / extent
    return full, multi, disp


@pytest.mark.parametrize("interpolation", ["landmark", "bilinear"])
def test_coarse_path_agrees_with_full_path_on_sinsin(interpolation):
    mesh = sinsin_mesh(100)  # a disc: lattice cells with missing corners along the whole border
    settings = dataclasses.replace(SMALL, interpolation=interpolation)
    full, multi, disp = agreement(mesh, settings, 2500)
    assert multi.level.step == 2
    assert multi.coarse is not None and multi.D.shape == (multi.landmarks.k, multi.level.mesh.n_vertices)
    np.testing.assert_array_equal(mesh.vertex_pixel[multi.landmarks.vertex], multi.landmarks.pixel)
    assert disp < 0.005  # mean (s, t) displacement under 0.5 % of the flat extent
    # same nominal landmarks, each moved to the lattice
    np.testing.assert_array_equal(full.landmarks.node, multi.landmarks.node)
    assert np.abs(full.landmarks.pixel - multi.landmarks.pixel).max() <= 2


@pytest.mark.parametrize("max_vertices, step", [(2200, 2), (1000, 3)])
def test_coarse_path_keeps_stress_on_a_face(tmp_path, max_vertices, step):
    mesh = face_mesh(tmp_path, 120)
    full, multi, disp = agreement(mesh, SMALL, max_vertices)
    assert multi.level.step == step
    assert disp < 0.005
    # Stress-1 of both against full-resolution geodesics, over the same pairs
    i, j = pair_sample(mesh.n_vertices, count=3000, seed=2, n_sources=20)
    src, row = np.unique(i, return_inverse=True)
    delta = GeodesicSolver(mesh.V, mesh.F).distances(src)[row, j]
    s_full, s_multi = stress1_pairs(delta, full.ST, i, j), stress1_pairs(delta, multi.ST, i, j)
    assert abs(s_multi - s_full) <= 0.02 * s_full


def test_flatten_mesh_takes_a_level_and_checks_the_solver():
    mesh = plane_mesh(40, 50)
    s = settings_from({"geodesic": {"max_vertices": 600}}, base=SMALL)
    lvl = geodesic_level(mesh, s)
    assert lvl is not None and lvl.mesh.n_vertices <= 600
    assert geodesic_level(mesh, settings_from({"geodesic": {"max_vertices": None}}, base=s)) is None
    assert geodesic_level(mesh, settings_from({"geodesic": {"max_vertices": 2000}}, base=s)) is None
    solver = GeodesicSolver(lvl.mesh.V, lvl.mesh.F)
    flat = flatten_mesh(mesh, s, solver=solver, level=lvl)
    assert flat.level is lvl
    with pytest.raises(ValueError, match=rf"solver: built for {lvl.mesh.n_vertices} vertices, but the geodesics "
                                         rf"run on the mesh with {mesh.n_vertices}"):
        flatten_mesh(mesh, SMALL, solver=solver)
    with pytest.raises(ValueError, match=rf"solver: built for {mesh.n_vertices} vertices, but the geodesics run on "
                                         rf"the coarse level with {lvl.mesh.n_vertices}"):
        flatten_mesh(mesh, s, solver=GeodesicSolver(mesh.V, mesh.F), level=lvl)
    with pytest.raises(ValueError, match=r"level: its vertices are not vertices of mesh \(300 vertices\)"):
        flatten_mesh(plane_mesh(15, 20), s, level=lvl)


# --- full-resolution outputs ---------------------------------------------------------------------

def face_scan(tmp_path, N=100):
    from flatscan import synthetic

    return synthetic.write_scan_folder(synthetic.face(N, N), tmp_path / "face")


def test_outputs_follow_the_full_resolution(tmp_path):
    scan = face_scan(tmp_path)
    runs = {}
    for name, mv in (("full", None), ("multi", 1500)):
        out = tmp_path / name
        out.mkdir()
        process_scan(scan, out, settings_from({"geodesic": {"max_vertices": mv}}, base=SMALL))
        runs[name] = out
    m = {k: json.loads((v / "metrics.json").read_text()) for k, v in runs.items()}
    assert m["full"]["grid"]["geodesic_level"] is None
    lvl = m["multi"]["grid"]["geodesic_level"]
    assert lvl["step"] >= 2 and lvl["vertices"] <= 1500
    assert m["multi"]["stress1"]["vertex_pairs_on"] == "geodesic level"
    assert m["multi"]["summary"]["n_vertices"] == m["full"]["summary"]["n_vertices"]
    for k, out in runs.items():
        st = read_exr_channels(out / "st_map.exr")
        assert st["S"].shape == (100, 100)
        assert read_color(out / "chessboard_overlay.png").shape[:2] == (100, 100)
        h, w = m[k]["texture"]["size"]
        assert read_color(out / "flat_texture.png").shape[:2] == (h, w)
    # one flat-texture pixel ~ one capture pixel in both
    hf, wf = m["full"]["texture"]["size"]
    hm, wm = m["multi"]["texture"]["size"]
    assert abs(hm - hf) <= 0.02 * hf and abs(wm - wf) <= 0.02 * wf
    a = read_exr_channels(runs["full"] / "st_map.exr")
    b = read_exr_channels(runs["multi"] / "st_map.exr")
    A, B = (np.stack([x["S"], x["T"]], -1).astype(float) for x in (a, b))
    ok = np.isfinite(A).all(-1)
    assert (np.isfinite(B).all(-1) == ok).all()
    assert np.linalg.norm(A[ok] - B[ok], axis=1).mean() < 0.005 * np.ptp(A[ok], axis=0).max()
    lm = json.loads((runs["multi"] / "landmarks.json").read_text())
    px = np.array([p["pixel"] for p in lm["landmarks"]])
    assert (px >= 0).all() and (px < 100).all()
    assert ((px - np.array(lvl["origin_pixel"])) % lvl["step"] == 0).all()  # on the lattice


def test_area_log_matches_triangle_distortion():
    mesh = sinsin_mesh(30)
    rng = np.random.default_rng(3)
    ST = mesh.V[:, :2] * [1.1, 0.9] + 1e-4 * rng.standard_normal((mesh.n_vertices, 2))
    want = np.abs(np.log(triangle_distortion(mesh.V, mesh.F, ST).area_ratio))
    np.testing.assert_allclose(_area_log(mesh.V, mesh.F, ST), want, rtol=1e-9, atol=1e-12)


def test_flat_texture_in_bands_equals_one_piece():
    from flatscan.core.texture import flat_bounds, flat_texture, rasterize, raster_size

    mesh = sinsin_mesh(40)
    ST = mesh.V[:, :2]
    bounds = flat_bounds(ST, pad=0.004, pixel=0.002)
    raster = rasterize(ST, mesh.F, mesh.vertex_pixel.astype(float), bounds=bounds, size=raster_size(bounds, 0.002))
    r, c = np.mgrid[0:40, 0:40]
    tex = np.stack([r / 40, c / 40, (r + c) / 80], -1)
    one = flat_texture(raster, tex)
    assert raster.size[0] > 7
    np.testing.assert_array_equal(_flat_texture_tiled(raster, tex, None, rows=7), one)


def test_small_scan_outputs_through_write_scan(tmp_path):
    # the shared fixture's scans also take the coarse path (orthographic grid, estimated footprint)
    N = 60
    r, c = np.mgrid[0:N, 0:N].astype(float)
    depth = (0.5 + 0.01 * np.sin(c / 9) * np.cos(r / 11)).astype(np.float32)
    scan = write_scan(tmp_path / "s", depth=depth, sidecar="range: range.exr\ncamera: {pixel_pitch: [0.002, 0.002]}\n")
    out = tmp_path / "out"
    out.mkdir()
    settings = settings_from({"geodesic": {"max_vertices": 400}, "outputs": ["st_map", "metrics"]}, base=SMALL)
    summary = process_scan(scan, out, settings)
    m = json.loads((out / "metrics.json").read_text())
    assert summary["n_vertices"] == N * N
    assert m["grid"]["geodesic_level"]["step"] == 3 and m["grid"]["geodesic_level"]["vertices"] == 400
    assert read_exr_channels(out / "st_map.exr")["S"].shape == (N, N)
