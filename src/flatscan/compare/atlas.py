"""flatscan's atlas against xatlas on one mesh, measured the same way (no I/O).

An atlas input (a closed surface, one with handles: :func:`flatscan.core.atlas.decide.atlas_reason`)
has no one-disk baseline (Tutte, LSCM, ARAP and SLIM need one boundary
loop); its baseline is the atlas generator everyone reaches for, xatlas
(``pip install xatlas``, a core dependency: its packer packs flatscan's
charts too). Two methods, :data:`ATLAS_METHODS`:

* ``flatscan``: what ``flatscan flatten`` does by default -- one map of a
  disk, or an atlas (:func:`flatscan.core.atlas.build.build_atlas`) when the
  surface is no disk or its one map is not good enough;
* ``xatlas``: ``xatlas.Atlas.add_mesh`` + ``generate()`` with its default
  chart and pack options (its own charts, parametrisation and packing).

Both are measured by one function, :func:`measure_atlas`, on the map as
texels: charts (connected pieces of the map), Sander's L2 stretch after the
best global scale, utilization (flat area over the image's ``w x h``
texels), flips (triangles whose orientation opposes the majority of their
chart: folds), texels covered by two triangles, and the share of the
surface area kept (triangles of non-zero flat area).

Frames: ``V`` x/y/z metres, ``F`` the package winding; maps ``XY`` (x, y)
texels = (column, row), row 0 at the top.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from flatscan.core import Settings, Surface

__all__ = ["ATLAS_COLUMNS", "ATLAS_METHODS", "TexelMap", "atlas_rows", "flatscan_map", "format_atlas_table",
           "measure_atlas", "xatlas_map"]

#: The methods of an atlas comparison, in table order.
ATLAS_METHODS = ("flatscan", "xatlas")

#: Columns of an atlas comparison's ``compare.csv`` (after ``method``).
ATLAS_COLUMNS = ("charts", "stretch_l2", "utilization", "flips", "texels_twice", "area_kept", "width", "height",
                 "seconds", "status")


@dataclass(frozen=True, eq=False)
class TexelMap:
    """A mesh mapped into one image (one chart or many).

    Attributes
    ----------
    vertex : ndarray, shape (N,), int64
        Surface vertex of every map vertex (vertices split at seams).
    F : ndarray, shape (m, 3), int64
        The surface's triangles into the map vertices.
    XY : ndarray, shape (N, 2), float64
        (x, y) texels of every map vertex.
    size : (h, w)
        Image size, texels.
    seconds : float
        Making the map.
    """

    vertex: np.ndarray
    F: np.ndarray
    XY: np.ndarray
    size: tuple[int, int]
    seconds: float


def _charts_of(F: np.ndarray, n: int) -> np.ndarray:
    """Connected piece of every triangle (triangles sharing a map vertex)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    m = len(F)
    G = coo_matrix((np.ones(3 * m), (np.repeat(np.arange(m), 3), F.ravel())), shape=(m, n)).tocsr()
    return connected_components(G @ G.T, directed=False)[1]


def measure_atlas(V: np.ndarray, tm: TexelMap) -> dict:
    """The :data:`ATLAS_COLUMNS` of one map (module docstring) of the surface's vertices ``V`` (n, 3) metres."""
    from flatscan.core.atlas.overlap import texel_cover_counts
    from flatscan.core.geometry import signed_areas
    from flatscan.core.metrics.distortion import triangle_distortion

    P, F, XY = np.asarray(V, np.float64)[tm.vertex], tm.F, tm.XY
    chart = _charts_of(F, len(XY))
    sa = signed_areas(XY, F)
    maj = np.sign(np.bincount(chart, weights=sa))
    flips = int(((np.sign(sa) * maj[chart]) < 0).sum())
    XYo = XY.copy()  # L2 with every chart in the package orientation (a mirrored chart is no fold)
    vchart = np.zeros(len(XY), np.int64)
    vchart[F.ravel()] = np.repeat(chart, 3)
    XYo[maj[vchart] < 0, 1] *= -1
    d = triangle_distortion(P, F, XYo, orientation="majority")
    ok = d.valid
    A = d.area_surface[ok]
    l2 = float(np.sqrt(np.sum(A * d.stretch_l2[ok] ** 2) / np.sum(A))) if ok.any() else float("nan")
    twice = int((texel_cover_counts(XY, F, tm.size) > 1).sum())
    kept = float(d.area_surface[np.abs(sa) > 0].sum() / d.area_surface.sum())
    h, w = (int(x) for x in tm.size)
    return dict(charts=int(chart.max()) + 1, stretch_l2=l2, utilization=float(np.abs(sa).sum() / (w * h)),
                flips=flips, texels_twice=twice, area_kept=kept, width=w, height=h, seconds=float(tm.seconds),
                status="ok" if flips == 0 and twice == 0 else "flipped" if flips else "overlapping")


def flatscan_map(surface: Surface, settings: Settings = Settings()) -> TexelMap:
    """flatscan's default: an atlas when the surface is no disk (or its one map is not good enough), else one map.

    The one map is the surface's farthest-point landmark flattening
    (``landmarks.count``) in texels at the single-disk path's resolution.
    """
    from flatscan.core.atlas.build import build_atlas
    from flatscan.core.atlas.decide import atlas_reason, map_reason
    from flatscan.core.flatten import flatten
    from flatscan.core.texture.raster import flat_bounds, raster_size, resolution_from_areas, surface_and_flat_areas

    t0 = time.perf_counter()
    if atlas_reason(surface, settings) is None:
        flat = flatten(surface, settings, n_landmarks=min(settings.landmarks.count, surface.n_vertices))
        if map_reason(surface, flat.ST, settings) is None:
            sec = time.perf_counter() - t0
            pixel = resolution_from_areas(*surface_and_flat_areas(surface.V, surface.F, flat.ST))
            b = flat_bounds(flat.ST, pad=2 * pixel, pixel=pixel)
            h, w = raster_size(b, pixel)
            XY = (flat.ST - [b[0], b[1]]) * [w / (b[2] - b[0]), h / (b[3] - b[1])]
            return TexelMap(np.arange(surface.n_vertices), surface.F, XY, (h, w), sec)
    at = build_atlas(surface, settings)
    return TexelMap(at.vertex, at.F, at.ST / at.pixel, at.size, time.perf_counter() - t0)


def xatlas_map(surface: Surface) -> TexelMap:
    """xatlas with its default options (``Atlas.add_mesh`` + ``generate``) on the surface in the files' winding.

    xatlas is given the triangles as a mesh file holds them (counter-clockwise seen from outside: the package
    winding reversed), as its users call it -- its charts depend on the winding (on trimesh's torus and the
    jittered sphere, the reversed winding gave it 0.61 and 0.62 utilization, the files' 0.54 and 0.53); its
    triangles come back in the package winding.
    """
    import xatlas

    t0 = time.perf_counter()
    a = xatlas.Atlas()
    a.add_mesh(surface.V.astype(np.float32), surface.F[:, [0, 2, 1]].astype(np.uint32))
    a.generate()
    vmap, idx, uv = a.get_mesh(0)
    sec = time.perf_counter() - t0
    return TexelMap(vmap.astype(np.int64), idx.astype(np.int64)[:, [0, 2, 1]],
                    uv.astype(np.float64) * [a.width, a.height], (int(a.height), int(a.width)), sec)


def atlas_rows(surface: Surface, settings: Settings = Settings(), *, methods=ATLAS_METHODS) -> list[dict]:
    """One row per method (``method`` then :data:`ATLAS_COLUMNS`), each on the same surface, one after the other.

    A method that raises gives a row with ``status = "error: ..."`` (NaN measures); the other is kept.
    """
    methods = tuple(methods)
    bad = [m for m in methods if m not in ATLAS_METHODS]
    if bad or not methods:
        raise ValueError(f"methods: expected some of {', '.join(ATLAS_METHODS)}, got {', '.join(map(repr, methods))}")
    rows = []
    for name in methods:
        t = time.perf_counter()
        try:
            tm = flatscan_map(surface, settings) if name == "flatscan" else xatlas_map(surface)
            rows.append({"method": name, **measure_atlas(surface.V, tm)})
        except Exception as exc:  # noqa: BLE001 -- one failing method must not lose the other's row
            row = {k: float("nan") for k in ATLAS_COLUMNS}
            row.update(method=name, seconds=time.perf_counter() - t, status=f"error: {type(exc).__name__}: {exc}")
            rows.append({"method": name, **{k: row[k] for k in ATLAS_COLUMNS}})
    return rows


def format_atlas_table(rows: list[dict]) -> str:
    """A fixed-width text table of :func:`atlas_rows`."""
    head = f"{'method':9s} {'sec':>6s} {'charts':>6s} {'L2':>7s} {'util':>5s} {'flips':>5s} {'twice':>6s} {'kept':>6s}  size"
    lines = [head]
    for r in rows:
        if not str(r["status"]).startswith("error"):
            lines.append(f"{r['method']:9s} {r['seconds']:6.2f} {r['charts']:6d} {r['stretch_l2']:7.4f} "
                         f"{r['utilization']:5.2f} {r['flips']:5d} {r['texels_twice']:6d} {r['area_kept']:6.1%}  "
                         f"{r['width']}x{r['height']}")
        else:
            lines.append(f"{r['method']:9s} {r['seconds']:6.2f} {r['status']}")
    return "\n".join(lines)
