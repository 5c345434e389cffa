"""Grid triangulation: diagonals, depth-jump cuts, holes and components."""

from __future__ import annotations

import re

import numpy as np
import pytest

from flatscan.core.mesh import triangulate_grid
from flatscan.core.mesh.manifold import manifold_mesh
from flatscan.core.mesh.triangulate import grid_footprint


def grid_points(H, W, z, pitch=0.01):
    r, c = np.mgrid[0:H, 0:W].astype(np.float64)
    return np.stack([c * pitch, r * pitch, z + 0 * r], -1)


def signed_uv_area(mesh):
    uv = mesh.vertex_pixel[:, ::-1].astype(float)  # (u, v) = (col, row)
    a = uv[mesh.F[:, 1]] - uv[mesh.F[:, 0]]
    b = uv[mesh.F[:, 2]] - uv[mesh.F[:, 0]]
    return 0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])


def test_full_grid_counts_and_orientation():
    mesh = triangulate_grid(grid_points(6, 7, 1.0), np.ones((6, 7), bool))
    assert mesh.n_vertices == 42 and mesh.n_triangles == 2 * 5 * 6
    np.testing.assert_allclose(signed_uv_area(mesh), 0.5)  # counter-clockwise in (u, v)
    # index maps both ways
    assert (mesh.pixel_vertex[tuple(mesh.vertex_pixel.T)] == np.arange(42)).all()
    np.testing.assert_allclose(mesh.V[mesh.pixel_vertex[2, 3]], [0.03, 0.02, 1.0])


def test_split_along_shorter_3d_diagonal():
    P = grid_points(2, 2, 0.0)
    P[1, 1, 2] = 0.05  # lifting corner d makes a-d longer than b-c
    mesh = triangulate_grid(P, np.ones((2, 2), bool), jump_factor=np.inf)
    a, b, c, d = (mesh.pixel_vertex[i, j] for i, j in ((0, 0), (0, 1), (1, 0), (1, 1)))
    edges = {frozenset(e) for t in mesh.F for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    assert frozenset((b, c)) in edges and frozenset((a, d)) not in edges
    P[1, 1, 2] = -0.05
    P[0, 1, 2] = 0.05
    mesh = triangulate_grid(P, np.ones((2, 2), bool), jump_factor=np.inf)
    edges = {frozenset(e) for t in mesh.F for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    assert frozenset((a, d)) in edges


def test_step_edge_is_cut_by_the_jump_rule():
    P = grid_points(10, 20, 1.0)
    P[:, 10:, 2] = 1.2  # a 20 cm step between columns 9 and 10; pitch 1 cm
    fp = np.full((10, 20), 0.01)
    mesh = triangulate_grid(P, np.ones((10, 20), bool), footprint=fp, keep="all")
    assert mesh.cut_triangles == 2 * 9  # the one column of cells across the step
    assert mesh.component_sizes == (100, 100)
    kept = triangulate_grid(P, np.ones((10, 20), bool), footprint=fp, jump_factor=np.inf)
    assert kept.cut_triangles == 0 and kept.component_sizes == (200,)
    # a gentle slope of 2 footprints per pixel is not cut
    P2 = grid_points(10, 20, 1.0)
    P2[..., 2] += np.arange(20) * 0.02
    assert triangulate_grid(P2, np.ones((10, 20), bool), footprint=fp).cut_triangles == 0


def test_hole_stays_a_hole():
    mask = np.ones((12, 12), bool)
    mask[4:7, 5:8] = False
    mesh = triangulate_grid(grid_points(12, 12, 1.0), mask)
    assert mesh.n_vertices == 144 - 9
    assert (mesh.pixel_vertex[4:7, 5:8] == -1).all()
    # no triangle spans the hole: all edges are grid neighbours (length <= sqrt(2) px)
    uv = mesh.vertex_pixel.astype(float)
    for i, j in ((0, 1), (1, 2), (2, 0)):
        assert (np.linalg.norm(uv[mesh.F[:, i]] - uv[mesh.F[:, j]], axis=1) <= np.sqrt(2) + 1e-9).all()
    # the cells that touch the 3x3 hole are gone: (12-1)^2 cells minus the 4x4 touching it
    assert mesh.n_triangles == 2 * (121 - 16)


def test_largest_component_is_kept_and_others_reported():
    mask = np.zeros((10, 30), bool)
    mask[:, 0:12] = True   # 120 pixels
    mask[2:6, 15:19] = True  # 16 pixels
    mask[0:3, 25:28] = True  # 9 pixels
    mask[8, 29] = True      # isolated pixel: no triangle
    mesh = triangulate_grid(grid_points(10, 30, 1.0), mask)
    assert mesh.component_sizes == (120, 16, 9)
    assert mesh.n_vertices == 120
    assert mesh.vertex_pixel[:, 1].max() == 11
    assert mesh.F.max() == 119


def test_nan_points_are_invalid_even_if_masked_valid():
    P = grid_points(5, 5, 1.0)
    P[2, 2] = np.nan
    mesh = triangulate_grid(P, np.ones((5, 5), bool))
    assert mesh.pixel_vertex[2, 2] == -1 and np.isfinite(mesh.V).all()


def test_grid_footprint_ignores_the_far_side_of_a_jump():
    P = grid_points(8, 8, 1.0, pitch=0.002)
    P[:, 4:, 2] = 2.0
    fp = grid_footprint(P, np.ones((8, 8), bool))
    np.testing.assert_allclose(fp, 0.002)


@pytest.mark.parametrize("kwargs, message", [
    (dict(points=np.zeros((4, 4)), mask=np.ones((4, 4), bool)), "points: expected shape (H, W, 3), got (4, 4)"),
    (dict(points=np.zeros((4, 4, 3)), mask=np.ones((4, 5), bool)), "mask: expected shape (4, 4), got (4, 5)"),
    (dict(points=np.zeros((4, 4, 3)), mask=np.ones((4, 4), bool), jump_factor=0), "jump_factor: expected a positive number, got 0"),
    (dict(points=np.zeros((4, 4, 3)), mask=np.ones((4, 4), bool), keep="biggest"), "keep: expected 'largest' or 'all', got 'biggest'"),
    (dict(points=np.zeros((4, 4, 3)), mask=np.ones((4, 4), bool), footprint=np.ones((3, 3))), "footprint: expected shape (4, 4), got (3, 3)"),
    (dict(points=np.zeros((4, 4, 3)), mask=np.eye(4, dtype=bool)), "no triangle survives: the mask has no 2x2 block of valid, connected pixels"),
])
def test_validation_messages(kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        triangulate_grid(**kwargs)


# --------------------------------------------------------------------------
# The compiled triangulation gives exactly the results of the first, numpy
# version, kept here as the reference.


def _reference_triangulate(points, mask, footprint, jump_factor, keep):
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    mask = mask & np.isfinite(points).all(axis=-1)
    H, W = mask.shape
    idx = np.arange(H * W).reshape(H, W)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    m = mask.ravel()
    cell_ok = m[a] & m[b] & m[c] & m[d]
    a, b, c, d = a[cell_ok], b[cell_ok], c[cell_ok], d[cell_ok]
    P = points.reshape(-1, 3)
    split_ad = np.linalg.norm(P[a] - P[d], axis=1) <= np.linalg.norm(P[b] - P[c], axis=1)
    t1 = np.where(split_ad[:, None], np.stack([a, d, c], 1), np.stack([a, b, c], 1))
    t2 = np.where(split_ad[:, None], np.stack([a, b, d], 1), np.stack([b, d, c], 1))
    T = np.concatenate([t1, t2])
    n_before = len(T)
    if np.isfinite(jump_factor) and len(T):
        fp = footprint.ravel()
        rows, cols = T // W, T % W
        keep_tri = np.ones(len(T), bool)
        for i, j in ((0, 1), (1, 2), (2, 0)):
            length = np.linalg.norm(P[T[:, i]] - P[T[:, j]], axis=1)
            grid_len = np.hypot(rows[:, i] - rows[:, j], cols[:, i] - cols[:, j])
            scale = np.fmax(fp[T[:, i]], fp[T[:, j]])
            with np.errstate(invalid="ignore"):
                keep_tri &= ~(length > jump_factor * scale * grid_len)
        T = T[keep_tri]
    used = np.unique(T)
    local = np.full(H * W, -1, np.int64)
    local[used] = np.arange(len(used))
    TL = local[T]
    e = np.concatenate([TL[:, [0, 1]], TL[:, [1, 2]]])
    g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(len(used), len(used)))
    ncomp, labels = connected_components(g, directed=False)
    sizes = np.bincount(labels, minlength=ncomp)
    order = np.argsort(-sizes, kind="stable")
    if keep == "largest":
        keep_v = labels == order[0]
        used, TL = used[keep_v], TL[keep_v[TL[:, 0]]]
        TL = (np.cumsum(keep_v) - 1)[TL]
    pixel_vertex = np.full((H, W), -1, np.int64)
    pixel_vertex.ravel()[used] = np.arange(len(used))
    vertex_pixel = np.stack([used // W, used % W], axis=1).astype(np.int64)
    return P[used], TL.astype(np.int64), vertex_pixel, pixel_vertex, tuple(sizes[order]), n_before - len(T)


def _random_capture(seed, H, W):
    rng = np.random.default_rng(seed)
    r, c = np.mgrid[0:H, 0:W].astype(np.float64)
    z = 1.0 + 0.05 * np.sin(r / 3.0) * np.cos(c / 4.0) + 0.002 * rng.standard_normal((H, W))
    z[rng.random((H, W)) < 0.03] += 0.3  # flying pixels: depth jumps
    P = np.stack([c * 0.002 * z, r * 0.002 * z, z], -1)
    mask = rng.random((H, W)) > 0.08
    mask[H // 3:H // 2, :] &= rng.random(W) > 0.5  # a ragged band splitting components
    P[rng.random((H, W)) < 0.01] = np.nan
    fp = 0.002 * z
    fp[rng.random((H, W)) < 0.05] = np.nan  # missing footprints never cut
    return P, mask, fp


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("keep", ["largest", "all"])
def test_same_mesh_as_the_reference_implementation(seed, keep):
    H, W = (17 + 7 * seed, 23 + 5 * seed)
    P, mask, fp = _random_capture(seed, H, W)
    jump = [5.0, 2.0, np.inf][seed % 3]
    mesh = triangulate_grid(P, mask, footprint=fp, jump_factor=jump, keep=keep)
    V, F, vp, pv, sizes, cut = _reference_triangulate(P, mask, fp, jump, "all")
    if keep == "largest":  # the largest edge-connected piece, pinches dropped: as the general manifold_mesh does
        mm = manifold_mesh(F, len(V), pinch="drop")
        V, F, vp, sizes = V[mm.vertex_old], mm.F, vp[mm.vertex_old], mm.component_sizes
        pv = np.full(pv.shape, -1, np.int64)
        pv[tuple(vp.T)] = np.arange(len(V))
    assert mesh.V.tobytes() == V.tobytes() and mesh.V.shape == V.shape
    assert mesh.F.dtype == F.dtype and np.array_equal(mesh.F, F)
    assert np.array_equal(mesh.vertex_pixel, vp) and np.array_equal(mesh.pixel_vertex, pv)
    assert mesh.component_sizes == sizes and mesh.cut_triangles == cut
    if seed == 0:
        assert len(sizes) > 1 and cut > 0  # the case exercises components and cuts


def _reference_footprint(points, mask):
    import warnings

    H, W = mask.shape
    best = np.full((H, W), np.inf)
    for axis in (0, 1):
        a = [slice(None)] * 2
        b = [slice(None)] * 2
        a[axis] = slice(0, -1)
        b[axis] = slice(1, None)
        a, b = tuple(a), tuple(b)
        with np.errstate(invalid="ignore"):
            d = np.where(mask[a] & mask[b], np.linalg.norm(points[a] - points[b], axis=-1), np.inf)
        best[a] = np.minimum(best[a], d)
        best[b] = np.minimum(best[b], d)
    best[~np.isfinite(best)] = np.nan
    best[~mask] = np.nan
    win = np.lib.stride_tricks.sliding_window_view(np.pad(best, 2, constant_values=np.nan), (5, 5))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        med = np.nanmedian(win.reshape(H, W, 25), axis=-1)
    med[~mask] = np.nan
    return med


@pytest.mark.parametrize("seed", range(4))
def test_grid_footprint_same_as_the_reference_implementation(seed):
    P, mask, _ = _random_capture(seed, 19 + 3 * seed, 26)
    P[0, 0] = np.nan
    mask[0, 0] = True  # a valid-flagged NaN point poisons its neighbours' minimum, as in numpy
    fp = grid_footprint(P, mask)
    ref = _reference_footprint(P, mask)
    assert fp.tobytes() == ref.tobytes()
    assert np.isnan(fp).any() and np.isfinite(fp).any()
