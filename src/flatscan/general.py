"""Flattening any disk-like triangle mesh, not only range images (paper Section VI, Fig. 12).

A range image comes with a (u, v) grid, which the range pipeline
(:mod:`flatscan.pipeline`) uses to place its landmarks and to orient the
result. A general mesh -- an OBJ or PLY of a face or an object, with or
without a texture -- has neither, so here:

1. the mesh is read as stored (:func:`flatscan.sources.mesh.meshfile.read_mesh`) and
   checked; its largest disk-like component is kept
   (:func:`flatscan.core.mesh.checks.clean_mesh`);
2. landmarks are chosen on the surface by geodesic farthest-point sampling
   (:func:`flatscan.core.mds.fps.farthest_points`; the paper's Section VI picks
   them on the mesh for Fig. 12), whose fast marching rows are the
   landmark-to-vertex distances ``D`` (Section II);
3. classical scaling of the landmark-landmark distances (Section IV),
   optionally refined by SMACOF;
4. every other vertex is placed from its own geodesic distances to the
   landmarks by landmark MDS (:func:`flatscan.core.interpolate.landmark_st`;
   de Silva and Tenenbaum 2003) -- the alternative to the paper's
   decimate-then-reinsert scheme;
5. a deterministic orientation without a grid (:func:`orient_general`):
   never mirrored relative to the faces' winding, ``s`` along the surface's
   x axis (or aligned with the mesh's own texture layout);
6. the flat texture is resampled from the mesh's own texture through its UVs
   (or from its vertex colours), and the same outputs as for range images
   are written (:func:`process_mesh_file`).

Winding convention
------------------
The package's triangles (:class:`flatscan.core.mesh.GridMesh`) are
counter-clockwise in the ``(s, t)`` plane drawn with ``t`` *down* (image
rows), so a faithful flattening has positive signed ``(s, t)`` area
(:func:`flatscan.core.texture.signed_areas`). OBJ/PLY faces are counter-clockwise
seen from the front. :func:`flatten_general` takes ``F`` in the package
convention (the majority of its triangles come out with positive signed
area); :func:`process_mesh_file` reverses the file's winding for it and
writes the output meshes with the file's winding again, so the flat texture
shows the surface as seen from its front, not mirrored.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from flatscan._run import StageClock, pair_stress
from flatscan.config.mesh_options import MeshOptions, mesh_options_to_dict, parse_mesh_options
from flatscan.config.settings import Settings, settings_to_dict
from flatscan.errors import ScanError
from flatscan.core.interpolate import landmark_st
from flatscan.core.mds import ClassicalScaling, SmacofResult, classical_scaling, smacof
from flatscan.core.mds.fps import FarthestPoints, farthest_points

__all__ = [
    "GeneralFlattening",
    "MeshSource",
    "flatten_general",
    "orient_general",
    "process_source",
    "process_mesh_file",
]


@dataclass(frozen=True)
class MeshSource:
    """A mesh file as a batch scan: the file, its scan name and its options.

    The batch's counterpart of a :class:`~flatscan.sources.range.Sidecar` for the
    general-mesh pipeline (:func:`process_source` dispatches on it).
    """

    path: Path
    name: str
    options: MeshOptions = MeshOptions()


def process_source(source, out_dir, settings: Settings = Settings(), *, progress=None) -> dict:
    """Run the pipeline a batch scan needs: a mesh file or a range capture.

    ``source`` is a :class:`MeshSource` (:func:`process_mesh_file`) or a
    sidecar / scan folder (:func:`flatscan.pipeline.process_scan`).
    """
    if isinstance(source, MeshSource):
        return process_mesh_file(source.path, out_dir, settings, mesh_options=source.options, name=source.name,
                                 progress=progress)
    from flatscan.pipeline import process_scan

    return process_scan(source, out_dir, settings, progress=progress)


# --- flattening ----------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class GeneralFlattening:
    """A flattened general mesh.

    Attributes
    ----------
    ST : ndarray, shape (n, 2), float64
        Flat position ``(s, t)`` of every vertex, in the units of ``V``
        (metres in the pipeline); oriented by :func:`orient_general`.
    landmarks : FarthestPoints
        The landmarks and their geodesic distances ``D`` (k, n).
    X : ndarray, shape (k, 2), float64
        Final ``(s, t)`` of the landmarks (``ST[landmarks.vertex]``).
    scaling : ClassicalScaling
        Classical scaling of the landmark distances (unoriented).
    refined : SmacofResult or None
    transform : ndarray, shape (2, 2), float64
        Orthogonal map applied after centring:
        ``ST = (ST_raw - centre) @ transform``; ``det < 0`` when the raw
        embedding had to be mirrored to match the faces' winding.
    centre : ndarray, shape (2,), float64
    positive_fraction : float
        Fraction of triangles with positive signed ``(s, t)`` area.
    seconds : dict of str to float
        Time of the geodesic (landmarks), mds and interpolate stages.
    """

    ST: np.ndarray
    landmarks: FarthestPoints
    X: np.ndarray
    scaling: ClassicalScaling
    refined: SmacofResult | None
    transform: np.ndarray
    centre: np.ndarray
    positive_fraction: float
    seconds: dict = field(default_factory=dict)

    @property
    def D(self) -> np.ndarray:
        """(k, n) geodesic distances from the landmarks to every vertex."""
        return self.landmarks.D

    @property
    def D_landmarks(self) -> np.ndarray:
        """(k, k) landmark-to-landmark geodesic distances, symmetrised."""
        return self.scaling.D


def _vertex_areas(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    P = V[F]
    A = 0.5 * np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1)
    w = np.zeros(len(V))
    for k in range(3):
        np.add.at(w, F[:, k], A / 3.0)
    return w


def _signed(ST: np.ndarray, F: np.ndarray) -> np.ndarray:
    a, b, c = ST[F[:, 0]], ST[F[:, 1]], ST[F[:, 2]]
    e1, e2 = b - a, c - a
    return 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])


def orient_general(ST, V, F, *, align_to=None) -> tuple[np.ndarray, np.ndarray]:
    """A deterministic orientation of a flattening that has no (u, v) grid.

    Returns ``centre, T`` so that ``(ST - centre) @ T`` is the oriented
    flattening, with ``T`` orthogonal, chosen as follows:

    1. *Centre*: the area-weighted centroid of the vertices (vertex weight =
       a third of the 3D area of its triangles), so the result does not
       depend on how finely a region is triangulated.
    2. *No mirror relative to the faces*: if the signed ``(s, t)`` areas of
       ``F`` sum to a negative number, ``t`` is negated first. When ``F`` is
       consistently wound, the majority of triangles then has positive
       signed area (in the package convention: counter-clockwise with ``t``
       drawn downwards, see the module docstring).
    3. *Rotation* (never a reflection):

       * default: ``+s`` along the direction of the flat plane in which the
         surface's x coordinate grows fastest (the area-weighted
         least-squares gradient of x over ``(s, t)``); if x hardly varies
         over the surface (gradient under a quarter of the largest of the
         x, y, z gradients) y is used, then z. A scan in a camera frame
         (x to the right) then shows up as the camera saw it.
       * ``align_to`` given: the rotation that best aligns the flattening
         with those reference positions (weighted orthogonal Procrustes
         restricted to rotations), e.g. a mesh's texture coordinates in
         pixels ``(col, row)``, so the flat texture looks like the mesh's
         own texture.

    The result does not depend on any rotation, reflection or translation
    of ``ST`` beforehand, nor on the vertex order.

    Parameters
    ----------
    ST : array_like, shape (n, 2), float64
        Flat positions (any orientation), units of ``V``.
    V : array_like, shape (n, 3), float64
        Vertex positions, x/y/z.
    F : array_like, shape (m, 3), int64
        Triangles in the package convention.
    align_to : array_like, shape (n, 2), float64, optional, keyword-only
        Reference 2D positions in a frame whose orientation matches
        ``(s, t)`` (x right, y down, e.g. texture ``(col, row)``).

    Returns
    -------
    centre : ndarray, shape (2,), float64
    T : ndarray, shape (2, 2), float64
        Orthogonal.

    Raises
    ------
    ValueError
        On shapes that disagree, or a flattening of zero area.
    """
    ST = np.asarray(ST, dtype=np.float64)
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    if ST.ndim != 2 or ST.shape[1] != 2:
        raise ValueError(f"ST: expected shape (n, 2), got {ST.shape}")
    if V.shape != (len(ST), 3):
        raise ValueError(f"V: expected shape ({len(ST)}, 3), got {V.shape}")
    if F.ndim != 2 or F.shape[1] != 3:
        raise ValueError(f"F: expected shape (m, 3), got {F.shape}")
    w = _vertex_areas(V, F)
    if not w.sum() > 0:
        raise ValueError("V: the surface has zero area")
    w = w / w.sum()
    centre = w @ ST
    Y = ST - centre
    total = float(_signed(ST, F).sum())
    if total == 0.0:
        raise ValueError("ST: the flattening has zero signed area; cannot orient")
    M = np.eye(2) if total > 0 else np.diag([1.0, -1.0])
    Y = Y @ M
    if align_to is not None:
        P = np.asarray(align_to, dtype=np.float64)
        if P.shape != ST.shape:
            raise ValueError(f"align_to: expected shape {ST.shape}, got {P.shape}")
        P = P - w @ P
        H = (Y * w[:, None]).T @ P
        theta = np.arctan2(H[0, 1] - H[1, 0], H[0, 0] + H[1, 1])
    else:
        A = np.hstack([Y, np.ones((len(Y), 1))]) * np.sqrt(w)[:, None]
        G, *_ = np.linalg.lstsq(A, (V - w @ V) * np.sqrt(w)[:, None], rcond=None)
        g = G[:2].T  # (3, 2): flat gradient of x, y and z
        norms = np.linalg.norm(g, axis=1)
        axis = int(np.flatnonzero(norms >= 0.25 * norms.max())[0])
        theta = np.arctan2(-g[axis, 1], g[axis, 0])
    c, s = np.cos(theta), np.sin(theta)
    R = np.array([[c, s], [-s, c]])
    return centre, M @ R


class _DijkstraSolver:
    """Edge-graph distances behind the solver interface (``settings.geodesic.method == "dijkstra"``)."""

    def __init__(self, V, F):
        self.V, self.F = V, F

    def distances(self, sources, *, allow_unreachable: bool = False, workers: int | None = None):
        from flatscan.core.geodesic import dijkstra_distances

        return dijkstra_distances(self.V, self.F, sources, allow_unreachable=allow_unreachable)


def flatten_general(V, F, *, n_landmarks: int = 625, refine: str = "none", solver=None, start: int | None = None,
                    align_to=None, smacof_max_iter: int = 300, smacof_tol: float = 1e-6) -> GeneralFlattening:
    """Flatten a connected disk-like mesh (no I/O).

    Farthest-point landmarks (:func:`flatscan.core.mds.fps.farthest_points`),
    classical scaling of their geodesic distances (Section IV), optional
    SMACOF, landmark MDS for every vertex
    (:func:`flatscan.core.interpolate.landmark_st`), and the orientation of
    :func:`orient_general`.

    Parameters
    ----------
    V : array_like, shape (n, 3), float64
        Vertex positions, x/y/z metres.
    F : array_like, shape (m, 3), int64
        Triangles of one connected component with a boundary (see
        :func:`flatscan.core.mesh.checks.clean_mesh`), in the package winding
        (the result has mostly positive signed ``(s, t)`` area for it).
    n_landmarks : int, keyword-only
        Landmarks, ``3 <= n_landmarks <= n`` (default 625).
    refine : {"none", "smacof"}, keyword-only
        Stress refinement of the landmarks.
    solver : GeodesicSolver, optional, keyword-only
        Built on ``(V, F)`` already (reused; else built here).
    start : int, optional, keyword-only
        Start vertex of the farthest-point sampling.
    align_to : array_like, shape (n, 2), optional, keyword-only
        Reference positions to rotate towards (see :func:`orient_general`).
    smacof_max_iter, smacof_tol : keyword-only
        As in :func:`flatscan.core.mds.smacof`.

    Returns
    -------
    GeneralFlattening

    Raises
    ------
    ValueError
        On invalid arguments, unreachable vertices, or degenerate
        (collinear) landmark distances.
    """
    if refine not in ("none", "smacof"):
        raise ValueError(f"refine: expected 'none' or 'smacof', got {refine!r}")
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    if F.ndim != 2 or F.shape[1] != 3 or not np.issubdtype(F.dtype, np.integer):
        raise ValueError(f"F: expected an integer array of shape (m, 3), got {F.dtype} {F.shape}")
    F = F.astype(np.int64)
    sec = {}
    t0 = time.perf_counter()
    if solver is None:
        from flatscan.core.geodesic import GeodesicSolver

        solver = GeodesicSolver(V, F)
    lm = farthest_points(V, F, count=n_landmarks, start=start, solver=solver)
    sec["geodesic"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    cs = classical_scaling(lm.D[:, lm.vertex])
    refined = None
    X = cs.X
    if refine == "smacof":
        refined = smacof(cs.D, cs.X, max_iter=smacof_max_iter, tol=smacof_tol)
        X = refined.X
    sec["mds"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    ST = landmark_st(lm.D, cs, X=X, vertex=lm.vertex)
    centre, T = orient_general(ST, V, F, align_to=align_to)
    ST = (ST - centre) @ T
    X = ST[lm.vertex].copy()
    sec["interpolate"] = time.perf_counter() - t0
    pos = float(np.mean(_signed(ST, F) > 0))
    return GeneralFlattening(ST=ST, landmarks=lm, X=X, scaling=cs, refined=refined, transform=T, centre=centre,
                             positive_fraction=pos, seconds=sec)


# --- the file pipeline ---------------------------------------------------------------------------

def _corner_mesh(ST: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unwelded copy of a mesh: one vertex per triangle corner (for per-corner attributes)."""
    m = len(F)
    return ST[F].reshape(-1, 2), np.arange(3 * m, dtype=np.int64).reshape(m, 3)


def _rgba(rgb: np.ndarray, good: np.ndarray) -> np.ndarray:
    out = np.zeros(good.shape + (4,), np.uint8)
    out[good, :3] = np.round(np.clip(rgb[good], 0.0, 1.0) * 255.0).astype(np.uint8)
    out[good, 3] = 255
    return out


def _bleed(rgba: np.ndarray) -> np.ndarray:
    """Copy the nearest covered colour into the transparent pixels (alpha stays 0).

    Texture lookups at the surface's boundary (a renderer's bilinear or mip-map
    filtering at the new UVs) then do not pick up black from outside the
    surface.
    """
    from scipy.ndimage import distance_transform_edt

    empty = rgba[..., 3] == 0
    if not empty.any() or empty.all():
        return rgba
    _, (ri, ci) = distance_transform_edt(empty, return_distances=True, return_indices=True)
    out = rgba.copy()
    out[empty, :3] = rgba[ri[empty], ci[empty], :3]
    return out


def _shading(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Grey per-vertex shading from the normals (for meshes without texture or colours)."""
    P = V[F]
    N = np.cross(P[:, 2] - P[:, 0], P[:, 1] - P[:, 0])  # package winding -> front normal
    Nv = np.zeros_like(V)
    for k in range(3):
        np.add.at(Nv, F[:, k], N)
    Nv /= np.maximum(np.linalg.norm(Nv, axis=1, keepdims=True), 1e-300)
    mean = Nv.mean(axis=0)
    view = mean / max(np.linalg.norm(mean), 1e-300)
    g = 0.25 + 0.75 * np.clip(Nv @ view, 0.0, 1.0)
    return np.repeat(g[:, None], 3, axis=1)


def _texture_stage(mf, V: np.ndarray, Fp: np.ndarray, Fp_uv, colors, ST: np.ndarray, settings: Settings) -> dict:
    """Flat texture, chessboard and (with a texture) the overlay and st map; no I/O."""
    from flatscan.sources.mesh.meshfile import uv_to_pixel
    from flatscan.core.texture import (
        auto_resolution, chessboard, chessboard_image, flat_bounds, flat_texture, overlay, raster_size, rasterize,
        signed_areas, texture_from_image,
    )
    from flatscan.core.metrics import triangle_distortion

    ts = settings.texture
    textured = mf.texture is not None and Fp_uv is not None
    ST_c, F_c = _corner_mesh(ST, Fp)
    if textured:
        H, W = mf.texture.shape[:2]
        rc_c = uv_to_pixel(mf.UV[Fp_uv].reshape(-1, 2), (H, W))
    if ts.pixel_size is not None:
        pixel = ts.pixel_size
    elif textured:
        # One flat pixel ~ one texture pixel: flat area over texture-pixel area.
        a_st = np.abs(signed_areas(ST_c, F_c)).sum()
        a_px = np.abs(signed_areas(rc_c[:, ::-1], F_c)).sum()
        pixel = ts.scale * float(np.sqrt(a_st / a_px)) if a_px > 0 else auto_resolution(V, Fp, ST, scale=ts.scale)
    else:
        pixel = auto_resolution(V, Fp, ST, scale=ts.scale)
    bounds = flat_bounds(ST, pad=2 * pixel, pixel=pixel)
    size = raster_size(bounds, pixel)
    if max(size) > ts.max_size:
        pixel *= max(size) / ts.max_size
        bounds = flat_bounds(ST, pad=2 * pixel, pixel=pixel)
        size = raster_size(bounds, pixel)

    tri = triangle_distortion(V, Fp, ST)
    with np.errstate(divide="ignore", invalid="ignore"):
        area_log = np.abs(np.log(tri.area_ratio))
    area_c = np.repeat(area_log, 3)[:, None]
    if textured:
        source = "texture"
        raster = rasterize(ST_c, F_c, np.hstack([rc_c, area_c]), bounds=bounds, size=size)
        flat_rgba = flat_texture(raster, mf.texture)
        area_img = raster.values[..., 2]
    else:
        if colors is not None:
            source, col = "vertex_colors", colors
        else:
            source, col = "shading", _shading(V, Fp)
        raster = rasterize(ST_c, F_c, np.hstack([col[Fp].reshape(-1, 3), area_c]), bounds=bounds, size=size)
        rgb = raster.values[..., :3].copy()
        fo = raster.foldover
        rgb[fo] = 0.5 * rgb[fo] + 0.5 * np.array([1.0, 0.0, 1.0])  # flat_texture's foldover tint
        flat_rgba = _rgba(rgb, raster.coverage & np.isfinite(rgb).all(axis=-1))
        area_img = raster.values[..., 3]

    cb = settings.chessboard
    if cb.image is not None:
        from flatscan.formats.images import read_color
        from flatscan.core.texture import pixel_centers

        user = read_color(cb.image)
        board = texture_from_image(pixel_centers(bounds, size), user, bounds=bounds)
        board_at = lambda st: texture_from_image(st, user, bounds=bounds)  # noqa: E731
    else:
        board = chessboard_image(bounds, size, cb.square)
        board_at = lambda st: chessboard(st, square=cb.square)  # noqa: E731
    board_rgba = _rgba(np.nan_to_num(board), raster.coverage)
    flat_rgba = _bleed(flat_rgba)

    out = dict(raster=raster, bounds=bounds, pixel=pixel, size=size, flat_rgba=flat_rgba, board_rgba=board_rgba,
               area_img=area_img, source=source, overlay=None, st_map=None)
    if textured:
        # Reverse mapping onto the mesh's own texture (Section V): every texture pixel that a
        # triangle covers in UV space takes the board's colour at its (s, t).
        xy = np.stack([rc_c[:, 1] + 0.5, rc_c[:, 0] + 0.5], axis=1)  # pixel (row, col) -> raster (x, y)
        uv_raster = rasterize(xy, F_c, ST_c, bounds=(0.0, 0.0, float(W), float(H)), size=(H, W))
        st_pix = np.where(uv_raster.coverage[..., None], uv_raster.values, np.nan)
        colors_tex = board_at(st_pix)
        out["overlay"] = overlay(mf.texture, colors_tex, uv_raster.coverage, alpha=0.6)
        out["st_map"] = st_pix
    return out


def process_mesh_file(path: str | Path, out_dir: str | Path, settings: Settings = Settings(), *,
                      mesh_options=None, name: str | None = None,
                      progress: Callable[[str], None] | None = None) -> dict:
    """Flatten one OBJ/PLY mesh file and write its outputs into ``out_dir``.

    Outputs (as for range images, where they make sense; filtered by
    ``settings.outputs``): ``flat_texture.png`` (resampled from the mesh's
    own texture through its UVs, else from its vertex colours, else a
    shading; transparent outside the surface, where the nearest surface
    colour is copied into RGB so texture filtering at the boundary does not
    pull in black), ``flat_chessboard.png``, ``mesh.obj`` + ``mesh.mtl`` (the kept
    component in the file's coordinates and winding, with new UVs into
    ``flat_texture.png``), ``mesh_chessboard.obj`` + ``.mtl``, ``mesh.ply``
    (per-vertex ``s, t`` texture coordinates, ``flat_s, flat_t`` in metres
    and ``source_vertex``, the file's vertex index), ``landmarks.json``,
    ``metrics.json``, ``geodesic_vs_flat.png``, ``distortion.png`` (in the
    flat frame) and, when the mesh has a texture, ``chessboard_overlay.png``
    and ``st_map.exr`` in the texture's pixels.

    Parameters
    ----------
    path : str or Path
        ``.obj`` or ``.ply`` file.
    out_dir : str or Path
        An existing folder (the caller makes it atomic, see
        :func:`flatscan.outputs.files.atomic_output_dir`).
    settings : Settings
        ``geodesic``, ``refine``, ``smacof_*``, ``texture``, ``chessboard``,
        ``pair_samples``, ``seed`` and ``outputs`` are used; ``mesh``,
        ``landmarks.grid`` and ``interpolation`` are range-image options and
        are ignored (the landmarks come from ``mesh_options``).
    mesh_options : dict or MeshOptions, optional, keyword-only
        See :func:`parse_mesh_options` (texture override, units, landmark
        count, cut plane ...).
    name : str, optional, keyword-only
        Name of the scan in the summary and in errors (a batch entry's
        ``name``); default the file name.
    progress : callable, optional, keyword-only
        Called with each stage's name as it starts (``read``, ``mesh``,
        ``geodesic``, ``metrics``, ``texture``, ``outputs``).

    Returns
    -------
    dict
        The key metrics (the ``summary`` part of ``metrics.json``), with the
        keys of :func:`flatscan.pipeline.process_scan`'s summary.

    Raises
    ------
    ScanError
        Naming the file, the stage that failed and why.
    """
    path = Path(path)
    out_dir = Path(out_dir)
    name = str(name) if name is not None else path.name
    clock = StageClock(progress)
    seconds = clock.seconds

    try:
        opts = parse_mesh_options(mesh_options)
        clock.start("read")
        from flatscan.sources.mesh.meshfile import read_mesh

        mf = read_mesh(path, texture=opts.texture)
        clock.stop()

        clock.start("mesh")
        from flatscan.core.mesh.checks import clean_mesh

        cut = None
        if opts.cut_plane is not None:
            cut = opts.cut_plane
        clean = clean_mesh(mf.V, mf.F, nonmanifold=opts.nonmanifold, cut_plane=cut)
        if clean.report.kept_vertices < 9:
            raise ValueError(f"the kept component has only {clean.report.kept_vertices} vertices")
        V = clean.V * opts.units
        Ff = clean.F  # file winding
        Fp = Ff[:, [0, 2, 1]]  # package winding
        Fp_uv = mf.F_uv[clean.face_old][:, [0, 2, 1]] if mf.F_uv is not None else None
        colors = mf.colors[clean.vertex_old] if mf.colors is not None else None
        start_v = None
        if opts.start_vertex is not None:
            if not 0 <= opts.start_vertex < mf.n_vertices or clean.vertex_new[opts.start_vertex] < 0:
                raise ValueError(f"start_vertex: file vertex {opts.start_vertex} is not in the kept component")
            start_v = int(clean.vertex_new[opts.start_vertex])
        n_landmarks = min(opts.landmarks, len(V))
        align = None
        if opts.orientation == "uv":
            if mf.UV is None:
                raise ValueError("orientation: 'uv' needs texture coordinates, and the mesh has none")
            align = _vertex_uv_pixels(mf, clean, Fp, Fp_uv)
        clock.stop()

        clock.start("geodesic")
        if settings.geodesic.method == "fmm":
            from flatscan.core.geodesic import GeodesicSolver

            solver = GeodesicSolver(V, Fp)
        else:
            solver = _DijkstraSolver(V, Fp)
        clock.stop("geodesic_setup")
        clock.start("flatten", report=False)
        flat = flatten_general(V, Fp, n_landmarks=n_landmarks, refine=settings.refine, solver=solver,
                               start=start_v, align_to=align, smacof_max_iter=settings.smacof.max_iter,
                               smacof_tol=settings.smacof.tol)
        seconds.update(flat.seconds)

        clock.start("metrics")
        from flatscan.outputs import metrics as M
        from flatscan.outputs.sections import measure, mds_section, stress_section, summary_section

        mds = mds_section(flat.scaling, flat.refined, settings.refine)
        distortion, quality = measure(V, Fp, flat.ST, spectrum_share=mds.spectrum_share, settings=settings.quality)
        dist_from = lambda src: solver.distances(src, allow_unreachable=True)  # noqa: E731
        pairs = pair_stress(dist_from, flat.ST, settings, len(V))
        stress = stress_section(flat.D_landmarks, flat.X, pairs, flat.ST, seed=settings.metrics.seed)
        clock.stop()

        clock.start("texture")
        tex = _texture_stage(mf, V, Fp, Fp_uv, colors, flat.ST, settings)
        clock.stop()

        rep = clean.report
        summary = summary_section(name, "mesh", len(V), len(Fp), n_landmarks=flat.landmarks.k, stress=stress,
                                  mds=mds, foldovers=tex["raster"].n_foldovers, texture_size=tex["raster"].size,
                                  quality=quality)
        metrics = dict(
            summary=summary,
            surface=M.SurfaceCounts(vertices=len(V), triangles=len(Fp), components=len(rep.component_sizes),
                                    dropped_component_sizes=tuple(rep.component_sizes[1:50]),
                                    boundary_loops=rep.boundary_loops, nonmanifold_vertices=rep.nonmanifold_vertices),
            cleaning=M.Cleaning(dropped_components=max(len(rep.component_sizes) - 1, 0),
                                cut_plane_triangles=rep.cut_triangles, nonmanifold_edges=rep.nonmanifold_edges,
                                nonmanifold_triangles=rep.nonmanifold_triangles,
                                degenerate_triangles=rep.degenerate_triangles,
                                duplicate_triangles=rep.duplicate_triangles,
                                unreferenced_vertices=rep.unreferenced_vertices,
                                inconsistent_edges=rep.inconsistent_edges),
            landmarks=M.LandmarkInfo(count=flat.landmarks.k, kind="farthest points",
                                     start_vertex=int(clean.vertex_old[flat.landmarks.start]),
                                     covering_radius_m=float(flat.landmarks.radius[-1])),
            mds=mds, stress1=stress, distortion=distortion,
            texture=M.TextureInfo(source=tex["source"], pixel_size_m=tex["pixel"], size=tuple(tex["raster"].size),
                                  bounds_st_m=tuple(tex["bounds"]), foldover_triangles=int(tex["raster"].n_foldovers)),
            quality=quality, settings=settings_to_dict(settings), seconds=seconds,
            mesh_file=M.MeshFile(
                file=str(path), format=path.suffix.lower().lstrip("."), vertices=mf.n_vertices,
                triangles=mf.n_triangles, polygons=mf.n_polygons, units_m=float(opts.units),
                texture=str(mf.texture_path) if mf.texture_path else None, has_uv=mf.UV is not None,
                has_vertex_colors=mf.colors is not None, notes=tuple(mf.notes),
                cut_plane=None if opts.cut_plane is None else (*map(float, opts.cut_plane[0]), float(opts.cut_plane[1])),
                orientation={"rule": "uv" if align is not None else "x",
                             "mirrored_from_classical": bool(np.linalg.det(flat.transform) < 0),
                             "positive_area_fraction": flat.positive_fraction},
                options=mesh_options_to_dict(opts), clean_report=rep.to_dict()))

        clock.start("outputs")
        from flatscan.outputs.writer import write_metrics, write_outputs

        write_outputs(out_dir, _output_data(mf, clean, Ff, flat, tex), settings)
        clock.stop()
        clock.total()
        summary = dataclasses.replace(summary, seconds=seconds["total"])
        write_metrics(out_dir, M.Metrics(**{**metrics, "summary": summary}), settings)
        return summary.to_dict()
    except ScanError:
        raise
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # noqa: BLE001 -- any failure of one mesh is reported, not raised raw
        raise ScanError(name, clock.stage, exc) from exc


def _vertex_uv_pixels(mf, clean, Fp: np.ndarray, Fp_uv: np.ndarray) -> np.ndarray:
    """Per-vertex texture position ``(col, row)`` in pixels (mean over the vertex's corners)."""
    from flatscan.sources.mesh.meshfile import uv_to_pixel

    shape = mf.texture.shape[:2] if mf.texture is not None else (1, 1)
    rc = uv_to_pixel(mf.UV[Fp_uv].reshape(-1, 2), shape)
    n = len(clean.V)
    acc = np.zeros((n, 2))
    cnt = np.zeros(n)
    np.add.at(acc, Fp.reshape(-1), rc[:, ::-1])
    np.add.at(cnt, Fp.reshape(-1), 1.0)
    return acc / np.maximum(cnt, 1.0)[:, None]


def _output_data(mf, clean, Ff: np.ndarray, flat: GeneralFlattening, tex: dict):
    """The mesh file's :class:`~flatscan.outputs.data.OutputData` (the file's coordinates and winding)."""
    from flatscan.core.texture import texcoords
    from flatscan.outputs.data import OutputData, fig5_pairs, point_landmarks_document

    VT = texcoords(flat.ST, tex["bounds"])
    lm = flat.landmarks
    delta, d = fig5_pairs(flat.D_landmarks, flat.X)
    rgba = tex["flat_rgba"]
    return OutputData(
        V=mf.V[clean.vertex_old], F=Ff, VT=VT, flat_rgba=rgba, board_rgba=tex["board_rgba"],
        landmarks=point_landmarks_document(clean.vertex_old[lm.vertex], mf.V[clean.vertex_old[lm.vertex]], flat.X,
                                           lm.radius),
        fig5_geodesic=delta, fig5_flat=d, distortion_map=tex["area_img"],
        distortion_background=np.where(rgba[..., 3:] > 0, rgba[..., :3] / 255.0, 1.0),  # white outside
        distortion_label="|log(flat area / surface area)| per triangle, in the flat (s, t) image",
        overlay=tex["overlay"], st_map=tex["st_map"],
        ply_properties={"s": VT[:, 0], "t": VT[:, 1], "flat_s": flat.ST[:, 0], "flat_t": flat.ST[:, 1],
                        "source_vertex": clean.vertex_old.astype(np.float64)},
        ply_comment=("flatscan: s, t = texture coordinates into flat_texture.png (v up); "
                     "flat_s, flat_t = flat position in metres; source_vertex = vertex index in the input"))
