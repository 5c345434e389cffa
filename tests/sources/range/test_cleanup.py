"""Clean-up filters on the depth grid, their sidecar keys and the capture hook."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.config.schema import Problems
from flatscan.sources.range import read_capture
from flatscan.sources.range.sidecar_keys import (
    Cleanup, FillHoles, MedianOutlier, Smooth, parse_cleanup, parse_depth_window,
)
from flatscan.sources.range.cleanup import (
    depth_window, enclosed_holes, harmonic_fill, median_outliers, remove_islands, smooth_depth,
)


def plane(H=40, W=50, slope=(0.002, -0.001)):
    r, c = np.mgrid[0:H, 0:W].astype(np.float64)
    return 1.0 + slope[0] * r + slope[1] * c


def test_fill_closes_a_small_hole_and_leaves_a_large_one():
    z = plane()
    mask = np.ones(z.shape, bool)
    mask[10:13, 10:13] = False  # 9 pixels
    mask[20:30, 30:40] = False  # 100 pixels
    mask[0:5, 0:3] = False  # touches the border: outside, never a hole
    fill, n, left = enclosed_holes(mask, max_area=30)
    assert (n, left) == (1, 1)
    np.testing.assert_array_equal(fill, ~mask & (np.indices(z.shape)[0] < 15) & (np.indices(z.shape)[1] >= 5))
    filled = harmonic_fill(np.where(mask, z, 0.0), fill)
    np.testing.assert_allclose(filled[10:13, 10:13], z[10:13, 10:13], rtol=0, atol=1e-12)  # a plane exactly
    assert (filled[20:30, 30:40] == 0).all() and (filled[0:5, 0:3] == 0).all()


def test_harmonic_fill_several_channels_and_border():
    z = plane()
    fill = np.zeros(z.shape, bool)
    fill[5:7, 20:24] = True
    v = np.stack([z, 2 * z, np.ones_like(z)], -1)
    out = harmonic_fill(np.where(fill[..., None], np.nan, v), fill)
    np.testing.assert_allclose(out, v, atol=1e-12)
    fill[0, 3] = True
    with pytest.raises(ValueError, match=r"^fill: pixels on the image border cannot be filled \(they are not enclosed\)$"):
        harmonic_fill(z, fill)


def test_median_outliers_remove_a_spike_only():
    z = plane()
    z[15, 17] += 0.05  # a flying pixel 5 cm in front of a plane
    mask = np.ones(z.shape, bool)
    out = median_outliers(z, mask, size=5, threshold=0.01)
    assert out.sum() == 1 and out[15, 17]
    # a real depth step (two planes 5 cm apart) is not an outlier
    step = plane() + 0.05 * (np.arange(50) >= 25)
    assert not median_outliers(step, mask, size=5, threshold=0.01).any()
    with pytest.raises(ValueError, match=r"^size: expected an odd integer >= 3, got 4$"):
        median_outliers(z, mask, size=4)


def test_remove_islands():
    mask = np.zeros((30, 30), bool)
    mask[2:20, 2:20] = True
    mask[25:27, 25:28] = True  # 6 pixels
    mask[22, 5] = True  # 1 pixel
    out, n = remove_islands(mask, min_size=10)
    assert n == 2 and out.sum() == 18 * 18 and out[2:20, 2:20].all()


def test_smoothing_keeps_planes_and_steps_and_removes_quantisation():
    z = plane()
    mask = np.ones(z.shape, bool)
    sm = smooth_depth(z, mask, sigma=1.0, depth_sigma=0.01)
    np.testing.assert_allclose(sm[4:-4, 4:-4], z[4:-4, 4:-4], atol=1e-12)
    # Kinect-like quantisation: 2 mm terraces (a few pixels wide) get much closer to the plane
    zt = plane(slope=(0.00037, 0.00023))
    q = np.round(zt / 0.002) * 0.002
    err_q = np.abs(q - zt)[6:-6, 6:-6].mean()
    err_s = np.abs(smooth_depth(q, mask, sigma=2.0, depth_sigma=0.01) - zt)[6:-6, 6:-6].mean()
    assert err_s < 0.3 * err_q
    # a 10 cm step stays sharp with the depth term, is blurred without it
    step = z + 0.1 * (np.arange(50) >= 25)
    kept = smooth_depth(step, mask, sigma=1.0, depth_sigma=0.01)
    blurred = smooth_depth(step, mask, sigma=1.0, depth_sigma=np.inf)
    jump = lambda a: (a[5:-5, 25] - a[5:-5, 24]).mean()  # noqa: E731
    assert jump(kept) == pytest.approx(0.1 - 0.001, abs=0.003)
    assert jump(blurred) < 0.07
    # invalid pixels never contribute and are returned unchanged
    m = mask.copy()
    m[:, 25:] = False
    out = smooth_depth(np.where(m, z, np.nan), m, sigma=1.0)
    assert np.isnan(out[:, 25:]).all() and np.isfinite(out[:, :25]).all()


def test_depth_window_uses_a_robust_nearest_surface():
    z = np.full((20, 20), 1.0)
    z[5:15, 5:15] = 0.8  # a face 20 cm in front of a torso
    z[0, 0] = 0.3  # one flying pixel far in front
    mask = np.ones(z.shape, bool)
    keep, near = depth_window(z, mask, width=0.1, near_percentile=5.0)
    assert near == 0.8 and keep.sum() == 100 and keep[5:15, 5:15].all()
    keep, near = depth_window(z, mask, width=0.1, near_percentile=0.0)  # the minimum: fooled
    assert near == 0.3 and keep.sum() == 1


def _p(fn, raw, name):
    problems = Problems("scan.yaml")
    return fn(raw, name, problems), [(p.path, p.message) for p in problems.items]


def test_cleanup_key_defaults_and_switches():
    cfg, probs = _p(parse_cleanup, {}, "cleanup")
    assert probs == [] and cfg == Cleanup()
    cfg, probs = _p(parse_cleanup, {"median_outlier": True, "fill_holes": True, "smooth": True,
                                    "min_island": True}, "cleanup")
    assert cfg == Cleanup(MedianOutlier(5, 0.01), 200, FillHoles(30), Smooth(1.0, 0.01))
    cfg, _ = _p(parse_cleanup, {"median_outlier": {"size": 7, "threshold": 0.02}, "fill_holes": False,
                                "smooth": {"sigma": 2, "depth_sigma": ".inf" and float("inf")},
                                "min_island": 50}, "cleanup")
    assert cfg == Cleanup(MedianOutlier(7, 0.02), 50, None, Smooth(2.0, float("inf")))


@pytest.mark.parametrize("raw, expected", [
    ({"median_outlier": {"size": 4}}, ("cleanup.median_outlier.size", "expected an odd window size, got 4")),
    ({"median_outlier": {"size": 21}}, ("cleanup.median_outlier.size", "expected an integer <= 15, got 21")),
    ({"median_outlier": {"threshold": -1}}, ("cleanup.median_outlier.threshold", "expected a positive number, got -1")),
    ({"median_outlier": 3}, ("cleanup.median_outlier", "expected a mapping, got 3")),
    ({"fill_holes": {"max_area": 0}}, ("cleanup.fill_holes.max_area", "expected an integer >= 1, got 0")),
    ({"fill_holes": {"area": 5}}, ("cleanup.fill_holes.area", "unknown key (did you mean `max_area`?)")),
    ({"smooth": {"sigma": 0}}, ("cleanup.smooth.sigma", "expected a positive number, got 0")),
    ({"smooth": {"sigma": 12}}, ("cleanup.smooth.sigma", "expected a number <= 10, got 12")),
    ({"smooth": {"depth_sigma": "x"}}, ("cleanup.smooth.depth_sigma", "expected a positive number, got 'x'")),
    ({"min_island": 2.5}, ("cleanup.min_island", "expected an integer, got 2.5")),
    ({"min_island": 0}, ("cleanup.min_island", "expected an integer >= 1, got 0")),
    ({"holes": True}, ("cleanup.holes", "unknown key (did you mean `fill_holes`?)")),
    ({"blur": True}, ("cleanup.blur", "unknown key (valid keys: fill_holes, median_outlier, min_island, smooth)")),
    ([1], ("cleanup", "expected a mapping, got a list")),
])
def test_cleanup_key_rejects(raw, expected):
    cfg, probs = _p(parse_cleanup, raw, "cleanup")
    assert cfg is None and probs == [expected]


@pytest.mark.parametrize("raw, expected", [
    ({}, ("depth_window.width", "required key is missing")),
    ({"width": 0}, ("depth_window.width", "expected a positive number, got 0")),
    ({"width": 0.2, "near_percentile": 60}, ("depth_window.near_percentile", "expected a number <= 50, got 60")),
    ({"width": 0.2, "far": 1}, ("depth_window.far", "unknown key (valid keys: near_percentile, width)")),
    (0.25, ("depth_window", "expected a mapping, got 0.25")),
])
def test_depth_window_key_rejects(raw, expected):
    cfg, probs = _p(parse_depth_window, raw, "depth_window")
    assert cfg is None and probs == [expected]


def test_depth_window_key_defaults():
    cfg, probs = _p(parse_depth_window, {"width": 0.25}, "depth_window")
    assert probs == [] and (cfg.width, cfg.near_percentile) == (0.25, 1.0)


def test_cleanup_hook_reports_counts_and_keeps_points_on_rays(make_scan):
    # A wall at 1.2 m in mm (PNG), a 2x2 dropout, a flying pixel, a stray island, quantisation.
    H, W = 40, 50
    r, c = np.mgrid[0:H, 0:W]
    d = (1200 + 0.6 * c).astype(np.uint16)  # 1 mm steps across the image
    d[0:8, 0:4] = 0  # touches the border: outside, stays
    d[20:22, 30:32] = 0  # a 4-pixel hole
    d[10, 10] = 1300  # a flying pixel 9 cm behind its neighbours, inside the window
    d[30, 5] = 1800  # background, beyond the depth window
    d[3, 45] = 0; d[4, 44] = 0; d[4, 46] = 0; d[5, 45] = 0  # noqa: E702  a moat around (4, 45):
    # a one-pixel island at the surface's own depth (not a median outlier)
    scan = make_scan(png_depth=d, sidecar=(
        "range: depth.png\ndepth_scale: 0.001\ncamera: {fx: 500, fy: 500, cx: 24.5, cy: 19.5}\n"
        "depth_window: {width: 0.3}\n"
        "cleanup: {median_outlier: {size: 5, threshold: 0.02}, min_island: 5, fill_holes: {max_area: 10},\n"
        "          smooth: {sigma: 1.0}}\n"))
    cap = read_capture(scan)
    rep = cap.meta["cleanup"]
    assert rep["depth_window"]["pixels_removed"] == 1 and rep["depth_window"]["near_m"] == 1.2
    assert rep["median_outlier"]["pixels_removed"] == 1
    assert rep["min_island"] == {"min_size": 5, "islands_removed": 1, "pixels_removed": 1}
    # holes: the 2x2 dropout, the flying pixel's, the background pixel's, the moat + island
    assert rep["fill_holes"] == {"max_area": 10, "holes_filled": 4, "pixels_filled": 4 + 1 + 1 + 5,
                                 "holes_left_open": 0}
    assert rep["smooth"]["mean_abs_change_m"] < 0.001
    assert cap.mask.sum() == H * W - 32 and not cap.mask[0:8, 0:4].any()
    assert sorted(map(tuple, cap.meta["filled_pixels"]))[:2] == [(3, 45), (4, 44)]
    # points stay on their camera rays: x = (col - cx) z / fx
    z = cap.points[..., 2]
    np.testing.assert_allclose(cap.points[..., 0][cap.mask], ((c - 24.5) * z / 500)[cap.mask], rtol=1e-12)
    np.testing.assert_allclose(z[20:22, 30:32], (1200 + 0.6 * c[20:22, 30:32]) / 1000, atol=1.5e-3)
    np.testing.assert_allclose(cap.footprint[cap.mask], z[cap.mask] / 500)
