"""Tests of the fair comparison: one cleaned mesh, the longest loop, SLIM and the (u, v) grid, failing methods."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.compare import baselines, compare_methods
from flatscan.compare.baselines import flatten_slim, flatten_tutte, flatten_uv_grid
from flatscan.compare.run import INJECTIVE, manifold_surface
from flatscan.core.geometry import signed_areas
from flatscan.core.mesh import triangulate_grid
from flatscan.core.mesh.topology import boundary_loops
from flatscan.core.metrics import distortion_summary
from flatscan.config.settings import settings_from
from tests.compare.test_baselines import cylinder_mesh, plane_mesh, uv_of
from tests.core.grid import grid_surface

SMALL = settings_from({"landmarks": {"grid": [6, 6]}, "metrics": {"pair_samples": 1000}})


def holed_plane(H=21, W=25, pitch=0.002):
    r, c = np.mgrid[0:H, 0:W].astype(float)
    mask = np.hypot(r - 10, c - 6) > 3.5  # a hole near the left edge
    P = np.stack([c * pitch, r * pitch, 1 + 0.2 * c * pitch], -1)
    return triangulate_grid(P, mask)


def test_slim_unrolls_the_cylinder_without_folds():
    mesh = cylinder_mesh()
    ST = flatten_slim(mesh.V, mesh.F, uv=uv_of(mesh))
    assert (signed_areas(ST, mesh.F) > 0).all()
    assert distortion_summary(mesh.V, mesh.F, ST)["stretch_l2"] == pytest.approx(1.0, abs=1e-3)


def test_uv_grid_of_a_plane_seen_square_on_is_an_isometry():
    mesh = plane_mesh()  # z tilted: the grid is an affine image of the surface, not an isometry
    d = distortion_summary(mesh.V, mesh.F, flatten_uv_grid(mesh.V, mesh.F, uv=uv_of(mesh)))
    assert d["foldovers"] == 0 and d["area_distortion_mean"] < 1e-9  # uniform area scale
    assert d["conformal_mean"] > 1.01  # but stretched along the tilt
    flat = triangulate_grid(np.dstack([*np.mgrid[0:9, 0:11][::-1] * 0.01, np.ones((9, 11))]), np.ones((9, 11), bool))
    d = distortion_summary(flat.V, flat.F, flatten_uv_grid(flat.V, flat.F, uv=uv_of(flat)))
    assert d["stretch_l2"] == pytest.approx(1.0, abs=1e-12)
    with pytest.raises(ValueError, match="uv: the uv-grid baseline needs"):
        flatten_uv_grid(flat.V, flat.F)


def test_tutte_fixes_the_longest_loop_on_the_circle():
    mesh = holed_plane()
    outer, hole = boundary_loops(mesh.F)[:2]
    ST = flatten_tutte(mesh.V, mesh.F, boundary="circle")
    rad = np.linalg.norm(ST - ST[outer].mean(axis=0), axis=1)
    assert np.ptp(rad[outer]) < 1e-9 * rad[outer].max()  # the whole outer loop on one circle
    assert rad[hole].max() < 0.99 * rad[outer].max()  # the hole is inside


def test_manifold_surface_drops_a_hinged_flap():
    mask = np.zeros((12, 12), bool)
    mask[:6, :6] = True
    mask[6:9, 6:9] = True  # touches the big square at one corner pixel only
    r, c = np.mgrid[0:12, 0:12].astype(float)
    mesh = triangulate_grid(np.stack([c, r, np.ones_like(c)], -1) * 0.01, mask, )
    clean = manifold_surface(grid_surface(mesh))
    assert clean.n_vertices == 36 and clean.n_triangles == 50
    g = clean.grid
    assert (g.pixel_vertex[g.vertex_pixel[:, 0], g.vertex_pixel[:, 1]] == np.arange(36)).all()
    assert manifold_surface(clean) is clean


@pytest.fixture(scope="module")
def face_cmp(tmp_path_factory):
    from flatscan.synthetic import face
    from tests.compare.test_run import capture_mesh

    mesh = capture_mesh(face(40), tmp_path_factory.mktemp("face") / "face")
    return compare_methods(mesh, SMALL, methods=["classical+landmark", INJECTIVE, "arap", "slim", "uv-grid"])


def test_injective_variant_is_fold_free_and_ranked(face_cmp):
    r = face_cmp[INJECTIVE]
    assert r.metrics["foldovers"] == 0 and r.metrics["collapsed"] == 0 and r.ranked
    assert face_cmp["slim"].ranked and face_cmp["slim"].metrics["foldovers"] == 0
    # flatscan's objective: lower stress than the distortion-only baselines
    key = "stress1_pairs_best_scale"  # judged on shape: the baselines are fitted by area
    assert r.metrics[key] < min(face_cmp[m].metrics[key] for m in ("arap", "slim"))
    assert r.metrics["seconds"] > face_cmp["classical+landmark"].metrics["seconds"]


def test_a_failing_method_gives_an_error_row_and_the_others_are_kept(monkeypatch):
    mesh = cylinder_mesh(12, 14)

    def broken(V, F, *, uv=None):
        raise RuntimeError("solver exploded")

    monkeypatch.setitem(baselines.BASELINES, "lscm", broken)
    monkeypatch.setitem(baselines.BASELINES, "tutte-circle", lambda V, F, *, uv=None: np.full((len(V), 2), np.inf))
    cmp = compare_methods(mesh, SMALL, methods=["classical+landmark", "lscm", "tutte-circle", "arap"])
    assert [r.name for r in cmp.results] == ["classical+landmark", "lscm", "tutte-circle", "arap"]
    assert cmp["lscm"].error == "RuntimeError: solver exploded"
    assert cmp["lscm"].metrics["status"] == "error: RuntimeError: solver exploded"
    assert np.isnan(cmp["lscm"].metrics["stress1_pairs"]) and not cmp["lscm"].ranked
    assert cmp["tutte-circle"].metrics["status"] == "non-finite" and not cmp["tutte-circle"].ranked
    assert cmp["arap"].ranked and cmp["classical+landmark"].ranked


def test_folded_rows_are_flagged_not_ranked(monkeypatch):
    mesh = cylinder_mesh(12, 14)

    def mirrored_half(V, F, *, uv=None):
        ST = uv.copy()
        ST[ST[:, 0] > 7, 0] = 14 - ST[ST[:, 0] > 7, 0]  # fold the right half back over the left
        return ST

    monkeypatch.setitem(baselines.BASELINES, "lscm", mirrored_half)
    cmp = compare_methods(mesh, SMALL, methods=["lscm"])
    assert cmp["lscm"].metrics["foldovers"] > 0 and cmp["lscm"].metrics["status"] in ("flipped", "collapsed")
    assert not cmp["lscm"].ranked
