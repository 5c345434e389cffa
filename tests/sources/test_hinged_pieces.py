"""Pieces hinged at one vertex (issue 13 item 3): dropped on the range and the mesh paths, the rest flattens.

A square of valid pixels with four 2x2-cell flaps that touch it at its corners only is one component
through shared vertices but five through shared edges; a flattening of the five together squeezes the
flaps to zero area (infinite Sander stretch). Both front ends keep the square alone.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flatscan.config.settings import settings_from
from flatscan.core.flatten import flatten
from flatscan.core.geometry import collapsed_triangles
from flatscan.core.mesh import triangulate_grid
from flatscan.core.mesh.manifold import manifold_mesh
from flatscan.core.metrics import distortion_summary
from flatscan.core.texture import signed_areas
from flatscan.sources.mesh.meshfile import read_mesh
from flatscan.sources.mesh.surface import surface_from_mesh_file
from flatscan.sources.range.capture import Capture
from flatscan.sources.range.surface import surface_from_capture
from tests.conftest import SHARED_SCANS

SMALL = settings_from({"landmarks": {"grid": [5, 5]}, "metrics": {"pair_samples": 500}})
PITCH = 0.002
SQUARE = 20  # pixels along a side of the square


def flaps_mask():
    """A 20 x 20-pixel square at rows/cols 3..22 and four 3 x 3-pixel flaps sharing one corner pixel each."""
    mask = np.zeros((26, 26), bool)
    mask[3:23, 3:23] = True
    for r, c in ((1, 1), (1, 22), (22, 1), (22, 22)):  # each flap's pixels r..r+2, c..c+2
        mask[r:r + 3, c:c + 3] = True
    return mask


def corner_squares_mask():
    """Two 3 x 3-pixel squares sharing the pixel (2, 2)."""
    mask = np.zeros((6, 6), bool)
    mask[0:3, 0:3] = True
    mask[2:5, 2:5] = True
    return mask


def plane_points(mask):
    r, c = np.mgrid[0:mask.shape[0], 0:mask.shape[1]].astype(float)
    return np.stack([c * PITCH, r * PITCH, np.ones_like(r)], -1)


def capture(mask):
    H, W = mask.shape
    return Capture(name="flaps", points=plane_points(mask), mask=mask, texture=np.zeros((H, W, 3), np.float32),
                   footprint=np.full((H, W), PITCH), meta={"range_kind": "exr"})


def write_obj(path: Path, mask) -> Path:
    """The grid triangles of ``mask`` (every piece) as an OBJ, file winding clockwise in (u, v)."""
    mesh = triangulate_grid(plane_points(mask), mask, keep="all", jump_factor=np.inf)
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in mesh.V]
    lines += ["f " + " ".join(str(i + 1) for i in t) for t in mesh.F[:, [0, 2, 1]]]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_two_squares_meeting_at_a_corner_keep_one_on_the_grid():
    mask = corner_squares_mask()
    every = triangulate_grid(plane_points(mask), mask, keep="all")
    assert every.n_vertices == 17 and every.component_sizes == (17,)  # one piece through the shared pixel
    mesh = triangulate_grid(plane_points(mask), mask)
    assert (mesh.n_vertices, mesh.n_triangles, mesh.component_sizes) == (9, 8, (9, 9))
    assert (mesh.nonmanifold_vertices, mesh.hinged_pieces, mesh.hinged_triangles, mesh.fan_triangles) == (1, 1, 8, 0)
    assert (mesh.vertex_pixel <= 2).all()  # the tie goes to the first square (lowest triangle)
    # the pixel maps agree with each other and with the points
    np.testing.assert_array_equal(mesh.pixel_vertex[tuple(mesh.vertex_pixel.T)], np.arange(9))
    assert (mesh.pixel_vertex >= 0).sum() == 9
    np.testing.assert_array_equal(mesh.V, plane_points(mask)[tuple(mesh.vertex_pixel.T)])


def test_four_flaps_are_dropped_on_the_grid():
    mask = flaps_mask()
    mesh = triangulate_grid(plane_points(mask), mask)
    assert mesh.n_vertices == SQUARE ** 2 and mesh.n_triangles == 2 * (SQUARE - 1) ** 2
    assert mesh.component_sizes == (400, 9, 9, 9, 9)
    assert (mesh.nonmanifold_vertices, mesh.hinged_pieces, mesh.hinged_triangles) == (4, 4, 32)
    assert manifold_mesh(mesh.F, mesh.n_vertices).n_components == 1  # one edge-connected piece, no pinch
    assert (mesh.vertex_pixel >= 3).all() and (mesh.vertex_pixel <= 22).all()


def test_a_pinch_inside_one_piece_drops_its_smaller_fan_on_the_grid():
    # a ring of cells around a 2 x 2-pixel hole, with the corner cell (1, 1) of the hole's frame removed
    # by invalidating pixel (0, 0)... the pinch: cells (0, 1) and (1, 0) touch at pixel (1, 1) only.
    mask = np.ones((4, 4), bool)
    mask[0, 0] = False
    mask[2, 2] = False  # kills the four cells around pixel (2, 2): cells (1, 1), (1, 2), (2, 1), (2, 2)
    mesh = triangulate_grid(plane_points(mask), mask, jump_factor=np.inf)
    every = triangulate_grid(plane_points(mask), mask, keep="all", jump_factor=np.inf)
    assert every.n_triangles == 2 * 4  # cells (0, 1), (0, 2), (1, 0), (2, 0)
    # pixel (1, 1) joins the cells (0, 1) and (1, 0) only: a pinch, and they are two edge pieces
    assert mesh.nonmanifold_vertices == 1 and mesh.component_sizes == (6, 6)
    assert mesh.n_triangles == 4 and manifold_mesh(mesh.F, mesh.n_vertices).n_components == 1


def flat_check(surface):
    flat = flatten(surface, SMALL)
    d = distortion_summary(surface.V, surface.F, flat.ST, orientation="uv" if surface.grid is not None else "majority")
    assert np.isfinite(d["stretch_l2"]) and d["stretch_l2"] < 1.5
    assert not collapsed_triangles(signed_areas(flat.ST, surface.F)).any()
    return d


def test_four_flaps_through_the_range_path_flatten_with_a_finite_stretch():
    s = surface_from_capture(capture(flaps_mask()))
    assert s.n_vertices == SQUARE ** 2
    cl = s.cleaning
    assert (cl.nonmanifold_vertices, cl.hinged_pieces, cl.hinged_triangles, cl.fan_triangles) == (4, 4, 32, 0)
    assert cl.dropped_component_sizes == (9, 9, 9, 9)
    assert ("4 non-manifold vertices (triangle fans touching at one pixel) resolved: 4 hinged pieces "
            "(32 triangles) and 0 triangles of smaller fans dropped") in cl.messages
    flat_check(s)


def test_four_flaps_through_the_mesh_path_flatten_with_a_finite_stretch(tmp_path):
    path = write_obj(tmp_path / "flaps.obj", flaps_mask())
    s = surface_from_mesh_file(read_mesh(path))
    rep = s.info.clean_report
    assert rep["n_vertices"] == 400 + 4 * 8 and s.n_vertices == 400 and s.n_triangles == 2 * 19 ** 2
    assert rep["component_sizes"] == [400, 9, 9, 9, 9] and rep["nonmanifold_vertices"] == 0
    cl = s.cleaning
    assert (cl.nonmanifold_vertices, cl.hinged_pieces, cl.hinged_triangles, cl.fan_triangles) == (4, 4, 32, 0)
    flat_check(s)


def test_two_squares_meeting_at_a_corner_through_the_mesh_path(tmp_path):
    path = write_obj(tmp_path / "two.obj", corner_squares_mask())
    mf = read_mesh(path)
    s = surface_from_mesh_file(mf)
    assert s.n_vertices == 9 and s.n_triangles == 8 and s.info.clean_report["component_sizes"] == [9, 9]
    assert (s.cleaning.nonmanifold_vertices, s.cleaning.hinged_pieces, s.cleaning.hinged_triangles) == (1, 1, 8)
    kept = {tuple(t) for t in s.vertex_file[s.F[:, [0, 2, 1]]].tolist()}  # the kept triangles, as in the file
    assert tuple(mf.F[0].tolist()) in kept  # the tie goes to the square holding the first triangle
    assert (s.V[:, :2] <= 2 * PITCH + 1e-9).all()  # ... the square at pixels 0..2


def test_the_real_bunny_has_no_hinged_piece_left():
    if not SHARED_SCANS.is_dir():
        pytest.skip("../shared/scans is not present")
    from flatscan.batch.config import load_batch_config
    from flatscan.sources.range.capture import capture_from_sidecar

    config = Path(__file__).resolve().parents[2] / "configs" / "real.yaml"
    jobs = {j.name: j for j in load_batch_config(config, out=SHARED_SCANS.parent / "unused").scans}
    job = jobs["bunny-bun000"]
    s = surface_from_capture(capture_from_sidecar(job.source), jump_factor=job.settings.mesh.jump_factor)
    assert s.cleaning.nonmanifold_vertices > 0  # bun000 has pinch pixels (15 before the fix)
    mm = manifold_mesh(s.F, s.n_vertices, pinch="drop")  # recomputed independently: nothing left to resolve
    assert mm.n_components == 1 and mm.nonmanifold_vertices == 0 and len(mm.F) == s.n_triangles
    flat = flatten(s, job.settings)
    d = distortion_summary(s.V, s.F, flat.ST)
    assert np.isfinite(d["stretch_l2"]) and np.isfinite(d["stretch_linf"])
    # Before, the hinged pieces collapsed (7 triangles, L2 stretch 1.3e12). What is left lies on fold
    # lines: every collapsed triangle shares a vertex with a folded-over one (folds are issue 13 item 5).
    A = signed_areas(flat.ST, s.F)
    near_fold = np.zeros(s.n_vertices, bool)
    near_fold[s.F[A < 0].ravel()] = True
    collapsed = collapsed_triangles(A)
    assert collapsed.sum() <= 3 and near_fold[s.F[collapsed]].any(axis=1).all()
