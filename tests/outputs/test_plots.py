"""Tests of flatscan.outputs.plots: valid PNG files of the expected size."""

import subprocess
import sys

import cv2
import numpy as np
import pytest

from flatscan.outputs.plots import plot_distortion_map, plot_geodesic_vs_flat

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def read_png(path):
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert img is not None
    return img


def test_geodesic_vs_flat_writes_a_png(tmp_path):
    rng = np.random.default_rng(0)
    delta = rng.uniform(0, 0.1, 5000)
    d = delta * rng.normal(1.0, 0.02, 5000)
    out = plot_geodesic_vs_flat(delta, d, tmp_path / "fig5.png", max_points=1000)
    assert out == tmp_path / "fig5.png"
    img = read_png(out)
    assert img.shape[:2] == (600, 600)  # 6 x 6 inches at 100 dpi
    assert img.std() > 10  # not blank


def test_distortion_map_writes_a_png_with_transparent_nan(tmp_path):
    H, W = 60, 80
    values = np.full((H, W), np.nan)
    values[:, W // 2 :] = np.linspace(0, 1, W // 2)[None, :]
    out = plot_distortion_map(values, tmp_path / "d.png", label="|log area ratio|")
    img = read_png(out)
    h, w = img.shape[:2]
    assert w == 700 and 400 <= h <= 700
    assert img.std() > 10
    # Grey background under NaN: the NaN half shows the grey, not the page white.
    bg = np.full((H, W), 0.5)
    grey = read_png(plot_distortion_map(values, tmp_path / "g.png", label="x", background=bg, cmap="viridis"))
    white = read_png(plot_distortion_map(values, tmp_path / "w.png", label="x", cmap="viridis"))
    changed = np.any(grey[..., :3] != white[..., :3], axis=-1)
    assert changed.sum() > 500
    # ... and only where the values are NaN: the changed pixels sit in the left part.
    cols = np.nonzero(changed)[1]
    assert np.percentile(cols, 99) < 0.6 * w


def test_plots_do_not_use_pyplot(tmp_path):
    code = (
        "import sys, numpy as np\n"
        "from flatscan.outputs import plots\n"
        f"plots.plot_distortion_map(np.ones((4, 4)), {str(tmp_path / 'a.png')!r}, label='x')\n"
        f"plots.plot_geodesic_vs_flat(np.ones(3), np.ones(3), {str(tmp_path / 'b.png')!r})\n"
        "print('matplotlib.pyplot' in sys.modules)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "False"


def test_plot_validation(tmp_path):
    p = tmp_path / "x.png"
    with pytest.raises(ValueError, match=r"^delta: expected shape \(p,\) with p >= 1, got \(0,\)$"):
        plot_geodesic_vs_flat(np.zeros(0), np.zeros(0), p)
    with pytest.raises(ValueError, match=r"^d: expected shape \(3,\), got \(2,\)$"):
        plot_geodesic_vs_flat(np.ones(3), np.ones(2), p)
    with pytest.raises(ValueError, match=r"^max_points: expected an integer >= 1, got 0$"):
        plot_geodesic_vs_flat(np.ones(3), np.ones(3), p, max_points=0)
    with pytest.raises(ValueError, match=r"^delta, d: no pair with finite distances$"):
        plot_geodesic_vs_flat(np.full(3, np.nan), np.ones(3), p)
    with pytest.raises(ValueError, match=r"^values: expected shape \(H, W\), got \(3,\)$"):
        plot_distortion_map(np.ones(3), p, label="x")
    with pytest.raises(ValueError, match=r"^label: expected a string, got int$"):
        plot_distortion_map(np.ones((3, 3)), p, label=3)
    with pytest.raises(ValueError, match=r"^background: expected shape \(3, 3\) or \(3, 3, 3\), got \(2, 2\)$"):
        plot_distortion_map(np.ones((3, 3)), p, label="x", background=np.ones((2, 2)))
    with pytest.raises(ValueError, match=r"^cmap: unknown colormap 'nope'$"):
        plot_distortion_map(np.ones((3, 3)), p, label="x", cmap="nope")
    assert not p.exists()


def test_robust_range_ignores_a_few_percent_of_outliers():
    from flatscan.outputs.plots import robust_range

    rng = np.random.default_rng(0)
    v = rng.uniform(0.0, 0.1, 10_000)
    v[:500] = 6.0  # 5 % outliers: the 99th percentile alone would be 6
    v[:3] = np.inf
    lo, hi = robust_range(np.r_[v, np.nan])
    assert lo == pytest.approx(0.0, abs=1e-3) and 0.09 < hi < 0.3
    clean = rng.uniform(0.0, 0.1, 10_000)
    assert robust_range(clean)[1] == pytest.approx(np.percentile(clean, 99))
    assert robust_range(np.full(5, 2.0))[1] > 2.0 and robust_range(np.full(3, np.nan)) == (0.0, 1.0)


def test_distortion_map_marks_clipped_values(tmp_path):
    from flatscan.outputs.plots import CLIP_COLOR

    H, W = 60, 80
    values = np.tile(np.linspace(0, 0.1, W), (H, 1))
    values[:20, :20] = 6.0  # outliers in the top-left corner
    values[20:30, :20] = np.inf  # collapsed: marked too, not transparent
    img = read_png(plot_distortion_map(values, tmp_path / "d.png", label="|log area ratio|"))
    cyan = np.array(CLIP_COLOR[::-1]) * 255  # BGR
    is_cyan = np.all(np.abs(img[..., :3].astype(float) - cyan) < 8, axis=-1)
    rows, cols = np.nonzero(is_cyan)
    h, w = img.shape[:2]
    # the map fills roughly the figure's left 85 %: the outlier block sits in its top-left quarter
    inside = (cols < 0.45 * w) & (rows < 0.6 * h)
    assert inside.sum() > 0.3 * (20 * 30) * (700 / 80 * 0.8) ** 2 / 4
    # and the unclipped part is drawn by the colormap over its whole range (not washed out to black)
    assert img[..., :3].std() > 30


def test_a_megapixel_map_is_drawn_at_the_figure_size_with_its_clipped_block(tmp_path):
    from flatscan.outputs.plots import CLIP_COLOR

    H, W = 1024, 1280
    values = np.tile(np.linspace(0, 0.1, W), (H, 1))
    values[:256, :320] = np.inf  # a collapsed quarter of the top-left corner: cyan, not transparent
    img = read_png(plot_distortion_map(values, tmp_path / "d.png", label="x", vmax=0.2))
    h, w = img.shape[:2]
    assert w == 700 and h == round(100 * (6.8 * H / W + 1.9))
    cyan = np.all(np.abs(img[..., :3].astype(float) - np.array(CLIP_COLOR[::-1]) * 255) < 8, axis=-1)
    rows, cols = np.nonzero(cyan[: h - 190])  # above the colour bar (its arrow is cyan too)
    # the block covers a quarter of the map's width and height, 680 x 544 pixels of the figure
    assert 0.8 * 170 * 136 < cyan[: h - 190].sum() < 1.2 * 170 * 136
    assert cols.max() < 10 + 175 and rows.min() >= 45
