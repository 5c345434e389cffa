"""Packing flattened charts into one rectangle: xatlas's packer (``xatlas.Atlas.add_uv_mesh`` + ``PackOptions``).

The charts arrive flattened, each in its own (s, t) frame in metres. Each is
first rotated (any angle, never mirrored) to its smallest bounding box
(rotating calipers over its convex hull); the packer then only places
them: ``gutter`` texels of padding between charts, the same texel density
for all (``texels_per_unit``) and one atlas of the size it needs
(``resolution`` 0). xatlas's own ``rotate_charts`` is off: its 90-degree
placements transpose a chart (a mirror image, which would flip every
triangle), and it stretches each chart to whole texels; so only its
placement is kept, each chart translated to it unchanged. It is xatlas's packer, not one written here: charts already packed by
a maintained library (the one behind Blender add-ons and the three.js /
Godot light-mappers) rather than a hand-written bin packer.

Frames: the packed positions are ``(x, y)`` texels with ``x`` along the
image columns and ``y`` along the rows (row 0 at the top, as the flat image
convention of :mod:`flatscan.core.texture.raster`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Packing", "pack_charts"]


@dataclass(frozen=True, eq=False)
class Packing:
    """Charts placed in one image.

    Attributes
    ----------
    XY : ndarray, shape (N, 2), float64
        Texel position of every input vertex, ``(x, y)`` = (column, row),
        pixel centres at half-integers (xatlas's convention).
    size : (h, w)
        Atlas size, texels.
    utilization : float
        Flat area of the charts over the atlas's ``w * h`` texels.
    """

    XY: np.ndarray
    size: tuple[int, int]
    utilization: float


def pack_charts(ST: np.ndarray, F: np.ndarray, chart: np.ndarray, *, texels_per_metre: float, gutter: int = 4,
                brute_force: bool = False, tries: int = 1, seed: int = 0, shortlist: int = 2) -> Packing:
    """Pack disjoint flattened charts into one atlas with xatlas.

    xatlas places the charts in a fixed order (largest first), each where it
    fits first; how well they fit depends on how each is turned. With
    ``tries`` above 1 the packing is repeated with every chart turned by a
    random quarter turn (a rotation, never a mirror; the first try turns
    none), and the packing of the smallest atlas is kept. When ``tries``
    exceeds ``shortlist + 1``, the tries are ranked on a grid twice as coarse
    as the packing's (four times fewer texels to search), and only the
    first try and the ``shortlist`` best are packed on the packing's own
    grid (on the 10k-vertex blob of benchmarks/atlas.py, 16 tries: 1.0 s of
    CPU against 2.0 s, the same utilization; the libigl cow and bunny 0.64
    and 0.62 against 0.64 and 0.64). The tries run one after the other (on
    threads, xatlas hung in a futex wait twice in the test suite).

    Parameters
    ----------
    ST : ndarray, shape (N, 2), float64
        Flat position of every vertex, metres; each vertex belongs to one
        chart (vertices split at seams), each chart in its own frame.
    F : ndarray, shape (m, 3), int64
        Triangles into ``ST``.
    chart : ndarray, shape (m,), int64
        Chart of each triangle, ``0 .. k-1``.
    texels_per_metre : float, keyword-only
        Texel density of every chart.
    gutter : int, keyword-only
        Texels of padding around each chart (>= 0).
    brute_force : bool, keyword-only
        xatlas's slower, tighter placement search.
    tries : int, keyword-only
        Packings tried (>= 1).
    seed : int, keyword-only
        Seed of the random quarter turns.
    shortlist : int, keyword-only
        Tries packed on the fine grid besides the first (>= 1), when
        ``tries`` is larger than ``shortlist + 1``.

    Returns
    -------
    Packing

    Raises
    ------
    ValueError
        On a bad ``texels_per_metre``, ``gutter``, ``tries`` or
        ``shortlist``, or when xatlas makes more than one atlas or changes a
        chart's size.
    """
    if not (np.isfinite(texels_per_metre) and texels_per_metre > 0):
        raise ValueError(f"texels_per_metre: expected a finite number > 0, got {texels_per_metre!r}")
    if int(gutter) != gutter or gutter < 0:
        raise ValueError(f"gutter: expected an integer >= 0, got {gutter!r}")
    if int(tries) != tries or tries < 1:
        raise ValueError(f"tries: expected an integer >= 1, got {tries!r}")
    if int(shortlist) != shortlist or shortlist < 1:
        raise ValueError(f"shortlist: expected an integer >= 1, got {shortlist!r}")
    F = np.asarray(F, np.int64)
    chart = np.asarray(chart, np.int64)
    k = int(chart.max()) + 1
    vchart = np.zeros(len(ST), np.int64)
    vchart[F.ravel()] = np.repeat(chart, 3)
    # Placed on a grid ``r = gutter`` times coarser with one texel of padding, then scaled back up: a
    # uniform scaling of a packing keeps it free of overlaps, the padding becomes ``gutter`` texels, and
    # the packer searches r**2 fewer texels (so its thorough search is affordable).
    r = float(max(int(gutter), 1))
    ST = _boxed(np.asarray(ST, np.float64) * texels_per_metre, vchart, k)
    rng = np.random.default_rng(seed)
    turns = [np.zeros(k, np.int64)] + [rng.integers(0, 4, k) for _ in range(int(tries) - 1)]
    pad = 1 if gutter else 0

    def packed(turn, grid):
        c, s = np.round(np.cos(turn * np.pi / 2)), np.round(np.sin(turn * np.pi / 2))
        X, Y = ST[:, 0] / grid, ST[:, 1] / grid
        S = np.stack([c[vchart] * X - s[vchart] * Y, s[vchart] * X + c[vchart] * Y], axis=1)
        XY, (h, w) = _placed(S, F, vchart, k, padding=pad, brute_force=bool(brute_force))
        return XY * grid, (int(np.ceil(h * grid)), int(np.ceil(w * grid)))

    keep = range(len(turns))
    if len(turns) > shortlist + 1:
        coarse = _threaded(lambda t: packed(t, 2 * r)[1], turns)
        ranked = sorted(range(1, len(turns)), key=lambda i: (coarse[i][0] * coarse[i][1], i))
        keep = [0] + ranked[:int(shortlist)]
    fine = _threaded(lambda i: packed(turns[i], r), list(keep))
    XY, (h, w) = min(fine, key=lambda p: p[1][0] * p[1][1])  # the first of the smallest
    from flatscan.core.geometry import signed_areas

    return Packing(XY=XY, size=(h, w), utilization=float(np.abs(signed_areas(XY, F)).sum() / (w * h)))


def _threaded(fn, items: list) -> list:
    """``[fn(x) for x in items]``, one after the other: xatlas packings on several threads at once hung the
    test suite twice in a futex wait (at the atlas packing tests), so the tries are not run concurrently."""
    return [fn(x) for x in items]


def _placed(S: np.ndarray, F: np.ndarray, vchart: np.ndarray, k: int, *, padding: int,
            brute_force: bool) -> tuple[np.ndarray, tuple[int, int]]:
    """One packing by xatlas of the charts ``S`` (texels of the packing grid), each translated to its place;
    ``XY, (h, w)``."""
    import xatlas

    lo, hi = _boxes(S, vchart, k)
    # xatlas welds coincident UVs into one chart: lay the charts side by side first (any placement
    # without overlap will do; the packer moves every chart anyway).
    width = hi[:, 0] - lo[:, 0] + 4
    x0 = np.r_[0.0, np.cumsum(width)[:-1]]
    UV = S - lo[vchart] + np.stack([x0[vchart], np.zeros(len(S))], axis=1)
    atlas = xatlas.Atlas()
    atlas.add_uv_mesh(UV.astype(np.float32), F.astype(np.uint32))
    opts = xatlas.PackOptions()
    opts.padding = padding
    opts.texels_per_unit = 1.0
    opts.resolution = 0
    opts.rotate_charts = False
    opts.rotate_charts_to_axis = False
    opts.bilinear = False
    opts.bruteForce = brute_force
    atlas.generate(pack_options=opts)
    if atlas.atlas_count != 1:
        raise ValueError(f"xatlas made {atlas.atlas_count} atlases, expected one")
    if atlas.chart_count != k:
        raise ValueError(f"xatlas packed {atlas.chart_count} charts, expected {k} (charts welded or split)")
    vmap, idx, uv = atlas.get_mesh(0)
    w, h = int(atlas.width), int(atlas.height)
    if not np.array_equal(vmap[idx.astype(np.int64)], F):
        raise ValueError("xatlas reordered the triangles")
    placed = np.empty((len(S), 2))
    placed[vmap.astype(np.int64)] = uv.astype(np.float64) * [w, h]
    at, _ = _boxes(placed, vchart, k)
    return S - lo[vchart] + at[vchart], (h, w)  # each chart as it was, its box's corner where xatlas put it


def _boxes(P: np.ndarray, vchart: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-chart lower and upper corners of the bounding boxes, (k, 2) each."""
    lo = np.full((k, 2), np.inf)
    hi = np.full((k, 2), -np.inf)
    np.minimum.at(lo, vchart, P)
    np.maximum.at(hi, vchart, P)
    return lo, hi


def _boxed(P: np.ndarray, vchart: np.ndarray, k: int) -> np.ndarray:
    """Every chart rotated about its centroid to its smallest-area bounding box, the longer side along x."""
    from scipy.spatial import ConvexHull, QhullError

    out = P.copy()
    order = np.argsort(vchart, kind="stable")
    for idx in np.split(order, np.cumsum(np.bincount(vchart, minlength=k))[:-1]):
        Q = P[idx] - P[idx].mean(axis=0)
        try:
            H = Q[ConvexHull(Q).vertices]
        except (QhullError, ValueError):  # a degenerate chart: leave it
            continue
        e = np.roll(H, -1, axis=0) - H
        ang = np.arctan2(e[:, 1], e[:, 0])
        c, s = np.cos(ang), np.sin(ang)
        x = H[:, 0][None, :] * c[:, None] + H[:, 1][None, :] * s[:, None]
        y = -H[:, 0][None, :] * s[:, None] + H[:, 1][None, :] * c[:, None]
        dx, dy = np.ptp(x, axis=1), np.ptp(y, axis=1)
        i = int(np.argmin(dx * dy))
        a = ang[i] + (np.pi / 2 if dy[i] > dx[i] else 0.0)
        R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        out[idx] = Q @ R
    return out
