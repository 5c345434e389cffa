"""The compiled grid pinch resolution against its numpy version (kept here as the reference), bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from flatscan.core.mesh import triangulate_grid
from flatscan.core.mesh.gridpinch import _local_fans, grid_resolve, keep_manifold_component
from flatscan.sources.range import read_capture


def _ref_edge_keys(mesh):
    W = mesh.shape[1]
    pix = mesh.vertex_pixel[:, 0] * W + mesh.vertex_pixel[:, 1]
    P = pix[mesh.F]
    a, b = P.reshape(-1), P[:, [1, 2, 0]].reshape(-1)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    d = hi - lo
    return 4 * lo + np.where((d == 1) & (lo % W < W - 1), 0, np.where(d == W, 1, np.where(d == W + 1, 2, 3)))


def _ref_components(key, alive, K):
    m = len(alive)
    h = np.flatnonzero(np.repeat(alive, 3))
    cnt = np.bincount(key[h], minlength=K)
    two = h[cnt[key[h]] == 2]
    first = np.full(K, -1, np.int64)
    first[key[two[::-1]]] = two[::-1]
    A = coo_matrix((np.ones(len(two), np.int8), (two // 3, first[key[two]] // 3)), shape=(m, m))
    _, label = connected_components(A, directed=False)
    return np.where(alive, label, -1)


def _ref_pinch_vertices(F, key, alive, K, n):
    h = np.flatnonzero(np.repeat(alive, 3))
    cnt = np.bincount(key[h], minlength=K)
    bnd = h[cnt[key[h]] == 1]
    a, b = F.reshape(-1), F[:, [1, 2, 0]].reshape(-1)
    return np.flatnonzero(np.bincount(a[bnd], minlength=n) + np.bincount(b[bnd], minlength=n) >= 4)


def reference_grid_resolve(mesh):
    """grid_resolve as it was in numpy (main ec03b3f): sorts, bincounts and scipy's connected_components."""
    F, n, m = mesh.F, mesh.n_vertices, mesh.n_triangles
    K = 4 * mesh.shape[0] * mesh.shape[1]
    key = _ref_edge_keys(mesh)
    alive = np.ones(m, bool)
    label0 = _ref_components(key, alive, K)
    pinch0 = _ref_pinch_vertices(F, key, alive, K, n)
    if label0.max() == 0 and len(pinch0) == 0:
        return None
    corner_order = np.argsort(F.reshape(-1), kind="stable")
    start = np.searchsorted(F.reshape(-1)[corner_order], np.arange(n + 1))
    at = lambda v: corner_order[start[v]:start[v + 1]] // 3
    vl = np.full(n, -1, np.int64)
    vl[F.reshape(-1)] = np.repeat(label0, 3)
    sizes = np.bincount(vl, minlength=label0.max() + 1)
    pinch_labels = {int(v): set(label0[at(v)].tolist()) for v in pinch0}
    for v, labs in pinch_labels.items():
        for lab in labs - {int(vl[v])}:
            sizes[lab] += 1
    fan_dropped = 0
    label = label0
    while True:
        tri_count = np.bincount(label[alive])
        best = int(label[np.flatnonzero(alive & (label >= 0) & (tri_count[np.maximum(label, 0)] == tri_count.max()))[0]])
        alive &= label == best
        pinches = _ref_pinch_vertices(F, key, alive, K, n)
        if len(pinches) == 0:
            break
        drop = []
        for v in pinches:
            tris = at(v)
            fans = sorted(_local_fans(F, int(v), tris[alive[tris]]), key=lambda f: (-len(f), min(f)))
            drop += [t for f in fans[1:] for t in f]
        drop = np.unique(np.asarray(drop, np.int64))
        alive[drop] = False
        fan_dropped += len(drop)
        label = _ref_components(key, alive, K)
    kept0 = int(label0[np.flatnonzero(alive)[0]])
    hinged = set()
    for labs in pinch_labels.values():
        if kept0 in labs:
            hinged |= labs - {kept0}
    tri0 = np.bincount(label0)
    order = np.argsort(-sizes, kind="stable")
    return dict(alive=alive, component_sizes=tuple(int(c) for c in sizes[order]),
                nonmanifold_vertices=len(pinch0), hinged_pieces=len(hinged),
                hinged_triangles=int(sum(tri0[h] for h in hinged)), fan_triangles=fan_dropped)


def assert_same(mesh):
    got, want = grid_resolve(mesh), reference_grid_resolve(mesh)
    if want is None:
        assert got is None
        return
    assert got is not None
    np.testing.assert_array_equal(got.pop("alive"), want.pop("alive"))
    assert got == want


def plane(mask):
    r, c = np.mgrid[0:mask.shape[0], 0:mask.shape[1]].astype(float)
    return np.stack([c, r, np.ones_like(r)], -1)


@pytest.mark.parametrize("density", [0.55, 0.7, 0.85, 0.95])
def test_random_masks_with_holes_pinches_and_hinges_agree_with_numpy(density):
    rng = np.random.default_rng(int(density * 100))
    seen = 0
    for _ in range(25):
        H, W = rng.integers(3, 30, 2)
        mask = rng.random((H, W)) < density
        if not (mask[:-1, :-1] & mask[1:, :-1] & mask[:-1, 1:] & mask[1:, 1:]).any():
            continue
        every = triangulate_grid(plane(mask), mask, keep="all", jump_factor=np.inf)
        assert_same(every)
        seen += grid_resolve(every) is not None
    assert seen > 5  # most masks have several pieces or pinches


def test_pieces_hinged_at_one_pixel_and_a_ring_pinch():
    mask = np.zeros((26, 26), bool)
    mask[3:23, 3:23] = True
    for r, c in ((1, 1), (1, 22), (22, 1), (22, 22)):  # flaps sharing one corner pixel of the square
        mask[r:r + 3, c:c + 3] = True
    mask[10:14, 10:14] = False  # a hole
    mask[9, 9] = mask[8, 8] = mask[8, 9] = mask[9, 8] = True
    every = triangulate_grid(plane(mask), mask, keep="all", jump_factor=np.inf)
    r = grid_resolve(every)
    assert r["hinged_pieces"] == 4 and r["nonmanifold_vertices"] >= 4
    assert_same(every)
    # a one-piece mesh needs nothing
    full = triangulate_grid(plane(np.ones((5, 6), bool)), np.ones((5, 6), bool), keep="all")
    assert grid_resolve(full) is None and keep_manifold_component(full).component_sizes == (30,)


def test_depth_jump_cuts_agree_with_numpy():
    rng = np.random.default_rng(3)
    for _ in range(10):
        mask = rng.random((40, 50)) < 0.9
        P = plane(mask)
        P[..., 2] += (rng.random((40, 50)) < 0.05) * 20.0  # flying pixels cut by the jump rule
        every = triangulate_grid(P, mask, footprint=np.ones((40, 50)), keep="all")
        assert every.cut_triangles > 0
        assert_same(every)


@pytest.mark.parametrize("name,scale,camera", [
    ("tum-rgbd-frame/TUM_depth.png", 0.0002, "{fx: 525, fy: 525, cx: 319.5, cy: 239.5}"),
    ("tum-rgbd-frame/person_depth_primesense.png", 0.001, "{fx: 525, fy: 525, cx: 319.5, cy: 239.5}"),
    ("pcl-openni-rgbd/frame_20121214T142255.814212_depth.tiff", 0.001, "{fx: 525, fy: 525, cx: 320, cy: 240}"),
])
def test_real_captures_agree_with_numpy(shared_scans, tmp_path, name, scale, camera):
    (tmp_path / "scan.yaml").write_text(f"range: {shared_scans / name}\ndepth_scale: {scale}\ncamera: {camera}\n")
    cap = read_capture(tmp_path, allow_outside_paths=True)
    every = triangulate_grid(cap.points, cap.mask, footprint=cap.footprint, keep="all")
    r = grid_resolve(every)
    assert r is not None and len(r["component_sizes"]) > 1  # real frames come in pieces
    assert_same(every)
