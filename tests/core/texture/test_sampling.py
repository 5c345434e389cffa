"""Tests of bilinear sampling and the flat texture image."""

import numpy as np
import pytest

from flatscan.core.mesh import triangulate_grid
from flatscan.core.texture import flat_bounds, flat_texture, rasterize, raster_size, sample_image


def linear_image(H=7, W=9):
    r, c = np.mgrid[0:H, 0:W].astype(float)
    return np.stack([2.0 * r + 3.0 * c + 1.0, -0.5 * r + 0.25 * c], axis=-1)


def test_bilinear_sampling_is_exact_on_a_linear_image():
    img = linear_image()
    rng = np.random.default_rng(3)
    rc = rng.uniform([0, 0], [6, 8], size=(50, 4, 2))
    got = sample_image(img, rc)
    assert got.shape == (50, 4, 2)
    want = np.stack([2 * rc[..., 0] + 3 * rc[..., 1] + 1, -0.5 * rc[..., 0] + 0.25 * rc[..., 1]], axis=-1)
    assert np.max(np.abs(got - want)) < 1e-12
    # Integer positions return the pixels themselves; a 2D image gives 2D output.
    assert sample_image(img[..., 0], np.array([[6.0, 8.0], [0.0, 0.0]])).tolist() == [37.0, 1.0]


def test_bilinear_sampling_of_a_product_is_bilinear():
    r, c = np.mgrid[0:4, 0:4].astype(float)
    img = (r * c)[..., None]
    # Bilinear in each cell: exact for r*c at any point.
    assert sample_image(img, np.array([1.25, 2.5]))[0] == pytest.approx(3.125, abs=1e-12)


def test_nan_and_outside_positions_give_nan_and_the_half_pixel_border_clamps():
    img = linear_image()
    rc = np.array([[np.nan, 1.0], [1.0, np.nan], [-0.6, 2.0], [2.0, 8.6], [-0.5, 0.0], [6.4, 8.5]])
    got = sample_image(img, rc)
    assert np.isnan(got[:4]).all()
    assert np.allclose(got[4], img[0, 0]) and np.allclose(got[5], img[6, 8])


def test_mask_excludes_invalid_pixels_and_renormalises():
    img = np.ones((3, 3, 1))
    img[1, 1] = 1e6
    mask = np.ones((3, 3), bool)
    mask[1, 1] = False
    assert sample_image(img, np.array([0.5, 0.5]), mask=mask)[0] == pytest.approx(1.0)
    assert sample_image(img, np.array([0.5, 0.5]))[0] > 1e5
    # Nothing valid around the position (only weight on the masked pixel): NaN.
    assert np.isnan(sample_image(img, np.array([1.0, 1.0]), mask=mask)[0])
    img[1, 1] = np.nan
    assert sample_image(img, np.array([0.9, 0.5]), mask=mask)[0] == pytest.approx(1.0)


def test_single_row_image():
    img = np.arange(5.0)[None, :, None]
    assert sample_image(img, np.array([0.2, 2.5]))[0] == pytest.approx(2.5)


def test_flat_texture_of_identity_flattening_is_the_texture():
    H, W = 6, 8
    r, c = np.mgrid[0:H, 0:W].astype(float)
    P = np.stack([c * 0.001, r * 0.001, np.ones_like(r)], axis=-1)
    m = triangulate_grid(P, np.ones((H, W), bool))
    rng = np.random.default_rng(0)
    tex = rng.uniform(size=(H, W, 3)).astype(np.float32)
    ST = m.vertex_pixel[:, ::-1] * 0.001
    b = flat_bounds(ST, 0.0005 + 0.002, pixel=0.001)  # two empty pixels around
    R = rasterize(ST, m.F, m.vertex_pixel.astype(float), bounds=b, size=raster_size(b, 0.001))
    out = flat_texture(R, tex)
    assert out.shape == (H + 4, W + 4, 4) and out.dtype == np.uint8
    assert (out[2:-2, 2:-2, 3] == 255).all()
    assert (out[[0, 1, -2, -1], :, 3] == 0).all() and (out[:, [0, 1, -2, -1], 3] == 0).all()
    assert np.array_equal(out[2:-2, 2:-2, :3], np.round(tex * 255).astype(np.uint8))


def test_flat_texture_tints_foldovers():
    ST = np.array([[0, 0], [1, 0], [0, 1], [0.3, 0.3]], float)
    F = np.array([[0, 1, 2], [1, 3, 2]])  # the second one is flipped
    rowcol = np.zeros((4, 2))  # every vertex samples pixel (0, 0)
    R = rasterize(ST, F, rowcol, bounds=(0, 0, 1, 1), size=(40, 40))
    tex = np.zeros((2, 2, 3), np.float32)
    tex[0, 0] = [0.0, 1.0, 0.0]  # green
    out = flat_texture(R, tex)
    assert R.foldover.any()
    assert (out[R.foldover, :3] == [128, 128, 128]).all()  # half green, half magenta
    good = R.coverage & ~R.foldover
    assert (out[good, :3] == [0, 255, 0]).all()
    solid = flat_texture(R, tex, foldover_mix=1.0, foldover_color=(1.0, 0.0, 0.0))
    assert (solid[R.foldover, :3] == [255, 0, 0]).all()



@pytest.mark.parametrize("mix", [0.0, 0.5, 0.3, 1.0])
def test_flat_texture_is_the_numpy_version_bit_for_bit(mix):
    from flatscan.core.texture.raster import Raster

    rng = np.random.default_rng(8)
    h, w, H, W = 30, 40, 12, 15
    tex = rng.uniform(-0.2, 1.2, (H, W, 3)).astype(np.float32)  # clipped beyond [0, 1]
    tex[0, :4] = [0.5, 0.5, 0.5]  # x * 255 = 127.5: half to even
    tex[1, 2] = np.nan
    rc = np.stack([rng.uniform(-1, H, (h, w)), rng.uniform(-1, W, (h, w))], -1)
    rc[0, :4] = [[0, 0], [0, 1], [0, 2], [0, 3]]
    cov = rng.random((h, w)) < 0.8
    R = Raster(values=rc, coverage=cov, triangle=np.where(cov, 0, -1), foldover=cov & (rng.random((h, w)) < 0.3),
               n_foldovers=1, bounds=(0.0, 0.0, 1.0, 1.0))
    mask = rng.random((H, W)) < 0.9
    fc = (0.9, 0.1, 0.6)
    rgb = sample_image(tex, rc, mask=mask)
    fo = R.foldover
    rgb[fo] = (1.0 - mix) * rgb[fo] + mix * np.asarray(fc)
    good = R.coverage & np.isfinite(rgb).all(axis=-1)
    want = np.zeros((h, w, 4), np.uint8)
    want[good, :3] = np.round(np.clip(rgb[good], 0.0, 1.0) * 255.0).astype(np.uint8)
    want[good, 3] = 255
    got = flat_texture(R, tex, mask=mask, foldover_color=fc, foldover_mix=mix)
    assert good.sum() > 100 and (~good & cov).any()
    np.testing.assert_array_equal(got, want)

def test_sampling_and_flat_texture_validation():
    img = linear_image()
    with pytest.raises(ValueError, match=r"^image: expected shape \(H, W\) or \(H, W, C\), got \(3,\)$"):
        sample_image(np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match=r"^image: expected a real-valued array, got dtype complex128$"):
        sample_image(np.zeros((2, 2), complex), np.zeros(2))
    with pytest.raises(ValueError, match=r"^rowcol: expected shape \(\.\.\., 2\), got \(4, 3\)$"):
        sample_image(img, np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"^mask: expected shape \(7, 9\), got \(9, 7\)$"):
        sample_image(img, np.zeros(2), mask=np.ones((9, 7), bool))
    ST = np.array([[0, 0], [1, 0], [0, 1]], float)
    R = rasterize(ST, np.array([[0, 1, 2]]), ST, bounds=(0, 0, 1, 1), size=(4, 4))
    tex = np.zeros((2, 2, 3), np.float32)
    with pytest.raises(ValueError, match=r"^raster: expected a Raster, got dict$"):
        flat_texture({}, tex)
    with pytest.raises(ValueError, match=r"^texture: expected shape \(H, W, 3\), got \(2, 2\)$"):
        flat_texture(R, tex[..., 0])
    with pytest.raises(ValueError, match=r"^texture: expected float RGB in \[0, 1\], got dtype uint8$"):
        flat_texture(R, tex.astype(np.uint8))
    with pytest.raises(ValueError, match=r"^foldover_color: expected \(r, g, b\), got \(1, 0\)$"):
        flat_texture(R, tex, foldover_color=(1, 0))
    with pytest.raises(ValueError, match=r"^foldover_mix: expected a number in \[0, 1\], got 2$"):
        flat_texture(R, tex, foldover_mix=2)
    R1 = rasterize(ST, np.array([[0, 1, 2]]), ST[:, :1], bounds=(0, 0, 1, 1), size=(4, 4))
    with pytest.raises(ValueError, match=r"^raster: expected values with \(row, col\) in the first 2 channels, got 1 channel\(s\)$"):
        flat_texture(R1, tex)
