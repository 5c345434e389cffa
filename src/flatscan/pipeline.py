"""The paper end to end: capture -> mesh -> geodesics -> classical scaling -> (s, t) -> images.

Stages (each a plain function; this module wires them and does the I/O):

1. read the capture (:func:`flatscan.sources.range.capture_from_sidecar`);
2. triangulate the grid (:func:`flatscan.core.mesh.triangulate_grid`);
3. landmarks on a regular (u, v) sub-grid and their geodesic distances to every
   vertex by fast marching (Section II, :class:`flatscan.core.geodesic.GeodesicSolver`);
4. classical scaling of the landmark distances (Section IV), oriented so s runs
   along u and t along v, optionally refined by SMACOF;
5. (u, v) -> (s, t) for every vertex: the paper's bilinear patches (Section VI)
   or landmark MDS;
6. scan conversion into the flat texture, and the chessboard mapped back onto
   the capture (Sections V-VI);
7. outputs and metrics.

Multi-resolution path (large captures). When the kept mesh has more than
``settings.geodesic.max_vertices`` vertices, stages 3-4 run on a coarser level
of the same capture (:func:`flatscan.core.mesh.decimate.coarse_level`: every k-th
pixel, triangulated by the same rules, k the smallest that fits), and stage 5
gives every full-resolution vertex its (s, t) from that level
(:func:`flatscan.core.interpolate.multires.upsample_st`: barycentric in the coarse
triangles in (u, v); or the paper's bilinear patches between the landmarks,
evaluated at full resolution). No ``(L, n)`` distance matrix exists at full
resolution. Scan conversion, the chessboard overlay, the per-triangle
distortion and all images run at full resolution; the vertex-pair Stress-1 is
sampled on the geodesic level (its vertices are full-resolution vertices, with
their final (s, t)), since its reference distances need geodesics from 64
sources over the whole surface.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from flatscan._run import StageClock, pair_stress
from flatscan.config.settings import Settings, settings_to_dict
from flatscan.errors import ScanError
from flatscan.core.geodesic import GeodesicSolver, dijkstra_distances
from flatscan.core.interpolate import bilinear_st, landmark_st
from flatscan.core.interpolate.multires import upsample_st
from flatscan.sources.range import Capture, Sidecar, capture_from_sidecar, read_sidecar
from flatscan.core.mds import ClassicalScaling, Landmarks, SmacofResult, classical_scaling, orient, select_landmarks, smacof
from flatscan.core.mesh import GridMesh, triangulate_grid
from flatscan.core.mesh.decimate import CoarseLevel, coarse_level

__all__ = ["Flattening", "flatten_mesh", "geodesic_level", "process_scan", "STAGES"]

# Stages reported to a progress callback, in order (geodesic covers the flattening too).
STAGES = ("read", "mesh", "geodesic", "metrics", "texture", "outputs")


@dataclass(frozen=True, eq=False)
class Flattening:
    """A flattened mesh.

    Attributes
    ----------
    ST : ndarray, shape (n, 2), float64
        Flat position (s, t) of every mesh vertex, metres; s roughly along u
        (columns), t along v (rows), not mirrored.
    landmarks : Landmarks
    X : ndarray, shape (k, 2), float64
        Final (s, t) of the landmarks (oriented, refined if asked).
    D : ndarray, shape (k, n_g), float64
        Geodesic distance from each landmark to every vertex of the mesh the
        geodesics ran on, metres: the mesh itself (``n_g = n``), or on the
        multi-resolution path the coarse level (``level.mesh``, whose own
        landmark ids are ``coarse.landmarks.vertex``).
    scaling : ClassicalScaling
        Classical scaling of the landmark distances (unoriented).
    refined : SmacofResult or None
    seconds : dict of str to float
        Time of the geodesic, mds and interpolate stages (and ``coarse_mesh``
        on the multi-resolution path).
    level : CoarseLevel or None
        The coarse level the geodesics ran on; None when they ran on the
        mesh itself.
    coarse : Flattening or None
        The flattening of ``level.mesh`` (lattice frame: its landmarks'
        pixels are lattice ``(i, j)``); None without a level.

    On the multi-resolution path ``landmarks`` are given in the full mesh's
    frame (vertex ids of the full mesh, full-resolution pixels).
    """

    ST: np.ndarray
    landmarks: Landmarks
    X: np.ndarray
    D: np.ndarray
    scaling: ClassicalScaling
    refined: SmacofResult | None
    seconds: dict
    level: CoarseLevel | None = None
    coarse: Flattening | None = None

    @property
    def D_landmarks(self) -> np.ndarray:
        """(k, k) landmark-to-landmark geodesic distances, symmetrised."""
        return self.scaling.D


def geodesic_level(mesh: GridMesh, settings: Settings = Settings(), *,
                   footprint: np.ndarray | None = None) -> CoarseLevel | None:
    """The coarse level the geodesics run on, or None when ``mesh`` is small enough.

    Parameters
    ----------
    mesh : GridMesh
    settings : Settings
        ``geodesic.max_vertices`` (None or 0: never decimate) and
        ``mesh.jump_factor`` are used.
    footprint : ndarray, shape (H, W), float64, optional, keyword-only
        The capture's pixel footprint (metres), for the depth-jump rule on
        the coarse grid; estimated there when omitted.

    Returns
    -------
    CoarseLevel or None
        None when ``mesh.n_vertices <= geodesic.max_vertices``.
    """
    maxv = settings.geodesic.max_vertices
    if not maxv or mesh.n_vertices <= maxv:
        return None
    return coarse_level(mesh, max_vertices=maxv, footprint=footprint, jump_factor=settings.mesh.jump_factor)


def _flatten_level(mesh: GridMesh, settings: Settings, solver: GeodesicSolver | None,
                   lm: Landmarks | None = None) -> Flattening:
    """Stages 3-5 on the mesh the geodesics run on (landmarks selected there unless given)."""
    sec = {}
    t0 = time.perf_counter()
    if lm is None:
        lm = select_landmarks(mesh, grid=settings.landmarks.grid)
    if settings.geodesic.method == "fmm":
        solver = solver or GeodesicSolver(mesh.V, mesh.F)
        D = solver.distances(lm.vertex)
    else:
        D = dijkstra_distances(mesh.V, mesh.F, lm.vertex)
    sec["geodesic"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    cs = classical_scaling(D[:, lm.vertex])
    X = orient(cs.X, lm.uv)
    refined = None
    if settings.refine == "smacof":
        refined = smacof(cs.D, X, max_iter=settings.smacof.max_iter, tol=settings.smacof.tol)
        X = orient(refined.X, lm.uv)
    sec["mds"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    if settings.interpolation == "landmark":
        ST = landmark_st(D, cs, X=X, vertex=lm.vertex)
    else:
        ST = bilinear_st(mesh.vertex_pixel.astype(np.float64), lm, X)
    sec["interpolate"] = time.perf_counter() - t0
    return Flattening(ST=ST, landmarks=lm, X=X, D=D, scaling=cs, refined=refined, seconds=sec)


def _landmarks_on_level(lm: Landmarks, level: CoarseLevel) -> Landmarks:
    """Full-resolution landmarks moved to the nearest coarse vertex (lattice frame).

    The nodes are those of the full mesh's sub-grid (over its own bounding
    box), so the coarse flattening uses the same nominal landmarks as a
    full-resolution one would; each moves by at most about ``step / sqrt(2)``
    pixels. A node whose nearest coarse vertex is farther than half the node
    spacing, or already taken by an earlier node, goes missing.
    """
    from scipy.spatial import cKDTree

    gr, gc = lm.grid_shape
    rows, cols = lm.node_pixel[:, 0, 0], lm.node_pixel[0, :, 1]
    spacing = min(np.ptp(rows) / (gr - 1), np.ptp(cols) / (gc - 1))
    radius = max(0.5 * spacing, level.step / np.sqrt(2.0) + 1e-9)
    dist, cv = cKDTree(level.pixel.astype(np.float64)).query(lm.pixel.astype(np.float64))
    ok = dist <= radius
    _, first = np.unique(np.where(ok, cv, -1 - np.arange(len(cv))), return_index=True)
    keep = np.zeros(len(cv), bool)
    keep[first] = True
    keep &= ok
    if keep.sum() < 3:
        raise ValueError(f"grid: fewer than 3 landmarks survive on the coarse level (step {level.step})")
    vertex = cv[keep].astype(np.int64)
    node = lm.node[keep]
    node_vertex = np.full((gr, gc), -1, np.int64)
    node_vertex[node[:, 0], node[:, 1]] = vertex
    origin = np.asarray(level.origin, np.float64)
    return Landmarks(vertex=vertex, node=node, node_vertex=node_vertex,
                     node_pixel=(lm.node_pixel - origin) / level.step, pixel=level.mesh.vertex_pixel[vertex])


def _landmarks_on_full(lm: Landmarks, level: CoarseLevel) -> Landmarks:
    """Coarse-level landmarks (lattice frame) expressed on the full mesh."""
    nv = np.where(lm.node_vertex >= 0, level.fine_vertex[np.maximum(lm.node_vertex, 0)], -1)
    return Landmarks(vertex=level.fine_vertex[lm.vertex], node=lm.node, node_vertex=nv,
                     node_pixel=level.to_pixels(lm.node_pixel),
                     pixel=np.rint(level.to_pixels(lm.pixel)).astype(np.int64))


def flatten_mesh(mesh: GridMesh, settings: Settings = Settings(), *, solver: GeodesicSolver | None = None,
                 level: CoarseLevel | None = None) -> Flattening:
    """Flatten a grid mesh (stages 3-5; no I/O).

    Parameters
    ----------
    mesh : GridMesh
    settings : Settings
        ``landmarks.grid``, ``geodesic.method``, ``geodesic.max_vertices``, ``refine``,
        ``interpolation`` are used.
    solver : GeodesicSolver, optional, keyword-only
        Reuse a solver already built for the mesh the geodesics run on:
        ``mesh``, or ``level.mesh`` on the multi-resolution path.
    level : CoarseLevel, optional, keyword-only
        Run the geodesics and the landmark flattening on this coarse level of
        ``mesh`` (:func:`geodesic_level`). By default one is made when
        ``mesh`` has more than ``settings.geodesic.max_vertices`` vertices.

    Returns
    -------
    Flattening
        ``ST`` for every vertex of ``mesh``. On the multi-resolution path the
        level's (s, t) are carried to every vertex by
        :func:`flatscan.core.interpolate.multires.upsample_st` (``interpolation:
        landmark``), or the paper's bilinear patches between the landmarks
        are evaluated at every full-resolution vertex (``bilinear``).

    Raises
    ------
    ValueError
        If ``solver`` was built for a mesh of another size than the one the
        geodesics run on, or ``level`` belongs to another mesh.
    """
    t0 = time.perf_counter()
    made = level is None
    if level is None:
        level = geodesic_level(mesh, settings)
    t_level = time.perf_counter() - t0
    if level is not None and (level.fine_vertex.size and level.fine_vertex.max() >= mesh.n_vertices):
        raise ValueError(f"level: its vertices are not vertices of mesh ({mesh.n_vertices} vertices)")
    target = mesh if level is None else level.mesh
    if solver is not None and solver.n_vertices != target.n_vertices:
        where = "the mesh" if level is None else "the coarse level"
        raise ValueError(f"solver: built for {solver.n_vertices} vertices, but the geodesics run on "
                         f"{where} with {target.n_vertices}")
    if level is None:
        return _flatten_level(mesh, settings, solver)

    t0 = time.perf_counter()
    lm_sel = select_landmarks(mesh, grid=settings.landmarks.grid)
    lm_level = _landmarks_on_level(lm_sel, level)
    t_select = time.perf_counter() - t0
    coarse = _flatten_level(level.mesh, settings, solver, lm_level)
    coarse.seconds["geodesic"] += t_select
    lm = _landmarks_on_full(coarse.landmarks, level)
    t0 = time.perf_counter()
    if settings.interpolation == "bilinear":
        ST = bilinear_st(mesh.vertex_pixel.astype(np.float64), lm, coarse.X)
    else:
        ST = upsample_st(mesh.vertex_pixel, level, coarse.ST)
    # The gauge of the full path: origin and rotation from orient() on the full-resolution
    # sub-grid landmarks (the coarse ones moved by up to step / sqrt(2) pixels).
    Y = ST[lm_sel.vertex]
    c = Y.mean(axis=0)
    R, *_ = np.linalg.lstsq(Y - c, orient(Y, lm_sel.uv), rcond=None)
    ST = (ST - c) @ R
    X = (coarse.X - c) @ R
    sec = dict(coarse.seconds)
    sec["interpolate"] += time.perf_counter() - t0
    if made:
        sec["coarse_mesh"] = t_level
    return Flattening(ST=ST, landmarks=lm, X=X, D=coarse.D, scaling=coarse.scaling,
                      refined=coarse.refined, seconds=sec, level=level, coarse=coarse)


def _area_log(V: np.ndarray, F: np.ndarray, ST: np.ndarray) -> np.ndarray:
    """``|log(area_ratio)|`` per triangle, as :func:`flatscan.core.metrics.triangle_distortion` defines it.

    ``area_ratio = c**2 |A_st| / A_3d`` after the global scale
    ``c**2 = sum A_3d / sum |A_st|``; NaN for triangles of zero surface area.
    Only the two areas are needed for the distortion map, not the whole
    per-triangle analysis (which :func:`distortion_summary` already makes).
    """
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    A3 = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    p, q, r = ST[F[:, 0]], ST[F[:, 1]], ST[F[:, 2]]
    A2 = 0.5 * np.abs((q[:, 0] - p[:, 0]) * (r[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (r[:, 0] - p[:, 0]))
    ok = A3 > 0
    scale2 = A3[ok].sum() / A2[ok].sum()
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(ok, np.abs(np.log(scale2 * A2 / A3)), np.nan)


def _vertex_map(mesh: GridMesh, values: np.ndarray, fill=np.nan) -> np.ndarray:
    """Scatter per-vertex values (n, ...) onto the (H, W, ...) pixel grid."""
    out = np.full(mesh.shape + values.shape[1:], fill, dtype=np.float64)
    r, c = mesh.vertex_pixel.T
    out[r, c] = values
    return out


def _texture_stage(cap: Capture, mesh: GridMesh, flat: Flattening, settings: Settings):
    from flatscan.core.texture import (
        auto_resolution, chessboard, chessboard_image, flat_bounds, overlay, raster_size,
        rasterize, texture_from_image,
    )

    ST = flat.ST
    ts = settings.texture
    pixel = ts.pixel_size if ts.pixel_size is not None else auto_resolution(mesh.V, mesh.F, ST, scale=ts.scale)
    bounds = flat_bounds(ST, pad=2 * pixel, pixel=pixel)
    size = raster_size(bounds, pixel)
    if max(size) > ts.max_size:  # keep the image within the cap, same aspect
        pixel *= max(size) / ts.max_size
        bounds = flat_bounds(ST, pad=2 * pixel, pixel=pixel)
        size = raster_size(bounds, pixel)
    raster = rasterize(ST, mesh.F, mesh.vertex_pixel.astype(np.float64), bounds=bounds, size=size)
    tmask = cap.mask if cap.texture_mask is None else (cap.mask & cap.texture_mask)
    flat_rgba = _flat_texture_tiled(raster, cap.texture, tmask)

    # Reverse mapping (Section V): every valid pixel's (s, t) picks its colour on the flat board.
    st_pix = _vertex_map(mesh, ST)
    on = mesh.pixel_vertex >= 0
    cb = settings.chessboard
    if cb.image is not None:
        from flatscan.formats.images import read_color

        user = read_color(cb.image)
        colors = texture_from_image(st_pix, user, bounds=bounds)
        board = texture_from_image(_centers(bounds, size), user, bounds=bounds)
    else:
        colors = chessboard(st_pix, square=cb.square)
        board = chessboard_image(bounds, size, cb.square)
    colors = np.where(on[..., None], colors, np.nan)
    over = overlay(cap.texture, colors, on, alpha=0.6)
    board_rgba = np.zeros(size + (4,), np.uint8)
    board_rgba[..., :3] = np.round(np.clip(np.nan_to_num(board), 0, 1) * 255).astype(np.uint8)
    board_rgba[..., 3] = np.where(raster.coverage, 255, 0)
    return dict(raster=raster, bounds=bounds, pixel=pixel, flat_rgba=flat_rgba, overlay=over,
                board_rgba=board_rgba, st_pix=st_pix)


# Rows of the flat texture sampled at a time (bounds the float64 temporaries of the sampling).
_TILE_ROWS = 512


def _flat_texture_tiled(raster, texture: np.ndarray, mask: np.ndarray, rows: int = _TILE_ROWS) -> np.ndarray:
    """:func:`flatscan.core.texture.flat_texture` in bands of ``rows`` image rows (same result)."""
    from flatscan.core.texture import Raster, flat_texture

    h, w = raster.size
    if h <= rows:
        return flat_texture(raster, texture, mask=mask)
    s0, t0, s1, t1 = raster.bounds
    dt = (t1 - t0) / h
    out = np.empty((h, w, 4), np.uint8)
    for a in range(0, h, rows):
        b = min(a + rows, h)
        band = Raster(values=raster.values[a:b], coverage=raster.coverage[a:b], triangle=raster.triangle[a:b],
                      foldover=raster.foldover[a:b], n_foldovers=raster.n_foldovers,
                      bounds=(s0, t0 + a * dt, s1, t0 + b * dt))
        out[a:b] = flat_texture(band, texture, mask=mask)
    return out


def _centers(bounds, size):
    from flatscan.core.texture import pixel_centers

    return pixel_centers(bounds, size)


def _output_data(cap: Capture, mesh: GridMesh, flat: Flattening, tex: dict, area_map: np.ndarray):
    """The range capture's :class:`~flatscan.outputs.data.OutputData`."""
    from flatscan.core.texture import texcoords
    from flatscan.outputs.data import OutputData, fig5_pairs, grid_landmarks_document

    lm = flat.landmarks
    delta, d = fig5_pairs(flat.D_landmarks, flat.X)
    # F is counter-clockwise in (u, v) with v down, i.e. its normals point away from the
    # scanner; OBJ viewers expect normals towards the viewer, so the winding is reversed.
    return OutputData(
        V=mesh.V, F=mesh.F[:, [0, 2, 1]], VT=texcoords(flat.ST, tex["bounds"]), flat_rgba=tex["flat_rgba"],
        board_rgba=tex["board_rgba"],
        landmarks=grid_landmarks_document(lm.grid_shape, lm.node, lm.vertex, lm.pixel, flat.X, lm.node_vertex),
        fig5_geodesic=delta, fig5_flat=d, distortion_map=area_map, distortion_background=cap.texture,
        distortion_label="|log(flat area / surface area)| (mean of the triangles at each pixel)",
        overlay=tex["overlay"], st_map=tex["st_pix"])


def process_scan(sidecar: Sidecar | str | Path, out_dir: str | Path, settings: Settings = Settings(), *,
                 progress: Callable[[str], None] | None = None) -> dict:
    """Run every stage on one scan and write its outputs into ``out_dir``.

    Parameters
    ----------
    sidecar : Sidecar or path
        The validated sidecar, or the scan folder / ``scan.yaml``.
    out_dir : path
        An existing folder (the caller makes it atomic, see
        :func:`flatscan.outputs.files.atomic_output_dir`).
    settings : Settings
    progress : callable, optional
        Called with each stage's name as it starts.

    Returns
    -------
    dict
        The key metrics (the ``summary`` part of ``metrics.json``).

    Raises
    ------
    ScanError
        Naming the scan, the stage that failed and why.
    """
    out_dir = Path(out_dir)
    name = getattr(sidecar, "name", None) or Path(sidecar).name
    clock = StageClock(progress)
    seconds = clock.seconds

    try:
        clock.start("read")
        sc = sidecar if isinstance(sidecar, Sidecar) else read_sidecar(sidecar)
        name = sc.name
        cap = capture_from_sidecar(sc)
        clock.stop()

        clock.start("mesh")
        mesh = triangulate_grid(cap.points, cap.mask, footprint=cap.footprint,
                                jump_factor=settings.mesh.jump_factor)
        if mesh.n_vertices < 9:
            raise ValueError(f"the kept component has only {mesh.n_vertices} vertices")
        clock.stop()
        clock.start("mesh", report=False)
        level = geodesic_level(mesh, settings, footprint=cap.footprint)
        geo = mesh if level is None else level.mesh  # the mesh the geodesics run on
        clock.stop("coarse_mesh")

        clock.start("geodesic")
        solver = GeodesicSolver(geo.V, geo.F) if settings.geodesic.method == "fmm" else None
        clock.stop("geodesic_setup")
        clock.start("flatten", report=False)
        flat = flatten_mesh(mesh, settings, solver=solver, level=level)
        seconds.update(flat.seconds)

        clock.start("metrics")
        from flatscan.core.metrics import triangle_values_to_pixels
        from flatscan.outputs import metrics as M
        from flatscan.outputs.sections import measure, mds_section, stress_section, summary_section

        mds = mds_section(flat.scaling, flat.refined, settings.refine)
        distortion, quality = measure(mesh.V, mesh.F, flat.ST, spectrum_share=mds.spectrum_share,
                                      settings=settings.quality)
        # Vertex-pair Stress-1 on the geodesic level: its reference distances need geodesics from
        # n_src sources over the whole surface, cheap there; the level's vertices are full-mesh
        # vertices, measured with their final (s, t).
        if solver is not None:
            dist_from = lambda src: solver.distances(src, allow_unreachable=True)  # noqa: E731
        else:
            dist_from = lambda src: dijkstra_distances(geo.V, geo.F, src, allow_unreachable=True)  # noqa: E731
        st_geo = flat.ST if level is None else flat.ST[level.fine_vertex]
        pairs = pair_stress(dist_from, st_geo, settings, geo.n_vertices)
        stress = stress_section(flat.D_landmarks, flat.X, pairs, st_geo, seed=settings.metrics.seed,
                                on="mesh" if level is None else "geodesic level")
        area_map = triangle_values_to_pixels(_area_log(mesh.V, mesh.F, flat.ST), mesh.F, mesh.vertex_pixel, mesh.shape)
        clock.stop()

        clock.start("texture")
        tex = _texture_stage(cap, mesh, flat, settings)
        clock.stop()

        summary = summary_section(name, "range", mesh.n_vertices, mesh.n_triangles, n_landmarks=flat.landmarks.k,
                                  stress=stress, mds=mds, foldovers=tex["raster"].n_foldovers,
                                  texture_size=tex["raster"].size, quality=quality,
                                  geodesic_step=1 if level is None else level.step)
        lm = flat.landmarks
        metrics = dict(
            summary=summary,
            surface=M.SurfaceCounts(vertices=mesh.n_vertices, triangles=mesh.n_triangles,
                                    components=len(mesh.component_sizes),
                                    dropped_component_sizes=tuple(int(c) for c in mesh.component_sizes[1:50]),
                                    boundary_loops=quality.boundary_loops),
            cleaning=M.Cleaning(dropped_components=max(len(mesh.component_sizes) - 1, 0),
                                depth_jump_triangles=int(mesh.cut_triangles), filters=cap.meta.get("cleanup")),
            landmarks=M.LandmarkInfo(count=lm.k, kind="grid", grid=tuple(lm.grid_shape),
                                     missing_nodes=int((lm.node_vertex < 0).sum())),
            mds=mds, stress1=stress, distortion=distortion,
            texture=M.TextureInfo(source="capture", pixel_size_m=tex["pixel"], size=tuple(tex["raster"].size),
                                  bounds_st_m=tuple(tex["bounds"]), foldover_triangles=int(tex["raster"].n_foldovers)),
            quality=quality, settings=settings_to_dict(settings), seconds=seconds,
            grid=M.Grid(
                capture=M.CaptureInfo(
                    grid=tuple(cap.shape), valid_pixels=int(cap.mask.sum()),
                    depth_range_m=(float(np.nanmin(cap.depth)), float(np.nanmax(cap.depth))),
                    footprint_median_m=float(np.nanmedian(cap.footprint)), range_kind=cap.meta.get("range_kind"),
                    texture_kind=cap.meta.get("texture_kind", "image"),
                    texture_coverage=cap.meta.get("texture_coverage")),
                geodesic_level=None if level is None else M.GeodesicLevelInfo(
                    step=level.step, origin_pixel=tuple(level.origin), vertices=level.mesh.n_vertices,
                    triangles=level.mesh.n_triangles, max_vertices=settings.geodesic.max_vertices,
                    grid=tuple(level.mesh.shape))))

        clock.start("outputs")
        from flatscan.outputs.writer import write_metrics, write_outputs

        write_outputs(out_dir, _output_data(cap, mesh, flat, tex, area_map), settings)
        clock.stop()
        clock.total()
        summary = dataclasses.replace(summary, seconds=seconds["total"])
        write_metrics(out_dir, M.Metrics(**{**metrics, "summary": summary}), settings)
        return summary.to_dict()
    except ScanError:
        raise
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # noqa: BLE001 -- any failure of one scan is reported, not raised raw
        raise ScanError(name, clock.stage, exc) from exc
