"""Tests of flatscan.outputs.quality on surfaces with known answers: disk, annulus, tube, Moebius strip."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flatscan.core.metrics import distortion_summary, triangle_distortion
from flatscan.core.settings import QualitySettings
from flatscan.outputs.quality import assess, flag_stretch


def band(n: int, rows: int = 3, twist: bool = False):
    """A closed band of n x rows quads around a circle of radius 1 (z across): a tube, or a Moebius strip."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    w = np.linspace(-0.2, 0.2, rows + 1)
    V = []
    for a in t:
        half = a / 2 if twist else 0.0
        for s in w:  # the cross-section turns by half the angle for a Moebius strip
            r = 1 + s * np.sin(half)
            V.append([r * np.cos(a), r * np.sin(a), s * np.cos(half)])
    V = np.array(V)
    idx = lambda i, j: (i % n) * (rows + 1) + j  # noqa: E731
    F = []
    for i in range(n):
        for j in range(rows):
            a, b = idx(i, j), idx(i + 1, j)
            c, d = idx(i, j + 1), idx(i + 1, j + 1)
            if twist and i == n - 1:  # the seam joins j to rows - j
                b, d = idx(0, rows - j), idx(0, rows - j - 1)
            F += [[a, b, d], [a, d, c]]
    return V, np.array(F)


def annulus(r_in: float, r_out: float, n: int = 48, rings: int = 4):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = np.linspace(r_in, r_out, rings + 1)
    V = np.array([[ri * np.cos(a), ri * np.sin(a), 0.0] for ri in r for a in t])
    F = []
    for k in range(rings):
        for i in range(n):
            a, b = k * n + i, k * n + (i + 1) % n
            c, d = a + n, b + n
            F += [[a, b, d], [a, d, c]]
    return V, np.array(F)


def grid_plane(n: int = 12, h: float = 0.01):
    """A flat n x n grid (x, y, 0) with triangles of positive signed (x, y) area."""
    r, c = np.mgrid[0:n, 0:n]
    V = np.stack([c.ravel() * h, r.ravel() * h, np.zeros(n * n)], axis=1)
    idx = np.arange(n * n).reshape(n, n)
    a, b, cc, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    F = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, cc], 1)])
    return V, F


def test_verdict_reasons():
    s = QualitySettings()
    V, F = grid_plane()
    q = assess(V, F, foldovers=0, collapsed_area_fraction=0.0, spectrum_share=0.95, settings=s)
    assert q.verdict == "ok" and q.reasons == () and q.boundary_loops == 1 and q.inner_loop_ratio is None
    tube = band(24)
    q = assess(*tube, foldovers=0, collapsed_area_fraction=0.0, spectrum_share=0.95, settings=s)
    assert q.verdict == "warning" and q.inner_loop_ratio == pytest.approx(1.0)
    assert q.reasons == ("2 boundary loops, the longest inner one 100 % of the outer (limit 50 %): "
                         "not a disk (a tube, or a scene)",)
    mobius = band(24, twist=True)
    m = len(mobius[1])
    q = assess(*mobius, foldovers=m // 2, collapsed_area_fraction=0.02, spectrum_share=0.6, settings=s)
    assert q.verdict == "warning" and q.non_orientable and q.boundary_loops == 1
    assert q.reasons == (
        "foldovers: 50.0 % of the triangles are flipped (limit 5 %)",
        "collapsed: 2.00 % of the surface area has (nearly) zero flat area (limit 1 %)",
        "non-orientable surface (no consistent winding, e.g. a Moebius strip)",
        "spectrum share 0.600 below 0.7: the geodesic distances are far from those of a flat surface")
    # Thresholds are settings: a lenient one passes the annulus' short inner loop, a strict one does not.
    V, F = annulus(0.3, 1.0)
    assert assess(V, F, foldovers=0, collapsed_area_fraction=0, spectrum_share=None, settings=s).verdict == "ok"
    strict = QualitySettings(max_inner_loop_ratio=0.2)
    assert assess(V, F, foldovers=0, collapsed_area_fraction=0, spectrum_share=None, settings=strict).verdict == "warning"



def test_a_refinement_that_is_not_fold_free_is_a_warning_whatever_the_foldover_limit():
    # A closed octahedron has no locally injective flat map: the refinement says so, the verdict warns.
    from flatscan.core.refine import refine_injective
    from flatscan.outputs.sections import refinement_section, refinement_warning

    V = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    F = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    ST0 = V[:, :2] + 0.01 * np.arange(12).reshape(6, 2)
    D = np.linalg.norm(V[[0, 2, 4]][:, None] - V[None], axis=2)
    ref = refinement_section(refine_injective(V, F, ST0, D, np.array([0, 2, 4]), max_iter=10), F, seconds=0.1)
    assert not ref.fold_free and ref.start == "none" and ref.folded_triangles >= 1
    why = refinement_warning(ref)
    assert why == (f"refinement could not remove {ref.folded_triangles} folded triangles: no fold-free start: "
                   "the mesh is closed (no boundary loop): cut it open first")
    V2, F2 = grid_plane()
    lenient = QualitySettings(max_foldover_fraction=1.0)
    q = assess(V2, F2, foldovers=0, collapsed_area_fraction=0.0, spectrum_share=0.95, settings=lenient,
               extra_reasons=(why,))
    assert q.verdict == "warning" and q.reasons == (why,)
    assert refinement_warning(None) is None


def flagged(V, F, ST, ratio=1e-3):
    return flag_stretch(distortion_summary(V, F, ST), triangle_distortion(V, F, ST), ratio)


def test_stretch_of_an_isometry_is_kept():
    V, F = grid_plane()
    d = flagged(V, F, V[:, :2])
    assert d.stretch_l2 == pytest.approx(1.0) and d.stretch_linf == pytest.approx(1.0)
    assert d.stretch_note is None and d.collapsed_triangles == 0 and d.collapsed_area_fraction == 0.0
    assert d.foldovers == 0
    assert d.stretch_l2_uncollapsed == pytest.approx(1.0)


def test_stretch_on_collapsed_triangles_is_flagged_not_printed():
    V, F = grid_plane()
    n = 12
    ST = V[:, :2].copy()
    v = 5 * n + 5  # an interior vertex moved onto its right neighbour: the two triangles on that edge collapse
    ST[v] = ST[v + 1]
    d = flagged(V, F, ST)
    on_edge = np.isin(F, [v, v + 1]).sum(axis=1) == 2
    assert d.stretch_l2 is None and d.stretch_linf is None
    assert d.collapsed_triangles == int(on_edge.sum()) == 2
    assert d.stretch_note == "not finite (2 collapsed triangles)"
    assert d.collapsed_area_fraction == pytest.approx(2 / len(F))
    assert 1.0 < d.stretch_l2_uncollapsed < 3.0
    # Nearly collapsed instead: finite but enormous, carried by those triangles -> flagged as dominated.
    ST[v] = V[v + 1, :2] - [1e-9, 0.0]
    d = flagged(V, F, ST)
    assert d.stretch_l2 is None and d.stretch_note == "dominated by 2 collapsed triangles"
    assert d.collapsed_triangles == 2 and d.stretch_l2_uncollapsed < 3.0
    # A mild distortion with no collapsed triangle is left as it is.
    ST = V[:, :2] * [1.2, 1.0]
    d = flagged(V, F, ST)
    assert d.stretch_note is None and d.stretch_l2 == pytest.approx(distortion_summary(V, F, ST)["stretch_l2"])


def test_a_conformal_mean_carried_by_collapsed_triangles_is_flagged():
    V, F = grid_plane()
    ST = V[:, :2].copy()
    v = 5 * 12 + 5
    ST[v] = V[v + 1, :2] - [1e-9, 0.0]
    d = flagged(V, F, ST)
    assert d.conformal_mean is None and d.conformal_p95 == pytest.approx(1.0)
    assert flagged(V, F, V[:, :2]).conformal_mean == pytest.approx(1.0)


def test_a_refinement_whose_boundary_crosses_itself_is_a_warning():
    # A fold-free map of an annular sector laid over 400 degrees: locally injective, its ends overlap.
    from flatscan.outputs.sections import refinement_section, refinement_warning
    from flatscan.core.refine import InjectiveResult
    from tests.core.refine.test_overlap import sector

    _, F = sector(300)
    coil, _ = sector(400)
    res = InjectiveResult(ST=coil[:, :2], iterations=1, energy=np.zeros(1), stress_initial=0.1, stress_final=0.1,
                          min_area=np.ones(1), seconds=0.0, start="given", untangle_iterations=0, converged=True,
                          fold_free=True, reason="r")
    ref = refinement_section(res, F)
    assert ref.fold_free and ref.boundary_overlaps > 0
    assert refinement_warning(ref) == (f"the map's boundary crosses itself ({ref.boundary_overlaps} pairs of boundary "
                                       "edges overlap in (s, t)): two parts of the surface share texels")
    plain = refinement_section(dataclasses.replace(res, ST=sector(300)[0][:, :2]), F)
    assert plain.boundary_overlaps == 0 and refinement_warning(plain) is None
