"""Shading of colourless scans."""

from __future__ import annotations

import re

import numpy as np
import pytest

from flatscan.core.texture import shade_grid


def test_plane_facing_the_scanner_is_uniform_and_tilt_changes_brightness():
    r, c = np.mgrid[0:10, 0:12].astype(float)
    flat = np.stack([c * 0.01, r * 0.01, 1 + 0 * r], -1)
    L = np.array([-0.3, -0.4, -1.0]) / np.linalg.norm([-0.3, -0.4, -1.0])
    s = shade_grid(flat, np.ones((10, 12), bool))
    np.testing.assert_allclose(s, 0.15 + 0.85 * L[2] * -1, rtol=1e-6)
    # tilted so the normal turns towards the light's direction (brighter) or away from it (darker)
    lit = np.stack([c * 0.01, r * 0.01, 1 - 0.003 * c - 0.004 * r], -1)
    away = np.stack([c * 0.01, r * 0.01, 1 + 0.003 * c + 0.004 * r], -1)
    ones = np.ones((10, 12), bool)
    assert shade_grid(lit, ones)[5, 5, 0] > s[5, 5, 0] > shade_grid(away, ones)[5, 5, 0]


def test_invalid_pixels_are_mid_grey_and_validation():
    P = np.zeros((4, 4, 3))
    P[..., 0], P[..., 1] = np.mgrid[0:4, 0:4][1], np.mgrid[0:4, 0:4][0]
    P[..., 2] = 1
    m = np.ones((4, 4), bool)
    m[0, 0] = False
    out = shade_grid(P, m)
    assert out.shape == (4, 4, 3) and out.dtype == np.float32 and out[0, 0, 0] == 0.5
    with pytest.raises(ValueError, match=re.escape("points: expected shape (H, W, 3), got (4, 4)")):
        shade_grid(np.zeros((4, 4)), m)
    with pytest.raises(ValueError, match=re.escape("ambient: expected a number in [0, 1), got 1.5")):
        shade_grid(P, m, ambient=1.5)
