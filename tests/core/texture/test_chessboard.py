"""Tests of the chessboard, user-image textures and overlays (the paper's Section V)."""

import numpy as np
import pytest

from flatscan.core.texture import chessboard, chessboard_image, overlay, pixel_centers, texture_from_image

WHITE, BLACK = [1.0, 1.0, 1.0], [0.0, 0.0, 0.0]


def test_squares_alternate_with_the_right_period():
    square = 0.01
    s = (np.arange(40) + 0.5) * square / 4  # four samples per square
    st = np.stack([s, np.full_like(s, 0.005)], axis=1)
    col = chessboard(st, square=square)
    parity = (np.arange(40) // 4) % 2
    assert np.array_equal(col[parity == 0], np.tile(WHITE, ((parity == 0).sum(), 1)))
    assert np.array_equal(col[parity == 1], np.tile(BLACK, ((parity == 1).sum(), 1)))
    # Along t too, and diagonal neighbours share a colour.
    assert np.array_equal(chessboard(np.array([[0.005, 0.015]])), [BLACK])
    assert np.array_equal(chessboard(np.array([[0.015, 0.015], [-0.005, -0.005]])), [WHITE, WHITE])
    # The period is two squares in both directions.
    rng = np.random.default_rng(1)
    p = rng.uniform(-0.1, 0.1, size=(200, 2))
    assert np.array_equal(chessboard(p), chessboard(p + [0.02, 0.0]))
    assert np.array_equal(chessboard(p), chessboard(p + [0.0, -0.02]))
    assert np.array_equal(chessboard(p), 1.0 - chessboard(p + [0.01, 0.0]))


def test_origin_square_size_colors_and_nan():
    st = np.array([[0.31, 0.21], [0.29, 0.21], [np.nan, 0.0]])
    col = chessboard(st, square=0.1, origin=(0.3, 0.2), colors=((1, 0, 0), (0, 0, 1)))
    assert np.array_equal(col[:2], [[1, 0, 0], [0, 0, 1]])
    assert np.isnan(col[2]).all()
    assert chessboard(np.zeros((2, 3, 2))).shape == (2, 3, 3)


def test_chessboard_image_uses_the_raster_convention():
    bounds, size = (0.0, 0.0, 0.04, 0.02), (20, 40)  # 1 mm pixels, 10 mm squares
    img = chessboard_image(bounds, size, 0.01)
    assert img.shape == (20, 40, 3)
    assert np.array_equal(img, chessboard(pixel_centers(bounds, size), square=0.01))
    # Rows follow t: rows 0-9 (t < 10 mm) start white, rows 10-19 start black.
    assert np.array_equal(img[0, 0], WHITE) and np.array_equal(img[15, 0], BLACK)
    assert np.array_equal(img[0, 15], BLACK)


def test_texture_from_image_round_trips_and_is_bilinear():
    bounds = (-0.02, 0.01, 0.02, 0.03)
    img = chessboard_image(bounds, (20, 40), 0.005)
    got = texture_from_image(pixel_centers(bounds, (20, 40)), img, bounds=bounds)
    assert np.allclose(got, img, rtol=0, atol=1e-9)
    r, c = np.mgrid[0:20, 0:40]
    ramp = (c * 6).astype(np.uint8)  # uint8 is scaled to [0, 1]
    s = -0.02 + (7.25 + 0.5) * 0.001
    v = texture_from_image(np.array([[s, 0.02]]), ramp, bounds=bounds)
    assert v[0] == pytest.approx(7.25 * 6 / 255)
    assert np.isnan(texture_from_image(np.array([[0.05, 0.02]]), ramp, bounds=bounds)).all()


def test_overlay_blends_inside_the_mask_only():
    tex = np.full((3, 4, 3), 0.2, np.float32)
    colors = np.ones((3, 4, 3))
    colors[0, 0] = np.nan
    mask = np.zeros((3, 4), bool)
    mask[:2] = True
    out = overlay(tex, colors, mask, alpha=0.25)
    assert out.dtype == np.float32
    assert np.allclose(out[1], 0.4) and np.allclose(out[2], 0.2)
    assert np.allclose(out[0, 0], 0.2) and np.allclose(out[0, 1], 0.4)


def test_chessboard_validation():
    with pytest.raises(ValueError, match=r"^st: expected shape \(\.\.\., 2\), got \(3,\)$"):
        chessboard(np.zeros(3))
    with pytest.raises(ValueError, match=r"^square: expected a positive number of metres, got 0$"):
        chessboard(np.zeros((1, 2)), square=0)
    with pytest.raises(ValueError, match=r"^origin: expected finite \(s, t\), got \(0, nan\)$"):
        chessboard(np.zeros((1, 2)), origin=(0, np.nan))
    with pytest.raises(ValueError, match=r"^colors: expected two \(r, g, b\) colours, got \(1, 0\)$"):
        chessboard(np.zeros((1, 2)), colors=(1, 0))
    with pytest.raises(ValueError, match=r"^image: expected shape \(h, w\) or \(h, w, C\), got \(4,\)$"):
        texture_from_image(np.zeros((1, 2)), np.zeros(4), bounds=(0, 0, 1, 1))
    with pytest.raises(ValueError, match=r"^bounds: expected finite"):
        texture_from_image(np.zeros((1, 2)), np.zeros((4, 4)), bounds=(0, 0, 0, 1))
    tex = np.zeros((2, 2, 3))
    with pytest.raises(ValueError, match=r"^texture: expected shape \(H, W, 3\), got \(2, 2\)$"):
        overlay(tex[..., 0], tex, np.ones((2, 2), bool))
    with pytest.raises(ValueError, match=r"^colors: expected shape \(2, 2, 3\), got \(2, 3\)$"):
        overlay(tex, tex[0], np.ones((2, 2), bool))
    with pytest.raises(ValueError, match=r"^mask: expected shape \(2, 2\), got \(2,\)$"):
        overlay(tex, tex, np.ones(2, bool))
    with pytest.raises(ValueError, match=r"^alpha: expected a number in \[0, 1\], got -0.1$"):
        overlay(tex, tex, np.ones((2, 2), bool), alpha=-0.1)


def test_chessboard_is_the_numpy_formula_bit_for_bit():
    # the compiled kernel against the numpy version it replaced: negative, huge, non-finite points
    rng = np.random.default_rng(2)
    st = rng.normal(scale=0.3, size=(50, 40, 2))
    st[0, :5] = [[np.nan, 0.0], [0.0, np.inf], [-np.inf, 1.0], [0.01, 0.02], [-0.01, -0.02]]
    st[1, :3] = [[1e6, -1e6], [0.02 - 1e-17, 0.0], [-0.0, 0.0]]
    colors, origin, square = ((0.2, 0.4, 0.6), (0.9, 0.1, 0.3)), (0.003, -0.07), 0.013
    c = np.asarray(colors)
    good = np.isfinite(st).all(axis=-1)
    idx = np.floor((np.where(good[..., None], st, 0.0) - np.asarray(origin)) / square).astype(np.int64)
    want = c[(idx[..., 0] + idx[..., 1]) % 2]
    want[~good] = np.nan
    got = chessboard(st, square=square, origin=origin, colors=colors)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(chessboard(st[..., ::-1], square=square), chessboard(st[..., ::-1].copy(), square=square))
    assert chessboard(np.array([0.005, 0.015])).shape == (3,)


@pytest.mark.parametrize("alpha", [0.0, 0.6, 1.0, 1 / 3])
def test_overlay_is_the_numpy_blend_bit_for_bit(alpha):
    rng = np.random.default_rng(3)
    tex = rng.random((20, 30, 3)).astype(np.float32)
    colors = rng.random((20, 30, 3))
    colors[0, :4, 1] = [np.nan, np.inf, -np.inf, 0.5]
    mask = rng.random((20, 30)) < 0.7
    want = tex.astype(np.float32, copy=True)
    m = mask & np.isfinite(colors).all(axis=-1)
    want[m] = ((1.0 - alpha) * want[m] + alpha * colors[m]).astype(np.float32)
    got = overlay(tex, colors, mask.astype(np.uint8), alpha=alpha)
    assert got.dtype == np.float32
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(overlay(tex.astype(np.float64), colors, mask, alpha=alpha),
                                  overlay(tex, colors, mask, alpha=alpha))
