"""fill_outside: the vertices covered by no coarse triangle re-placed by a Poisson fit to the inside affine maps."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.core.interpolate.multires import fill_outside, upsample_st
from flatscan.core.mesh import triangulate_grid
from flatscan.core.mesh.decimate import coarse_level

# d(s, t) / d(row, col) of the test's affine map (metres per pixel) and its offset
A = np.array([[0.3e-3, 1.9e-3], [2.1e-3, -0.4e-3]])
C = np.array([0.05, -0.2])


def ragged_mesh():
    """A disc with a ragged border, a hole, and a spur two pixels wide that the coarse lattice (step 4) misses."""
    rng = np.random.default_rng(5)
    r, c = np.mgrid[0:70, 0:80]
    rim = 30 + 3 * np.sin(np.arctan2(r - 35, c - 38) * 7) + rng.random((70, 80))
    mask = ((r - 35) ** 2 + (c - 38) ** 2 < rim ** 2) & ((r - 30) ** 2 + (c - 45) ** 2 > 6 ** 2)
    mask[33:35, 60:80] = True  # the spur: outside every coarse triangle
    z = 1.0 + 0.01 * np.sin(c / 5.0)
    mesh = triangulate_grid(np.stack([c * 0.002, r * 0.002, z], -1).astype(float), mask)
    return mesh


def inside_of(mesh, step=4):
    """Which vertices lie in a triangle of the mesh's coarse level (step 4)."""
    level = coarse_level(mesh, step=step)
    _, inside = upsample_st(mesh.vertex_pixel, level, np.zeros((level.mesh.n_vertices, 1)), return_inside=True)
    return inside


def test_an_affine_map_comes_back_exactly_and_the_inside_rows_are_untouched():
    mesh = ragged_mesh()
    inside = inside_of(mesh)
    pix = mesh.vertex_pixel.astype(float)
    spur = np.flatnonzero(pix[:, 1] > 72)
    assert (~inside).sum() > 100 and len(spur) > 10 and not inside[spur].any()
    affine = pix @ A.T + C
    out = fill_outside(pix, mesh.F, affine, inside)
    np.testing.assert_allclose(out, affine, rtol=0, atol=1e-12)
    # from garbage outside: the inside affine pieces alone set the outside, the spur's tip too
    ST = affine.copy()
    rng = np.random.default_rng(0)
    ST[~inside] += rng.normal(scale=0.05, size=((~inside).sum(), 2))
    out = fill_outside(pix, mesh.F, ST, inside)
    np.testing.assert_array_equal(out[inside], ST[inside])
    # to within the 1e-6 pull towards the given (garbage, 0.05 m off) places, spur length^2 times
    np.testing.assert_allclose(out, affine, rtol=0, atol=1e-4 * 0.05)


def test_the_fill_moves_with_the_map():
    mesh = ragged_mesh()
    inside = inside_of(mesh)
    pix = mesh.vertex_pixel.astype(float)
    rng = np.random.default_rng(1)
    ST = pix @ A.T + C + rng.normal(scale=1e-4, size=(mesh.n_vertices, 2))
    M, c = np.array([[0.8, -0.6], [0.6, 0.8]]) * 1.7, np.array([3.0, -1.0])
    np.testing.assert_allclose(fill_outside(pix, mesh.F, ST @ M + c, inside),
                               fill_outside(pix, mesh.F, ST, inside) @ M + c, rtol=0, atol=1e-10)


def test_a_map_with_every_vertex_inside_is_returned_as_it_is():
    mask = np.ones((9, 13), bool)
    mesh = triangulate_grid(np.dstack([*np.mgrid[0:9, 0:13][::-1] * 0.01, np.ones((9, 13))]), mask)
    ST = mesh.V[:, :2].copy()
    assert fill_outside(mesh.vertex_pixel, mesh.F, ST, np.ones(mesh.n_vertices, bool)) is ST


def test_mismatched_shapes_are_refused():
    mesh = ragged_mesh()
    ST = np.zeros((mesh.n_vertices, 2))
    with pytest.raises(ValueError, match=r"pixels, ST, inside: expected shapes \(n, 2\), \(n, 2\), \(n,\) and F"):
        fill_outside(mesh.vertex_pixel, mesh.F, ST, np.ones(mesh.n_vertices - 1, bool))
