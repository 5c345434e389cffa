"""Tests of the fast-marching solver on surfaces with known geodesics."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.core.geodesic import GeodesicSolver, dijkstra_distances, geodesic_distances
from flatscan.core.mesh import triangulate_grid


def grid_mesh(points, mask=None):
    """Triangulate an (H, W, 3) point grid; returns V, F and pixel_vertex."""
    if mask is None:
        mask = np.ones(points.shape[:2], bool)
    m = triangulate_grid(points, mask, jump_factor=np.inf, keep="all")
    return m.V, m.F, m.pixel_vertex


def plane_points(H, W, *, h=0.01):
    """Grid in a tilted plane; returns points (H, W, 3) and the in-plane (x, y)."""
    v, u = np.mgrid[0:H, 0:W].astype(float)
    x, y = h * u, h * v
    c, s = np.cos(0.4), np.sin(0.4)
    P = np.stack([x, c * y, s * y], -1)
    return P, np.stack([x, y], -1)


#: Relative tolerance of "exact" distances: the sweep stores its stencil geometry in float32
#: (rounded by at most 2**-24 = 6e-8 relative) and computes in float64.
EXACT = 1e-7


def rel(D, E):
    m = E > 0
    return np.abs(D[m] - E[m]) / E[m]


def test_plane_is_euclidean_exactly():
    P, _ = plane_points(30, 25)
    V, F, _ = grid_mesh(P)
    src = np.array([0, 24, 30 * 25 - 1, 15 * 25 + 12, 7])
    D = GeodesicSolver(V, F).distances(src)
    E = np.linalg.norm(V[src][:, None] - V[None], axis=-1)
    assert D.shape == (5, V.shape[0]) and D.dtype == np.float64
    np.testing.assert_allclose(D, E, rtol=EXACT)


def test_cylinder_is_unrolled_plane():
    R, H, W = 0.1, 20, 40
    th = np.linspace(-0.45 * np.pi, 0.45 * np.pi, W)
    y = np.linspace(0.0, 0.2, H)
    T, Y = np.meshgrid(th, y)
    P = np.stack([R * np.sin(T), Y, R * np.cos(T)], -1)
    V, F, _ = grid_mesh(P)
    src = np.array([0, 10 * W + 20, H * W - 1])
    D = GeodesicSolver(V, F).distances(src)
    # The polyhedral cylinder unrolls exactly onto a grid of chord width.
    chord = 2 * R * np.sin((th[1] - th[0]) / 2)
    col, row = np.arange(H * W) % W, np.arange(H * W) // W
    E = np.hypot(chord * (col[src][:, None] - col[None]), y[row[src]][:, None] - y[row][None])
    np.testing.assert_allclose(D, E, rtol=EXACT)
    # ... and within the chord error of the smooth cylinder's unrolled distance.
    E_smooth = np.hypot(R * (T.ravel()[src][:, None] - T.ravel()[None]), Y.ravel()[src][:, None] - Y.ravel()[None])
    assert rel(D, E_smooth).max() < 1e-3


def test_sphere_cap_is_great_circle():
    R, N = 1.0, 41
    t = np.linspace(-1, 1, N)
    a, b = np.meshgrid(t, t)
    p, q = a * np.sqrt(1 - b * b / 2), b * np.sqrt(1 - a * a / 2)
    rho, phi = (np.pi / 3) * np.minimum(np.hypot(p, q), 1), np.arctan2(q, p)
    P = R * np.stack([np.sin(rho) * np.cos(phi), np.sin(rho) * np.sin(phi), np.cos(rho)], -1)
    V, F, pv = grid_mesh(P)
    solver = GeodesicSolver(V, F)
    assert solver.n_obtuse > 0 and solver.n_split > 0
    lm = pv[::8, ::8].ravel()
    D = solver.distances(lm)[:, lm]
    U = V[lm] / np.linalg.norm(V[lm], axis=1, keepdims=True)
    E = R * np.arctan2(np.linalg.norm(np.cross(U[:, None], U[None]), axis=-1), U @ U.T)
    r = rel(D, E)
    assert r.mean() < 2e-3 and r.max() < 1e-2
    # polyhedral distances on an inscribed mesh are shorter, never much longer
    assert (D <= E * (1 + 2e-3) + 1e-12).all()


def sheared_mesh(n=21, shear=1.0):
    """Plane grid sheared by ``shear`` and split along the long diagonal.

    Every cell gives a triangle with a 90 + atan(shear) degree angle.
    """
    v, u = np.mgrid[0:n, 0:n].astype(float)
    X = np.stack([u + shear * v, v, np.zeros_like(u)], -1).reshape(-1, 3) * 0.01
    idx = np.arange(n * n).reshape(n, n)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    F = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
    return X, F, idx


def test_sheared_grid_obtuse_triangles_are_unfolded_accurate_and_monotone():
    V, F, idx = sheared_mesh()
    solver = GeodesicSolver(V, F)
    assert solver.n_obtuse == len(F)  # one obtuse corner in every triangle
    assert solver.n_split > 0.8 * solver.n_obtuse
    src = np.array([idx[10, 10], idx[0, 0], idx[20, 3]])
    D = solver.distances(src)
    E = np.linalg.norm(V[src][:, None] - V[None], axis=-1)
    r = rel(D, E)
    assert r.mean() < 1e-3 and r.max() < 1e-2
    assert (D >= E * (1 - EXACT)).all()  # never shorter than the straight line
    # monotone: along every grid row D rises and falls exactly as the
    # Euclidean distance does (no spurious dips at the obtuse corners)
    for row_d, row_e in zip(D, E):
        dd = np.diff(row_d.reshape(idx.shape), axis=1)
        de = np.diff(row_e.reshape(idx.shape), axis=1)
        assert (np.sign(dd) == np.sign(de)).all()


def test_unfolding_beats_plain_obtuse_update():
    """Without the unfolding (shear keeps no acute section inside the mesh)
    the same obtuse grid is less accurate: the split matters."""
    V, F, idx = sheared_mesh(shear=1.0)
    src = np.array([idx[10, 10]])
    E = np.linalg.norm(V[src][:, None] - V[None], axis=-1)
    err_split = rel(GeodesicSolver(V, F).distances(src), E).mean()
    from flatscan.core.geodesic import _fmm

    saved = _fmm.MAX_UNFOLD
    try:
        _fmm.MAX_UNFOLD = 0
        err_plain = rel(GeodesicSolver(V, F).distances(src), E).mean()
    finally:
        _fmm.MAX_UNFOLD = saved
    assert err_split < 0.5 * err_plain


def sinsin_mesh(N=30):
    t = np.linspace(0, 2 * np.pi, N)
    x, y = np.meshgrid(t, t)
    return grid_mesh(np.stack([x, y, np.sin(x) * np.sin(y)], -1))


def test_symmetry_between_landmarks():
    V, F, pv = sinsin_mesh()
    lm = pv[::5, ::5].ravel()
    D = GeodesicSolver(V, F).distances(lm)[:, lm]
    off = ~np.eye(len(lm), dtype=bool)
    asym = np.abs(D - D.T)[off] / np.maximum(D, D.T)[off]
    assert asym.max() < 1e-2 and asym.mean() < 2e-3
    assert np.all(np.diag(D) == 0)


def test_fmm_beats_dijkstra_on_sinsin_and_is_below_it():
    V, F, pv = sinsin_mesh()
    lm = pv[::5, ::5].ravel()
    D = GeodesicSolver(V, F).distances(lm)
    Dd = dijkstra_distances(V, F, lm)
    # Dijkstra paths are mesh-edge paths: never shorter than a geodesic.
    assert (Dd >= D * (1 - 1e-6)).all()
    assert (Dd - D).mean() > 0.03 * D.mean()


def test_sources_on_the_boundary_and_next_to_a_hole():
    # 41 x 41 unit grid with a square hole: vertices strictly inside
    # (14, 26)^2 are missing, so the hole's corners are (14, 14) ... (26, 26).
    P, xy = plane_points(41, 41, h=1.0)
    mask = np.ones((41, 41), bool)
    mask[15:26, 15:26] = False
    V, F, pv = grid_mesh(P, mask)
    solver = GeodesicSolver(V, F)
    # boundary source: the hole does not shadow the top rows from a top corner
    D = solver.distances([pv[0, 0]])[0]
    for r, c in [(0, 40), (10, 40), (14, 30), (40, 0)]:
        assert D[pv[r, c]] == pytest.approx(np.hypot(r, c), rel=1e-9)
    # source left of the hole, target right of it: around two corners
    # (in the hole's shadow the virtual-source update is approximate: the
    # wave behind a corner is a circle about the corner with an offset)
    D = solver.distances([pv[20, 10]])[0]
    Dd = dijkstra_distances(V, F, [pv[20, 10]])[0]
    exact = 12 + 2 * np.sqrt(52)
    assert D[pv[20, 30]] == pytest.approx(exact, rel=5e-3)
    assert exact <= D[pv[20, 30]] < Dd[pv[20, 30]]
    # source on the hole's edge: to the opposite edge around one corner each way
    D = solver.distances([pv[14, 20]])[0]
    assert D[pv[26, 20]] == pytest.approx(6 + 12 + 6, rel=1e-9)
    assert D[pv[20, 26]] == pytest.approx(6 + 6, rel=1e-9)
    # a vertex in the hole's shadow
    assert D[pv[30, 20]] == pytest.approx(6 + 12 + np.hypot(4, 6), rel=5e-3)


def test_disconnected_vertex_is_inf_or_an_error():
    P, _ = plane_points(4, 4)
    V, F, _ = grid_mesh(P)
    V = np.vstack([V, [[5.0, 5.0, 5.0]]])  # vertex 16: in no triangle
    solver = GeodesicSolver(V, F)
    D = solver.distances([0, 5], allow_unreachable=True)
    assert np.isinf(D[:, 16]).all() and np.isfinite(D[:, :16]).all()
    with pytest.raises(ValueError, match=r"^1 of 17 vertices are unreachable from 2 of 2 sources \(the mesh has several components or unreferenced vertices\); pass allow_unreachable=True to get inf there$"):
        solver.distances([0, 5])
    D = solver.distances([16], allow_unreachable=True)
    assert D[0, 16] == 0 and np.isinf(D[0, :16]).all()


def test_two_components():
    P, _ = plane_points(3, 3)
    V1, F1, _ = grid_mesh(P)
    V = np.vstack([V1, V1 + [1.0, 0, 0]])
    F = np.vstack([F1, F1 + 9])
    D = geodesic_distances(V, F, [0, 9], allow_unreachable=True)
    assert np.isfinite(D[0, :9]).all() and np.isinf(D[0, 9:]).all()
    assert np.isfinite(D[1, 9:]).all() and np.isinf(D[1, :9]).all()
    np.testing.assert_allclose(D[0, :9], D[1, 9:])
    with pytest.raises(ValueError, match=r"^18 of 18 vertices are unreachable from 2 of 2 sources"):
        geodesic_distances(V, F, [0, 9])


def test_one_off_matches_solver_and_workers_agree():
    V, F, _ = sinsin_mesh(20)
    src = np.arange(0, 400, 37)
    D1 = geodesic_distances(V, F, src, workers=1)
    D2 = GeodesicSolver(V, F).distances(src, workers=2)
    D3 = GeodesicSolver(V, F).distances(src[::-1])[::-1]
    np.testing.assert_array_equal(D1, D2)
    np.testing.assert_array_equal(D1, D3)


def test_scalar_source_and_list_inputs():
    P, _ = plane_points(3, 3)
    V, F, _ = grid_mesh(P)
    D = geodesic_distances(V.tolist(), F.tolist(), 4)
    assert D.shape == (1, 9)
    assert D[0, 4] == 0 and D[0, 0] == pytest.approx(0.01 * np.sqrt(2))


def test_degenerate_triangle_keeps_its_edges():
    # a zero-area sliver along the top edge of a unit right triangle pair
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0.5, 0, 0]], float)
    F = np.array([[0, 4, 2], [4, 1, 2], [1, 3, 2], [0, 4, 1]])
    D = geodesic_distances(V, F, [0])
    np.testing.assert_allclose(D[0], np.linalg.norm(V, axis=1), rtol=1e-12)


# ------------------------------------------------------------------ validation

V_OK = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
F_OK = np.array([[0, 1, 2]])


@pytest.mark.parametrize(
    "V, F, message",
    [
        (np.zeros((3, 2)), F_OK, r"^V: expected an array of shape \(n, 3\), got shape \(3, 2\)$"),
        (np.zeros(9), F_OK, r"^V: expected an array of shape \(n, 3\), got shape \(9,\)$"),
        (np.array([["a", "b", "c"]] * 3), F_OK, r"^V: expected a real-valued array, got dtype <U1$"),
        (V_OK + 1j, F_OK, r"^V: expected a real-valued array, got dtype complex128$"),
        (np.where(np.eye(3, dtype=bool), np.nan, V_OK), F_OK, r"^V: 3 vertices have non-finite coordinates$"),
        (np.array([[0, 0, np.inf], [1, 0, 0], [0, 1, 0]]), F_OK, r"^V: 1 vertices have non-finite coordinates$"),
        (V_OK, np.array([0, 1, 2]), r"^F: expected an array of shape \(m, 3\), got shape \(3,\)$"),
        (V_OK, np.zeros((2, 4), int), r"^F: expected an array of shape \(m, 3\), got shape \(2, 4\)$"),
        (V_OK, np.zeros((0, 3), int), r"^F: expected at least one triangle, got 0$"),
        (V_OK, F_OK.astype(float), r"^F: expected an integer array, got dtype float64$"),
        (V_OK, np.array([[0, 1, 3]]), r"^F: vertex indices must lie in \[0, 3\), got min 0 and max 3$"),
        (V_OK, np.array([[-1, 1, 2]]), r"^F: vertex indices must lie in \[0, 3\), got min -1 and max 2$"),
        (V_OK, np.array([[0, 1, 2], [0, 2, 2]]), r"^F: 1 triangles repeat a vertex index \(first: triangle 1\)$"),
    ],
)
def test_mesh_validation(V, F, message):
    with pytest.raises(ValueError, match=message):
        GeodesicSolver(V, F)
    with pytest.raises(ValueError, match=message):
        dijkstra_distances(V, F, [0])


@pytest.mark.parametrize(
    "sources, message",
    [
        (np.zeros((2, 2), int), r"^sources: expected a 1-D array of vertex indices, got shape \(2, 2\)$"),
        (np.array([], int), r"^sources: expected at least one source vertex, got 0$"),
        (np.array([0.0, 1.0]), r"^sources: expected integer vertex indices, got dtype float64$"),
        (np.array([True]), r"^sources: expected integer vertex indices, got dtype bool$"),
        (np.array([0, 3]), r"^sources: vertex indices must lie in \[0, 3\), got min 0 and max 3$"),
        (-1, r"^sources: vertex indices must lie in \[0, 3\), got min -1 and max -1$"),
    ],
)
def test_source_validation(sources, message):
    with pytest.raises(ValueError, match=message):
        GeodesicSolver(V_OK, F_OK).distances(sources)
    with pytest.raises(ValueError, match=message):
        dijkstra_distances(V_OK, F_OK, sources)


@pytest.mark.parametrize("workers", [0, -2, 1.5, True, "2"])
def test_workers_validation(workers):
    with pytest.raises(ValueError, match=r"^workers: expected a positive integer, got "):
        GeodesicSolver(V_OK, F_OK).distances([0], workers=workers)


# ------------------------------------------------------------------ update records


def _reference_records(sc, sa, sb, sg, n):
    """The first, numpy regrouping of the stencils into the sweep's records (kept as the reference).

    A record is ten 4-byte words: int32 C, O1, O2, then float32 |XC| and (L, d_c, h_c) of the two slots.
    """
    from flatscan.core.geodesic import _fmm

    two = sb >= 0
    X = np.concatenate([sa, sb[two]])
    C = np.concatenate([sc, sc[two]])
    O = np.concatenate([sb, sa[two]])
    ax, ay, bx, by = np.concatenate([sg, sg[two][:, [2, 3, 0, 1]]]).T
    ex, ey = bx - ax, by - ay
    L = np.hypot(ex, ey)
    with np.errstate(invalid="ignore", divide="ignore"):
        ux, uy = ex / L, ey / L
    slot_geo = np.stack([L, -(ux * ax + uy * ay), np.abs(ux * ay - uy * ax)], axis=1)
    edge = np.hypot(ax, ay)
    order = np.lexsort((C, X))
    X, C, O, slot_geo, edge = X[order], C[order], O[order], slot_geo[order], edge[order]
    new_group = np.ones(len(X), bool)
    new_group[1:] = (X[1:] != X[:-1]) | (C[1:] != C[:-1])
    slot = (np.arange(len(X)) - np.maximum.accumulate(np.where(new_group, np.arange(len(X)), 0))) % 2
    first = slot == 0
    entry = np.cumsum(first) - 1
    rec = np.zeros((int(first.sum()), _fmm.REC_WORDS), np.float32)
    reci = rec.view(np.int32)
    reci[:, 0] = C[first]
    reci[:, 1:3] = -1
    reci[entry, 1 + slot] = O
    rec[:, 3] = edge[first]
    for q in range(3):
        rec[entry, 4 + q + 3 * slot] = slot_geo[:, q]
    indptr = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(X[first], minlength=n), out=indptr[1:])
    return indptr, rec


@pytest.mark.parametrize("case", ["sheared", "degenerate", "sinsin"])
def test_update_records_same_as_the_reference_implementation(case):
    from flatscan.core.geodesic import _fmm
    from flatscan.core.geodesic.solver import _opposite_triangles

    if case == "sheared":
        V, F, _ = sheared_mesh()
    elif case == "degenerate":
        V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0.5, 0, 0]], float)
        F = np.array([[0, 4, 2], [4, 1, 2], [1, 3, 2], [0, 4, 1]])
    else:
        v, u = np.mgrid[0:15, 0:17] / 4.0
        V, F, _ = grid_mesh(np.stack([u, v, np.sin(u) * np.sin(v)], -1))
    st = _fmm.build_stencils(V, F, _opposite_triangles(F, len(V)), _fmm.MAX_UNFOLD)
    if case == "degenerate":
        assert (st[2] < 0).any()  # edge-only stencils present
    indptr, rec = _fmm.build_records(*st[:4], len(V), _fmm.REC_WORDS)
    ref_indptr, ref_rec = _reference_records(*st[:4], len(V))
    assert np.array_equal(indptr, ref_indptr)
    assert rec.shape == ref_rec.shape and rec.tobytes() == ref_rec.tobytes()


# ------------------------------------------------------------------ compact records vs float64


def _virtual_source(P, tp, Q, tq):
    """Two-point update of C = origin from P, Q with distances tp, tq (all float64), or inf.

    The virtual source S with |S - P| = tp, |S - Q| = tq on the far side of PQ from C, used
    when the segment S -> C crosses PQ (written independently of the kernel's frame).
    """
    e = Q - P
    L = np.hypot(*e)
    u = e / L
    a = (tp * tp - tq * tq + L * L) / (2 * L)
    h2 = tp * tp - a * a
    if h2 < -1e-12 * L * L:
        return np.inf
    nrm = np.array([-u[1], u[0]])
    if nrm @ -P > 0:  # towards C: flip to the far side
        nrm = -nrm
    S = P + a * u + np.sqrt(max(h2, 0.0)) * nrm
    cross = lambda p, q: p[0] * q[1] - p[1] * q[0]  # noqa: E731
    X = S * (cross(P, e) / cross(S, e))  # where the line S -> C meets the line PQ
    t = (X - P) @ e / (L * L)
    return float(np.hypot(*S)) if -1e-9 <= t <= 1 + 1e-9 else np.inf


def _reference_march(V, F, source):
    """Fast marching in plain Python on the float64 stencils (heapq, lazy deletion)."""
    import heapq

    from flatscan.core.geodesic import _fmm
    from flatscan.core.geodesic.solver import _opposite_triangles

    sc, sa, sb, sg, *_ = _fmm.build_stencils(V, F, _opposite_triangles(F, len(V)), _fmm.MAX_UNFOLD)
    under = [[] for _ in range(len(V))]
    for i in range(len(sc)):
        under[sa[i]].append((i, 0))
        if sb[i] >= 0:
            under[sb[i]].append((i, 1))
    T = np.full(len(V), np.inf)
    done = np.zeros(len(V), bool)
    T[source] = 0.0
    heap = [(0.0, source)]
    while heap:
        tx, x = heapq.heappop(heap)
        if done[x]:
            continue
        done[x] = True
        for i, k in under[x]:
            c = sc[i]
            if done[c]:
                continue
            P, Q = (sg[i, :2], sg[i, 2:]) if k == 0 else (sg[i, 2:], sg[i, :2])
            other = sb[i] if k == 0 else sa[i]
            best = tx + np.hypot(*P)
            if other >= 0 and done[other]:
                t2 = _virtual_source(P, tx, Q, T[other])
                if tx <= t2 < best:
                    best = t2
            if best < T[c]:
                T[c] = best
                heapq.heappush(heap, (best, c))
    return T


@pytest.mark.parametrize("case", ["sinsin", "sheared"])
def test_float32_records_stay_within_1e6_of_the_float64_sweep(case):
    """The sweep's records hold the stencil geometry in float32 (40 instead of 72 bytes, issue 15);
    its distances stay within 1e-6 relative of a float64 sweep of the same stencils."""
    V, F, _ = sinsin_mesh(20) if case == "sinsin" else sheared_mesh(15)[:2] + (None,)
    src = np.array([0, len(V) // 2 + 3, len(V) - 1])
    D = GeodesicSolver(V, F).distances(src)
    R = np.stack([_reference_march(V, F, s) for s in src])
    assert np.isfinite(R).all()
    r = rel(D, R)
    assert r.max() <= 1e-6 and r.mean() <= 1e-7


def test_heap_pops_by_distance_then_vertex_and_decreases_keys():
    """The sweep's heap: int64 nodes = float64 distance bits with the vertex in the lowest bits."""
    from numba import njit

    from flatscan.core.geodesic import _fmm

    @njit(cache=False)
    def run(dist, lower, mask):
        n = dist.shape[0]
        h = np.empty(n, np.int64)
        pos = np.full(n, -1, np.int32)
        bits = dist.view(np.int64)
        size = 0
        for v in range(n):
            size = _fmm._heap_push(h, pos, size, v, (bits[v] & ~mask) | v, mask)
        for v in range(0, n, 3):  # decrease-key of every third vertex
            dist[v] = lower[v]
            size = _fmm._heap_push(h, pos, size, v, (bits[v] & ~mask) | v, mask)
        order = np.empty(n, np.int64)
        for k in range(n):
            order[k], size = _fmm._heap_pop(h, pos, size, mask)
            pos[order[k]] = -2
        return order, size

    rng = np.random.default_rng(3)
    n = 1000
    dist = rng.uniform(0.0, 2.0, n)
    dist[::7] = dist[1]  # exact ties
    dist[5::11] = np.nextafter(dist[2], 3.0)  # near-ties: 1 ulp apart
    lower = dist * rng.uniform(0.5, 1.0, n)
    order, size = run(dist.copy(), lower, 1023)
    final = dist.copy()
    final[::3] = lower[::3]
    trunc = final.view(np.int64) & ~1023
    assert size == 0 and sorted(order) == list(range(n))
    assert np.array_equal(order, np.lexsort((np.arange(n), trunc)))  # by truncated distance, then vertex
    assert (np.diff(final[order]) >= -np.abs(final[order][1:]) * 2.0**-42).all()  # in distance order to 2**(10-52)
