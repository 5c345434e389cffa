"""flatscan.synthetic's analytic surfaces: their exact geodesics and flat coordinates are what they claim."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan import synthetic


def test_grid_plane_and_cylinder_flat_coordinates_are_isometric():
    for s in (synthetic.grid_plane(9, 11, pitch=0.02, rotation=np.linalg.qr(np.arange(9.0).reshape(3, 3) + np.eye(3))[0]),
              synthetic.grid_cylinder(9, 11, radius=0.3, ds=0.02, dt=0.01, s0=-0.1)):
        # every edge of the mesh: its 3D length equals its flat length to second order in the pitch
        E = np.concatenate([s.F[:, [0, 1]], s.F[:, [1, 2]], s.F[:, [2, 0]]])
        l3 = np.linalg.norm(s.V[E[:, 0]] - s.V[E[:, 1]], axis=1)
        l2 = np.linalg.norm(s.flat[E[:, 0]] - s.flat[E[:, 1]], axis=1)
        np.testing.assert_allclose(l3, l2, rtol=2e-3)
        # chord <= geodesic, and the geodesic along a straight grid line is its flat length
        D = s.D(np.arange(len(s.V)))
        chord = np.linalg.norm(s.V[:, None] - s.V[None], axis=-1)
        assert (chord <= D + 1e-12).all() and np.allclose(np.diag(D), 0)


def test_cylinder_rejects_an_arc_of_pi_or_more():
    with pytest.raises(ValueError, match=r"^ds: the arc spans 3.2 rad; it must be below pi$"):
        synthetic.grid_cylinder(3, 33, radius=0.1, ds=0.01, dt=0.01)


@pytest.mark.parametrize("make", [
    lambda: synthetic.grid_sphere_cap(21, 21, radius=0.3, pitch=0.01, extent=0.8),
    lambda: synthetic.grid_sphere_cap(15, 15, radius=0.15, sampling="disc", half_angle=np.pi / 3),
    lambda: synthetic.mesh_sphere_cap(0.1, 50.0, 0.01),
])
def test_sphere_caps_lie_on_the_sphere_and_measure_great_circles(make):
    s = make()
    R = np.linalg.norm(s.V, axis=1)
    np.testing.assert_allclose(R, R[0], rtol=1e-12)
    D = s.D([0])
    chord = np.linalg.norm(s.V - s.V[0], axis=1)
    np.testing.assert_allclose(D[0], 2 * R[0] * np.arcsin(chord / (2 * R[0])), atol=1e-12)


def test_irregular_meshes_are_counter_clockwise_in_their_parameters():
    for s in (synthetic.mesh_plane(), synthetic.mesh_cylinder(), synthetic.mesh_sphere_cap()):
        a, b, c = (s.params[s.F[:, k]] for k in range(3))
        cross = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
        assert (cross > 0).all() and len(np.unique(s.F)) == len(s.V)
