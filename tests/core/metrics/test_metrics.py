"""Tests of flatscan.core.metrics on cases with known answers."""

import numpy as np
import pytest

from flatscan.core.mesh import triangulate_grid
from flatscan.core.metrics import (
    PairStress,
    distortion_summary,
    pair_sample,
    sample_pairs_stress,
    stress1,
    stress1_pairs,
    triangle_distortion,
    triangle_values_to_pixels,
)


def grid(H=8, W=11, pitch=0.002):
    r, c = np.mgrid[0:H, 0:W].astype(float)
    P = np.stack([c * pitch, r * pitch, np.zeros_like(r)], axis=-1)
    return triangulate_grid(P, np.ones((H, W), bool))


def rotation3(seed=0):
    Q, R = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return Q * np.sign(np.diag(R))


ROT2 = np.array([[0.6, -0.8], [0.8, 0.6]])


def isometric_case():
    """A plane placed anywhere in 3D, flattened by a rotation + translation."""
    m = grid()
    V = m.V @ rotation3().T + [0.1, -0.3, 0.7]
    ST = m.V[:, :2] @ ROT2.T + [0.05, 0.02]
    return V, m.F, ST


def assert_isometric(summary):
    assert summary["stretch_l2"] == pytest.approx(1.0, abs=1e-12)
    assert summary["stretch_linf"] == pytest.approx(1.0, abs=1e-12)
    assert summary["area_distortion_mean"] == pytest.approx(0.0, abs=1e-12)
    assert summary["area_distortion_p95"] == pytest.approx(0.0, abs=1e-12)
    assert summary["angle_distortion_mean_deg"] == pytest.approx(0.0, abs=1e-10)
    assert summary["conformal_mean"] == pytest.approx(1.0, abs=1e-12)
    assert summary["conformal_p95"] == pytest.approx(1.0, abs=1e-12)
    assert summary["foldovers"] == 0


def test_isometry_scores_one_and_zero():
    V, F, ST = isometric_case()
    d = triangle_distortion(V, F, ST)
    assert np.allclose(d.sigma1, 1.0, atol=1e-12) and np.allclose(d.sigma2, 1.0, atol=1e-12)
    assert np.allclose(d.stretch_l2, 1.0) and np.allclose(d.stretch_linf, 1.0)
    assert np.allclose(d.area_ratio, 1.0) and np.allclose(d.angle_diff, 0.0, atol=1e-10)
    assert d.scale == pytest.approx(1.0) and not d.flipped.any()
    s = distortion_summary(V, F, ST)
    assert_isometric(s)
    assert s["n_triangles"] == len(F) and s["n_degenerate"] == 0


def test_developable_bent_sheet_is_an_isometry():
    # A sheet folded by 60 degrees along the grid column x = 10 mm is
    # piecewise planar, and its unfolding is exact.
    m = grid(W=11, pitch=0.002)
    x, y = m.V[:, 0], m.V[:, 1]
    a = np.radians(60)
    beyond = x > 0.010 + 1e-12
    V = m.V.copy()
    V[beyond, 0] = 0.010 + (x[beyond] - 0.010) * np.cos(a)
    V[beyond, 2] = (x[beyond] - 0.010) * np.sin(a)
    assert np.ptp(V[:, 2]) > 0.005
    assert_isometric(distortion_summary(V, m.F, np.stack([x, y], axis=1)))


def test_uniform_scaling_scores_one_after_the_best_global_scale():
    V, F, ST = isometric_case()
    d = triangle_distortion(V, F, 3.5 * ST)
    assert d.scale == pytest.approx(1 / 3.5)
    assert np.allclose(d.sigma1, 1.0) and np.allclose(d.sigma2, 1.0)
    assert_isometric(distortion_summary(V, F, 3.5 * ST))
    raw = triangle_distortion(V, F, 3.5 * ST, normalize=False)
    assert raw.scale == 1.0 and np.allclose(raw.sigma1, 3.5) and np.allclose(raw.area_ratio, 3.5**2)
    assert np.allclose(raw.stretch_linf, 1 / 3.5)


@pytest.mark.parametrize("a, b", [(2.0, 0.5), (0.7, 1.9), (3.0, 3.0)])
def test_affine_stretch_scores_its_singular_values(a, b):
    m = grid()
    V = m.V @ rotation3(1).T
    # diag(a, b) in the sheet's own axes, then a rotation in the plane.
    ST = (m.V[:, :2] * [a, b]) @ ROT2.T
    raw = triangle_distortion(V, m.F, ST, normalize=False)
    hi, lo = max(a, b), min(a, b)
    assert np.allclose(raw.sigma1, hi, atol=1e-12) and np.allclose(raw.sigma2, lo, atol=1e-12)
    assert np.allclose(raw.stretch_linf, 1 / lo)
    assert np.allclose(raw.stretch_l2, np.sqrt((1 / a**2 + 1 / b**2) / 2))
    assert np.allclose(raw.conformal, hi / lo) and np.allclose(raw.area_ratio, a * b)
    # After the best global scale c = 1/sqrt(ab) the area is preserved and
    # the singular values become sqrt(hi/lo), sqrt(lo/hi).
    d = triangle_distortion(V, m.F, ST)
    assert d.scale == pytest.approx(1 / np.sqrt(a * b))
    assert np.allclose(d.sigma1, np.sqrt(hi / lo)) and np.allclose(d.sigma2, np.sqrt(lo / hi))
    s = distortion_summary(V, m.F, ST)
    assert s["stretch_l2"] == pytest.approx(np.sqrt((hi / lo + lo / hi) / 2))
    assert s["stretch_linf"] == pytest.approx(np.sqrt(hi / lo))
    assert s["area_distortion_mean"] == pytest.approx(0.0, abs=1e-12)
    assert s["conformal_mean"] == pytest.approx(hi / lo)


def test_angle_differences_of_a_stretched_right_triangle():
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    F = np.array([[0, 1, 2]])
    d = triangle_distortion(V, F, np.array([[0.0, 0], [2, 0], [0, 1]]))
    small = np.degrees(np.arctan(0.5))
    assert np.allclose(d.angle_diff, [[0.0, small - 45.0, 45.0 - small]], atol=1e-12)
    s = distortion_summary(V, F, np.array([[0.0, 0], [2, 0], [0, 1]]))
    assert s["angle_distortion_mean_deg"] == pytest.approx(2 * (45.0 - small) / 3)


def test_area_distortion_of_a_nonuniform_map():
    # Two triangles of equal surface area; the flat areas are in ratio 4:1,
    # so after the global scale their log area ratios are +-log(2) * ... exactly:
    V = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    F = np.array([[0, 1, 2], [0, 2, 3]])
    ST = np.array([[0.0, 0], [2, 0], [2, 2], [0, 1]])  # areas 2 and 1 (surface: 0.5, 0.5)
    d = triangle_distortion(V, F, ST)
    assert d.scale == pytest.approx(np.sqrt(1.0 / 3.0))
    assert np.allclose(d.area_ratio, [4 / 3, 2 / 3])
    s = distortion_summary(V, F, ST)
    assert s["area_distortion_mean"] == pytest.approx((np.log(4 / 3) + abs(np.log(2 / 3))) / 2)


def test_flipped_triangles_are_counted():
    V, F, ST = isometric_case()
    ST = ST.copy()
    # Mirror one vertex of triangle 0 across its opposite edge.
    a, b, c = F[0]
    p, q = ST[b], ST[c]
    e = (q - p) / np.linalg.norm(q - p)
    x = ST[a] - p
    ST[a] = p + 2 * (x @ e) * e - x
    d = triangle_distortion(V, F, ST)
    assert d.flipped[0]
    # A mirror image of a triangle has the same shape: its singular values are 1.
    assert d.sigma1[0] == pytest.approx(d.sigma2[0]) and d.conformal[0] == pytest.approx(1.0)
    s = distortion_summary(V, F, ST)
    assert s["foldovers"] == int(d.flipped.sum()) >= 1
    assert s["foldovers"] < len(F) // 4


def test_a_mirrored_flattening_is_flipped_in_uv_but_not_by_majority():
    V, F, ST = isometric_case()
    mirrored = ST * [-1.0, 1.0]
    assert distortion_summary(V, F, mirrored)["foldovers"] == len(F)
    s = distortion_summary(V, F, mirrored, orientation="majority")
    assert_isometric(s)


def test_degenerate_surface_triangle_is_skipped():
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]])
    F = np.array([[0, 1, 2], [0, 1, 3]])  # the second is a segment in 3D
    ST = np.array([[0.0, 0], [1, 0], [0, 1], [2, 0.5]])
    d = triangle_distortion(V, F, ST)
    assert list(d.valid) == [True, False] and not d.flipped[1] and np.isnan(d.sigma1[1])
    s = distortion_summary(V, F, ST)
    assert s["n_degenerate"] == 1
    assert np.isfinite(s["stretch_l2"])


def test_stress1_known_answers():
    rng = np.random.default_rng(2)
    X = rng.normal(size=(30, 2))
    D = np.linalg.norm(X[:, None] - X[None], axis=-1)
    assert stress1(D, X) == pytest.approx(0.0, abs=1e-12)
    # Flat distances half the reference: sqrt(sum (d/2 - d)^2 / sum d^2) = 1/2.
    assert stress1(D, X / 2) == pytest.approx(0.5)
    assert stress1(D, X / 2, scale="best") == pytest.approx(0.0, abs=1e-12)
    # Symmetrisation: an asymmetric D counts the mean of both directions.
    D2 = D.copy()
    D2[0, 1] += 0.2
    D2[1, 0] -= 0.2
    assert stress1(D2, X) == pytest.approx(0.0, abs=1e-12)
    # One pair off by e: sqrt(e^2 / sum delta^2).
    D3 = D.copy()
    D3[0, 1] = D3[1, 0] = D[0, 1] + 0.1
    iu = np.triu_indices(30, 1)
    want = 0.1 / np.sqrt(np.sum(D3[iu] ** 2))
    assert stress1(D3, X) == pytest.approx(want)


def test_pair_sample_is_fixed_distinct_and_complete_when_small():
    i, j = pair_sample(1000, count=500, seed=7)
    assert len(i) == 500 and (i < j).all() and (j < 1000).all() and (i >= 0).all()
    assert len(set(zip(i.tolist(), j.tolist()))) == 500
    i2, j2 = pair_sample(1000, count=500, seed=7)
    assert np.array_equal(i, i2) and np.array_equal(j, j2)
    assert not np.array_equal(i, pair_sample(1000, count=500, seed=8)[0])
    ia, ja = pair_sample(5, count=100)
    assert sorted(zip(ia.tolist(), ja.tolist())) == [(a, b) for a in range(5) for b in range(a + 1, 5)]
    # Decoding of large pair numbers stays exact.
    ib, jb = pair_sample(200_000, count=2000, seed=1)
    assert (ib < jb).all() and (jb < 200_000).all() and ib.dtype == np.int64


def test_pair_sample_with_few_sources():
    i, j = pair_sample(500, count=300, seed=3, n_sources=4)
    assert len(np.unique(i)) <= 4 and (i != j).all()
    key = np.minimum(i, j) * 500 + np.maximum(i, j)
    assert len(np.unique(key)) == len(key) and 290 <= len(key) <= 300
    i, j = pair_sample(4, count=100, n_sources=2)
    key = set(zip(np.minimum(i, j).tolist(), np.maximum(i, j).tolist()))
    assert len(key) == len(i) == 5  # 2 * 3 ordered, minus the pair of the two sources once


def test_stress1_pairs_and_sampled_stress():
    rng = np.random.default_rng(4)
    ST = rng.uniform(size=(200, 2))
    exact = lambda src: np.linalg.norm(ST[src][:, None] - ST[None], axis=-1)
    i, j = pair_sample(200, count=400, seed=0)
    delta = np.linalg.norm(ST[i] - ST[j], axis=1)
    assert stress1_pairs(delta, ST, i, j) == pytest.approx(0.0, abs=1e-12)
    assert stress1_pairs(2 * delta, ST, i, j) == pytest.approx(0.5)
    assert stress1_pairs(2 * delta, ST, i, j, scale="best") == pytest.approx(0.0, abs=1e-12)
    calls = []
    res = sample_pairs_stress(lambda s: (calls.append(s), exact(s))[1], ST, count=500, n_sources=8, seed=1)
    assert isinstance(res, PairStress)
    assert res.stress == pytest.approx(0.0, abs=1e-12)
    assert len(calls) == 1 and len(calls[0]) <= 8
    assert np.allclose(res.delta, res.d)
    assert res.dropped == 0
    # Unreachable pairs (inf) are left out and counted.
    def far(src):
        D = exact(src)
        D[:, :20] = np.inf
        return D

    part = sample_pairs_stress(far, ST, count=500, n_sources=8, seed=1)
    assert part.dropped == int(np.sum(res.j < 20)) > 0
    assert (part.j >= 20).all()
    assert part.dropped + len(part.i) == len(res.i) and part.stress == pytest.approx(0.0, abs=1e-12)
    doubled = sample_pairs_stress(lambda s: 1.25 * exact(s), ST, count=500, n_sources=8, seed=1)
    assert doubled.stress == pytest.approx(0.2)


def test_pair_sample_draws_its_sources_from_the_candidates():
    cand = np.array([7, 3, 150, 42, 99, 3])
    i, j = pair_sample(200, count=300, seed=5, n_sources=4, candidates=cand)
    assert set(np.unique(i).tolist()) <= {3, 7, 42, 99, 150} and len(np.unique(i)) == 4
    assert (i != j).all() and (j >= 0).all() and (j < 200).all()
    i2, j2 = pair_sample(200, count=300, seed=5, n_sources=4, candidates=cand)
    assert np.array_equal(i, i2) and np.array_equal(j, j2)  # fixed by the seed
    i3, _ = pair_sample(200, count=300, seed=5, n_sources=64, candidates=cand)
    assert len(np.unique(i3)) == 5  # at most every candidate
    with pytest.raises(ValueError, match=r"^candidates: expected at least one vertex id in \[0, 200\)$"):
        pair_sample(200, count=3, n_sources=2, candidates=[5, 200])


def test_sampled_stress_reads_known_rows_without_solving():
    rng = np.random.default_rng(6)
    ST = rng.uniform(size=(150, 2))
    lm = np.array([4, 90, 17, 33, 120, 61])
    rows = 1.1 * np.linalg.norm(ST[lm][:, None] - ST[None], axis=-1)

    def never(src):
        raise AssertionError("no geodesic may be computed")

    res = sample_pairs_stress(never, ST, count=400, n_sources=4, seed=2, known=(lm, rows))
    assert set(res.i.tolist()) <= set(lm.tolist()) and len(np.unique(res.i)) == 4
    assert np.allclose(res.delta, 1.1 * np.linalg.norm(ST[res.i] - ST[res.j], axis=1))
    assert res.stress == pytest.approx(0.1 / 1.1)
    with pytest.raises(ValueError, match=r"^known: expected vertices \(k,\) and rows \(k, 150\), got shapes \(6,\) and \(6, 149\)$"):
        sample_pairs_stress(never, ST, count=5, known=(lm, rows[:, 1:]))


def test_triangle_values_to_pixels_averages_around_vertices():
    m = grid(H=3, W=3)
    values = np.arange(len(m.F), dtype=float)
    img = triangle_values_to_pixels(values, m.F, m.vertex_pixel, (4, 3))
    assert img.shape == (4, 3) and np.isnan(img[3]).all()
    v = m.pixel_vertex[1, 1]
    around = np.nonzero((m.F == v).any(axis=1))[0]
    assert img[1, 1] == pytest.approx(values[around].mean())
    values[around[0]] = np.nan
    assert triangle_values_to_pixels(values, m.F, m.vertex_pixel, (3, 3))[1, 1] == pytest.approx(values[around[1:]].mean())



def test_triangle_values_to_pixels_is_the_bincount_version_bit_for_bit():
    rng = np.random.default_rng(4)
    mask = rng.random((30, 40)) < 0.9
    r, c = np.mgrid[0:30, 0:40].astype(float)
    m = triangulate_grid(np.stack([c, r, np.sin(c) * 0.1], -1), mask, keep="all", jump_factor=np.inf)
    values = rng.normal(size=len(m.F)) * 10.0 ** rng.integers(-8, 8, len(m.F))
    values[::7] = np.nan
    values[3::11] = np.inf
    ok = np.isfinite(values)
    corners = m.F[ok].T.ravel()
    tot = np.bincount(corners, weights=np.tile(values[ok], 3), minlength=m.n_vertices)
    cnt = np.bincount(corners, minlength=m.n_vertices).astype(np.float64)
    want = np.full((31, 40), np.nan)
    has = cnt > 0
    want[m.vertex_pixel[has, 0], m.vertex_pixel[has, 1]] = tot[has] / cnt[has]
    np.testing.assert_array_equal(triangle_values_to_pixels(values, m.F, m.vertex_pixel, (31, 40)), want)


def _reference_summary(d):
    """summarize_distortion as it was (main ec03b3f): boolean selections throughout."""
    ok = d.valid
    A = d.area_surface[ok]
    with np.errstate(divide="ignore"):
        log_area = np.abs(np.log(d.area_ratio[ok]))
    ang, conf = np.abs(d.angle_diff[ok]).ravel(), d.conformal[ok]
    pct = lambda x: float(np.percentile(x, 95, method="inverted_cdf"))
    return {"stretch_l2": float(np.sqrt(np.sum(A * d.stretch_l2[ok] ** 2) / np.sum(A))),
            "stretch_linf": float(np.max(d.stretch_linf[ok])), "area_distortion_mean": float(np.mean(log_area)),
            "area_distortion_p95": pct(log_area), "angle_distortion_mean_deg": float(np.mean(ang)),
            "angle_distortion_p95_deg": pct(ang), "conformal_mean": float(np.mean(conf)), "conformal_p95": pct(conf),
            "foldovers": int(d.flipped.sum()), "scale": float(d.scale), "n_triangles": len(ok),
            "n_degenerate": int((~ok).sum())}


@pytest.mark.parametrize("degenerate", [False, True])
def test_threads_and_the_summary_give_the_single_pass_numbers_bit_for_bit(monkeypatch, degenerate):
    from flatscan.core.metrics import distortion, summarize_distortion

    rng = np.random.default_rng(6)
    m = grid(H=60, W=70)
    V = m.V + rng.normal(scale=3e-4, size=m.V.shape)
    if degenerate:
        V[m.F[5]] = V[m.F[5, 0]]  # triangles around it lose their area
    ST = m.V[:, :2] + rng.normal(scale=4e-4, size=(m.n_vertices, 2))
    monkeypatch.setattr(distortion, "_THREAD_MIN", 10**9)
    one = triangle_distortion(V, m.F, ST)
    monkeypatch.setattr(distortion, "_THREAD_MIN", 1)
    monkeypatch.setattr("flatscan.core._threads.compute_threads", lambda: 3)  # range_workers reads it
    three = triangle_distortion(V, m.F, ST)
    for name in ("sigma1", "sigma2", "area_flat", "area_ratio", "angle_diff", "stretch_l2", "stretch_linf",
                 "conformal", "flipped"):
        np.testing.assert_array_equal(getattr(three, name), getattr(one, name))
    assert one.valid.all() != degenerate
    got, want = summarize_distortion(three), _reference_summary(one)
    assert got == want and list(got) == list(want)  # the same numbers, in the same order (metrics.json)

def test_metrics_validation():
    V, F, ST = isometric_case()
    cases = [
        (lambda: triangle_distortion(V[:, :2], F, ST), r"^V: expected an array of shape \(n, 3\), got shape \(88, 2\)$"),
        (lambda: triangle_distortion(V, F, ST[:, :1]), r"^ST: expected shape \(n, 2\), got \(88, 1\)$"),
        (lambda: triangle_distortion(V, F, ST[:-1]), r"^ST: expected 88 rows \(one per vertex\), got 87$"),
        (lambda: triangle_distortion(V, F[:, :2], ST), r"^F: expected an array of shape \(m, 3\), got shape \(140, 2\)$"),
        (lambda: triangle_distortion(V, F * 1.0, ST), r"^F: expected an integer array, got dtype float64$"),
        (lambda: triangle_distortion(V, F[:0], ST), r"^F: expected at least one triangle, got 0$"),
        (lambda: triangle_distortion(V, F + 1, ST), r"^F: vertex indices must lie in \[0, 88\), got min 1 and max 88$"),
        (lambda: triangle_distortion(V, F, ST * np.nan), r"^V, ST: vertices used by F must have finite coordinates$"),
        (lambda: triangle_distortion(V * 0, F, ST), r"^V: every triangle has zero surface area$"),
        (lambda: triangle_distortion(V, F, ST * 0), r"^ST: the flattening has zero total area$"),
        (lambda: triangle_distortion(V, F, ST, orientation="cw"), r"^orientation: expected 'uv' or 'majority', got 'cw'$"),
        (lambda: stress1(np.zeros((3, 2)), ST[:3]), r"^D: expected a square \(L, L\) matrix, got shape \(3, 2\)$"),
        (lambda: stress1(np.zeros((3, 3)), ST[:4]), r"^X: expected shape \(3, k\), got \(4, 2\)$"),
        (lambda: stress1(np.zeros((1, 1)), ST[:1]), r"^D: expected at least 2 points, got 1$"),
        (lambda: stress1(np.full((2, 2), np.inf), ST[:2]), r"^D: contains non-finite distances$"),
        (lambda: stress1(np.zeros((2, 2)), ST[:2]), r"^delta: all reference distances are zero$"),
        (lambda: pair_sample(1, count=3), r"^n: expected an integer >= 2, got 1$"),
        (lambda: pair_sample(10, count=0), r"^count: expected an integer >= 1, got 0$"),
        (lambda: pair_sample(10, count=2.5), r"^count: expected an integer >= 1, got 2.5$"),
        (lambda: pair_sample(10, count=3, n_sources=0), r"^n_sources: expected an integer >= 1, got 0$"),
        (lambda: stress1_pairs(np.ones((2, 2)), ST, [0], [1]), r"^delta: expected shape \(p,\) with p >= 1, got \(2, 2\)$"),
        (lambda: stress1_pairs(np.ones(2), ST[:, 0], [0, 1], [1, 2]), r"^ST: expected shape \(n, k\), got \(88,\)$"),
        (lambda: stress1_pairs(np.ones(2), ST, [0], [1, 2]), r"^i: expected shape \(2,\), got \(1,\)$"),
        (lambda: stress1_pairs(np.ones(2), ST, [0, 1], [1.0, 2.0]), r"^j: expected an integer array, got dtype float64$"),
        (lambda: stress1_pairs(np.ones(2), ST, [0, 1], [1, 88]), r"^j: indices must lie in \[0, 88\), got \[1, 88\]$"),
        (lambda: stress1_pairs(np.array([1.0, np.nan]), ST, [0, 1], [1, 2]), r"^delta: contains non-finite distances$"),
        (lambda: sample_pairs_stress(lambda s: np.zeros((1, 1)), ST, count=5), r"^distances_from: expected a \(\d+, 88\) array, got shape \(1, 1\)$"),
        (lambda: sample_pairs_stress(lambda s: np.full((len(s), 88), np.nan), ST, count=5), r"^distances_from: no sampled pair has a finite distance$"),
        (lambda: sample_pairs_stress(lambda s: None, ST[:, :1]), r"^ST: expected shape \(n, 2\), got \(88, 1\)$"),
        (lambda: triangle_values_to_pixels(np.zeros(3), F, np.zeros((88, 2), int), (8, 11)), r"^values: expected shape \(140,\), got \(3,\)$"),
        (lambda: triangle_values_to_pixels(np.zeros(140), F * 1.0, np.zeros((88, 2), int), (8, 11)), r"^F: expected an integer array, got dtype float64$"),
        (lambda: triangle_values_to_pixels(np.zeros(140), F, np.zeros((88, 3), int), (8, 11)), r"^vertex_pixel: expected shape \(n, 2\), got \(88, 3\)$"),
        (lambda: triangle_values_to_pixels(np.zeros(140), F, np.zeros((80, 2), int), (8, 11)), r"^F: vertex indices must lie in \[0, 80\), got min 0 and max 87$"),
        (lambda: triangle_values_to_pixels(np.zeros(140), F, np.full((88, 2), 9), (8, 11)), r"^vertex_pixel: pixels must lie inside shape \(8, 11\)$"),
    ]
    for call, message in cases:
        with pytest.raises(ValueError, match=message):
            call()


def test_a_triangle_collapsed_in_the_plane_has_infinite_stretch():
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    F = np.array([[0, 1, 2], [1, 3, 2]])
    ST = np.array([[0.0, 0], [1, 0], [0, 1], [0.5, 0.5]])  # triangle 1 is a segment
    d = triangle_distortion(V, F, ST)
    assert d.sigma2[1] == 0 and np.isinf(d.stretch_linf[1]) and not d.flipped[1]
    s = distortion_summary(V, F, ST)
    assert np.isinf(s["stretch_linf"]) and np.isinf(s["area_distortion_p95"]) and s["foldovers"] == 0


def _numpy_distortion(V, F, ST):
    """The per-triangle measures written with whole-array numpy (the formulas the kernel follows)."""
    P, Q = V[F], ST[F]
    e1, e2 = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
    f1, f2 = Q[:, 1] - Q[:, 0], Q[:, 2] - Q[:, 0]
    n = np.cross(e1, e2)
    A3 = 0.5 * np.linalg.norm(n, axis=1)
    signed = 0.5 * (f1[:, 0] * f2[:, 1] - f1[:, 1] * f2[:, 0])
    c = np.sqrt(A3.sum() / np.abs(signed).sum())
    l1 = np.linalg.norm(e1, axis=1)
    ex = e1 / l1[:, None]
    ey = np.cross(n / (2 * A3)[:, None], ex)
    q2x, q2y = (e2 * ex).sum(1), (e2 * ey).sum(1)
    J = np.empty((len(F), 2, 2))
    J[:, :, 0] = c * f1 / l1[:, None]
    J[:, :, 1] = (c * f2 - J[:, :, 0] * q2x[:, None]) / q2y[:, None]
    sv = np.linalg.svd(J, compute_uv=False)

    def angles(a, b, two_area):
        d = b - a
        return np.stack([np.arctan2(two_area, (a * b).sum(1)), np.arctan2(two_area, -(a * d).sum(1)),
                         np.arctan2(two_area, (b * d).sum(1))], 1)

    ang = np.degrees(angles(f1, f2, 2 * np.abs(signed)) - angles(e1, e2, 2 * A3))
    return sv[:, 0], sv[:, 1], c * c * np.abs(signed) / A3, ang


def test_triangle_distortion_agrees_with_whole_array_numpy():
    rng = np.random.default_rng(11)
    m = grid(H=20, W=25)
    V = m.V + rng.normal(scale=3e-4, size=m.V.shape)  # a bumpy, irregular surface
    ST = m.V[:, :2] @ ROT2.T + rng.normal(scale=2e-4, size=(len(m.V), 2))
    d = triangle_distortion(V, m.F, ST)
    s1, s2, ratio, ang = _numpy_distortion(V, m.F, ST)
    assert np.allclose(d.sigma1, s1, rtol=1e-12, atol=0) and np.allclose(d.sigma2, s2, rtol=1e-10, atol=0)
    assert np.allclose(d.area_ratio, ratio, rtol=1e-12, atol=0)
    assert np.allclose(d.angle_diff, ang, rtol=0, atol=1e-11)
    assert np.allclose(d.stretch_linf, 1 / s2, rtol=1e-10) and np.allclose(d.conformal, s1 / s2, rtol=1e-10)
