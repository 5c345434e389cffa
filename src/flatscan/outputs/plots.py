"""Figures of a flattening's quality, written as PNG files.

Each function builds a :class:`matplotlib.figure.Figure` directly (Agg
canvas, no pyplot, no global state), writes one PNG and returns its path.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["CLIP_COLOR", "plot_distortion_map", "plot_geodesic_vs_flat", "robust_range"]

#: Colour of the values above the colour range (clipped) and of infinite values, RGB in [0, 1].
CLIP_COLOR = (0.0, 1.0, 1.0)

# Width of the robust range in scaled median absolute deviations above the median.
_MAD_WIDTH = 6.0


def robust_range(values: np.ndarray) -> tuple[float, float]:
    """A colour range that a few (or a few percent of) outliers do not wash out.

    ``vmin`` is the finite minimum; ``vmax`` the smaller of the 99th
    percentile and ``median + 6 * 1.4826 * MAD`` (the median absolute
    deviation, scaled to a normal sigma) of the finite values. A flat map
    with folds has outliers over several percent of the pixels (a folded or
    collapsed triangle covers a large flat area), which a percentile alone
    does not reject.

    Parameters
    ----------
    values : ndarray, float
        Any shape; NaN and inf are ignored.

    Returns
    -------
    vmin, vmax : float
        ``vmax > vmin`` (``(0, 1)`` without finite values).
    """
    finite = np.asarray(values, dtype=np.float64)
    finite = finite[np.isfinite(finite)]
    if not finite.size:
        return 0.0, 1.0
    vmin = float(finite.min())
    vmax = float(np.percentile(finite, 99))
    med = float(np.median(finite))
    mad = 1.4826 * float(np.median(np.abs(finite - med)))
    if mad > 0:
        vmax = min(vmax, med + _MAD_WIDTH * mad)
    if not vmax > vmin:
        vmax = vmin + (abs(vmin) * 1e-9 if vmin != 0 else 1.0)
    return vmin, vmax


def _save(fig: Figure, path, dpi: int) -> Path:
    path = Path(path)
    FigureCanvasAgg(fig)
    fig.savefig(path, format="png", dpi=dpi, pil_kwargs={"compress_level": 3})  # 6: ~1.6x the time, 5 % smaller
    return path


def plot_geodesic_vs_flat(
    delta: np.ndarray,
    d: np.ndarray,
    path,
    *,
    max_points: int = 20_000,
    seed: int = 0,
    title: str | None = None,
    dpi: int = 100,
) -> Path:
    """Geodesic against flat distance, with the diagonal (the paper's Fig. 5).

    A perfect (isometric) flattening puts every pair on the diagonal. The
    Stress-1 of the plotted pairs is shown in the legend.

    Parameters
    ----------
    delta : ndarray, shape (p,), float64
        Geodesic distance of each pair on the surface, metres.
    d : ndarray, shape (p,), float64
        Euclidean distance of the same pair in the ``(s, t)`` plane, metres.
    path : str or Path
        PNG file to write.
    max_points : int, keyword-only
        At most this many pairs are drawn (a fixed random subset).
    seed : int, keyword-only
        Seed of that subset.
    title : str, optional, keyword-only
    dpi : int, keyword-only
        The figure is 6 x 6 inches.

    Returns
    -------
    Path
    """
    delta = np.asarray(delta, dtype=np.float64)
    d = np.asarray(d, dtype=np.float64)
    if delta.ndim != 1 or len(delta) == 0:
        raise ValueError(f"delta: expected shape (p,) with p >= 1, got {delta.shape}")
    if d.shape != delta.shape:
        raise ValueError(f"d: expected shape {delta.shape}, got {d.shape}")
    if isinstance(max_points, bool) or not isinstance(max_points, (int, np.integer)) or max_points < 1:
        raise ValueError(f"max_points: expected an integer >= 1, got {max_points!r}")
    ok = np.isfinite(delta) & np.isfinite(d)
    if not ok.any():
        raise ValueError("delta, d: no pair with finite distances")
    x, y = delta[ok] * 1e3, d[ok] * 1e3
    den = np.sum(x**2)
    stress = np.sqrt(np.sum((y - x) ** 2) / den) if den > 0 else np.nan
    if len(x) > max_points:
        keep = np.random.default_rng(seed).choice(len(x), size=max_points, replace=False)
        x, y = x[keep], y[keep]
    top = max(float(x.max()), float(y.max()), 1e-9) * 1.05

    fig = Figure(figsize=(6, 6))
    ax = fig.add_axes((0.12, 0.09, 0.84, 0.84))  # fixed margins: tight_layout would draw the figure twice
    ax.scatter(x, y, s=2, alpha=0.3, color="tab:blue", linewidths=0, rasterized=True, label=f"{ok.sum()} pairs, Stress-1 = {stress:.4f}")
    ax.plot([0, top], [0, top], color="tab:red", lw=1, label="diagonal (isometry)")
    ax.set_xlim(0, top)
    ax.set_ylim(0, top)
    ax.set_aspect("equal")
    ax.set_xlabel("geodesic distance on the surface [mm]")
    ax.set_ylabel("Euclidean distance in the flat (s, t) plane [mm]")
    ax.set_title(title or "Geodesic vs flat distance")
    ax.legend(loc="upper left", markerscale=4)
    ax.grid(True, alpha=0.3)
    return _save(fig, path, dpi)


def plot_distortion_map(
    values: np.ndarray,
    path,
    *,
    label: str,
    background: np.ndarray | None = None,
    vmin: float | None = None,
    vmax: float | None = None,
    cmap: str = "magma",
    title: str | None = None,
    dpi: int = 100,
) -> Path:
    """A per-pixel distortion map in the scanner's view, with a colour bar.

    NaN pixels are transparent: the ``background`` (e.g. the capture's
    texture, shown in grey) or the white page shows through. Values above
    the colour range and infinite values (collapsed triangles) are *marked*
    in :data:`CLIP_COLOR` (cyan), shown as the colour bar's arrow, and the
    fraction of clipped pixels is given under the colour bar.

    Parameters
    ----------
    values : ndarray, shape (H, W), float64
        ``(row, col)`` frame, row 0 at the top (e.g. from
        :func:`flatscan.core.metrics.triangle_values_to_pixels`).
    path : str or Path
        PNG file to write.
    label : str, keyword-only
        Colour-bar label (the quantity and its unit).
    background : ndarray, shape (H, W) or (H, W, 3), float, optional, keyword-only
        Image in [0, 1] drawn (in grey) under the map.
    vmin, vmax : float, optional, keyword-only
        Colour range; by default :func:`robust_range` (so outliers do not
        wash the map out).
    cmap : str, keyword-only
        A matplotlib colormap name.
    title : str, optional, keyword-only
    dpi : int, keyword-only
        The figure is 7 inches wide.

    Returns
    -------
    Path
    """
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 2 or min(values.shape) < 1:
        raise ValueError(f"values: expected shape (H, W), got {values.shape}")
    if not isinstance(label, str):
        raise ValueError(f"label: expected a string, got {type(label).__name__}")
    if background is not None:
        background = np.asarray(background, dtype=np.float64)
        if background.shape[:2] != values.shape or background.ndim not in (2, 3):
            raise ValueError(f"background: expected shape {values.shape} or {values.shape + (3,)}, got {background.shape}")
    try:
        cm = colormaps[cmap].with_extremes(bad=(0.0, 0.0, 0.0, 0.0), over=CLIP_COLOR)
    except KeyError:
        raise ValueError(f"cmap: unknown colormap {cmap!r}") from None
    lo, hi = robust_range(values)
    vmin = lo if vmin is None else float(vmin)
    vmax = hi if vmax is None else float(vmax)
    if not vmax > vmin:
        vmax = vmin + 1e-12 if vmin != 0 else 1.0
    shown = ~np.isnan(values)
    over = shown & (values > vmax)  # +inf included
    pct = 100.0 * over.sum() / max(int(shown.sum()), 1)

    H, W = values.shape
    # Fixed axes in inches (no tight_layout: it draws the figure once more): the title on top, the
    # map 6.8 inches wide (at most 9 tall) under it, the colour bar and its label below, across.
    img_h = min(6.8 * H / W, 9.0)
    fig_h = img_h + 1.9
    fig = Figure(figsize=(7.0, fig_h))
    ax = fig.add_axes((0.1 / 7.0, 1.45 / fig_h, 6.8 / 7.0, img_h / fig_h))
    cax = fig.add_axes((0.1, 1.05 / fig_h, 0.8, 0.16 / fig_h))
    # The map is drawn nearest-neighbour into fewer pixels than a megapixel capture has: take every
    # k-th pixel first (what nearest resampling would pick), so colouring and resampling see ~k^2 less.
    k = max(1, round(W / (6.8 * dpi)), round(H / (img_h * dpi)))
    values = values[::k, ::k]
    values = np.where(np.isposinf(values), vmax + abs(vmax) + 1.0, values)  # drawn as "over", not as NaN
    # Both layers coloured here, as RGBA bytes, then drawn nearest-neighbour: the same pixels as
    # imshow(values, cmap) (which resamples, then colours) for less work on megapixel maps.
    if background is not None:
        background = background[::k, ::k]
        if background.ndim == 3:  # grey: the mean of the channels, of the pixels drawn only
            background = background[..., :3].mean(axis=-1)
        ax.imshow(colormaps["gray"](Normalize(0.0, 1.0)(background), bytes=True), interpolation="nearest")
    norm = Normalize(vmin=vmin, vmax=vmax)
    ax.imshow(cm(norm(np.ma.masked_invalid(values)), bytes=True), interpolation="nearest")
    im = ScalarMappable(norm=norm, cmap=cm)  # the colour bar's scale
    ax.set_axis_off()
    fig.suptitle(title or label, y=1.0 - 0.12 / fig_h, va="top", fontsize=11)
    cb = fig.colorbar(im, cax=cax, orientation="horizontal", extend="max")
    cb.set_label(f"{label}\n(above {vmax:.3g}, {pct:.1f}% of pixels: clipped, cyan)")
    return _save(fig, path, dpi)
