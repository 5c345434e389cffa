"""Folds of an upsampled map at the mesh border (issue 15): the vertices outside the coarse level
re-placed by fill_outside, then unfolded locally; the real room scenes come out fold-free."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flatscan.config.settings import settings_from
from flatscan.core.flatten import flatten
from flatscan.core.interpolate.multires import upsample_st
from flatscan.core.geometry import signed_areas
from flatscan.core.mesh import triangulate_grid
from flatscan.core.geometry import folded_triangles as folded
from flatscan.core.refine.local import unfold_local
from tests.core.grid import grid_surface
from tests.core.refine.test_coarse import CAPPED
from tests.core.test_flatten_multires import sinsin_mesh

REAL = Path(__file__).resolve().parents[3] / "configs" / "real.yaml"


def shaken_plane(seed, H=20, W=10):
    """A 0.01 m plane grid whose top three (border) rows are shaken by 0.03 m noise: (mesh, map, shaken rows)."""
    r, c = np.mgrid[0:H, 0:W] * 0.01
    mesh = triangulate_grid(np.stack([c, r, np.ones_like(r)], -1), np.ones((H, W), bool))
    shaken = mesh.vertex_pixel[:, 0] <= 2
    ST = mesh.V[:, :2].copy()
    ST[shaken] += np.random.default_rng(seed).normal(scale=0.03, size=(shaken.sum(), 2))
    return mesh, ST, shaken


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_folds_at_the_free_border_are_removed_and_the_far_rows_stay(seed):
    mesh, ST, _ = shaken_plane(seed)
    out, before, after, freed = unfold_local(mesh.V, mesh.F, ST)
    assert before > 20 and after == 0  # main 12f7a48 left every one of them
    assert (signed_areas(out, mesh.F) > 0).all()
    far = mesh.vertex_pixel[:, 0] > 2 + 8  # beyond the largest ring of the shaken rows
    np.testing.assert_array_equal(out[far], ST[far])
    assert 0 < freed < mesh.n_vertices


def test_the_bounded_untangling_gives_up_where_the_unbounded_one_does_not():
    from flatscan.core.refine import _kernels as K
    from flatscan.core.refine._solver import Energy, preconditioner, untangle
    from flatscan.core.refine.injective import rest_frames

    mesh, ST, shaken = shaken_plane(0)
    F = np.asarray(mesh.F, np.int64)
    R, A = rest_frames(mesh.V, F)
    a, lv, D = A / A.sum(), np.zeros(0, np.int64), np.zeros((0, mesh.n_vertices))
    energy = Energy(F, R, a, lv, D, 0.0, 1.0, "dirichlet")
    lu = preconditioner(F, R, a, lv, mesh.n_vertices, 0.0, free=np.flatnonzero(shaken))
    schedule = {"inner": 100, "inner_tol": 1e-6, "patience": 50}
    X, _ = untangle(ST.copy(), energy, lu, F, R, 5000, bounded=True, **schedule)
    assert X is None  # no positive triangle may flip: the shaken border cannot be combed out
    X, used = untangle(ST.copy(), energy, lu, F, R, 5000, bounded=False, **schedule)
    assert X is not None and K.min_det(X, F, R) > 0 and 0 < used <= 5000
    np.testing.assert_array_equal(X[~shaken], ST[~shaken])  # the pinned rows never move


def _gives_up(V, F, ST):
    """An unfolding that moves nothing."""
    return ST, len(folded(ST, F)), len(folded(ST, F)), 0


def test_the_fill_alone_removes_the_border_folds_and_moves_only_the_outside_vertices(monkeypatch):
    import flatscan.core.interpolate.multires as multires
    import flatscan.core.refine.stage as stage

    mesh = sinsin_mesh(150)
    monkeypatch.setattr(stage, "unfold_local", _gives_up)
    real = multires.fill_outside
    monkeypatch.setattr(multires, "fill_outside", lambda pixels, F, ST, inside: ST)
    folds = flatten(grid_surface(mesh), settings_from(CAPPED))  # the upsampled map as it was
    monkeypatch.setattr(multires, "fill_outside", real)
    flat = flatten(grid_surface(mesh), settings_from(CAPPED))
    _, inside = upsample_st(mesh.vertex_pixel, flat.level, flat.coarse.ST, return_inside=True)
    before = len(folded(folds.ST, mesh.F))
    assert before > 0 and folded(folds.ST, mesh.F[~inside[mesh.F].all(axis=1)]).size == before  # all at the border
    assert len(folded(flat.ST, mesh.F)) == 0 and flat.refinement.fold_free
    np.testing.assert_array_equal(flat.ST[inside], folds.ST[inside])
    assert (np.abs(flat.ST[~inside] - folds.ST[~inside]).max(axis=1) > 0).mean() > 0.5
    assert (f"the upsampled map had {before} folded triangles, 0 after re-placing its {(~inside).sum()} vertices "
            "outside the level (a Poisson fill), 0 unfolded") in flat.refinement.reason


@pytest.fixture(scope="module")
def scenes():
    from flatscan.batch.config import load_batch_config
    from tests.conftest import SHARED_SCANS

    if not SHARED_SCANS.is_dir():
        pytest.skip("../shared/scans is not present")
    return {j.name: j for j in load_batch_config(REAL, out=SHARED_SCANS.parent / "unused").scans}


@pytest.mark.parametrize("name", ["tum-frame", "openni-frame", "pcl-mug-cloud"])
def test_the_room_scenes_come_out_fold_free_under_a_small_level(scenes, name, monkeypatch):
    import flatscan.core.refine.stage as stage
    from flatscan.sources.range.capture import capture_from_sidecar
    from flatscan.sources.range.surface import surface_from_capture

    surface = surface_from_capture(capture_from_sidecar(scenes[name].source))
    seen = []
    real = stage._unfold_upsampled
    monkeypatch.setattr(stage, "_unfold_upsampled", lambda s, f: (seen.append(f.ST), real(s, f))[1])
    # a level of ~3000 vertices (step 7): the same border folds as under the defaults, in a second;
    # main 12f7a48 left 553, 227 and 358 of them
    flat = flatten(surface, settings_from({"geodesic": {"max_vertices": 3000}, "injective": {"max_vertices": 5000}}))
    assert flat.level.step >= 5 and flat.coarse.refinement.fold_free
    (up,) = seen
    assert len(folded(up, surface.F)) > 100
    assert len(folded(flat.ST, surface.F)) == 0 and flat.refinement.fold_free
    # no vertex thrown out of the map: the extent is at most that of the upsampled map, plus 5 %
    lo, hi = up.min(axis=0), up.max(axis=0)
    assert (flat.ST.min(axis=0) >= lo - 0.05 * (hi - lo)).all() and (flat.ST.max(axis=0) <= hi + 0.05 * (hi - lo)).all()
