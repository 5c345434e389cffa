"""``refine: injective`` on the coarse geodesic level of a surface over ``injective.max_vertices``,
and the local unfolding of the upsampling's folds with the rest of the map pinned."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.config.settings import settings_from
from flatscan.core.flatten import flatten
from flatscan.core.geometry import signed_areas
from flatscan.core.interpolate.multires import upsample_st
from flatscan.core.mesh import triangulate_grid
from flatscan.core.geometry import folded_triangles as folded
from flatscan.core.refine.local import unfold_local
from flatscan.outputs.sections import refinement_section
from tests.core.grid import grid_surface
from tests.core.test_flatten_multires import sinsin_mesh

# sin.sin on a disc, 16084 vertices; its geodesic level (step 6) has 449
CAPPED = {"landmarks": {"grid": [9, 9]}, "geodesic": {"max_vertices": 600}, "injective": {"max_vertices": 2000}}


@pytest.mark.parametrize("interpolation", ["landmark", "bilinear"])
def test_a_surface_over_the_cap_is_refined_on_its_coarse_level_and_comes_out_fold_free(interpolation):
    mesh = sinsin_mesh(150)
    capped = {**CAPPED, "interpolation": interpolation}
    plain = flatten(grid_surface(mesh), settings_from({**capped, "refine": "none"}))
    flat = flatten(grid_surface(mesh), settings_from(capped))
    lvl = flat.level
    assert mesh.n_vertices > 2000 >= lvl.mesh.n_vertices and lvl.step >= 2
    assert len(folded(plain.ST, mesh.F)) > 0  # the paper's upsampled map folds near the border
    assert len(folded(flat.ST, mesh.F)) == 0 and flat.refinement.fold_free
    assert (signed_areas(flat.ST, mesh.F) > 0).all() and flat.positive_fraction == 1.0
    # the refinement ran on the level, with the level's own landmarks and distances
    coarse = flat.coarse.refinement
    assert coarse.on == "mesh" and coarse.vertices == lvl.mesh.n_vertices and coarse.landmarks == 64
    assert (signed_areas(flat.coarse.ST, lvl.mesh.F) > 0).all()
    assert flat.refinement.on == "geodesic level" and flat.refinement.vertices == lvl.mesh.n_vertices
    assert flat.refinement.reason.startswith(f"on the geodesic level ({lvl.mesh.n_vertices} vertices, lattice step "
                                             f"{lvl.step} pixels), then upsampled to the surface's {mesh.n_vertices}")
    assert "(the rest pinned)" in flat.refinement.reason
    sec = refinement_section(flat.refinement, mesh.F, flat.seconds["refine"])
    assert (sec.on, sec.vertices, sec.fold_free, sec.folded_triangles) == ("geodesic level", lvl.mesh.n_vertices,
                                                                           True, 0)
    assert sec.stress1_after < sec.stress1_before  # the level's stress went down
    np.testing.assert_array_equal(flat.X, flat.ST[flat.landmark_vertex])


def test_a_surface_within_the_cap_is_still_refined_at_full_resolution():
    mesh = sinsin_mesh(50)
    flat = flatten(grid_surface(mesh), settings_from({**CAPPED, "geodesic": {"max_vertices": 600}}))
    assert flat.level is not None and mesh.n_vertices <= 2000
    assert flat.coarse.refinement is None
    assert flat.refinement.on == "mesh" and flat.refinement.vertices == mesh.n_vertices and flat.refinement.fold_free


def plane(H=12, W=14):
    r, c = np.mgrid[0:H, 0:W] * 0.01
    return triangulate_grid(np.stack([c, r, np.ones_like(r)], -1), np.ones((H, W), bool))


def test_unfold_local_removes_a_fold_and_moves_only_the_vertices_near_it():
    mesh = plane()
    ST = mesh.V[:, :2].copy()
    v = int(mesh.pixel_vertex[5, 6])
    ST[v] += [0.025, 0.0]  # pushed over two neighbours: its fan folds
    assert len(folded(ST, mesh.F)) > 0
    out, before, after, freed = unfold_local(mesh.V, mesh.F, ST, rings=(2,))
    assert (before, after) == (len(folded(ST, mesh.F)), 0)
    assert (signed_areas(out, mesh.F) > 0).all()
    moved = np.flatnonzero(np.abs(out - ST).max(axis=1) > 0)
    pix = mesh.vertex_pixel[moved]
    assert 0 < len(moved) <= freed < mesh.n_vertices
    # only vertices within 2 + 2 edges of the pushed vertex (its folded fan, then two rings) move
    assert np.abs(pix - [5, 6]).max() <= 4


def test_unfold_local_leaves_a_fold_free_map_alone():
    mesh = plane()
    ST = mesh.V[:, :2].copy()
    out, before, after, freed = unfold_local(mesh.V, mesh.F, ST)
    assert (before, after, freed) == (0, 0, 0) and out is ST


def test_folds_the_local_unfolding_cannot_remove_are_reported(monkeypatch):
    import flatscan.core.refine.stage as stage

    import flatscan.core.interpolate.multires as multires

    mesh = sinsin_mesh(150)
    # an unfolding that gives up, and a fill of the outside vertices that changes nothing: the folds stay
    monkeypatch.setattr(stage, "unfold_local", lambda V, F, ST: (ST, len(folded(ST, F)), len(folded(ST, F)), 0))
    monkeypatch.setattr(multires, "fill_outside", lambda pixels, F, ST, inside: ST)
    flat = flatten(grid_surface(mesh), settings_from(CAPPED))
    left = len(folded(flat.ST, mesh.F))
    assert left > 0 and not flat.refinement.fold_free
    assert flat.refinement.reason.endswith(f"0 unfolded by moving 0 vertices near them (the rest pinned); "
                                           f"{left} left folded")
    sec = refinement_section(flat.refinement, mesh.F)
    assert (sec.fold_free, sec.folded_triangles, sec.on) == (False, left, "geodesic level")


def test_a_level_refinement_that_is_not_fold_free_is_not_applied(monkeypatch):
    import dataclasses

    import flatscan.core.flatten as fl

    real = fl.refine_level

    def failing(n, coarse, level, settings):  # as on a scene that is no disk: the level stays folded
        out = real(n, coarse, level, settings)
        if out is None:  # refine: none
            return out
        return dataclasses.replace(out, refinement=dataclasses.replace(out.refinement, fold_free=False,
                                                                        reason="max_iter (1) reached"))

    monkeypatch.setattr(fl, "refine_level", failing)
    mesh = sinsin_mesh(150)
    plain = flatten(grid_surface(mesh), settings_from({**CAPPED, "refine": "none"}))
    flat = flatten(grid_surface(mesh), settings_from(CAPPED))
    np.testing.assert_array_equal(flat.coarse.ST, plain.coarse.ST)  # the paper's level map was upsampled
    moved = np.abs(flat.ST - plain.ST).max(axis=1) > 0
    _, inside = upsample_st(mesh.vertex_pixel, flat.level, plain.coarse.ST, return_inside=True)
    # the fill moved vertices outside the level, the local unfolding only a few inside ones, near the folds
    assert 0 < moved.sum() and moved[inside].sum() < 0.02 * mesh.n_vertices
    assert flat.refinement.reason.startswith(
        f"on the geodesic level ({flat.level.mesh.n_vertices} vertices, lattice step {flat.level.step} pixels), then "
        f"upsampled to the surface's {mesh.n_vertices} vertices: not applied: the level's refinement did not reach a "
        "fold-free map (max_iter (1) reached); the upsampled map had ")
    assert flat.refinement.fold_free == (len(folded(flat.ST, mesh.F)) == 0)
    assert flat.seconds["refine"] > 0


def test_a_refined_level_map_is_never_mirrored_by_the_grid_gauge(monkeypatch):
    import flatscan.core.flatten as fl

    real = fl.orient
    # orient()'s affine mirror test fooled (as by a strongly distorted scene): it asks for a reflection
    monkeypatch.setattr(fl, "orient", lambda Y, uv: real(Y, uv) * [1.0, -1.0])
    mesh = sinsin_mesh(150)
    flat = flatten(grid_surface(mesh), settings_from(CAPPED))
    assert flat.coarse.refinement.fold_free
    assert (signed_areas(flat.ST, mesh.F) > 0).all() and flat.refinement.fold_free


def test_a_cluster_that_cannot_be_unfolded_leaves_the_others_unfolded(monkeypatch):
    import flatscan.core.refine.local as local

    mesh = plane(30, 30)
    ST = mesh.V[:, :2].copy()
    good, stuck = int(mesh.pixel_vertex[6, 6]), int(mesh.pixel_vertex[22, 22])
    ST[[good, stuck]] += [0.025, 0.0]  # two folded fans, far apart
    real = local._unfold_patch
    # the patch around `stuck` cannot be untangled (as a fold whose pinned ring leaves it no room)
    monkeypatch.setattr(local, "_unfold_patch",
                        lambda V, F, S, free, *a: None if free[stuck] else real(V, F, S, free, *a))
    out, before, after, freed = unfold_local(mesh.V, mesh.F, ST)
    near_good = np.isin(mesh.F, np.flatnonzero(np.abs(mesh.vertex_pixel - [6, 6]).max(axis=1) <= 3)).any(axis=1)
    assert len(folded(out, mesh.F[near_good])) == 0  # unfolded, although the other cluster failed
    assert 0 < after < before and after == len(folded(ST, mesh.F[~near_good]))
    np.testing.assert_array_equal(out[stuck], ST[stuck])  # the failed cluster is left as it was
    assert 0 < freed < mesh.n_vertices


def test_refining_a_map_whose_level_was_not_refined_says_so():
    # refine_map on a multi-resolution flattening made with refine: none (a library caller, or what
    # compare did) used to fail with "'NoneType' object has no attribute 'reason'".
    from flatscan.core.flatten import refine_map

    mesh = sinsin_mesh(150)
    plain = flatten(grid_surface(mesh), settings_from({**CAPPED, "refine": "none"}))
    assert plain.level is not None and plain.coarse is not None and plain.coarse.refinement is None
    with pytest.raises(ValueError, match=r"^flat: its coarse level's map was not refined \(a flattening made with "
                                         r"refine other than 'injective'\); flatten the surface with refine: "
                                         r"injective instead$"):
        refine_map(grid_surface(mesh), plain, settings_from(CAPPED))


def _dirichlet(V, F, ST):
    from flatscan.core.refine.injective import rest_frames

    R, A = rest_frames(V, F)
    E = np.stack([ST[F[:, 1]] - ST[F[:, 0]], ST[F[:, 2]] - ST[F[:, 0]]], axis=2)
    J = E @ R
    det = np.linalg.det(J)
    return float(np.sum(A * np.einsum("tij,tij->t", J, J) * (1.0 + 1.0 / det ** 2)))


def test_a_patch_over_the_polish_limit_is_untangled_and_polished_less(monkeypatch):
    from flatscan.core.refine import local

    mesh = plane()
    ST = mesh.V[:, :2].copy()
    ST[int(mesh.pixel_vertex[5, 6])] += [0.025, 0.0]
    full, *_ = unfold_local(mesh.V, mesh.F, ST, rings=(2,))
    monkeypatch.setattr(local, "_POLISH_BIG", 0)  # untangled only
    short, before, after, freed = unfold_local(mesh.V, mesh.F, ST, rings=(2,), polish_limit=0)
    within, *_ = unfold_local(mesh.V, mesh.F, ST, rings=(2,), polish_limit=mesh.n_vertices)
    assert after == 0 and (signed_areas(short, mesh.F) > 0).all() and freed > 0
    moved = np.flatnonzero(np.abs(short - ST).max(axis=1) > 0)
    assert np.abs(mesh.vertex_pixel[moved] - [5, 6]).max() <= 4  # still only the patch moves
    # the polish lowers the patch's energy; a patch within the limit gets the whole polish
    assert _dirichlet(mesh.V, mesh.F, full) < _dirichlet(mesh.V, mesh.F, short)
    np.testing.assert_array_equal(within, full)
