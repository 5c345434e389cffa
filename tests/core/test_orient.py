"""orient_general: a deterministic, never mirrored orientation without a grid (rule by rule)."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan import synthetic
from flatscan.core.orient import orient_general


def _area_centre(V, F, P):
    A = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    w = np.zeros(len(V))
    for k in range(3):
        np.add.at(w, F[:, k], A / 3)
    return w @ P / w.sum()


def test_orientation_follows_x_whatever_the_input_rotation():
    surf = synthetic.mesh_plane()
    V, F, P = surf.V, surf.F, surf.params
    ST = P @ np.array([[0.6, 0.8], [-0.8, 0.6]]) + [3.0, -2.0]  # rotated and moved
    c, T = orient_general(ST, V, F)
    out = (ST - c) @ T
    np.testing.assert_allclose(T @ T.T, np.eye(2), atol=1e-12)
    expected = P - _area_centre(V, F, P)  # s along x, centred on the area centroid
    np.testing.assert_allclose(out, expected, atol=1e-12)
    # A mirrored input comes back unmirrored.
    c2, T2 = orient_general(ST * [1, -1], V, F)
    np.testing.assert_allclose((ST * [1, -1] - c2) @ T2, expected, atol=1e-12)
    # A patch in the y-z plane (x constant) falls back to y.
    Vyz = np.stack([np.zeros(len(P)), P[:, 0], P[:, 1]], axis=1)
    c3, T3 = orient_general(ST, Vyz, F)
    np.testing.assert_allclose((ST - c3) @ T3, expected, atol=1e-12)
    # align_to: rotated towards reference positions (e.g. texture pixels), never mirrored.
    ref = P @ np.array([[0.0, 1.0], [-1.0, 0.0]])
    c4, T4 = orient_general(ST, V, F, align_to=ref)
    np.testing.assert_allclose((ST - c4) @ T4, ref - _area_centre(V, F, ref), atol=1e-12)
    c5, T5 = orient_general(ST, V, F, align_to=ref * [1, -1])  # a mirrored reference cannot mirror it
    assert np.linalg.det(T5) == pytest.approx(np.linalg.det(T))
    with pytest.raises(ValueError, match=r"align_to: expected shape \(\d+, 2\), got \(3, 2\)"):
        orient_general(ST, V, F, align_to=ref[:3])
