"""Tests of flatscan.core.texture.raster: scan conversion and the image convention."""

import numpy as np
import pytest

from flatscan.core.mesh import triangulate_grid
from flatscan.core.texture import (
    Raster,
    auto_resolution,
    flat_bounds,
    pixel_centers,
    raster_size,
    rasterize,
    signed_areas,
    st_to_pixel,
    texcoords,
)


def plane_mesh(H=12, W=17, pitch=0.002):
    """A flat grid at z = 1 m: vertex (row, col) at x = col * pitch, y = row * pitch."""
    r, c = np.mgrid[0:H, 0:W].astype(float)
    P = np.stack([c * pitch, r * pitch, np.ones_like(r)], axis=-1)
    return triangulate_grid(P, np.ones((H, W), bool))


UNIT_SQUARE_ST = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
UNIT_SQUARE_F = np.array([[0, 1, 2], [0, 2, 3]])


def test_affine_flattening_round_trips_row_col_exactly():
    m = plane_mesh()
    uv = m.vertex_pixel[:, ::-1].astype(float)  # (u, v) = (col, row)
    A = np.array([[1.3e-3, 0.4e-3], [-0.2e-3, 0.9e-3]])  # det > 0: not flipped
    off = np.array([0.05, -0.02])
    ST = uv @ A.T + off
    b = flat_bounds(ST, 0.001)
    R = rasterize(ST, m.F, m.vertex_pixel.astype(float), bounds=b, size=(61, 83))
    assert R.n_foldovers == 0 and not R.foldover.any()
    # Invert the affine map at every pixel centre: the analytic (row, col).
    st = pixel_centers(b, (61, 83))
    uv_true = (st - off) @ np.linalg.inv(A).T
    rc_true = uv_true[..., ::-1]
    got = R.values[R.coverage]
    assert got.shape[1] == 2
    assert np.max(np.abs(got - rc_true[R.coverage])) < 1e-9
    # Coverage is exactly the pixel centres inside the parallelogram.
    H, W = m.shape
    tol = 1e-9
    inside = (rc_true[..., 0] > tol) & (rc_true[..., 0] < H - 1 - tol) & (rc_true[..., 1] > tol) & (rc_true[..., 1] < W - 1 - tol)
    outside = (rc_true[..., 0] < -tol) | (rc_true[..., 0] > H - 1 + tol) | (rc_true[..., 1] < -tol) | (rc_true[..., 1] > W - 1 + tol)
    assert inside.sum() > 1000
    assert R.coverage[inside].all()
    assert not R.coverage[outside].any()
    assert np.isnan(R.values[~R.coverage]).all()
    assert (R.triangle[~R.coverage] == -1).all() and (R.triangle[R.coverage] >= 0).all()


def test_identity_flattening_reproduces_the_capture_picture():
    # (s, t) = pitch * (u, v): the flat image must equal the capture's grid,
    # pixel for pixel -- not mirrored, not flipped upside down.
    m = plane_mesh(H=9, W=14, pitch=0.001)
    ST = m.vertex_pixel[:, ::-1] * 0.001
    b = flat_bounds(ST, 0.0005, pixel=0.001)
    size = raster_size(b, 0.001)
    assert size == (9, 14)
    R = rasterize(ST, m.F, m.vertex_pixel.astype(float), bounds=b, size=size)
    assert R.coverage.all()
    r, c = np.mgrid[0:9, 0:14]
    assert np.allclose(R.values, np.stack([r, c], axis=-1), atol=1e-12)
    assert np.all(signed_areas(ST, m.F) > 0)


def test_image_convention_rows_follow_t_and_columns_follow_s():
    small = np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 0.1]])
    F = np.array([[0, 1, 2]])
    bounds, size = (0.0, 0.0, 1.0, 1.0), (20, 20)
    low_t = rasterize(small + [0.45, 0.05], F, np.zeros((3, 1)), bounds=bounds, size=size)
    high_t = rasterize(small + [0.45, 0.85], F, np.zeros((3, 1)), bounds=bounds, size=size)
    high_s = rasterize(small + [0.85, 0.45], F, np.zeros((3, 1)), bounds=bounds, size=size)
    rows = lambda R: np.nonzero(R.coverage)[0]
    cols = lambda R: np.nonzero(R.coverage)[1]
    # Row 0 is the smallest t: a larger t lands in a lower row of the picture.
    assert rows(low_t).max() < 4 and rows(high_t).min() > 15
    # Columns grow with s.
    assert cols(low_t).max() < 12 and cols(high_s).min() > 15
    assert np.allclose(st_to_pixel([0.025, 0.975], bounds, size), [19.0, 0.0])
    assert np.allclose(pixel_centers(bounds, size)[19, 0], [0.025, 0.975])


def test_unit_square_coverage():
    R = rasterize(UNIT_SQUARE_ST, UNIT_SQUARE_F, UNIT_SQUARE_ST, bounds=(0, 0, 1, 1), size=(10, 10))
    assert R.coverage.all()
    assert set(np.unique(R.triangle)) == {0, 1}
    # Below the diagonal s > t is triangle 0, above it triangle 1.
    st = pixel_centers((0, 0, 1, 1), (10, 10))
    assert (R.triangle[st[..., 0] > st[..., 1]] == 0).all()
    assert (R.triangle[st[..., 0] < st[..., 1]] == 1).all()
    R3 = rasterize(UNIT_SQUARE_ST, UNIT_SQUARE_F, UNIT_SQUARE_ST, bounds=(-1, -1, 2, 2), size=(30, 30))
    assert R3.coverage.sum() == 100
    assert R3.coverage[10:20, 10:20].all()


def test_folded_triangle_is_detected_counted_and_drawn_on_top():
    # Two triangles sharing the edge 1-2; vertex 3 is pulled across that edge,
    # so triangle (1, 3, 2) flips and lies entirely on top of (0, 1, 2).
    ST = np.array([[0, 0], [1, 0], [0, 1], [1, 1], [3, 0], [3, 1]], float)
    F = np.array([[0, 1, 2], [1, 3, 2], [4, 5, 3]])
    ST_fold = ST.copy()
    ST_fold[3] = [0.3, 0.3]
    area = signed_areas(ST_fold, F)
    assert area[1] < 0 and area[0] > 0
    for order in (np.arange(3), np.array([1, 0, 2]), np.array([2, 1, 0])):
        R = rasterize(ST_fold, F[order], np.arange(6.0)[:, None], bounds=(0, 0, 3, 1), size=(40, 120))
        flipped_index = int(np.nonzero(order == 1)[0][0])
        good_index = int(np.nonzero(order == 0)[0][0])
        assert R.n_foldovers == 1
        assert np.array_equal(R.foldover, R.triangle == flipped_index)
        st = pixel_centers(R.bounds, R.size)
        a, b, c = ST_fold[1], ST_fold[3], ST_fold[2]
        cross = lambda p, q: (q[0] - p[0]) * (st[..., 1] - p[1]) - (q[1] - p[1]) * (st[..., 0] - p[0])
        in_flipped = (cross(a, b) < -1e-3) & (cross(b, c) < -1e-3) & (cross(c, a) < -1e-3)
        assert in_flipped.sum() > 50
        # Every such pixel is also inside triangle (0, 1, 2), but shows the flipped one.
        assert (st[in_flipped].sum(axis=-1) < 1).all()
        assert R.foldover[in_flipped].all() and (R.triangle[in_flipped] == flipped_index).all()
        assert (R.triangle == good_index).sum() > 50
    unfolded = rasterize(ST, F, np.zeros((6, 1)), bounds=(0, 0, 3, 1), size=(40, 120))
    assert unfolded.n_foldovers == 0 and not unfolded.foldover.any()


def test_foldovers_are_counted_on_a_grid():
    m = plane_mesh(H=5, W=5, pitch=1.0)
    ST = m.V[:, :2].copy()
    centre = m.pixel_vertex[2, 2]
    ST[centre] = [2.0, 5.0]  # dragged far past its row neighbours
    area = signed_areas(ST, m.F)
    R = rasterize(ST, m.F, np.zeros((len(ST), 1)), bounds=(0, 0, 4, 6), size=(30, 20))
    assert R.n_foldovers == int((area < 0).sum()) >= 2
    assert R.foldover.any()


def test_zero_area_triangle_is_neither_drawn_nor_counted():
    ST = np.array([[0, 0], [1, 0], [2, 0], [0, 1]], float)
    F = np.array([[0, 1, 2], [0, 1, 3]])
    R = rasterize(ST, F, np.zeros((4, 1)), bounds=(0, 0, 2, 1), size=(8, 16))
    assert R.n_foldovers == 0
    assert not (R.triangle == 0).any() and (R.triangle == 1).any()


def test_raster_properties():
    R = rasterize(UNIT_SQUARE_ST, UNIT_SQUARE_F, UNIT_SQUARE_ST, bounds=(0, 0, 2, 1), size=(4, 10))
    assert isinstance(R, Raster)
    assert R.size == (4, 10)
    assert np.allclose(R.pixel_size, (0.2, 0.25))
    assert R.values.shape == (4, 10, 2) and R.values.dtype == np.float64
    assert R.triangle.dtype == np.int64 and R.coverage.dtype == bool


def test_auto_resolution_is_the_pixel_footprint_in_flat_units():
    m = plane_mesh(pitch=0.002)
    ST = m.V[:, :2].copy()
    assert auto_resolution(m.V, m.F, ST) == pytest.approx(0.002, rel=1e-12)
    assert auto_resolution(m.V, m.F, ST, scale=2.0) == pytest.approx(0.004, rel=1e-12)
    # A parameterisation ten times larger needs pixels ten times larger.
    assert auto_resolution(m.V, m.F, 10 * ST) == pytest.approx(0.02, rel=1e-12)


def test_flat_bounds_and_raster_size():
    ST = np.array([[0.0, 0.0], [0.0105, 0.02], [np.nan, 5.0]])
    assert flat_bounds(ST) == (0.0, 0.0, 0.0105, 0.02)
    assert flat_bounds(ST, 0.001) == pytest.approx((-0.001, -0.001, 0.0115, 0.021))
    b = flat_bounds(ST, 0.0, pixel=0.001)
    assert b[2] - b[0] == pytest.approx(0.011) and b[3] - b[1] == pytest.approx(0.020)
    assert (b[0] + b[2]) / 2 == pytest.approx(0.00525)
    assert raster_size(b, 0.001) == (20, 11)


def test_texcoords_put_v_zero_at_the_bottom_row():
    b = (0.0, 0.0, 2.0, 1.0)
    uv = texcoords(np.array([[0.0, 0.0], [2.0, 1.0], [0.5, 0.25]]), b)
    # t0 is the top row of the image, so it has v' = 1.
    assert np.allclose(uv, [[0.0, 1.0], [1.0, 0.0], [0.25, 0.75]])


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(ST=np.zeros((4, 3))), r"^ST: expected shape \(n, 2\), got \(4, 3\)$"),
        (dict(F=np.array([[0, 1]])), r"^F: expected an array of shape \(m, 3\), got shape \(1, 2\)$"),
        (dict(F=np.array([[0, 1, 2.0]])), r"^F: expected an integer array, got dtype float64$"),
        (dict(F=np.array([[0, 1, 4]])), r"^F: vertex indices must lie in \[0, 4\), got min 0 and max 4$"),
        (dict(attrs=np.zeros((3, 2))), r"^attrs: expected shape \(4, k\), got \(3, 2\)$"),
        (dict(bounds=(0, 0, 1)), r"^bounds: expected finite \(s0, t0, s1, t1\) with s1 > s0 and t1 > t0, got \(0, 0, 1\)$"),
        (dict(bounds=(0, 1, 1, 0)), r"^bounds: expected finite .* got \(0, 1, 1, 0\)$"),
        (dict(bounds="abcd"), r"^bounds: expected \(s0, t0, s1, t1\), got 'abcd'$"),
        (dict(size=(0, 5)), r"^size: expected \(height, width\) positive integers, got \(0, 5\)$"),
        (dict(size=(2.5, 5)), r"^size: expected \(height, width\) positive integers, got \(2.5, 5\)$"),
        (dict(size=3), r"^size: expected \(height, width\) positive integers, got 3$"),
    ],
)
def test_rasterize_validation(kwargs, message):
    args = dict(ST=UNIT_SQUARE_ST, F=UNIT_SQUARE_F, attrs=UNIT_SQUARE_ST, bounds=(0, 0, 1, 1), size=(4, 4))
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        rasterize(args["ST"], args["F"], args["attrs"], bounds=args["bounds"], size=args["size"])


def test_helper_validation():
    m = plane_mesh(H=3, W=3)
    with pytest.raises(ValueError, match=r"^V: expected shape \(n, 3\), got \(9, 2\)$"):
        auto_resolution(m.V[:, :2], m.F, m.V[:, :2])
    with pytest.raises(ValueError, match=r"^ST: expected 9 rows \(one per vertex\), got 8$"):
        auto_resolution(m.V, m.F, m.V[:8, :2])
    with pytest.raises(ValueError, match=r"^scale: expected a positive number, got 0$"):
        auto_resolution(m.V, m.F, m.V[:, :2], scale=0)
    with pytest.raises(ValueError, match=r"^ST: the flattening has zero total area$"):
        auto_resolution(m.V, m.F, np.zeros((9, 2)))
    with pytest.raises(ValueError, match=r"^F: no triangle with a positive, finite surface area$"):
        auto_resolution(np.zeros((9, 3)), m.F, m.V[:, :2])
    with pytest.raises(ValueError, match=r"^pad: expected a non-negative number, got -1$"):
        flat_bounds(UNIT_SQUARE_ST, -1)
    with pytest.raises(ValueError, match=r"^pixel: expected a positive number, got 0.0$"):
        flat_bounds(UNIT_SQUARE_ST, pixel=0.0)
    with pytest.raises(ValueError, match=r"^ST: no finite point$"):
        flat_bounds(np.full((2, 2), np.nan))
    with pytest.raises(ValueError, match=r"^pixel: expected a positive number, got -2$"):
        raster_size((0, 0, 1, 1), -2)
    with pytest.raises(ValueError, match=r"^st: expected shape \(\.\.\., 2\), got \(3,\)$"):
        st_to_pixel(np.zeros(3), (0, 0, 1, 1), (2, 2))


def test_collapsed_triangle_is_not_a_foldover():
    from flatscan.core.texture import flipped_triangles

    # rounding noise on a collapsed (zero-area) triangle is not a fold; a real flip is
    area = np.array([1e-6, 2e-6, -1e-21, 0.0, -1e-7])
    np.testing.assert_array_equal(flipped_triangles(area), [False, False, False, False, True])


def test_bands_of_rows_on_threads_draw_the_same_image(monkeypatch):
    # overlapping and flipped triangles: the later one wins a pixel, in bands as in one pass
    from flatscan.core.texture import raster as R

    rng = np.random.default_rng(9)
    ST = rng.random((300, 2))
    F = rng.integers(0, 300, (2000, 3))
    attrs = rng.normal(size=(300, 3))
    kw = dict(bounds=(0.0, 0.0, 1.0, 1.0), size=(37, 41))
    monkeypatch.setattr(R, "_THREAD_MIN", 10**9)
    one = R.rasterize(ST, F, attrs, **kw)
    monkeypatch.setattr(R, "_THREAD_MIN", 1)
    monkeypatch.setattr("flatscan.core._threads.compute_threads", lambda: 3)  # range_workers reads it
    three = R.rasterize(ST, F, attrs, **kw)
    assert one.foldover.any() and (one.triangle >= 0).mean() > 0.9
    for name in ("values", "coverage", "triangle", "foldover"):
        np.testing.assert_array_equal(getattr(three, name), getattr(one, name))
