"""The paper end to end on analytic surfaces with known flattenings."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from scipy.interpolate import LinearNDInterpolator

from flatscan.config.settings import settings_from
from flatscan.errors import ScanError
from flatscan.formats.images import read_color, read_exr_channels
from flatscan.core.mesh import triangulate_grid
from flatscan.pipeline import flatten_mesh, process_scan
from flatscan.core.metrics import stress1
from tests.conftest import write_scan

SMALL = settings_from({"landmarks": {"grid": [9, 9]}, "metrics": {"pair_samples": 2000}})


def rigid_fit_error(A, B):
    """Max distance after the best rigid motion (no reflection) taking A onto B."""
    a, b = A - A.mean(0), B - B.mean(0)
    U, _, Wt = np.linalg.svd(a.T @ b)
    R = U @ Wt
    if np.linalg.det(R) < 0:
        U[:, -1] *= -1
        R = U @ Wt
    return np.linalg.norm(a @ R - b, axis=1).max()


def plane_mesh(H=41, W=51, pitch=0.002):
    r, c = np.mgrid[0:H, 0:W].astype(float)
    # a tilted plane: z = 1 + 0.3 x + 0.2 y (developable, flat metric)
    x, y = c * pitch, r * pitch
    P = np.stack([x, y, 1 + 0.3 * x + 0.2 * y], -1)
    return triangulate_grid(P, np.ones((H, W), bool))


def cylinder_points(H=60, W=60, R=0.1, half_angle=np.radians(60)):
    th = np.linspace(-half_angle, half_angle, W)
    y = np.arange(H) * (R * 2 * half_angle / (W - 1))
    TH, Y = np.meshgrid(th, y)
    P = np.stack([R * np.sin(TH), Y, 0.5 - R * np.cos(TH)], -1)
    return P, np.stack([R * TH, Y], -1)


@pytest.mark.parametrize("interpolation", ["landmark", "bilinear"])
def test_plane_flattens_to_itself_up_to_rigid_motion(interpolation):
    mesh = plane_mesh()
    flat = flatten_mesh(mesh, dataclasses.replace(SMALL, interpolation=interpolation))
    # the plane's intrinsic coordinates: unroll the tilt
    V = mesh.V
    e1 = np.array([1, 0, 0.3]) / np.linalg.norm([1, 0, 0.3])
    e2 = np.array([0, 1, 0.2]) - (np.array([0, 1, 0.2]) @ e1) * e1
    e2 /= np.linalg.norm(e2)
    truth = np.stack([V @ e1, V @ e2], 1)
    extent = np.ptp(truth, axis=0).max()
    assert rigid_fit_error(flat.ST, truth) <= 1e-3 * extent
    # orientation: s along u (columns), t along v (rows), not mirrored
    J = np.linalg.lstsq(np.c_[mesh.vertex_pixel[:, ::-1], np.ones(mesh.n_vertices)], flat.ST, rcond=None)[0][:2]
    assert J[0, 0] > 0 and J[1, 1] > 0 and np.linalg.det(J) > 0


def test_cylinder_unrolls_isometrically():
    P, truth = cylinder_points()
    mesh = triangulate_grid(P, np.ones(P.shape[:2], bool))
    flat = flatten_mesh(mesh, SMALL)
    assert stress1(flat.D_landmarks, flat.X) <= 0.005
    extent = np.ptp(truth, axis=0).max()
    T = truth.reshape(-1, 2)[mesh.pixel_vertex.ravel() >= 0]
    assert rigid_fit_error(flat.ST, T) <= 5e-3 * extent
    # chessboard squares of 10 mm in (s, t) mapped back onto the surface keep 10 mm sides
    to3d = LinearNDInterpolator(flat.ST, mesh.V)
    L = 0.01
    lo, hi = flat.ST.min(0), flat.ST.max(0)
    a = np.arange(np.ceil(lo[0] / L) + 1, np.floor(hi[0] / L) - 1) * L
    b = np.arange(np.ceil(lo[1] / L) + 1, np.floor(hi[1] / L) - 1) * L
    A, B = np.meshgrid(a, b)
    C = to3d(np.stack([A, B], -1))
    assert np.isfinite(C).all() and C.shape[0] >= 5 and C.shape[1] >= 5
    sides = np.concatenate([np.linalg.norm(np.diff(C, axis=0), axis=-1).ravel(),
                            np.linalg.norm(np.diff(C, axis=1), axis=-1).ravel()])
    assert np.abs(sides / L - 1).max() <= 0.02


def test_sinsin_landmark_interpolation_no_worse_than_bilinear():
    N = 61
    c = np.linspace(0, 0.2, N)
    X, Y = np.meshgrid(c, c)
    Z = 0.5 - 0.02 * np.sin(2 * np.pi * X / 0.1) * np.sin(2 * np.pi * Y / 0.1)
    mesh = triangulate_grid(np.stack([X, Y, Z], -1), np.ones((N, N), bool))
    from flatscan.core.geodesic import GeodesicSolver
    from flatscan.core.metrics import pair_sample, stress1_pairs

    solver = GeodesicSolver(mesh.V, mesh.F)
    i, j = pair_sample(mesh.n_vertices, count=3000, seed=1, n_sources=30)
    src, row = np.unique(i, return_inverse=True)
    delta = solver.distances(src)[row, j]
    out = {}
    for method in ("landmark", "bilinear"):
        flat = flatten_mesh(mesh, dataclasses.replace(SMALL, interpolation=method), solver=solver)
        out[method] = stress1_pairs(delta, flat.ST, i, j)
    assert out["landmark"] <= out["bilinear"]
    assert out["landmark"] < 0.1  # a curved surface: distorted, but near the diagonal


def test_smacof_refinement_lowers_landmark_stress():
    N = 41
    c = np.linspace(-1, 1, N)
    X, Y = np.meshgrid(c, c)
    Z = 1.5 - np.sqrt(np.clip(4 - X ** 2 - Y ** 2, 0, None))  # sphere cap, R = 2
    mesh = triangulate_grid(np.stack([X, Y, Z], -1) * 0.05, np.ones((N, N), bool))
    plain = flatten_mesh(mesh, SMALL)
    ref = flatten_mesh(mesh, dataclasses.replace(SMALL, refine="smacof"))
    assert ref.refined is not None
    assert ref.refined.stress_after < ref.refined.stress_before
    assert stress1(ref.D_landmarks, ref.X) < stress1(plain.D_landmarks, plain.X)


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
    assert set(m["seconds"]) >= {"read", "mesh", "geodesic", "mds", "interpolate", "texture", "outputs"}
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
