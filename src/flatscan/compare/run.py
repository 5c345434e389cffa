"""flatscan's flattenings against the baselines on one mesh, in numbers (no I/O).

The paper's Fig. 13 compares its geodesic MDS flattening with Floater's
shape-preserving map on a face; :func:`compare_methods` does the same for
any grid mesh and any of :data:`METHODS`:

* flatscan's own (Sections IV and VI): classical scaling of the landmark
  geodesic distances, with the paper's bilinear patches or landmark MDS
  for the other vertices, each with and without SMACOF refinement
  (:func:`flatscan.core.flatten.flatten`); the landmark distances are
  computed once and shared by the four variants;
* ``classical+landmark+injective``: the landmark flattening made fold-free
  by the core's ``refine: injective`` stage (:func:`flatscan.core.flatten.refine_map`,
  :func:`flatscan.core.refine.refine_injective`; its seconds include the
  landmark flattening's; a map the refinement could not make fold-free is
  kept, its ``foldovers`` and ``status`` say so);
* the baselines of :mod:`flatscan.compare.baselines` (libigl's Tutte, LSCM,
  ARAP and SLIM, and the raw ``(u, v)`` grid).

Every method runs on the same cleaned manifold mesh
(:func:`manifold_surface`: the largest edge-connected component, the
smaller fans of pinch vertices dropped) and is measured the same way: the distortion
summary of :func:`flatscan.core.metrics.distortion_summary` (after the best
global scale), Kruskal's Stress-1 against the geodesic distances over the
landmark pairs and over one fixed random sample of vertex pairs (the same
pairs for every method), at the metric scale (the map's own metres, as in
``metrics.json``) and after the least-squares scale of the flat distances
(``*_best_scale``: a method judged on its shape, not its size), the
foldovers, the collapsed triangles, and the seconds it took. A method that
fails gives a row with its error (NaN measures) and the others are kept;
``status`` says whether a row can be ranked: ``ok``, ``flipped`` (folded
triangles), ``collapsed`` (zero-area triangles), ``non-finite`` or
``error: ...``.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from flatscan.core import (Grid, GridMesh, Settings, Surface, collapsed_triangles, flipped_triangles,
                           make_solver, signed_areas)
from flatscan.core.flatten import flatten, geodesic_level, refine_map

__all__ = ["COLUMNS", "FLATSCAN_METHODS", "INJECTIVE", "METHODS", "Comparison", "MethodResult", "compare_methods",
           "comparison_rows", "format_table", "manifold_surface"]

#: flatscan's variants: method name -> (interpolation, refine).
FLATSCAN_METHODS = {
    "classical+landmark": ("landmark", "none"),
    "classical+landmark+smacof": ("landmark", "smacof"),
    "classical+bilinear": ("bilinear", "none"),
    "classical+bilinear+smacof": ("bilinear", "smacof"),
}

#: The landmark flattening refined to a fold-free map (``refine: injective``).
INJECTIVE = "classical+landmark+injective"

#: Every method name, in table order.
METHODS = tuple(FLATSCAN_METHODS) + (INJECTIVE, "tutte-circle", "tutte-convex", "lscm", "arap", "slim", "uv-grid")

#: Columns of ``compare.csv``, in order (after ``method``).
COLUMNS = (
    "stretch_l2", "stretch_l2_uncollapsed", "stretch_linf", "area_distortion_mean", "area_distortion_p95",
    "angle_distortion_mean_deg", "angle_distortion_p95_deg", "conformal_mean", "conformal_p95",
    "stress1_landmarks", "stress1_landmarks_best_scale", "stress1_pairs", "stress1_pairs_best_scale",
    "foldovers", "collapsed", "scale", "n_triangles", "n_degenerate", "seconds", "status", "stretch_note",
)


@dataclass(frozen=True, eq=False)
class MethodResult:
    """One method's flattening and its measures.

    Attributes
    ----------
    name : str
        One of :data:`METHODS`.
    ST : ndarray, shape (n, 2), float64
        ``(s, t)`` metres of every vertex, s along u, t along v, not mirrored
        (NaN when the method failed).
    metrics : dict
        The :data:`COLUMNS` (plain Python numbers; ``status`` a string).
    error : str or None
        Why the method failed.
    """

    name: str
    ST: np.ndarray
    metrics: dict
    error: str | None = None

    @property
    def ranked(self) -> bool:
        """True when the row may be ranked (finite, no flipped or collapsed triangle)."""
        return self.metrics.get("status") == "ok"


@dataclass(frozen=True, eq=False)
class Comparison:
    """Every method on one mesh.

    Attributes
    ----------
    results : tuple of MethodResult
        In the order asked for.
    landmark_vertex : ndarray, shape (k,), int64
        The landmarks the landmark Stress-1 is measured on (flatscan's
        sub-grid, the same for every method).
    pair_i, pair_j : ndarray, shape (p,), int64
        The vertex pairs of the sampled Stress-1.
    pair_delta : ndarray, shape (p,), float64
        Their geodesic distances, metres.
    geodesic_seconds : float
        Building the solver and the landmark distances (counted in every
        flatscan method's ``seconds``, as if it ran alone).
    mesh : Surface or None
        The cleaned manifold surface every method ran on (the ``ST`` rows
        are its vertices).
    """

    results: tuple
    landmark_vertex: np.ndarray
    pair_i: np.ndarray
    pair_j: np.ndarray
    pair_delta: np.ndarray
    geodesic_seconds: float
    mesh: Surface | None = None

    def __getitem__(self, name: str) -> MethodResult:
        for r in self.results:
            if r.name == name:
                return r
        raise KeyError(name)


class _SharedDistances:
    """A geodesic solver that answers each set of sources once (shared by flatscan's variants)."""

    def __init__(self, solve, n_vertices: int):
        self._solve = solve
        self._cache: dict[bytes, np.ndarray] = {}
        self.n_vertices = int(n_vertices)

    def distances(self, sources, **kw) -> np.ndarray:
        key = np.asarray(sources, dtype=np.int64).tobytes()
        if key not in self._cache:
            self._cache[key] = self._solve(np.asarray(sources, dtype=np.int64))
        return self._cache[key]


def _distances(solver):
    """``sources -> (k, n) distances`` of a solver, inf where unreachable."""
    return lambda src: solver.distances(src, allow_unreachable=True)


def _surface(mesh) -> Surface:
    """The surface compared: a grid :class:`Surface`, or a :class:`GridMesh` made one."""
    if isinstance(mesh, GridMesh):
        return Surface("mesh", mesh.V, mesh.F, grid=Grid(mesh.vertex_pixel, mesh.pixel_vertex))
    if not isinstance(mesh, Surface):
        raise ValueError(f"mesh: expected a GridMesh, got {type(mesh).__name__}")
    if mesh.grid is None:
        raise ValueError("mesh: the baselines need a surface with a pixel grid (its (u, v) for orientation)")
    return mesh


def _check_methods(methods) -> tuple[str, ...]:
    if isinstance(methods, str):
        methods = (methods,)
    methods = tuple(methods)
    if not methods:
        raise ValueError("methods: expected at least one method")
    bad = [m for m in methods if m not in METHODS]
    if bad:
        raise ValueError(f"methods: unknown {', '.join(map(repr, bad))}; choose from {', '.join(METHODS)}")
    if len(set(methods)) != len(methods):
        raise ValueError("methods: a method is listed twice")
    return methods


def _collapsed(ST: np.ndarray, F: np.ndarray) -> int:
    """Triangles whose flat area is zero to rounding (:func:`flatscan.core.geometry.collapsed_triangles`)."""
    return int(collapsed_triangles(signed_areas(ST, F)).sum())


def manifold_surface(surface: Surface) -> Surface:
    """The cleaned manifold surface every method runs on.

    The largest edge-connected component of ``surface``, the smaller fans of
    every pinch (bow-tie) vertex dropped
    (:func:`flatscan.core.mesh.manifold.manifold_mesh` with ``pinch="drop"``,
    so each vertex keeps its own pixel). Returns ``surface`` itself when it
    is already manifold and edge-connected.
    """
    from flatscan.core.mesh.manifold import manifold_mesh

    mm = manifold_mesh(surface.F, surface.n_vertices, pinch="drop")
    if mm.n_vertices == surface.n_vertices and len(mm.F) == len(surface.F):
        return surface
    g = surface.grid
    pix = g.vertex_pixel[mm.vertex_old]
    pv = np.full(g.pixel_vertex.shape, -1, np.int64)
    pv[pix[:, 0], pix[:, 1]] = np.arange(mm.n_vertices)
    grid = Grid(pix, pv, footprint=g.footprint, jump_factor=g.jump_factor)
    return Surface(surface.name, surface.V[mm.vertex_old], mm.F, grid=grid, cleaning=surface.cleaning)


def _status(ST: np.ndarray, F: np.ndarray) -> str:
    if not np.isfinite(ST).all():
        return "non-finite"
    if _collapsed(ST, F):
        return "collapsed"
    return "flipped" if flipped_triangles(signed_areas(ST, F)).any() else "ok"


def _measure(mesh: Surface, ST, landmark_vertex, D_landmarks, pairs, seconds, collapse_ratio: float) -> dict:
    from flatscan.core import stress1, stress1_pairs
    from flatscan.core.metrics import summarize_distortion, triangle_distortion
    from flatscan.outputs.quality import flag_stretch

    status = _status(ST, mesh.F)
    if status == "non-finite":
        return _failed_row(status, seconds, len(mesh.F))
    i, j, delta = pairs
    tri = triangle_distortion(mesh.V, mesh.F, ST)
    # As metrics.json: a stretch figure carried by (nearly) collapsed triangles is no measure of the
    # map (1e12 for 35 slivers): NaN then, with the L2 over the other triangles and a note.
    flagged = flag_stretch(summarize_distortion(tri), tri, collapse_ratio)
    row = {k: (float("nan") if v is None else v) for k, v in dataclasses.asdict(flagged).items()}
    row["stretch_note"] = flagged.stretch_note or ""
    for scale, tail in (("metric", ""), ("best", "_best_scale")):
        row["stress1_landmarks" + tail] = stress1(D_landmarks, ST[landmark_vertex], scale=scale)
        row["stress1_pairs" + tail] = stress1_pairs(delta, ST, i, j, scale=scale)
    row["collapsed"] = _collapsed(ST, mesh.F)
    row["seconds"] = float(seconds)
    row["status"] = status
    return {k: row[k] for k in COLUMNS}


def _failed_row(status: str, seconds: float, n_triangles: int) -> dict:
    row = {k: float("nan") for k in COLUMNS}
    row.update(status=status, seconds=float(seconds), n_triangles=int(n_triangles), stretch_note="")
    return row


def _injective(surface: Surface, ref, settings: Settings, full_solver, shared, level):
    """The landmark flattening refined by the core's ``refine: injective``, and its seconds.

    At full resolution ``ref`` (the ``classical+landmark`` flattening) is
    refined as it is. On the multi-resolution path (``level``) the
    flattening is made again with ``refine: injective`` on the ``shared``
    distances, as ``flatscan flatten`` makes it: a surface over
    ``injective.max_vertices`` has its coarse level's map refined before the
    upsampling, which ``ref`` (made with ``refine: none``) has not. Its
    mds/interpolate seconds are then counted instead of ``ref``'s.
    """
    t = time.perf_counter()
    s = dataclasses.replace(settings, interpolation=FLATSCAN_METHODS["classical+landmark"][0], refine="injective")
    if level is not None:
        flat = flatten(surface, s, shared, level=level)
        extra = 0.0
    else:
        flat = refine_map(surface, ref, s, solver=full_solver)
        extra = ref.seconds["mds"] + ref.seconds["interpolate"]
    # Not fold-free (a scene that is no disk): the row is kept, its folds and status say so.
    return flat.ST, time.perf_counter() - t + extra


class _FullSolver:
    """``distances(sources)`` on the surface itself, by a solve function (for the refinement)."""

    def __init__(self, solve, n_vertices: int):
        self._solve, self.n_vertices = solve, int(n_vertices)

    def distances(self, sources, **kw) -> np.ndarray:
        return self._solve(np.asarray(sources, dtype=np.int64))


def compare_methods(mesh, settings: Settings = Settings(), *, methods=METHODS) -> Comparison:
    """Flatten one mesh by several methods and measure each the same way.

    Parameters
    ----------
    mesh : Surface or GridMesh
        A connected grid surface with a boundary (a :class:`GridMesh` is
        taken as a surface with its grid); every method runs on its cleaned
        manifold part (:func:`manifold_surface`, ``Comparison.mesh``).
    settings : Settings
        flatscan's options (``landmarks.grid``, ``geodesic``, ``smacof``,
        and the multi-resolution limit: above it flatscan's geodesics run
        on a coarser level, exactly as in ``flatscan flatten``);
        ``interpolation`` and ``refine`` are set by each method. The
        reference distances of the vertex-pair Stress-1 are computed on the
        surface itself: ``pair_samples`` pairs from at most 64 sources,
        seeded by ``seed``.
    methods : sequence of str, keyword-only
        Names from :data:`METHODS` (default: all).

    Returns
    -------
    Comparison
        A method that raised has a row with ``status = "error: ..."``.

    Raises
    ------
    ValueError
        On an unknown method; ImportError when a baseline is asked for and
        libigl is missing.
    """
    from flatscan.compare.baselines import BASELINES, require_igl
    from flatscan.core import pair_sample

    methods = _check_methods(methods)
    surface = _surface(mesh)
    if any(m in BASELINES for m in methods):
        require_igl()
    surface = manifold_surface(surface)

    # flatscan's geodesics, as `flatscan flatten` runs them (on a coarser level for large meshes), once:
    # the landmark distances are shared by the four variants and are the reference of every method's
    # landmark Stress-1.
    t0 = time.perf_counter()
    level = geodesic_level(surface, settings)
    target = surface if level is None else level.mesh
    solver = make_solver(settings.geodesic.method, target.V, target.F)
    shared = _SharedDistances(_distances(solver), target.n_vertices)

    def flatscan(name):
        interp, refine = FLATSCAN_METHODS[name]
        return flatten(surface, dataclasses.replace(settings, interpolation=interp, refine=refine), shared,
                       level=level)

    ref = flatscan("classical+landmark")
    geo_seconds = time.perf_counter() - t0 - ref.seconds["mds"] - ref.seconds["interpolate"]
    lm_vertex = ref.landmarks.vertex
    D_landmarks = ref.D_landmarks

    # The vertex pairs: exact geodesics on the surface itself.
    n = surface.n_vertices
    i, j = pair_sample(n, count=settings.metrics.pair_samples, seed=settings.metrics.seed,
                       n_sources=int(min(n - 1, 64)))
    src, row = np.unique(i, return_inverse=True)
    solve_full = shared._solve if level is None else _distances(make_solver(settings.geodesic.method,
                                                                            surface.V, surface.F))
    delta = solve_full(src)[row, j]
    ok = np.isfinite(delta)
    pairs = (i[ok], j[ok], delta[ok])

    uv = surface.grid.vertex_pixel[:, ::-1].astype(np.float64)
    results = []
    for name in methods:
        t = time.perf_counter()
        try:
            if name == INJECTIVE:
                ST, sec = _injective(surface, ref, settings, _FullSolver(solve_full, n), shared, level)
                seconds = geo_seconds + sec
            elif name in FLATSCAN_METHODS:
                flat = ref if name == "classical+landmark" else flatscan(name)
                ST = flat.ST
                seconds = geo_seconds + flat.seconds["mds"] + flat.seconds["interpolate"]
            else:
                ST = BASELINES[name](surface.V, surface.F, uv=uv)
                seconds = time.perf_counter() - t
            row = _measure(surface, ST, lm_vertex, D_landmarks, pairs, seconds, settings.quality.collapse_ratio)
            results.append(MethodResult(name, ST, row))
        except Exception as exc:  # noqa: BLE001 -- one failing method must not lose the others' rows
            msg = f"{type(exc).__name__}: {exc}"
            row = _failed_row(f"error: {msg}", time.perf_counter() - t, len(surface.F))
            results.append(MethodResult(name, np.full((n, 2), np.nan), row, error=msg))
    return Comparison(results=tuple(results), landmark_vertex=lm_vertex, pair_i=pairs[0], pair_j=pairs[1],
                      pair_delta=pairs[2], geodesic_seconds=geo_seconds, mesh=surface)


def comparison_rows(comparison: Comparison) -> list[dict]:
    """One dict per method: ``method`` then the :data:`COLUMNS` (for ``compare.csv``)."""
    return [{"method": r.name, **r.metrics} for r in comparison.results]


_SHORT = {
    "stretch_l2": "L2", "stretch_l2_uncollapsed": "L2_rest", "stretch_linf": "Linf", "area_distortion_mean": "area", "area_distortion_p95": "area95",
    "angle_distortion_mean_deg": "angle", "angle_distortion_p95_deg": "angle95", "conformal_mean": "conf",
    "conformal_p95": "conf95", "stress1_landmarks": "S1_lm", "stress1_pairs": "S1_pairs",
    "stress1_pairs_best_scale": "S1_pairs_best", "foldovers": "folds", "collapsed": "collapsed", "seconds": "sec",
    "status": "status",
}


def format_table(rows: list[dict]) -> str:
    """A fixed-width text table of :func:`comparison_rows` (the columns worth reading)."""
    cols = list(_SHORT)
    head = ["method"] + [_SHORT[c] for c in cols]
    body = []
    for r in rows:
        cells = [r["method"]]
        for c in cols:
            v = r[c]
            if isinstance(v, str):
                cells.append(v if len(v) <= 40 else v[:37] + "...")
            elif isinstance(v, int):
                cells.append(str(v))
            elif not np.isfinite(v):
                cells.append("inf" if v > 0 else "nan")
            elif abs(v) >= 1e4:
                cells.append(f"{v:.3g}")
            else:
                cells.append(f"{v:.4f}" if c != "seconds" else f"{v:.2f}")
        body.append(cells)
    w = [max(len(x[k]) for x in [head] + body) for k in range(len(head))]
    lines = ["  ".join(x.ljust(w[0]) if k == 0 else x.rjust(w[k]) for k, x in enumerate(cells))
             for cells in [head] + body]
    notes = [f"{r['method']}: stretch {r['stretch_note']}" for r in rows if r.get("stretch_note")]
    if notes:
        notes.append("(collapsed in these notes: flat area under quality.collapse_ratio of the surface area, "
                     "as in metrics.json; L2_rest: the L2 over the other triangles; the collapsed column: "
                     "zero flat area to rounding)")
    return "\n".join(lines + notes)
