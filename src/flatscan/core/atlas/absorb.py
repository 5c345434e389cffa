"""Small charts taken into a neighbour: the neighbour's map grown over them, triangle by triangle, isometrically.

After the charts are flattened and split (:mod:`flatscan.core.atlas.build`)
some are a few triangles: a crease's piece, the end of a split. Each costs
a seam and a gutter round it in the atlas. :func:`absorb_small_charts`
offers every small chart to its neighbours, the longest shared seam first:
the neighbour's map is grown over the small chart's triangles, each one
that shares an edge with the map so far laid flat across that edge with its
own shape (its two mapped corners kept, the third placed so the triangle is
similar to the surface's; a triangle whose corners are all mapped already
is just added), and the union is kept when its map passes the neighbour's
check (no fold, the boundary not crossing itself, the stretch bound for the
union's share of the area) and it is a topological disk. A small chart that
no neighbour takes stays as it is.

Frames: ``V`` x/y/z metres; a chart's ``ST`` (s, t) metres, package winding
(positive signed areas).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from flatscan.core.atlas.chart import ChartMap, restrict_chart
from flatscan.core.atlas.graph import FaceGraph

__all__ = ["absorb_small_charts", "grown_map"]


def grown_map(V: np.ndarray, F: np.ndarray, cm: ChartMap, faces: np.ndarray) -> ChartMap | None:
    """The map of chart ``cm`` grown over the triangles ``faces`` (module docstring), or None when some
    triangle of ``faces`` never comes to share an edge with the map.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        The surface's vertices, x/y/z metres.
    F : ndarray, shape (m, 3), int64
        The surface's triangles, package winding.
    cm : ChartMap
        A chart's map.
    faces : ndarray, shape (k,), int64
        Triangles of ``F`` not in ``cm``.

    Returns
    -------
    ChartMap or None
        Over ``cm.faces`` and ``faces``, rescaled to its best L2 scale and
        measured (:func:`flatscan.core.atlas.chart.restrict_chart`); not
        checked for folds or overlaps.
    """
    pos = dict(zip(cm.vertices.tolist(), cm.ST))
    todo = [int(f) for f in faces]
    while todo:
        left = []
        for f in todo:
            tri = [int(v) for v in F[f]]
            known = [v in pos for v in tri]
            if sum(known) < 2:
                left.append(f)
                continue
            if sum(known) == 2:
                r = known.index(False)  # the corner to place: (a, b, x) in the triangle's winding
                a, b, x = tri[(r + 1) % 3], tri[(r + 2) % 3], tri[r]
                pos[x] = _unfolded(V[a], V[b], V[x], pos[a], pos[b])
        if len(left) == len(todo):
            return None
        todo = left
    vertices = np.array(sorted(pos), np.int64)
    ST = np.array([pos[v] for v in vertices.tolist()])
    whole = ChartMap(faces=np.concatenate([cm.faces, np.asarray(faces, np.int64)]), vertices=vertices,
                     local_F=np.searchsorted(vertices, F[np.concatenate([cm.faces, faces])]), ST=ST,
                     method=cm.method, stretch_l2=np.nan, folded=0)
    return restrict_chart(V, F, whole, whole.faces)


def _unfolded(A, B, X, a, b) -> np.ndarray:
    """Flat position of ``X`` making the flat triangle (a, b, x) similar to (A, B, X), counter-clockwise."""
    e = B - A
    ee = float(e @ e)
    u = float((X - A) @ e) / ee
    v = float(np.linalg.norm(np.cross(e, X - A))) / ee
    d = b - a
    return a + u * d + v * np.array([-d[1], d[0]])


def absorb_small_charts(V: np.ndarray, F: np.ndarray, g: FaceGraph, charts: list[ChartMap], *, max_share: float,
                        passes: Callable[[ChartMap], bool]) -> list[ChartMap]:
    """Every chart of at most ``max_share`` of the surface's area offered to its neighbours (module docstring).

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        x/y/z metres.
    F : ndarray, shape (m, 3), int64
        The surface's triangles.
    g : FaceGraph
        The face graph of ``(V, F)`` (:func:`flatscan.core.atlas.graph.face_graph`).
    charts : list of ChartMap
        Disjoint charts covering ``F``.
    max_share : float, keyword-only
        Charts holding at most this share of the area are offered, smallest first.
    passes : callable, keyword-only
        ``passes(chart_map)``: whether a union's map is good enough (the
        caller's check: folds, overlaps, stretch bound).

    Returns
    -------
    list of ChartMap
        The charts after the absorptions (fewer or the same).
    """
    from flatscan.core.atlas.segment import chart_euler

    area = g.area
    total = float(area.sum())
    label = np.empty(len(F), np.int64)
    charts = list(charts)
    for c, cm in enumerate(charts):
        label[cm.faces] = c
    alive = [True] * len(charts)
    order = sorted(range(len(charts)), key=lambda c: float(area[charts[c].faces].sum()))
    for c in order:
        if float(area[charts[c].faces].sum()) > max_share * total:
            break
        a, b = label[g.f1], label[g.f2]
        mine = (a == c) ^ (b == c)
        other = np.where(a[mine] == c, b[mine], a[mine])
        seam = np.bincount(other, weights=g.length[mine], minlength=len(charts))
        for n in np.argsort(-seam, kind="stable"):
            if seam[n] <= 0:
                break
            grown = grown_map(V, F, charts[n], charts[c].faces)
            if grown is None or chart_euler(F[grown.faces], np.zeros(len(grown.faces), np.int64), len(V))[0] != 1:
                continue
            if passes(grown):
                charts[n] = grown
                label[charts[c].faces] = n
                alive[c] = False
                break
    return [cm for c, cm in enumerate(charts) if alive[c]]
