"""flatscan's flattenings against the baselines on one mesh, in numbers (no I/O).

The paper's Fig. 13 compares its geodesic MDS flattening with Floater's
shape-preserving map on a face; :func:`compare_methods` does the same for
any grid mesh and any of :data:`METHODS`:

* flatscan's own (Sections IV and VI): classical scaling of the landmark
  geodesic distances, with the paper's bilinear patches or landmark MDS
  for the other vertices, each with and without SMACOF refinement
  (:func:`flatscan.pipeline.flatten_mesh`); the landmark distances are
  computed once and shared by the four variants;
* ``classical+landmark+injective``: the landmark flattening made fold-free
  by :func:`flatscan.refine.refine_injective` (its seconds include the
  landmark flattening's);
* the baselines of :mod:`flatscan.compare.baselines` (libigl's Tutte, LSCM,
  ARAP and SLIM, and the raw ``(u, v)`` grid).

Every method runs on the same cleaned manifold mesh
(:func:`manifold_grid_mesh`: the largest edge-connected component, the
smaller fans of pinch vertices dropped) and is measured the same way: the distortion
summary of :func:`flatscan.report.metrics.distortion_summary` (after the best
global scale), Kruskal's Stress-1 against the geodesic distances over the
landmark pairs and over one fixed random sample of vertex pairs (the same
pairs for every method; after the least-squares scale of the flat distances,
so a method is judged on its shape, not its size), the foldovers, and the
seconds it took. A method that fails gives a row with its error (NaN
measures) and the others are kept; ``status`` says whether a row can be
ranked: ``ok``, ``flipped`` (folded triangles), ``collapsed`` (zero-area
triangles), ``non-finite`` or ``error: ...``.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from flatscan.config.settings import Settings
from flatscan.mesh import GridMesh

__all__ = ["COLUMNS", "FLATSCAN_METHODS", "INJECTIVE", "METHODS", "Comparison", "MethodResult", "compare_methods",
           "comparison_rows", "format_table", "manifold_grid_mesh"]

#: flatscan's variants: method name -> (interpolation, refine).
FLATSCAN_METHODS = {
    "classical+landmark": ("landmark", "none"),
    "classical+landmark+smacof": ("landmark", "smacof"),
    "classical+bilinear": ("bilinear", "none"),
    "classical+bilinear+smacof": ("bilinear", "smacof"),
}

#: The landmark flattening refined to a fold-free map (:func:`flatscan.refine.refine_injective`).
INJECTIVE = "classical+landmark+injective"

#: Every method name, in table order.
METHODS = tuple(FLATSCAN_METHODS) + (INJECTIVE, "tutte-circle", "tutte-convex", "lscm", "arap", "slim", "uv-grid")

#: Columns of ``compare.csv``, in order (after ``method``).
COLUMNS = (
    "stretch_l2", "stretch_linf", "area_distortion_mean", "area_distortion_p95",
    "angle_distortion_mean_deg", "angle_distortion_p95_deg", "conformal_mean", "conformal_p95",
    "stress1_landmarks", "stress1_pairs", "foldovers", "collapsed", "scale", "n_triangles", "n_degenerate",
    "seconds", "status",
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
    mesh : GridMesh or None
        The cleaned manifold mesh every method ran on (the ``ST`` rows are
        its vertices).
    """

    results: tuple
    landmark_vertex: np.ndarray
    pair_i: np.ndarray
    pair_j: np.ndarray
    pair_delta: np.ndarray
    geodesic_seconds: float
    mesh: GridMesh | None = None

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


def _solver_for(mesh: GridMesh, method: str):
    """``sources -> (k, n) distances`` on ``mesh`` by fast marching or Dijkstra (inf if unreachable)."""
    from flatscan.geodesic import GeodesicSolver, dijkstra_distances

    if method == "fmm":
        fmm = GeodesicSolver(mesh.V, mesh.F)
        return lambda src: fmm.distances(src, allow_unreachable=True)
    return lambda src: dijkstra_distances(mesh.V, mesh.F, src, allow_unreachable=True)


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
    """Triangles whose flat area is below 1e-9 of the median (zero to rounding)."""
    from flatscan.texture import signed_areas

    a = np.abs(signed_areas(ST, F))
    return int(np.sum(a <= 1e-9 * float(np.median(a))))


def manifold_grid_mesh(mesh: GridMesh) -> GridMesh:
    """The cleaned manifold mesh every method runs on, as a grid mesh.

    The largest edge-connected component of ``mesh``, the smaller fans of
    every pinch (bow-tie) vertex dropped (:func:`flatscan.refine.manifold_mesh`
    with ``pinch="drop"``, so each vertex keeps its own pixel). Returns
    ``mesh`` itself when it is already manifold and edge-connected.
    """
    from flatscan.refine import manifold_mesh

    mm = manifold_mesh(mesh.F, mesh.n_vertices, pinch="drop")
    if mm.n_vertices == mesh.n_vertices and len(mm.F) == mesh.n_triangles:
        return mesh
    pix = mesh.vertex_pixel[mm.vertex_old]
    pv = np.full(mesh.shape, -1, np.int64)
    pv[pix[:, 0], pix[:, 1]] = np.arange(mm.n_vertices)
    return GridMesh(V=mesh.V[mm.vertex_old], F=mm.F, vertex_pixel=pix, pixel_vertex=pv,
                    component_sizes=mesh.component_sizes, cut_triangles=mesh.cut_triangles)


def _status(ST: np.ndarray, F: np.ndarray) -> str:
    from flatscan.texture import signed_areas

    if not np.isfinite(ST).all():
        return "non-finite"
    if _collapsed(ST, F):
        return "collapsed"
    return "flipped" if (signed_areas(ST, F) < 0).any() else "ok"


def _measure(mesh: GridMesh, ST, landmark_vertex, D_landmarks, pairs, seconds) -> dict:
    from flatscan.report.metrics import distortion_summary, stress1, stress1_pairs

    status = _status(ST, mesh.F)
    if status == "non-finite":
        return _failed_row(status, seconds, mesh.n_triangles)
    i, j, delta = pairs
    row = distortion_summary(mesh.V, mesh.F, ST)
    row["stress1_landmarks"] = stress1(D_landmarks, ST[landmark_vertex], best_scale=True)
    row["stress1_pairs"] = stress1_pairs(delta, ST, i, j, best_scale=True)
    row["collapsed"] = _collapsed(ST, mesh.F)
    row["seconds"] = float(seconds)
    row["status"] = status
    return {k: row[k] for k in COLUMNS}


def _failed_row(status: str, seconds: float, n_triangles: int) -> dict:
    row = {k: float("nan") for k in COLUMNS}
    row.update(status=status, seconds=float(seconds), n_triangles=int(n_triangles))
    return row


def _injective(mesh: GridMesh, ref, solve_full, seed: int):
    """The landmark flattening ``ref`` refined to a fold-free map, and the refinement's seconds."""
    from flatscan.refine import refine_injective
    from flatscan.refine.injective import landmark_subset

    t = time.perf_counter()
    lv = ref.landmarks.vertex
    if ref.level is None:
        D = ref.D
    else:  # multi-resolution: the geodesics ran on a coarse level; the refinement needs them on the mesh
        rows = landmark_subset(ref.D_landmarks, np.arange(len(lv)), 64, seed)
        lv = lv[rows]
        D = solve_full(lv)
    res = refine_injective(mesh.V, mesh.F, ref.ST, D, lv, seed=seed)
    if not res.fold_free:
        raise ValueError(f"refine_injective: {res.reason}")
    return res.ST, time.perf_counter() - t


def compare_methods(mesh: GridMesh, settings: Settings = Settings(), *, methods=METHODS) -> Comparison:
    """Flatten one mesh by several methods and measure each the same way.

    Parameters
    ----------
    mesh : GridMesh
        A grid mesh with a boundary; every method runs on its cleaned
        manifold part (:func:`manifold_grid_mesh`, ``Comparison.mesh``).
    settings : Settings
        flatscan's options (``landmark_grid``, ``geodesic``, ``smacof_*``,
        and the multi-resolution limit when the pipeline has one: above it
        flatscan's geodesics run on a coarser level, exactly as in
        ``flatscan flatten``); ``interpolation`` and ``refine`` are set by
        each method. The reference distances of the vertex-pair Stress-1
        are computed on the mesh itself: ``pair_samples`` pairs from at most
        64 sources, seeded by ``seed``.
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
    from flatscan import pipeline
    from flatscan.compare.baselines import BASELINES, require_igl
    from flatscan.report.metrics import pair_sample

    methods = _check_methods(methods)
    if not isinstance(mesh, GridMesh):
        raise ValueError(f"mesh: expected a GridMesh, got {type(mesh).__name__}")
    if any(m in BASELINES for m in methods):
        require_igl()
    mesh = manifold_grid_mesh(mesh)

    # flatscan's geodesics, as `flatscan flatten` runs them (on a coarser level for large meshes when
    # the pipeline has that path), once: the landmark distances are shared by the flatscan variants and
    # are the reference of every method's landmark Stress-1.
    t0 = time.perf_counter()
    level = pipeline.geodesic_level(mesh, settings) if hasattr(pipeline, "geodesic_level") else None
    target = mesh if level is None else level.mesh
    shared = _SharedDistances(_solver_for(target, settings.geodesic), target.n_vertices)
    extra = {} if level is None else {"level": level}

    def flatscan(name):
        interp, refine = FLATSCAN_METHODS[name]
        # geodesic="fmm" makes flatten_mesh ask `shared`, which runs the method asked for
        s = dataclasses.replace(settings, interpolation=interp, refine=refine, geodesic="fmm")
        return pipeline.flatten_mesh(mesh, s, solver=shared, **extra)

    ref = flatscan("classical+landmark")
    ref_seconds = ref.seconds["mds"] + ref.seconds["interpolate"]
    geo_seconds = time.perf_counter() - t0 - ref_seconds
    lm_vertex = ref.landmarks.vertex
    D_landmarks = ref.D_landmarks

    # The vertex pairs: exact geodesics on the mesh itself.
    i, j = pair_sample(mesh.n_vertices, count=settings.pair_samples, seed=settings.seed,
                       n_sources=int(min(mesh.n_vertices - 1, 64)))
    src, row = np.unique(i, return_inverse=True)
    solve_full = shared._solve if level is None else _solver_for(mesh, settings.geodesic)
    delta = solve_full(src)[row, j]
    ok = np.isfinite(delta)
    pairs = (i[ok], j[ok], delta[ok])

    uv = mesh.vertex_pixel[:, ::-1].astype(np.float64)
    results = []
    for name in methods:
        t = time.perf_counter()
        try:
            if name == INJECTIVE:
                ST, sec = _injective(mesh, ref, solve_full, settings.seed)
                seconds = geo_seconds + ref_seconds + sec
            elif name in FLATSCAN_METHODS:
                flat = ref if name == "classical+landmark" else flatscan(name)
                ST = flat.ST
                seconds = geo_seconds + flat.seconds["mds"] + flat.seconds["interpolate"]
            else:
                ST = BASELINES[name](mesh.V, mesh.F, uv=uv)
                seconds = time.perf_counter() - t
            results.append(MethodResult(name, ST, _measure(mesh, ST, lm_vertex, D_landmarks, pairs, seconds)))
        except Exception as exc:  # noqa: BLE001 -- one failing method must not lose the others' rows
            msg = f"{type(exc).__name__}: {exc}"
            row = _failed_row(f"error: {msg}", time.perf_counter() - t, mesh.n_triangles)
            results.append(MethodResult(name, np.full((mesh.n_vertices, 2), np.nan), row, error=msg))
    return Comparison(results=tuple(results), landmark_vertex=lm_vertex, pair_i=pairs[0], pair_j=pairs[1],
                      pair_delta=pairs[2], geodesic_seconds=geo_seconds, mesh=mesh)


def comparison_rows(comparison: Comparison) -> list[dict]:
    """One dict per method: ``method`` then the :data:`COLUMNS` (for ``compare.csv``)."""
    return [{"method": r.name, **r.metrics} for r in comparison.results]


_SHORT = {
    "stretch_l2": "L2", "stretch_linf": "Linf", "area_distortion_mean": "area", "area_distortion_p95": "area95",
    "angle_distortion_mean_deg": "angle", "angle_distortion_p95_deg": "angle95", "conformal_mean": "conf",
    "conformal_p95": "conf95", "stress1_landmarks": "S1_lm", "stress1_pairs": "S1_pairs",
    "foldovers": "folds", "collapsed": "collapsed", "seconds": "sec", "status": "status",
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
    return "\n".join(lines)
