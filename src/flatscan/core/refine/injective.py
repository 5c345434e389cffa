"""Injective stress refinement: a fold-free flat map that keeps flatscan's objective.

The landmark-MDS map (:func:`flatscan.interpolate.landmark_st`) has the
lowest geodesic stress of the flattenings we measured, but near a boundary
every landmark's geodesic arrives from the same side, the map is nearly
rank-1 there and triangles fold. :func:`refine_injective` minimises

    E(X) = sum_{l, i} (|x_i - x_{v_l}| - D_{l i})^2 / sum D^2
           + mu * sum_t A_t (|J_t|^2 + |J_t^-1|^2 - 4) / sum_t A_t

over the flat positions ``X``: the first term is Kruskal's raw stress (the
square of Stress-1) over the landmark -> vertex geodesic distances the
pipeline already has (Section IV's objective, here over every vertex); the
second is the symmetric Dirichlet energy of the per-triangle Jacobians
``J_t`` (surface -> plane), zero for an isometry and infinite when a
triangle collapses (with the default ``barrier="sander"``, Sander's L2
stretch instead). A triangle far larger than the triangles around it (a
chord across a curved border, :mod:`flatscan.core.refine.weights`) keeps
the barrier with a negligible weight. The boundary is free. The minimisation starts from a
fold-free map (the given one if it has no flipped triangle, else a Tutte
embedding, :mod:`flatscan.core.refine.start`) and every step is cut below the
first time any triangle's signed area would reach zero (Smith and Schaefer,
"Bijective parameterization with free boundaries", SIGGRAPH 2015), so every
iterate, the result included, is locally injective. Globally too with
``boundary="barrier"``, by the same paper's boundary barrier
(:mod:`flatscan.core.refine.boundary`): the start's boundary crossings are
first uncurled locally, then no step brings a boundary vertex onto a
boundary edge.

The minimiser is L-BFGS preconditioned by a fixed sparse matrix (the
stress term's diagonal plus the barrier's Hessian at an isometry, a
cotangent Laplacian), factorised once by SuperLU; energy, gradient and step
bound are numba kernels (:mod:`flatscan.core.refine._kernels`).

Stress is measured over all landmark rows when there are at most
``max_landmarks``; otherwise over that many of them, chosen by farthest-point
sampling on their own geodesic distances (deterministic, from ``seed``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from flatscan.core.geometry import signed_areas
from flatscan.core.refine import _kernels as K
from flatscan.core.refine._newton import Hessian, newton
from flatscan.core.refine.boundary import BarrierEnergy, BoundaryBarrier, separate_boundary
from flatscan.core.refine.overlap import boundary_overlaps
from flatscan.core.refine._solver import Energy, preconditioner, untangle
from flatscan.core.mesh.topology import boundary_edges, boundary_loops
from flatscan.core.refine.start import convex_outline, tutte_start
from flatscan.core.refine.weights import OUTLIER_AREA, barrier_weights

__all__ = ["InjectiveResult", "REPAIR_DISTORTION", "landmark_subset", "refine_injective", "rest_frames"]

#: Symmetric Dirichlet energy (4 at an isometry) above which a triangle of the given map is repaired
#: locally before the global refinement, like a fold: on the Biwi face 4 % of the landmark map's
#: triangles are above it and hold all but 1e-5 of its L2 stretch; 90 % of them are below 4.4.
REPAIR_DISTORTION = 20.0
# Newton steps per factorisation of the Hessian at most (the later ones solved by CG preconditioned by
# it, refactorised when CG slows down: flatscan.core.refine._newton): on the bunny range grid 3
# factorisations in 11 steps; with the lagged factor as the Hessian and 3 it took 13 in 20.
_REUSE = 1000
# Vertex pairs of the never-worse rule's Stress-1: metrics.json's sample (MetricsSettings.pair_samples, seed 0)
_PAIRS = 20000


@dataclass(frozen=True, eq=False)
class InjectiveResult:
    """Output of :func:`refine_injective`.

    Attributes
    ----------
    ST : ndarray, shape (n, 2), float64
        Flat positions ``(s, t)``, metres. Locally injective (every signed
        area positive) when ``fold_free``.
    iterations : int
        Optimisation steps taken (untangling included).
    energy : ndarray, shape (iterations - untangle_iterations + 1,), float64
        Total energy ``E`` at the fold-free start and after every later step.
    stress_initial, stress_final : float
        Stress-1 over the refinement's landmark -> vertex pairs (no
        rescaling) of ``ST0`` and of ``ST``.
    min_area : ndarray, shape (len(energy),), float64
        Smallest signed triangle area (m^2) of every iterate from the
        fold-free start on; all positive when ``fold_free``.
    seconds : float
    start : str
        ``"given"`` (``ST0`` was fold-free and nowhere nearly collapsed),
        ``"repaired"`` (``ST0`` with its folds and nearly collapsed triangles
        repaired locally, :func:`_start`), ``"untangled"`` (``ST0`` with
        its folds removed), ``"tutte"`` (a Tutte/Floater embedding, see
        :func:`_tutte`) or ``"none"`` (no fold-free start was found).
    untangle_iterations : int
        Steps spent removing the folds of ``ST0``.
    converged : bool
        The relative energy decrease fell below ``tol``.
    fold_free : bool
        No triangle of ``ST`` is flipped or collapsed.
    reason : str
        Why the refinement stopped, or why no fold-free map was reached.
    landmarks : int
        Landmark rows of the stress term (at most ``max_landmarks``).
    vertices : int
        Vertices of the mesh the refinement ran on (0: not set).
    on : str
        ``"mesh"`` (the surface itself) or ``"geodesic level"`` (its coarse
        level, the map then upsampled; :func:`flatscan.core.refine.stage.refine_level`).
    boundary_overlaps : int
        Pairs of boundary edges of ``ST`` that cross
        (:func:`flatscan.core.refine.overlap.boundary_overlaps`); 0 with
        ``fold_free``: the map is globally injective.
    """

    ST: np.ndarray
    iterations: int
    energy: np.ndarray
    stress_initial: float
    stress_final: float
    min_area: np.ndarray
    seconds: float
    start: str
    untangle_iterations: int
    converged: bool
    fold_free: bool
    reason: str
    landmarks: int = 0
    vertices: int = 0
    on: str = "mesh"
    boundary_overlaps: int = 0


def _check(V, F, ST0, D, landmark_vertex):
    V = np.ascontiguousarray(V, dtype=np.float64)
    if V.ndim != 2 or V.shape[1] != 3 or not np.isfinite(V).all():
        raise ValueError(f"V: expected finite coordinates of shape (n, 3), got shape {V.shape}")
    n = len(V)
    F = np.asarray(F)
    if F.ndim != 2 or F.shape[1] != 3 or len(F) == 0 or not np.issubdtype(F.dtype, np.integer):
        raise ValueError(f"F: expected an integer array of shape (m, 3), m >= 1, got {F.dtype} {F.shape}")
    F = np.ascontiguousarray(F, dtype=np.int64)
    if F.min() < 0 or F.max() >= n:
        raise ValueError(f"F: vertex indices must lie in [0, {n}), got [{F.min()}, {F.max()}]")
    ST0 = np.ascontiguousarray(ST0, dtype=np.float64)
    if ST0.shape != (n, 2) or not np.isfinite(ST0).all():
        raise ValueError(f"ST0: expected finite values of shape ({n}, 2), got shape {ST0.shape}")
    D = np.asarray(D, dtype=np.float64)
    if D.ndim != 2 or D.shape[1] != n or D.shape[0] < 3:
        raise ValueError(f"D: expected shape (k, {n}) with k >= 3, got {D.shape}")
    if not np.isfinite(D).all() or (D < 0).any():
        raise ValueError("D: expected finite, non-negative distances")
    lv = np.asarray(landmark_vertex)
    if lv.shape != (len(D),) or not np.issubdtype(lv.dtype, np.integer):
        raise ValueError(f"landmark_vertex: expected an integer array of shape ({len(D)},), got {lv.dtype} {lv.shape}")
    if lv.min() < 0 or lv.max() >= n:
        raise ValueError(f"landmark_vertex: ids must lie in [0, {n}), got [{lv.min()}, {lv.max()}]")
    return V, F, ST0, D, lv.astype(np.int64)


def rest_frames(V: np.ndarray, F: np.ndarray):
    """Rest frames of the triangles of a surface.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
    F : ndarray, shape (m, 3), int64

    Returns
    -------
    R : ndarray, shape (m, 2, 2), float64
        ``J = [x1 - x0, x2 - x0] R`` is the Jacobian (surface -> plane) of a
        flat triangle ``x0, x1, x2`` in an orthonormal frame of the 3D
        triangle, oriented so a faithful flattening has ``det J > 0``.
    A : ndarray, shape (m,), float64
        Surface areas, m^2.
    """
    with np.errstate(invalid="ignore", divide="ignore"):  # zero-area triangles: refused by the callers
        e1 = V[F[:, 1]] - V[F[:, 0]]
        e2 = V[F[:, 2]] - V[F[:, 0]]
        l1 = np.linalg.norm(e1, axis=1)
        nrm = np.cross(e1, e2)
        A2 = np.linalg.norm(nrm, axis=1)
        ex = e1 / l1[:, None]
        ey = np.cross(nrm / A2[:, None], ex)
        q = np.einsum("ij,ij->i", e2, ex)
        h = np.einsum("ij,ij->i", e2, ey)  # = A2 / l1 > 0: the rest triangle is counter-clockwise
        # Rest edge matrix P = [[l1, q], [0, h]]; R = P^-1.
        R = np.zeros((len(F), 2, 2))
        R[:, 0, 0] = 1.0 / l1
        R[:, 0, 1] = -q / (l1 * h)
        R[:, 1, 1] = 1.0 / h
    return R, 0.5 * A2


def landmark_subset(D: np.ndarray, lv: np.ndarray, count: int, seed: int = 0) -> np.ndarray:
    """Rows of ``D`` the refinement's stress uses.

    Parameters
    ----------
    D : ndarray, shape (k, n), float64
        Landmark -> vertex geodesic distances.
    lv : ndarray, shape (k,), int64
        Vertex id of each landmark.
    count : int
    seed : int
        Picks the first landmark.

    Returns
    -------
    ndarray, shape (min(k, count),), int64
        All rows when ``k <= count``, else ``count`` rows by farthest-point
        sampling on the landmarks' mutual distances, sorted.
    """
    k = len(lv)
    if k <= count:
        return np.arange(k)
    Dl = 0.5 * (D[:, lv] + D[:, lv].T)
    rows = [int(np.random.default_rng(seed).integers(k))]
    near = Dl[rows[0]].copy()
    for _ in range(count - 1):
        r = int(np.argmax(near))
        rows.append(r)
        near = np.minimum(near, Dl[r])
    return np.sort(np.asarray(rows, np.int64))


def _stress1(X, lv, D):
    return float(np.sqrt(K.stress_energy(np.ascontiguousarray(X), lv, D, 1.0 / float(np.sum(D * D)))))


def _tutte(V, F, ST0):
    """A Tutte start, or (None, why not).

    First Floater's shape-preserving map: the outer loop on the convex hull
    of its ``ST0`` positions, mean value weights inside; if that folds
    (collinear boundary triangles), Tutte's uniform map with the outer loop
    on a circle, which cannot fold on a disk with holes.
    """
    loops = boundary_loops(F)
    if not loops:
        return None, "the mesh is closed (no boundary loop): cut it open first"
    try:  # a singular system means some vertex is not tied to the outer loop: no embedding either way
        outline = convex_outline(ST0[loops[0]]) if len(loops[0]) >= 3 else None
        if outline is not None:
            X = tutte_start(V, F, loops, outer_positions=outline, weights="mean-value")
            if (signed_areas(X, F) > 0).all():
                return X, ""
        X = tutte_start(V, F, loops)
    except RuntimeError as exc:
        return None, f"the Tutte embedding failed ({exc}): is the mesh connected and manifold?"
    n_edges = len(np.unique(np.sort(np.vstack([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1), axis=0))
    chi = len(V) - n_edges + len(F)
    bad = int((signed_areas(X, F) <= 0).sum())
    if bad:
        what = "" if chi + len(loops) == 2 else (f" (Euler characteristic {chi} with {len(loops)} boundary loops: "
                                                 "not a disk with holes)")
        return None, f"the Tutte embedding folds {bad} triangles{what}"
    return X, ""


def _start(V, F, R, ST0, init, energy, make_lu, budget, weight):
    """A fold-free start: (X or None, its name, iterations spent, why none).

    Local first: the folds of ``ST0`` and its nearly collapsed triangles
    (symmetric Dirichlet energy over :data:`REPAIR_DISTORTION`) are repaired
    with every other vertex pinned (:func:`flatscan.core.refine.local.unfold_local`);
    only what that leaves folded is untangled globally, and only what that
    cannot unfold starts from Tutte.
    """
    from flatscan.core.refine.local import Anchor, unfold_local

    used = 0
    if init != "tutte":
        anchor = Anchor(energy.lv, energy.D, energy.w, energy.mu * energy.area_scale)
        X, _, left, freed = unfold_local(V, F, ST0, max_distortion=REPAIR_DISTORTION, anchor=anchor, weight=weight,
                                         polish_limit=len(V) // 10)
        if K.min_det(X, F, R) > 0:
            return X, ("given" if freed == 0 else "repaired"), 0, ""
        X, used = untangle(X.copy(), energy, make_lu(), F, R, budget)
        if X is not None:
            return X, "untangled", used, ""
        if init == "untangle":
            return None, "none", used, f"untangling ST0 did not remove every fold in {used} iterations"
    X, why = _tutte(V, F, ST0)
    return X, ("tutte" if X is not None else "none"), used, why


def _vertex_pairs(lv, D):
    """metrics.json's vertex-pair sample (:func:`flatscan.core.metrics.sample_pairs_stress` with the landmark rows
    known): ``(i, j, delta)``, the pairs and their geodesic distances."""
    from flatscan.core.metrics.stress import pair_sample

    n = D.shape[1]
    i, j = pair_sample(n, count=_PAIRS, seed=0, n_sources=int(min(n - 1, 64)), candidates=lv)
    first = np.full(n, -1, np.int64)
    first[lv[::-1]] = np.arange(len(lv))[::-1]  # the first row of each landmark vertex
    return i, j, D[first[i], j]


def _measured(V, F, X, samples, sampled, overlaps=True):
    """``((folds, boundary overlaps), Stress-1 over each of ``samples``, Sander's L2 stretch)`` of a map, as
    metrics.json ranks them (overlaps 0 unless ``overlaps``).

    ``samples``: ``(lv, D)`` (the stress's own landmark -> vertex pairs) and ``(i, j, delta)``
    (:func:`_vertex_pairs`, metrics.json's vertex pairs). The L2 over the ``sampled`` triangles (weight 1
    in the barrier, :mod:`flatscan.core.refine.weights`): the exact unrolling of a cylinder patch has L2
    2,878 over all its triangles, the hull's chords included.
    """
    from flatscan.core.geometry import folded_triangles
    from flatscan.core.metrics import distortion_summary, stress1_pairs

    (lv, D), (i, j, delta) = samples
    Fs = F if sampled.all() else F[sampled]
    crossings = boundary_overlaps(X, F) if overlaps else 0
    return ((len(folded_triangles(X, F)), crossings), (_stress1(X, lv, D), stress1_pairs(delta, X, i, j)),
            float(distortion_summary(V, Fs, X)["stretch_l2"]))


def _better(a, b) -> bool:
    """Whether measures ``a`` beat ``b``: fewer folds (then fewer boundary overlaps), or as few with a lower
    Stress-1 at no worse L2.

    Lower on either pair sample: the landmark pairs alone kept the repaired map of a cylinder patch (seed 0,
    whose geodesics run 14 % of the extent short through the hull's chords; 1.78 % off the exact unrolling,
    the global result 0.61 %), metrics.json's pairs alone that of the RealSense face (L2 1.0244, the global
    result 1.0058 at a Stress-1 higher by 0.2 %); a result higher on both (the issue's cylinder: 0.026
    against 0.0032) is never written.
    """
    lower = a[1][0] < b[1][0] or a[1][1] < b[1][1]
    return a[0] < b[0] or (a[0] == b[0] and lower and a[2] <= b[2])


def _boundary_start(V, F, X, energy, mu):
    """``boundary="barrier"``: the fold-free start ``X`` uncurled, the energy to minimise and its Newton Hessian.

    A start whose boundary crosses itself is uncurled locally
    (:func:`flatscan.core.refine.boundary.separate_boundary`), then the
    barrier keeps it apart from the first step (there the guard alone would
    stop where the boundary first meets itself: on the bunny range grid at
    L2 1.0103, the barrier 1.0043). A start that never crossed runs under the
    guard alone, as with ``boundary="guard"`` (the barrier resumed at the
    guard's contact instead took biwi-face-0 from Stress-1 0.02737 to 0.02757).
    Returns ``(X, energy, None, "")`` for that one; else the fourth item is a note for the reason.
    """
    X, crossed, left = separate_boundary(V, F, X)
    if not crossed:
        return X, energy, None, ""
    bar = BoundaryBarrier(F, X, mu / len(F))
    note = (f"; the start's {crossed} boundary crossings uncurled locally ({left} left, kept out of the "
            "boundary barrier)" if left else f"; the start's {crossed} boundary crossings uncurled locally")
    return X, BarrierEnergy(energy, bar), Hessian(F, len(X), extra=bar.pattern_triangles()), note


def refine_injective(V, F, ST0, D, landmark_vertex, *, mu: float = 0.4, max_iter: int = 300,
                     tol: float = 1e-5, max_landmarks: int = 64, seed: int = 0,
                     init: str = "auto", barrier: str = "sander",
                     outlier_area: float | None = OUTLIER_AREA, boundary: str = "guard") -> InjectiveResult:
    """Fold-free refinement of a flattening (see the module docstring for the energy).

    Parameters
    ----------
    V : array_like, shape (n, 3), float64
        Vertex positions, x/y/z metres.
    F : array_like, shape (m, 3), int
        Triangles of a connected manifold mesh (:func:`flatscan.core.mesh.manifold_mesh`),
        counter-clockwise in the package's convention (positive signed area
        in ``(s, t)`` for a faithful flattening; see
        :func:`flatscan.core.geometry.signed_areas`).
    ST0 : array_like, shape (n, 2), float64
        The flattening to refine, ``(s, t)`` metres (e.g. landmark MDS).
    D : array_like, shape (k, n), float64
        Geodesic distance from each landmark to every vertex, metres.
    landmark_vertex : array_like, shape (k,), int
        Vertex id of each landmark (row of ``D``).
    mu : float, keyword-only
        Weight of the symmetric Dirichlet barrier relative to the squared
        Stress-1 (> 0).
    max_iter : int, keyword-only
        Maximum optimisation steps.
    tol : float, keyword-only
        Stop when one step lowers the energy by less than ``tol`` times it.
    max_landmarks : int, keyword-only
        At most this many landmark rows enter the stress (farthest-point
        subset, see the module docstring).
    seed : int, keyword-only
        Seed of the farthest-point subset's first landmark.
    init : {"auto", "untangle", "tutte"}, keyword-only
        ``"auto"``: start from ``ST0`` when it is fold-free, else from ``ST0``
        untangled (a regularised barrier, see :func:`flatscan.core.refine._solver.untangle`; at most
        ``max_iter // 2`` steps), else from a Tutte embedding (holes
        filled; Floater's map with the outer loop on the convex hull of its
        ``ST0`` positions, else Tutte's with a circle,
        :func:`flatscan.core.refine.start.tutte_start`). ``"untangle"``:
        never Tutte. ``"tutte"``: always Tutte.
    outlier_area : float or None, keyword-only
        A triangle over this many times the median area of the triangles
        around it stays in the barrier without weight
        (:mod:`flatscan.core.refine.weights`); None: every triangle weighs
        its area (an atlas chart's: a mesh's triangles may legitimately
        differ that much, and a chart is judged on all of them).
    boundary : {"guard", "barrier"}, keyword-only
        ``"guard"``: only a step that would make a start without crossings
        cross is refused (the line search's lazy guard; a start that crosses
        keeps its crossings and may gain more). ``"barrier"``: the fold-free
        start's boundary crossings are uncurled locally
        (:func:`flatscan.core.refine.boundary.separate_boundary`), then a
        boundary barrier keeps every boundary vertex off every boundary edge
        (:class:`flatscan.core.refine.boundary.BoundaryBarrier`; the guard
        stays on), and the never-worse rule counts boundary overlaps after folds.

    Returns
    -------
    InjectiveResult
        With ``fold_free=False`` and ``ST = ST0`` when no fold-free start
        exists (``reason`` says why); never a map with a new fold.

    Raises
    ------
    ValueError
        On bad arrays or options.
    """
    t0 = time.perf_counter()
    V, F, ST0, D, lv = _check(V, F, ST0, D, landmark_vertex)
    if not (isinstance(mu, (int, float)) and mu > 0 and np.isfinite(mu)):
        raise ValueError(f"mu: expected a positive number, got {mu!r}")
    for name, val, lo in (("max_iter", max_iter, 0), ("max_landmarks", max_landmarks, 3), ("seed", seed, 0)):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < lo:
            raise ValueError(f"{name}: expected an integer >= {lo}, got {val!r}")
    if outlier_area is not None and not (isinstance(outlier_area, (int, float)) and outlier_area >= 1):
        raise ValueError(f"outlier_area: expected a number >= 1 or None, got {outlier_area!r}")
    if not (isinstance(tol, (int, float)) and tol >= 0):
        raise ValueError(f"tol: expected a non-negative number, got {tol!r}")
    if init not in ("auto", "untangle", "tutte"):
        raise ValueError(f"init: expected 'auto', 'untangle' or 'tutte', got {init!r}")
    if barrier not in ("dirichlet", "sander"):
        raise ValueError(f"barrier: expected 'dirichlet' or 'sander', got {barrier!r}")
    if boundary not in ("guard", "barrier"):
        raise ValueError(f"boundary: expected 'guard' or 'barrier', got {boundary!r}")
    R, A = rest_frames(V, F)
    if not (A > 0).all():
        raise ValueError(f"V: {int((A <= 0).sum())} triangles have zero surface area")
    rows = landmark_subset(D, lv, int(max_landmarks), int(seed))
    Ds, lvs = np.ascontiguousarray(D[rows]), np.ascontiguousarray(lv[rows])
    s0 = _stress1(ST0, lvs, Ds)
    w = 1.0 / float(np.sum(Ds * Ds))
    weight = barrier_weights(A, F, outlier_area)  # triangles far larger than their neighbours: no pull (core.refine.weights)
    sampled = weight == 1.0
    Ab = A * weight / float(A[sampled].sum())
    energy = Energy(F, R, Ab, lvs, Ds, w, float(mu), barrier)
    energy.area_scale = 1.0 / float(A[sampled].sum())
    energy.Fa = np.ascontiguousarray(F[sampled])
    energy.a_untangle = A / float(A[sampled].sum())
    X, start, used, why = _start(V, F, R, ST0, init, energy, lambda: preconditioner(F, R, float(mu) * Ab, lvs, len(V), w),
                                 int(max_iter) // 2, weight)
    if X is None:
        a0 = float(signed_areas(ST0, F).min())
        return InjectiveResult(ST=ST0.copy(), iterations=used, energy=np.zeros(0), stress_initial=s0,
                               stress_final=s0, min_area=np.array([a0]), seconds=time.perf_counter() - t0,
                               start="none", untangle_iterations=used, converged=False, fold_free=False,
                               reason=f"no fold-free start: {why}", landmarks=len(lvs), vertices=len(V),
                               boundary_overlaps=boundary_overlaps(ST0, F))
    edges = boundary_edges(F)
    X, run_energy, hessian, note = (_boundary_start(V, F, X, energy, float(mu)) if boundary == "barrier"
                                    else (X, energy, None, ""))
    base = X if start in ("given", "repaired") else ST0
    # when the minimum would run the boundary over itself (and X does not), the steps from the first one that
    # did are searched again refusing every step that would (the result is then globally injective, stopped
    # where two parts of the boundary meet, or deflected by the barrier): newton's lazy guard, the guarded run
    # without its common start. A start near the result (the given or repaired map) with a clean boundary is
    # guarded from its first step: its path does not cross and clear again as a Tutte start's does, and the
    # lazy guard's rerun from the last contact repeated 5 of biwi-face-0's 14 steps (guarded: 9, the same map)
    near = start in ("given", "repaired") and boundary_overlaps(X, F, edges) == 0
    Y, hist, amin, converged, reason = newton(X, run_energy, F, int(max_iter) - used, float(tol), reuse=_REUSE,
                                              admissible=lambda Z: boundary_overlaps(Z, F, edges) == 0,
                                              lazy=not near, hessian=hessian, far=start == "tutte")
    reason += note
    samples = (lvs, Ds), _vertex_pairs(lv, D)
    rank = boundary == "barrier"  # (the guard alone ranks by folds only)
    mb, my = _measured(V, F, base, samples, sampled, rank), _measured(V, F, Y, samples, sampled, rank)
    if not _better(my, mb):
        # never worse: the global result is written only when it beats the start, measured as metrics.json does
        what = "the locally repaired map" if start == "repaired" else "the given map"
        reason += (f"; kept {what}: the global refinement's Stress-1 {my[1][0]:.5f} (landmark pairs), "
                   f"{my[1][1]:.5f} (vertex pairs), L2 {my[2]:.5f}, {my[0][0]} folds and {my[0][1]} boundary overlaps "
                   f"do not beat its {mb[1][0]:.5f}, {mb[1][1]:.5f}, {mb[2]:.5f}, {mb[0][0]} and {mb[0][1]}")
        Y = base
    if not sampled.all():
        reason += (f"; {int((~sampled).sum())} triangles over {outlier_area:g} times the area of the triangles around "
                   "them (spans across the surface, not samples of it) kept in the barrier without weight")
    fold_free = bool(signed_areas(Y, F).min() > 0)
    return InjectiveResult(ST=Y, iterations=used + len(hist) - 1, energy=hist, stress_initial=s0,
                           stress_final=_stress1(Y, lvs, Ds), min_area=amin, seconds=time.perf_counter() - t0,
                           start=start, untangle_iterations=used, converged=converged, fold_free=fold_free,
                           reason=reason, landmarks=len(lvs), vertices=len(V),
                           boundary_overlaps=boundary_overlaps(Y, F, edges))
