"""The side-by-side comparison figure (like the paper's Fig. 13).

For each method, one column: on top its ``(s, t)`` parameterisation drawn as
the capture's grid lines (every few pixel rows and columns of the mesh) in
the flat plane, folded-over triangles in red; below, a chessboard of equal
squares in ``(s, t)`` mapped back onto the capture (Section V), seen from
the scanner. An isometric flattening keeps the grid lines evenly spaced and
the squares the same size and square everywhere on the surface.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure

__all__ = ["grid_line_segments", "plot_comparison"]


def _num(x: float) -> str:
    return f"{x:.3f}" if abs(x) < 1000 else f"{x:.3g}"


def grid_line_segments(vertex_pixel: np.ndarray, F: np.ndarray, *, step: int) -> tuple[np.ndarray, np.ndarray]:
    """Mesh edges that lie on every ``step``-th pixel row or column.

    Parameters
    ----------
    vertex_pixel : ndarray, shape (n, 2), int64
        ``(row, col)`` of each vertex.
    F : ndarray, shape (m, 3), int64
        Triangles.
    step : int, keyword-only
        Spacing of the drawn lines in pixels (>= 1).

    Returns
    -------
    a, b : ndarray, shape (e,), int64
        End vertices of each edge between 4-neighbours on a drawn row
        (``row % step == 0``) or column (``col % step == 0``), each edge once.
    """
    vp = np.asarray(vertex_pixel, dtype=np.int64)
    F = np.asarray(F, dtype=np.int64)
    if isinstance(step, bool) or not isinstance(step, (int, np.integer)) or step < 1:
        raise ValueError(f"step: expected an integer >= 1, got {step!r}")
    E = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    E = np.unique(np.sort(E, axis=1), axis=0)
    d = vp[E[:, 1]] - vp[E[:, 0]]
    r, c = vp[E[:, 0], 0], vp[E[:, 0], 1]
    horiz = (d[:, 0] == 0) & (np.abs(d[:, 1]) == 1) & (r % step == 0)
    vert = (d[:, 1] == 0) & (np.abs(d[:, 0]) == 1) & (c % step == 0)
    keep = horiz | vert
    return E[keep, 0], E[keep, 1]


def plot_comparison(
    results,
    *,
    F: np.ndarray,
    vertex_pixel: np.ndarray,
    texture: np.ndarray,
    path,
    square: float = 0.01,
    lines: int = 30,
    columns: int = 4,
    dpi: int = 100,
) -> Path:
    """Write the comparison figure as a PNG.

    Parameters
    ----------
    results : sequence of MethodResult
        From :func:`flatscan.compare.compare_methods`; the panel titles show
        each method's L2 stretch, mean area distortion, mean angle
        distortion and Stress-1 over the vertex pairs.
    F : ndarray, shape (m, 3), int64, keyword-only
        Triangles, counter-clockwise in ``(u, v)`` (negative signed area in
        ``(s, t)`` is a foldover).
    vertex_pixel : ndarray, shape (n, 2), int64, keyword-only
        ``(row, col)`` of each vertex in ``texture``.
    texture : ndarray, shape (H, W, 3), float, keyword-only
        The capture's texture in [0, 1].
    path : str or Path, keyword-only
        PNG file to write.
    square : float, keyword-only
        Chessboard square side, metres.
    lines : int, keyword-only
        About this many grid lines across the larger side of the mesh.
    columns : int, keyword-only
        Methods per block of two rows (parameterisations above, capture
        below).
    dpi : int, keyword-only
        Each panel is about 3 inches wide.

    Returns
    -------
    Path
    """
    from flatscan.core import flipped_triangles, signed_areas
    from flatscan.core import chessboard, overlay

    results = list(results)
    if not results:
        raise ValueError("results: expected at least one method")
    vp = np.asarray(vertex_pixel, dtype=np.int64)
    texture = np.asarray(texture, dtype=np.float64)
    if texture.ndim != 3 or texture.shape[2] != 3:
        raise ValueError(f"texture: expected shape (H, W, 3), got {texture.shape}")
    H, W = texture.shape[:2]
    r0, c0 = vp.min(axis=0)
    r1, c1 = vp.max(axis=0)
    step = max(1, int(round(max(r1 - r0, c1 - c0) / max(int(lines), 1))))
    a, b = grid_line_segments(vp, F, step=step)
    on = np.zeros((H, W), bool)
    on[vp[:, 0], vp[:, 1]] = True

    n = len(results)
    ncols = min(n, int(columns))
    blocks = -(-n // ncols)
    aspect = (r1 - r0 + 1) / (c1 - c0 + 1)
    pw = 3.2
    fig = Figure(figsize=(pw * ncols, blocks * (0.9 * pw * 2 * max(aspect, 0.5) + 0.9) + 0.4))
    axes = fig.subplots(2 * blocks, ncols, squeeze=False)
    for k in range(n, blocks * ncols):  # empty places of the last block
        axes[2 * (k // ncols), k % ncols].set_axis_off()
        axes[2 * (k // ncols) + 1, k % ncols].set_axis_off()
    for k, res in enumerate(results):
        ST = res.ST
        m = res.metrics
        top, bottom = axes[2 * (k // ncols), k % ncols], axes[2 * (k // ncols) + 1, k % ncols]
        seg = np.stack([ST[a], ST[b]], axis=1) * 1e3
        top.add_collection(LineCollection(seg, colors="0.15", linewidths=0.5))
        flipped = flipped_triangles(signed_areas(ST, F))
        if flipped.any():
            top.add_collection(PolyCollection(ST[F[flipped]] * 1e3, facecolors="red", edgecolors="red",
                                              linewidths=0.8))
        lo, hi = ST.min(axis=0) * 1e3, ST.max(axis=0) * 1e3
        pad = 0.03 * float(max(hi - lo))
        top.set_xlim(lo[0] - pad, hi[0] + pad)
        top.set_ylim(hi[1] + pad, lo[1] - pad)  # t grows downwards, like v in the capture
        top.set_aspect("equal")
        top.tick_params(labelsize=6)
        top.set_xlabel("s [mm]", fontsize=7)
        if k % ncols == 0:
            top.set_ylabel("t [mm]", fontsize=7)
        top.set_title(f"{res.name}\nL2 {_num(m['stretch_l2'])}  area {m['area_distortion_mean']:.3f}\n"
                      f"angle {m['angle_distortion_mean_deg']:.2f}°  S1 {m['stress1_pairs']:.4f}"
                      + (f"  folds {m['foldovers']}" if m["foldovers"] else ""), fontsize=8)

        st_pix = np.full((H, W, 2), np.nan)
        st_pix[vp[:, 0], vp[:, 1]] = ST
        colors = chessboard(st_pix, square=square)
        colors = np.where(on[..., None], colors, np.nan)
        img = overlay(texture.astype(np.float32), colors, on, alpha=0.6)
        bottom.imshow(np.clip(img[r0:r1 + 1, c0:c1 + 1], 0, 1), interpolation="nearest")
        bottom.set_axis_off()
        if k % ncols == 0:
            bottom.set_title(f"chessboard ({square * 1e3:g} mm squares) on the capture", fontsize=7)
    fig.suptitle("(s, t) parameterisation (capture grid lines) and the flat chessboard mapped back "
                 "onto the surface", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    FigureCanvasAgg(fig)
    fig.savefig(path, format="png", dpi=dpi)
    return path
