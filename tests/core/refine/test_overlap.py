"""Global injectivity: boundary edges that cross in (s, t), counted and kept out of the refinement."""

from __future__ import annotations

import numpy as np

from flatscan.core.geometry import folded_triangles
from flatscan.core.refine import refine_injective
from flatscan.core.mesh.topology import boundary_edges
from flatscan.core.refine.overlap import boundary_overlaps


def sector(span_deg, n_ang=80, n_rad=4, r0=0.1, r1=0.13):
    """A planar annular sector (x/y metres, z = 0) spanning ``span_deg``, counter-clockwise triangles."""
    th = np.radians(np.linspace(0.0, span_deg, n_ang))
    r = np.linspace(r0, r1, n_rad)
    T, Rr = np.meshgrid(th, r, indexing="ij")
    V = np.stack([Rr * np.cos(T), Rr * np.sin(T), np.zeros_like(T)], -1).reshape(-1, 3)
    idx = np.arange(n_ang * n_rad).reshape(n_ang, n_rad)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    F = np.r_[np.c_[a, d, b], np.c_[b, d, c]].astype(np.int64)
    xy = V[:, :2]
    e1, e2 = xy[F[:, 1]] - xy[F[:, 0]], xy[F[:, 2]] - xy[F[:, 0]]
    flip = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] < 0
    F[flip] = F[flip][:, [0, 2, 1]]
    return V, F


def test_a_simple_boundary_has_no_overlap_and_a_coil_has():
    V, F = sector(300)
    assert len(boundary_edges(F)) == 2 * (80 - 1) + 2 * (4 - 1)
    assert boundary_overlaps(V[:, :2], F) == 0
    coil, _ = sector(400)  # the same mesh laid over more than a full turn: fold-free, not injective
    assert len(folded_triangles(coil[:, :2], F)) == 0
    assert boundary_overlaps(coil[:, :2], F) > 0


def _coil_energy(mu):
    """The 330-degree sector, and the energy of the refinement whose stress fits a 420-degree coil."""
    from flatscan.core.refine._solver import Energy
    from flatscan.core.refine.injective import rest_frames

    V, F = sector(330)
    coil, _ = sector(420)
    lv = np.arange(0, len(V), 23)
    D = np.linalg.norm(coil[lv][:, None, :2] - coil[None, :, :2], axis=2)
    R, A = rest_frames(V, F)
    energy = Energy(F, R, A / A.sum(), lv, D, 1.0 / float(np.sum(D * D)), mu, "sander")
    energy.area_scale = 1.0 / A.sum()
    return V, F, D, lv, energy


def test_the_line_search_does_not_run_the_boundary_over_itself():
    # The stress alone pulls the sector's two ends over each other; the admissibility test stops short.
    from flatscan.core.refine._newton import newton

    V, F, D, lv, energy = _coil_energy(0.01)
    X0 = np.ascontiguousarray(V[:, :2])
    free, *_ = newton(X0, energy, F, 100, 1e-9)
    assert len(folded_triangles(free, F)) == 0 and boundary_overlaps(free, F) > 0
    kept, hist, *_ = newton(X0, energy, F, 100, 1e-9, admissible=lambda Z: boundary_overlaps(Z, F) == 0)
    assert len(folded_triangles(kept, F)) == 0 and boundary_overlaps(kept, F) == 0
    assert hist[-1] < hist[0]  # it still went as far as it could


def test_the_refinement_reports_and_keeps_a_simple_boundary():
    V, F, D, lv, _ = _coil_energy(0.01)
    r = refine_injective(V, F, V[:, :2].copy(), D, lv, mu=0.01)
    assert r.fold_free and r.boundary_overlaps == 0 == boundary_overlaps(r.ST, F)


def test_the_lazy_guard_resumes_the_guarded_run_it_shares_a_start_with():
    # lazy: unguarded until a step overlaps; the guarded search from there on is the guarded run from X0,
    # step for step (same energies, same map), without its common start
    from flatscan.core.refine._newton import newton

    V, F, D, lv, energy = _coil_energy(0.01)
    X0 = np.ascontiguousarray(V[:, :2])
    test = lambda Z: boundary_overlaps(Z, F) == 0
    calls = []
    counted = lambda Z: calls.append(1) or test(Z)
    guarded, hist, amin, conv, why = newton(X0, energy, F, 100, 1e-9, admissible=test)
    lazy, hist_l, amin_l, conv_l, why_l = newton(X0, energy, F, 100, 1e-9, admissible=counted, lazy=True)
    assert boundary_overlaps(lazy, F) == 0 and len(folded_triangles(lazy, F)) == 0
    np.testing.assert_array_equal(lazy, guarded)
    np.testing.assert_array_equal(hist_l, hist)
    np.testing.assert_array_equal(amin_l, amin)
    assert (conv_l, why_l) == (conv, why)
    # an overlapping start is never guarded: the lazy run is then the unguarded one
    Xo = newton(X0, energy, F, 1, 1e-9)[0]
    assert boundary_overlaps(Xo, F) > 0
    free, hist_f, *_ = newton(Xo, energy, F, 100, 1e-9)
    calls.clear()
    same, hist_s, *_ = newton(Xo, energy, F, 100, 1e-9, admissible=counted, lazy=True)
    np.testing.assert_array_equal(same, free)
    np.testing.assert_array_equal(hist_s, hist_f)
    assert len(calls) == 1  # the start's test only


def test_a_tutte_start_of_the_biwi_face_ends_where_its_landmark_map_does(shared_scans):
    # The circle's boundary runs over itself on the way to the face's outline and clears again; the guard
    # resumed at that first contact stopped there (Stress-1 0.189, L2 4.08); from the last one the Tutte
    # start ends at the minimum, globally injective (0.0307, 1.0041 against 0.0312, 1.0036 from the landmark map)
    import dataclasses

    from flatscan.batch.config import load_batch_config
    from flatscan.compare.run import manifold_surface
    from flatscan.core.flatten import flatten
    from flatscan.core.metrics import distortion_summary
    from flatscan.sources.range.capture import capture_from_sidecar
    from flatscan.sources.range.surface import surface_from_capture
    from tests.conftest import REPO

    job = next(j for j in load_batch_config(REPO / "configs" / "real.yaml", out=shared_scans.parent / "unused").scans
               if j.name == "biwi-face-0")
    mesh = manifold_surface(surface_from_capture(capture_from_sidecar(job.source)))
    flat = flatten(mesh, dataclasses.replace(job.settings, refine="none"))
    res = refine_injective(mesh.V, mesh.F, flat.ST, flat.D, flat.landmark_vertex, init="tutte")
    assert res.start == "tutte" and res.converged and res.fold_free and res.boundary_overlaps == 0
    assert res.stress_final < 0.9 * res.stress_initial  # below the landmark map's own Stress-1 (0.0384)
    assert distortion_summary(mesh.V, mesh.F, res.ST)["stretch_l2"] < 1.01
