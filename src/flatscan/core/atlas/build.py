"""An atlas end to end: charts (:mod:`.segment`), each flattened (:mod:`.chart`), checked, packed (:mod:`.pack`).

:func:`build_atlas`:

1. cuts the surface into disk charts (:func:`flatscan.core.atlas.segment.segment_charts`);
2. flattens every chart by the paper's method (:func:`flatscan.core.atlas.chart.flatten_chart`);
3. splits in two, and flattens again, every chart whose map folds a
   triangle, overlaps itself (a texel covered twice) or has an L2 stretch
   above ``atlas.max_stretch`` (loosened for a chart of under a tenth of the
   area, :func:`chart_bound`) -- until every chart passes or is one
   triangle, or (the stretch alone) the split stopped helping. A half of a
   fold-free chart first takes its part of the parent's map
   (:func:`flatscan.core.atlas.chart.restrict_chart`) and is flattened
   anew only when that fails its own check (on the libigl cow 96 charts in
   8.4 s where a fresh flattening of every half made 106 in 13.5 s);
4. offers every chart of at most ``_SMALL_SHARE`` of the area to its
   neighbours, whose maps are grown over it isometrically, triangle by
   triangle, when the union still passes its check
   (:func:`flatscan.core.atlas.absorb.absorb_small_charts`: the libigl cow
   73 charts instead of 95, at the same L2);
5. packs the charts into one image (xatlas's packer) at the texture's pixel
   size, ``atlas.gutter`` texels apart.

Frames: ``V`` x/y/z metres. The atlas's ``ST`` is metres in the flat image's
frame (:mod:`flatscan.core.texture.raster`: ``s`` along columns, ``t`` along
rows, row 0 at the top), so the atlas image is ``bounds = (0, 0, w * pixel,
h * pixel)`` with ``size = (h, w)``.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from flatscan.core.atlas.absorb import absorb_small_charts
from flatscan.core.atlas.chart import ChartMap, flatten_chart, restrict_chart
from flatscan.core.atlas.graph import face_graph
from flatscan.core.atlas.overlap import self_overlapping
from flatscan.core.atlas.pack import pack_charts
from flatscan.core.atlas.segment import segment_charts, split_chart
from flatscan.core.geometry import signed_areas
from flatscan.core.settings import Settings
from flatscan.core.surface import Surface

__all__ = ["Atlas", "build_atlas", "chart_bound"]

# Rounds of splitting the charts that fail their check.
_MAX_ROUNDS = 12
# A chart holding at least this share of the area is held to atlas.max_stretch itself (chart_bound).
_FULL_SHARE = 0.1
# The injective refinement of a chart stops at this relative energy change (or injective.tol, if looser):
# on a 6,809-vertex sphere chart 1e-6 took 4.3 s and 1e-4 1.2 s for the same L2 stretch (1.00224).
_CHART_TOL = 1e-4
# A chart holding less curvature than this (steradians) whose split did not lower its stretch: noise.
_NOISE_CURVATURE = 0.25
# ... and after at most this many iterations (50 there: the same L2, 1.2 s); the refinement's linear solves are
# 90 % of an atlas's time on a scan. With one factorisation serving many Newton steps, 8 against 15: libigl cow
# 94 charts / 4.8 s against 96 / 5.9 s, elephant 55 / 10.4 s against 55 / ~12 s, the other meshes' charts and
# L2 the same; 4 made the capsule 7 charts (xatlas 6).
_CHART_MAX_ITER = 8
# A chart whose landmark MDS map folds more than this share of its triangles is split without being refined:
# on the libigl cow and elephant every such chart failed its bound after the refinement (L2 1.04-1.99), while
# the charts that passed had folded at most 13 % (benchmarks/atlas.py); the refinement of the elephant's
# first charts (3,304 vertices, 85 % folded) was a quarter of its time.
_HOPELESS_FOLDS = 0.2
# Charts of at most this share of the area are offered to their neighbours once all pass (core.atlas.absorb):
# 0.002 took the libigl cow from 95 charts to 73 (utilization 0.64 -> 0.65); 0.01 to 67, but the grown charts'
# ragged edges packed worse (0.64, the elephant 0.61 -> 0.60).
_SMALL_SHARE = 0.002
# Packings tried, each chart turned by random quarter turns, ranked on a coarse grid; the first and the best three
# packed on the real one (pack_charts' shortlist): 16 and 2 left the elephant at 0.594 utilization, 24 and 3 0.613.
_PACK_TRIES = 24
# Side of an untextured mesh's atlas, texels (before texture.scale).
_AUTO_SIDE = 1024


@dataclass(frozen=True, eq=False)
class Atlas:
    """A surface cut into charts, flattened chart by chart and packed in one image.

    Attributes
    ----------
    vertex : ndarray, shape (N,), int64
        Surface vertex of every atlas vertex (vertices split at seams: one
        copy per chart that uses the vertex).
    F : ndarray, shape (m, 3), int64
        The surface's triangles (same order and winding) into the atlas vertices.
    chart : ndarray, shape (m,), int64
        Chart of every triangle, ``0 .. k-1``.
    ST : ndarray, shape (N, 2), float64
        Atlas position of every atlas vertex, metres (module docstring).
    size : (h, w)
        Atlas image size, texels.
    pixel : float
        Metres per texel.
    gutter : int
        Texels between charts.
    charts : tuple of ChartMap
        Each chart's flattening, in its own frame (index = chart id).
    utilization : float
        Share of the atlas's texels the charts cover, as xatlas reports it.
    seconds : dict
        ``segment``, ``flatten``, ``pack``.
    """

    vertex: np.ndarray
    F: np.ndarray
    chart: np.ndarray
    ST: np.ndarray
    size: tuple[int, int]
    pixel: float
    gutter: int
    charts: tuple
    utilization: float
    seconds: dict = field(default_factory=dict)

    @property
    def n_charts(self) -> int:
        return len(self.charts)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        h, w = self.size
        return 0.0, 0.0, w * self.pixel, h * self.pixel


def chart_bound(max_stretch: float, share: float) -> float:
    """The L2 stretch a chart holding ``share`` (0 .. 1] of the surface's area may have.

    ``max_stretch`` for a chart of at least ``_FULL_SHARE`` (a tenth) of the
    area; a smaller chart may have an excess ``L2**2 - 1`` larger by
    ``sqrt(_FULL_SHARE / share)``. Its part of the whole's ``L2**2`` (the
    area-weighted mean) is its excess times its share, so it adds at most
    ``sqrt(share * _FULL_SHARE)`` times a full chart's excess: a chart of 1 %
    of the area about a thirtieth of it, at three times the excess.
    Splitting the small charts on to meet one bound made most of the charts
    of the libigl cow (187 for 33 grown; now 106, xatlas 107-111) for a
    thousandth of its L2.
    """
    return float(np.sqrt(1.0 + (max_stretch ** 2 - 1.0) * max(1.0, np.sqrt(_FULL_SHARE / max(share, 1e-12)))))


def _passes(cm: ChartMap, bound: float) -> bool:
    if cm.folded or not np.isfinite(cm.stretch_l2):
        return False
    if cm.stretch_l2 > bound:
        return False
    return not self_overlapping(cm.ST, cm.local_F)


def _flattened_charts(surface: Surface, label: np.ndarray, settings: Settings, g) -> list[ChartMap]:
    """Every chart flattened; those failing their check split and flattened again (step 3).

    A chart over the stretch bound alone (fold-free, not overlapping) is kept when it holds little curvature
    (under ``_NOISE_CURVATURE`` sr at its interior vertices) and splitting its parent removed less than a
    twentieth of the parent's stretch above 1: a scan's noise, unlike curvature, does not get less by
    cutting, and splitting on would cut a noisy surface into single triangles.
    """
    from flatscan.core.atlas.segment import vertex_defects

    defect = vertex_defects(surface.V, surface.F, signed=True)
    degree = np.bincount(surface.F.ravel(), minlength=surface.n_vertices)

    def curvature(cm: ChartMap) -> float:
        inner = np.bincount(cm.local_F.ravel(), minlength=len(cm.vertices)) == degree[cm.vertices]
        return abs(float(defect[cm.vertices[inner]].sum()))

    a = settings.atlas
    inj = settings.injective
    settings = dataclasses.replace(settings, injective=dataclasses.replace(
        inj, tol=max(inj.tol, _CHART_TOL), max_iter=min(inj.max_iter, _CHART_MAX_ITER)))
    todo = [(np.flatnonzero(label == c), np.inf, None) for c in range(int(label.max()) + 1)]
    total = max(float(g.area.sum()), 1e-300)
    done: list[ChartMap] = []
    for _ in range(_MAX_ROUNDS):
        nxt = []
        for faces, parent, pm in todo:
            bound = chart_bound(a.max_stretch, float(g.area[faces].sum()) / total)
            cm = None
            if pm is not None and not pm.folded:  # a half of a fold-free chart: its part of the parent's map
                cm = restrict_chart(surface.V, surface.F, pm, faces)
                if not _passes(cm, bound):
                    cm = None
            if cm is None:
                cm = flatten_chart(surface.V, surface.F, faces, settings, landmarks=a.chart_landmarks,
                                   max_fold_share=None if len(faces) == 1 else _HOPELESS_FOLDS)
            ok = _passes(cm, bound)
            if not ok and not cm.folded and cm.stretch_l2 > bound and \
                    cm.stretch_l2 - 1 > 0.95 * (parent - 1) and curvature(cm) < _NOISE_CURVATURE and \
                    not self_overlapping(cm.ST, cm.local_F):
                ok = True  # the split did not help: noise, not curvature
            if len(faces) == 1 or ok:
                done.append(cm)
                continue
            half = split_chart(g, faces)
            nxt += [(faces[half == 0], cm.stretch_l2, cm), (faces[half == 1], cm.stretch_l2, cm)]
        todo = [(f, p, m) for f, p, m in nxt if len(f)]
        if not todo:
            break
    else:
        done += [flatten_chart(surface.V, surface.F, f, settings, landmarks=a.chart_landmarks) for f, _, _ in todo]
    done = absorb_small_charts(surface.V, surface.F, g, done, max_share=_SMALL_SHARE,
                               passes=lambda cm: _passes(cm, chart_bound(a.max_stretch, float(g.area[cm.faces].sum()) / total)))
    done.sort(key=lambda cm: int(cm.faces.min()))
    return done


def _pixel(charts: list[ChartMap], surface: Surface, settings: Settings) -> float:
    """Metres per texel: ``texture.pixel_size``; else the mesh texture's own density when it has one; else
    an atlas of about ``_AUTO_SIDE`` texels a side, finer if a mean edge would be under two texels; then
    times ``texture.scale``, and coarser if needed to keep the atlas within ``texture.max_size``."""
    ts = settings.texture
    area = float(sum(np.abs(_areas(cm)).sum() for cm in charts))
    c = surface.colors
    if ts.pixel_size is not None:
        pixel = float(ts.pixel_size)
    elif c.corner_rc is not None:
        m = surface.n_triangles
        a_px = float(np.abs(signed_areas(c.corner_rc.reshape(-1, 2)[:, ::-1], np.arange(3 * m).reshape(m, 3))).sum())
        pixel = ts.scale * float(np.sqrt(area / a_px)) if a_px > 0 else np.sqrt(area / _AUTO_SIDE ** 2)
    else:
        E = surface.V[surface.F]
        edge = float(np.mean(np.linalg.norm(E - E[:, [1, 2, 0]], axis=2)))
        pixel = ts.scale * min(np.sqrt(area / (0.7 * _AUTO_SIDE ** 2)), edge / 2.0)
    side = np.sqrt(area / 0.5) / pixel  # a side at 50 % utilization
    if side > ts.max_size:
        pixel *= side / ts.max_size
    return float(pixel)


def _areas(cm: ChartMap) -> np.ndarray:
    return signed_areas(cm.ST, cm.local_F)


def build_atlas(surface: Surface, settings: Settings = Settings()) -> Atlas:
    """Cut, flatten and pack a surface into one atlas (module docstring).

    Parameters
    ----------
    surface : Surface
        Any edge-manifold, orientable surface: closed, of any genus, or with
        boundaries.
    settings : Settings
        ``atlas`` (``max_stretch``, ``max_curvature``, ``sharp_angle_deg``,
        ``gutter``, ``chart_landmarks``), ``texture`` (``pixel_size``,
        ``scale``, ``max_size``) and the flattening's settings.

    Returns
    -------
    Atlas
    """
    a = settings.atlas
    sec = {}
    t0 = time.perf_counter()
    g = face_graph(surface.V, surface.F)
    label = segment_charts(surface.V, surface.F, max_curvature=a.max_curvature,
                           sharp_angle=np.radians(a.sharp_angle_deg), graph=g)
    sec["segment"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    charts = _flattened_charts(surface, label, settings, g)
    sec["flatten"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    m = surface.n_triangles
    chart = np.empty(m, np.int64)
    Fa = np.empty((m, 3), np.int64)
    vertex, ST = [], []
    base = 0
    for c, cm in enumerate(charts):
        chart[cm.faces] = c
        Fa[cm.faces] = cm.local_F + base
        vertex.append(cm.vertices)
        ST.append(cm.ST)
        base += len(cm.vertices)
    vertex, ST = np.concatenate(vertex), np.concatenate(ST)
    pixel = _pixel(charts, surface, settings)
    pk = pack_charts(ST, Fa, chart, texels_per_metre=1.0 / pixel, gutter=a.gutter, brute_force=True,
                     tries=_PACK_TRIES, shortlist=3)
    sec["pack"] = time.perf_counter() - t0
    return Atlas(vertex=vertex, F=Fa, chart=chart, ST=pk.XY * pixel, size=pk.size, pixel=pixel, gutter=a.gutter,
                 charts=tuple(charts), utilization=pk.utilization, seconds=sec)
