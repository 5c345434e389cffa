"""The paper's method end to end on one :class:`~flatscan.core.surface.Surface` (no I/O).

:func:`flatten` is the one flattening of the package, for range captures and
mesh files alike (and for ``flatscan compare`` and the benchmarks):

1. landmarks and their geodesic distances to every vertex (Section II): on a
   regular (u, v) sub-grid when the surface has a pixel grid (Sections IV and
   VI, :func:`flatscan.core.mds.select_landmarks`), else by geodesic
   farthest-point sampling (Section VI, Fig. 12,
   :func:`flatscan.core.mds.farthest_points`); the solver comes from
   :func:`flatscan.core.geodesic.make_solver`;
2. classical scaling of the landmark distances (Section IV), optionally
   refined by SMACOF (``refine: smacof``, beyond the paper);
3. every vertex's (s, t) (Section VI): the paper's bilinear patches between
   grid landmarks (``interpolation: bilinear``, grid only) or landmark MDS
   from the vertex's own geodesic distances (``landmark``; always without a
   grid);
4. a refinement of the whole map after interpolation (:func:`refine_map`):
   ``refine: injective`` (the default, beyond the paper) makes the map
   locally injective, no flipped and no collapsed triangle
   (:func:`flatscan.core.refine.refine_injective`); ``refine: none`` keeps
   the paper's exact map;
5. a deterministic orientation (:mod:`flatscan.core.orient`): s along u with
   a grid, s along x (or the mesh's texture layout) without.

Multi-resolution (grid only). When the surface has more than
``settings.geodesic.max_vertices`` vertices, stages 1-3 run on a coarser
level of the same grid (:func:`geodesic_level`; every k-th pixel) and every
full-resolution vertex gets its (s, t) from that level: barycentric in the
coarse triangles (``landmark``) or the bilinear patches evaluated at full
resolution (``bilinear``). No ``(L, n)`` distance matrix exists at full
resolution then. ``refine: injective`` runs at full resolution when the
surface has at most ``injective.max_vertices`` vertices, its stress over a
subset of at most ``injective.max_landmarks`` landmarks whose distances are
computed on the full surface (so the result is fold-free at full
resolution). A larger surface whose level is within that cap has the
level's map refined instead, before the upsampling
(:func:`flatscan.core.refine.stage.refine_level`; always barycentric then,
whatever the interpolation): the upsampled map is affine inside every coarse
triangle, hence fold-free there, and the few triangles it folds where
full-resolution vertices lie outside every coarse triangle (borders, holes)
are removed: those vertices re-placed by a Poisson fill
(:func:`flatscan.core.interpolate.multires.fill_outside`), then the folds
left unfolded with the rest of the map pinned
(:func:`flatscan.core.refine.local.unfold_local`).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from flatscan.core._threads import one_blas_thread

from flatscan.core.geodesic import distances_in_chunks, make_solver
from flatscan.core.geometry import signed_areas
from flatscan.core.interpolate import bilinear_st, landmark_st
from flatscan.core.interpolate.multires import upsample_st
from flatscan.core.mds import classical_scaling, farthest_points, select_landmarks, smacof
from flatscan.core.mds.landmarks import landmarks_on_fine, landmarks_on_level
from flatscan.core.mesh.decimate import CoarseLevel, coarse_level
from flatscan.core.orient import orient, orient_general
from flatscan.core.refine.stage import REFINE_METHODS, check_refine, refine_level, refine_map
from flatscan.core.settings import Settings
from flatscan.core.surface import Surface

__all__ = ["REFINE_METHODS", "Flattening", "Orientation", "flatten", "geodesic_level", "refine_map"]

_AUTO = object()  # flatten(level=...) default: choose the level from the settings


@dataclass(frozen=True, eq=False)
class Orientation:
    """The rigid map from the MDS frame to the final (s, t): ``X = (X_mds - centre) @ transform``.

    Attributes
    ----------
    rule : str
        ``"grid"`` (s along u, :func:`flatscan.core.orient.orient`), ``"x"``
        or ``"uv"`` (:func:`flatscan.core.orient.orient_general`).
    centre : ndarray, shape (2,), float64
    transform : ndarray, shape (2, 2), float64
        Orthogonal; ``det < 0`` when the MDS frame had to be mirrored.
    """

    rule: str
    centre: np.ndarray
    transform: np.ndarray

    @property
    def mirrored(self) -> bool:
        """Whether the classical-scaling frame was mirrored."""
        return bool(np.linalg.det(self.transform) < 0)


@dataclass(frozen=True, eq=False)
class Flattening:
    """A flattened surface.

    Attributes
    ----------
    ST : ndarray, shape (n, 2), float64
        Flat position (s, t) of every vertex, metres; not mirrored relative
        to the package winding.
    landmarks : Landmarks or FarthestPoints
        Grid landmarks (``vertex``, ``node``, ``pixel`` ...) or farthest
        points (``vertex``, ``radius``, ``start`` ...). On the
        multi-resolution path in the full surface's frame (its vertex ids,
        full-resolution pixels).
    X : ndarray, shape (k, 2), float64
        Final (s, t) of the landmarks.
    D : ndarray, shape (k, n_g), float64
        Geodesic distance from each landmark to every vertex of the mesh the
        geodesics ran on: the surface (``n_g = n``) or ``level.mesh``.
    scaling : ClassicalScaling
        Classical scaling of the landmark distances (unoriented).
    refined : SmacofResult or None
    orientation : Orientation
    interpolation : str
        ``"bilinear"`` or ``"landmark"`` (what was used; always
        ``"landmark"`` without a grid).
    seconds : dict of str to float
        ``geodesic``, ``mds``, ``interpolate`` (and ``coarse_mesh`` when the
        level was made here).
    level : CoarseLevel or None
        The coarse level the geodesics ran on; None: the surface itself.
    coarse : Flattening or None
        The flattening of ``level.mesh`` (lattice frame); None without a level.
    positive_fraction : float
        Fraction of triangles with positive signed (s, t) area.
    refinement : InjectiveResult or None
        The map's refinement (``refine: injective``; its ``fold_free`` and
        ``reason`` say whether the map is locally injective). ``ST`` and
        ``X`` are then the refined map; ``orientation`` is still the rigid
        map of the interpolated one.

    Examples
    --------
    A 10 x 10 plane flattens onto itself (an isometry of the flat plane):

    >>> import numpy as np
    >>> from flatscan import Grid, Settings, Surface, flatten, settings_from
    >>> from flatscan.core.mesh import triangulate_grid
    >>> r, c = np.mgrid[0:10, 0:10] * 0.01
    >>> m = triangulate_grid(np.stack([c, r, np.ones_like(r)], -1), np.ones((10, 10), bool))
    >>> flat = flatten(Surface("plane", m.V, m.F, grid=Grid(m.vertex_pixel, m.pixel_vertex)),
    ...                settings_from({"landmarks": {"grid": [4, 4]}}))
    >>> flat.ST.shape, flat.X.shape, flat.D.shape, flat.interpolation
    ((100, 2), (16, 2), (16, 100), 'landmark')
    >>> bool(np.allclose(np.ptp(flat.ST, axis=0), 0.09, atol=1e-3)), flat.positive_fraction
    (True, 1.0)
    """

    ST: np.ndarray
    landmarks: object
    X: np.ndarray
    D: np.ndarray
    scaling: object
    refined: object
    orientation: Orientation
    interpolation: str
    seconds: dict = field(default_factory=dict)
    level: CoarseLevel | None = None
    coarse: Flattening | None = None
    positive_fraction: float = float("nan")
    refinement: object = None

    @property
    def D_landmarks(self) -> np.ndarray:
        """(k, k) landmark-to-landmark geodesic distances, symmetrised."""
        return self.scaling.D

    @property
    def landmark_vertex(self) -> np.ndarray:
        """(k,) int64 vertex id of each landmark."""
        return self.landmarks.vertex

    @property
    def landmark_pixel(self) -> np.ndarray | None:
        """(k, 2) int64 ``(row, col)`` of each grid landmark; None without a grid."""
        return getattr(self.landmarks, "pixel", None)

    @property
    def transform(self) -> np.ndarray:
        return self.orientation.transform

    @property
    def centre(self) -> np.ndarray:
        return self.orientation.centre


def geodesic_level(surface: Surface, settings: Settings = Settings()) -> CoarseLevel | None:
    """The coarse level the geodesics run on, or None when the surface is small enough (or has no grid).

    Parameters
    ----------
    surface : Surface
    settings : Settings
        ``geodesic.max_vertices`` (None or 0: never decimate) is used; the
        level is triangulated by the grid's own depth-jump rule.

    Returns
    -------
    CoarseLevel or None
    """
    maxv = settings.geodesic.max_vertices
    if surface.grid is None or not maxv or surface.n_vertices <= maxv:
        return None
    return coarse_level(surface.grid_mesh(), max_vertices=maxv, footprint=surface.grid.footprint,
                        jump_factor=surface.grid.jump_factor)


def _rigid(raw: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``centre, T`` with ``(raw - centre) @ T = X`` for an oriented (centred) ``X``."""
    c = raw.mean(axis=0)
    T, *_ = np.linalg.lstsq(raw - c, X, rcond=None)
    return c, T


def _smacof(cs, X0: np.ndarray, settings: Settings):
    """SMACOF from ``X0`` when ``refine: smacof`` (stage 2, beyond the paper), else None."""
    if settings.refine != "smacof":
        return None
    return smacof(cs.D, X0, max_iter=settings.smacof.max_iter, tol=settings.smacof.tol)


def _flatten_level(mesh, settings: Settings, solver, lm=None, advance=None) -> Flattening:
    """Stages 1-3 on a grid mesh the geodesics run on (landmarks selected there unless given)."""
    sec = {}
    t0 = time.perf_counter()
    if lm is None:
        lm = select_landmarks(mesh, grid=settings.landmarks.grid)
    solver = solver or make_solver(settings.geodesic.method, mesh.V, mesh.F)
    D = distances_in_chunks(solver, lm.vertex, advance)
    sec["geodesic"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    cs = classical_scaling(D[:, lm.vertex])
    X = orient(cs.X, lm.uv)
    refined = _smacof(cs, X, settings)  # from the oriented classical scaling
    if refined is not None:
        X = orient(refined.X, lm.uv)
    raw = cs.X if refined is None else refined.X
    centre, T = _rigid(raw, X)
    sec["mds"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    if settings.interpolation == "landmark":
        ST = landmark_st(D, cs, X=X, vertex=lm.vertex)
    else:
        ST = bilinear_st(mesh.vertex_pixel.astype(np.float64), lm, X)
    sec["interpolate"] = time.perf_counter() - t0
    return Flattening(ST=ST, landmarks=lm, X=X, D=D, scaling=cs, refined=refined,
                      orientation=Orientation("grid", centre, T), interpolation=settings.interpolation, seconds=sec)


def _flatten_grid(surface: Surface, settings: Settings, solver, level: CoarseLevel | None,
                  advance=None) -> Flattening:
    """Grid surfaces: sub-grid landmarks, on the surface or on a coarse level of it."""
    mesh = surface.grid_mesh()
    if level is None:
        return _flatten_level(mesh, settings, solver, advance=advance)
    t0 = time.perf_counter()
    lm_sel = select_landmarks(mesh, grid=settings.landmarks.grid)
    lm_level = landmarks_on_level(lm_sel, level)
    t_select = time.perf_counter() - t0
    coarse = _flatten_level(level.mesh, settings, solver, lm_level, advance)
    coarse.seconds["geodesic"] += t_select
    refined = refine_level(surface.n_vertices, coarse, level, settings)  # too large to refine at full resolution
    if refined is not None and not refined.refinement.fold_free:
        # Not injective on the level either (scenes that are no disk): upsampling it would spread its
        # folds and its higher stress, so the paper's map is upsampled and the attempt reported.
        res = refined.refinement
        why = f"not applied: the level's refinement did not reach a fold-free map ({res.reason})"
        coarse.seconds["refine"] = refined.seconds.get("refine", 0.0)
        coarse = dataclasses.replace(coarse, refinement=dataclasses.replace(res, ST=coarse.ST, reason=why))
        refined = None
    coarse = coarse if refined is None else refined
    lm = landmarks_on_fine(coarse.landmarks, level)
    t0 = time.perf_counter()
    if settings.interpolation == "bilinear" and refined is None:
        ST = bilinear_st(mesh.vertex_pixel.astype(np.float64), lm, coarse.X)
    else:
        ST = upsample_st(mesh.vertex_pixel, level, coarse.ST)
    # The gauge of the full path: origin and rotation from orient() on the full-resolution
    # sub-grid landmarks (the coarse ones moved by up to step / sqrt(2) pixels).
    Y = ST[lm_sel.vertex]
    c = Y.mean(axis=0)
    R, *_ = np.linalg.lstsq(Y - c, orient(Y, lm_sel.uv), rcond=None)
    if refined is not None and np.linalg.det(R) < 0:
        # A refined level map is fold-free in the package winding, never mirrored: orient()'s affine
        # mirror test can be fooled by a strongly distorted map (a scene that is no disk, a Tutte start).
        U, _, Wt = np.linalg.svd(R)
        R = U @ np.diag([1.0, -1.0]) @ Wt
    with one_blas_thread():  # (n, 2) x (2, 2): 2 OpenBLAS threads took 0.2 s (issue 15)
        ST = (ST - c) @ R
    X = (coarse.X - c) @ R
    o = coarse.orientation
    orientation = Orientation("grid", o.centre + c @ np.linalg.pinv(o.transform), o.transform @ R)
    sec = dict(coarse.seconds)
    sec["interpolate"] += time.perf_counter() - t0
    return Flattening(ST=ST, landmarks=lm, X=X, D=coarse.D, scaling=coarse.scaling, refined=coarse.refined,
                      orientation=orientation, interpolation=settings.interpolation, seconds=sec, level=level,
                      coarse=coarse)


def _flatten_points(surface: Surface, settings: Settings, solver, n_landmarks: int | None,
                    advance=None) -> Flattening:
    """Surfaces without a grid: farthest-point landmarks, landmark MDS, orient_general."""
    V, F = surface.V, surface.F
    # default: settings.landmarks.count, at most every vertex
    k = n_landmarks if n_landmarks is not None else min(settings.landmarks.count, len(V))
    sec = {}
    t0 = time.perf_counter()
    solver = solver or make_solver(settings.geodesic.method, V, F)
    lm = farthest_points(V, F, count=k, start=surface.start_vertex, solver=solver, advance=advance)
    sec["geodesic"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    cs = classical_scaling(lm.D[:, lm.vertex])
    refined = _smacof(cs, cs.X, settings)
    X = cs.X if refined is None else refined.X
    sec["mds"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    ST = landmark_st(lm.D, cs, X=X, vertex=lm.vertex)
    centre, T = orient_general(ST, V, F, align_to=surface.orient_to)
    ST = (ST - centre) @ T
    sec["interpolate"] = time.perf_counter() - t0
    rule = "uv" if surface.orient_to is not None else "x"
    return Flattening(ST=ST, landmarks=lm, X=ST[lm.vertex].copy(), D=lm.D, scaling=cs, refined=refined,
                      orientation=Orientation(rule, centre, T), interpolation="landmark", seconds=sec)


def flatten(surface: Surface, settings: Settings = Settings(), solver=None, *, level=_AUTO,
            n_landmarks: int | None = None, advance: Callable[[int, int], None] | None = None) -> Flattening:
    """Flatten a surface: the paper's method end to end (Sections II, IV, VI; module docstring).

    Parameters
    ----------
    surface : Surface
        With a grid: sub-grid landmarks, ``settings.interpolation``, grid
        orientation and the multi-resolution level. Without: farthest-point
        landmarks, landmark MDS and :func:`flatscan.core.orient.orient_general`
        (towards ``surface.orient_to`` when given).
    settings : Settings
        ``landmarks.grid`` (or ``landmarks.count`` without a grid), ``geodesic.method``, ``geodesic.max_vertices``,
        ``interpolation``, ``refine``, ``smacof``.
    solver : optional
        A solver already built (:func:`flatscan.core.geodesic.make_solver`)
        for the mesh the geodesics run on: the surface, or ``level.mesh``.
        Built here by ``settings.geodesic.method`` when omitted.
    level : CoarseLevel or None, keyword-only
        Grid only: run the geodesics on this coarse level (None: on the
        surface). By default :func:`geodesic_level` decides, and its time is
        reported as ``seconds["coarse_mesh"]``.
    n_landmarks : int, optional, keyword-only
        Without a grid: number of farthest-point landmarks instead of
        ``settings.landmarks.count`` (that one is capped at ``n``; given:
        ``3 <= n_landmarks <= n``).
    advance : callable, optional, keyword-only
        Follows the geodesic stage: called as ``advance(done, total)`` with
        the landmarks whose distances are solved so far (increasing, the
        last call has ``done == total``, the number of landmarks), from the
        calling thread. The distances are the same with or without it.

    Returns
    -------
    Flattening

    Raises
    ------
    ValueError
        When ``solver`` was built for another number of vertices than the
        geodesics run on, ``level`` belongs to another surface, or a stage
        rejects its input (unreachable vertices, collinear landmarks ...).

    Examples
    --------
    >>> import numpy as np
    >>> from flatscan.core.mesh import triangulate_grid
    >>> from flatscan.core.settings import LandmarkSettings
    >>> from flatscan.core.surface import Grid, Surface
    >>> r, c = np.mgrid[0:20, 0:20] * 0.01
    >>> m = triangulate_grid(np.stack([c, r, np.ones_like(r)], -1), np.ones((20, 20), bool))
    >>> s = Surface("plane", m.V, m.F, grid=Grid(m.vertex_pixel, m.pixel_vertex))
    >>> flat = flatten(s, Settings(landmarks=LandmarkSettings(grid=(5, 5))))
    >>> bool(np.ptp(flat.ST[:, 0]) > 0.189)
    True
    """
    if not isinstance(surface, Surface):
        raise TypeError(f"surface: expected a Surface, got {type(surface).__name__}")
    check_refine(settings.refine)
    sec = {}
    if surface.grid is None:
        if level is not _AUTO and level is not None:
            raise ValueError("level: a coarse level needs a surface with a pixel grid")
        level = None
    elif level is _AUTO:
        t0 = time.perf_counter()
        level = geodesic_level(surface, settings)
        if level is not None:
            sec["coarse_mesh"] = time.perf_counter() - t0
    if level is not None and level.fine_vertex.size and level.fine_vertex.max() >= surface.n_vertices:
        raise ValueError(f"level: its vertices are not vertices of mesh ({surface.n_vertices} vertices)")
    n_target = surface.n_vertices if level is None else level.mesh.n_vertices
    if solver is not None and solver.n_vertices != n_target:
        where = "the mesh" if level is None else "the coarse level"
        raise ValueError(f"solver: built for {solver.n_vertices} vertices, but the geodesics run on "
                         f"{where} with {n_target}")
    if surface.grid is None:
        flat = _flatten_points(surface, settings, solver, n_landmarks, advance)
    else:
        flat = _flatten_grid(surface, settings, solver, level, advance)
    flat = refine_map(surface, flat, settings)
    pos = float(np.mean(signed_areas(flat.ST, surface.F) > 0))
    return dataclasses.replace(flat, seconds={**flat.seconds, **sec}, positive_fraction=pos)
