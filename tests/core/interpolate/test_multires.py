"""upsample_st (compiled) against its numpy version, kept here as the reference: the same bits."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from flatscan.core.interpolate.multires import _barycentric, _cell_triangles, upsample_st
from flatscan.core.mesh import triangulate_grid
from flatscan.core.mesh.decimate import coarse_level
from flatscan.sources.range import read_capture


def reference_upsample_st(pixels, level, ST):
    """upsample_st as it was in numpy (main ec03b3f), returning (ST_full, inside)."""
    pixels = np.asarray(pixels, dtype=np.float64)
    cm = level.mesh
    ij = cm.vertex_pixel.astype(np.float64)
    F = cm.F
    Hc, Wc = cm.shape
    q = (pixels - np.asarray(level.origin, np.float64)) / level.step
    ci = np.clip(np.floor(q[:, 0]).astype(np.int64), 0, max(Hc - 2, 0))
    cj = np.clip(np.floor(q[:, 1]).astype(np.int64), 0, max(Wc - 2, 0))
    table = _cell_triangles(cm.vertex_pixel, F, (Hc, Wc))
    cand = table[ci * max(Wc - 1, 1) + cj]
    N = len(q)
    tri = np.full(N, -1, np.int64)
    lam = np.zeros((N, 3))
    for slot in (0, 1):
        t = cand[:, slot]
        sel = np.flatnonzero((tri < 0) & (t >= 0))
        if sel.size == 0:
            continue
        f = F[t[sel]]
        with np.errstate(divide="ignore", invalid="ignore"):
            b = _barycentric(q[sel], ij[f[:, 0]], ij[f[:, 1]], ij[f[:, 2]])
        hit = (b >= -1e-9).all(axis=1)
        tri[sel[hit]] = t[sel[hit]]
        lam[sel[hit]] = b[hit]
    inside = tri >= 0
    out_ = np.flatnonzero(~inside)
    if out_.size:
        centroid = ij[F].mean(axis=1)
        _, near = cKDTree(centroid).query(q[out_])
        f = F[near]
        tri[out_] = near
        lam[out_] = _barycentric(q[out_], ij[f[:, 0]], ij[f[:, 1]], ij[f[:, 2]])
    f = F[tri]
    res = (lam[:, 0:1] * ST[f[:, 0]] + lam[:, 1:2] * ST[f[:, 1]] + lam[:, 2:3] * ST[f[:, 2]])
    return res, inside


def bumpy(mask, rng):
    H, W = mask.shape
    r, c = np.mgrid[0:H, 0:W].astype(float)
    z = 1 + 0.02 * np.sin(c / 3) * np.cos(r / 5) + 0.001 * rng.random((H, W))
    return np.stack([c * 0.002, r * 0.002, z], -1)


def check(mesh, level, rng, d=2):
    ST = rng.normal(size=(level.mesh.n_vertices, d))
    got, inside = upsample_st(mesh.vertex_pixel, level, ST, return_inside=True)
    want, want_inside = reference_upsample_st(mesh.vertex_pixel, level, ST)
    np.testing.assert_array_equal(inside, want_inside)
    np.testing.assert_array_equal(got, want)  # bit for bit
    return inside


@pytest.mark.parametrize("step", [2, 3, 4, 7])
def test_random_masks_and_steps_agree_with_numpy_bit_for_bit(step):
    rng = np.random.default_rng(step)
    for density in (0.97, 0.995, 1.0):
        mask = rng.random((61, 83)) < density
        mask[:, :3] = False  # a border the lattice does not reach
        mesh = triangulate_grid(bumpy(mask, rng), mask)
        level = coarse_level(mesh, step=step)
        inside = check(mesh, level, rng, d=2 if density < 1 else 3)
        assert inside.any() and not inside.all()  # both paths taken


def test_a_disc_with_a_hole_agrees_with_numpy():
    rng = np.random.default_rng(0)
    r, c = np.mgrid[0:90, 0:90]
    mask = ((r - 45) ** 2 + (c - 45) ** 2 < 44 ** 2) & ((r - 40) ** 2 + (c - 50) ** 2 > 8 ** 2)
    mesh = triangulate_grid(bumpy(mask, rng), mask)
    check(mesh, coarse_level(mesh, step=4), rng)


def test_a_real_capture_agrees_with_numpy(shared_scans, tmp_path):
    (tmp_path / "scan.yaml").write_text(f"range: {shared_scans / 'tum-rgbd-frame' / 'TUM_depth.png'}\n"
                                        "depth_scale: 0.0002\ncamera: {fx: 525, fy: 525, cx: 319.5, cy: 239.5}\n")
    cap = read_capture(tmp_path, allow_outside_paths=True)
    mesh = triangulate_grid(cap.points, cap.mask, footprint=cap.footprint)
    rng = np.random.default_rng(1)
    check(mesh, coarse_level(mesh, step=3, footprint=cap.footprint), rng)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_one_non_finite_value_is_refused(bad):
    rng = np.random.default_rng(2)
    mask = np.ones((20, 25), bool)
    mesh = triangulate_grid(bumpy(mask, rng), mask)
    level = coarse_level(mesh, step=2)
    ST = rng.normal(size=(level.mesh.n_vertices, 2))
    pixels = mesh.vertex_pixel.astype(float)
    pixels[7, 1] = bad
    with pytest.raises(ValueError, match="pixels: expected finite values"):
        upsample_st(pixels, level, ST)
    ST[3, 0] = bad
    with pytest.raises(ValueError, match="ST: expected finite values"):
        upsample_st(mesh.vertex_pixel, level, ST)
