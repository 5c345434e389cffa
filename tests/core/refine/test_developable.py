"""Developable surfaces triangulated from random points (slivers on the hull): the refinement stays at the unrolling.

Issue 22: a patch of 6,000 random points Delaunay-triangulated in its unrolled plane, no extra points on
the rim, so the hull carries slivers; compared with the exact unrolling after the best rigid motion.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial import Delaunay

from flatscan.core.flatten import flatten, refine_map
from flatscan.core.geometry import folded_triangles
from flatscan.core.settings import Settings
from flatscan.core.surface import Surface


def random_patch(seed, *, n=6000, bend=True, R=0.1, angle=120.0, height=0.15):
    """``V`` (x/y/z metres), ``F``, and the exact unrolling ``P`` ((s, t) metres) of a cylinder patch or a plane."""
    rng = np.random.default_rng(seed)
    w = R * np.radians(angle)
    P = rng.uniform([-w / 2, 0.0], [w / 2, height], (n, 2))
    F = Delaunay(P).simplices.astype(np.int64)
    a, b, c = P[F[:, 0]], P[F[:, 1]], P[F[:, 2]]
    cross = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
    F[cross < 0] = F[cross < 0][:, [0, 2, 1]]
    if bend:
        V = np.stack([R * np.sin(P[:, 0] / R), P[:, 1], R * np.cos(P[:, 0] / R)], axis=1)
    else:
        V = np.stack([P[:, 0], P[:, 1], np.zeros(n)], axis=1)
    return V, F, P


def unrolling_error(ST, P):
    """Distances of ``ST`` from ``P`` after the best rotation and translation, over P's extent (n,)."""
    a, b = ST - ST.mean(0), P - P.mean(0)
    U, _, Wt = np.linalg.svd(a.T @ b)
    Rm = U @ np.diag([1.0, np.sign(np.linalg.det(U @ Wt))]) @ Wt
    return np.linalg.norm(a @ Rm - b, axis=1) / np.ptp(P, axis=0).max()


def refined(V, F):
    surface = Surface("patch", V, F)
    flat = flatten(surface, dataclasses.replace(Settings(), refine="none"))
    return flat, refine_map(surface, flat, Settings())


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_plane_with_slivers_stays_at_its_unrolling(seed):
    V, F, P = random_patch(seed, bend=False)
    flat, out = refined(V, F)
    err = unrolling_error(out.ST, P)
    assert len(folded_triangles(out.ST, F)) == 0 and out.refinement.fold_free and out.refinement.converged
    assert err.max() <= 0.01 and err.mean() <= 0.001
    assert out.refinement.boundary_overlaps == 0


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_cylinder_with_slivers_stays_at_its_unrolling(seed):
    # Without rim points, the hull's triangles join rim points far apart along the curved sides: chords
    # that cut through the cylinder, up to 12,830 times their unrolled area (seed 0), and the geodesics run
    # through them (up to 14 % of the extent short). The barrier gives them no weight (core.refine.weights) and
    # the never-worse rule also ranks by metrics.json's vertex pairs: the map stays at the unrolling (issue 22).
    V, F, P = random_patch(seed)
    flat, out = refined(V, F)
    err = unrolling_error(out.ST, P)
    assert len(folded_triangles(flat.ST, F)) > 0  # the paper's map folds on the hull
    assert len(folded_triangles(out.ST, F)) == 0 and out.refinement.fold_free and out.refinement.converged
    assert out.refinement.boundary_overlaps == 0
    assert err.max() <= 0.01 and err.mean() <= 0.001
