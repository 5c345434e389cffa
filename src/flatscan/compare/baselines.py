"""Baseline flatteners from libigl, behind one small interface.

The paper compares its geodesic MDS flattening with Floater's
"shape preserving" parameterisation (Section I and Fig. 13): the boundary
vertices are fixed on a convex polygon and every interior vertex is a convex
combination of its neighbours. The baselines here are the standard
parameterisations of that family and after it, all computed by libigl's
Python bindings (``pip install flatscan[compare]``), not by hand-written
solvers:

* :func:`flatten_tutte` -- Tutte/Floater-style fixed-boundary map: the
  boundary loop fixed to a circle or to the convex hull of the boundary
  projected on its best-fit plane, interior vertices harmonic (cotangent
  weights, ``igl.harmonic``) or barycentres of their neighbours (Tutte's
  uniform weights, on ``igl.adjacency_matrix``);
* :func:`flatten_lscm` -- least-squares conformal maps (Levy et al. 2002),
  two boundary vertices pinned (``igl.lscm``);
* :func:`flatten_arap` -- as-rigid-as-possible parameterisation (Liu et al.
  2008), started from the harmonic circle map (``igl.arap_precomputation``
  / ``igl.arap_solve``);
* :func:`flatten_slim` -- scalable locally injective maps (Rabinovich et al.
  2017) minimising the symmetric Dirichlet energy with a free boundary,
  started from a Tutte embedding (``igl.slim_precompute`` / ``igl.slim_solve``);
* :func:`flatten_uv_grid` -- the raw ``(u, v)`` pixel grid itself, the
  texture a range scanner gives for free (no libigl).

The boundary loop of the fixed-boundary maps is the mesh's *longest* loop
(:func:`flatscan.core.mesh.manifold.boundary_loops`; ``igl.boundary_loop``
returns one loop, on real scans often a fragment of the outer one). Run
them on a cleaned manifold mesh (:func:`flatscan.core.mesh.manifold.manifold_mesh`).

Every function takes ``V (n, 3)`` x/y/z metres and ``F (m, 3)``
(counter-clockwise in ``(u, v)`` for a grid mesh) and returns
``ST (n, 2)`` float64 in metres, fitted to the surface like flatscan's own
flattenings (:func:`fit_to_surface`): scaled so the flat area equals the
surface area (the best global scale of :mod:`flatscan.core.metrics`),
never mirrored (positive total signed area for ``F``'s winding) and, when
the vertices' ``uv`` grid positions are given, rotated so ``s`` runs along
``u`` and ``t`` along ``v`` (:func:`flatscan.core.mds.orient`).
"""

from __future__ import annotations

import numpy as np

from flatscan.core import check_mesh, signed_areas, surface_area

__all__ = ["BASELINES", "fit_to_surface", "flatten_arap", "flatten_lscm", "flatten_slim", "flatten_tutte",
           "flatten_uv_grid", "require_igl"]


def require_igl():
    """Import libigl's Python bindings, or fail with an actionable message.

    Returns
    -------
    module
        ``igl``.

    Raises
    ------
    ImportError
        When ``libigl`` is not installed.
    """
    try:
        import igl
    except ImportError as exc:  # pragma: no cover -- igl is installed where the tests run
        raise ImportError(
            "the baseline flatteners need libigl's Python bindings: pip install 'flatscan[compare]' "
            "(or pip install libigl)") from exc
    return igl


def _check_vf(V, F) -> tuple[np.ndarray, np.ndarray]:
    return check_mesh(V, F, repeated="allow", unreferenced="error")


def _signed_area_total(ST: np.ndarray, F: np.ndarray) -> float:
    return float(signed_areas(ST, F).sum())


def fit_to_surface(V, F, ST, *, uv=None) -> np.ndarray:
    """Scale, un-mirror and orient a parameterisation like flatscan's flattenings.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        Vertex positions, x/y/z metres.
    F : ndarray, shape (m, 3), int64
        Triangles; for a grid mesh counter-clockwise in ``(u, v)``.
    ST : ndarray, shape (n, 2), float64
        A parameterisation of any scale, rotation and handedness.
    uv : ndarray, shape (n, 2), float64, optional, keyword-only
        ``(u, v) = (col, row)`` of every vertex (``GridMesh.vertex_pixel[:, ::-1]``).

    Returns
    -------
    ndarray, shape (n, 2), float64
        ``(s, t)`` metres: times ``c = sqrt(surface area / |flat area|)``
        (so the total flat and surface areas agree), mirrored if its total
        signed area for ``F`` was negative, and -- with ``uv`` -- rotated
        by :func:`flatscan.core.mds.orient` (centroid at the origin, s along u,
        t along v). Without ``uv`` it is only centred.
    """
    V, F = _check_vf(V, F)
    ST = np.asarray(ST, dtype=np.float64)
    if ST.shape != (len(V), 2):
        raise ValueError(f"ST: expected shape ({len(V)}, 2), got {ST.shape}")
    if not np.isfinite(ST).all():
        raise ValueError("ST: expected finite coordinates")
    signed = _signed_area_total(ST, F)
    flat = abs(signed)
    if not flat > 0:
        raise ValueError("ST: the parameterisation has zero total area")
    out = (ST - ST.mean(axis=0)) * np.sqrt(surface_area(V, F) / flat)
    if signed < 0:
        out[:, 0] = -out[:, 0]
    if uv is not None:
        from flatscan.core.mds import orient

        uv = np.asarray(uv, dtype=np.float64)
        if uv.shape != (len(V), 2):
            raise ValueError(f"uv: expected shape ({len(V)}, 2), got {uv.shape}")
        out = orient(out, uv)
    return out


def _boundary_loop(igl, F: np.ndarray) -> np.ndarray:
    """The longest boundary loop (``igl`` is unused: its ``boundary_loop`` may return a fragment)."""
    from flatscan.core.mesh.topology import boundary_loops

    loops = boundary_loops(F)
    loop = loops[0] if loops else np.zeros(0, np.int64)
    if len(loop) < 3:
        raise ValueError("F: the mesh has no boundary loop (a closed surface cannot be flattened without a cut)")
    return loop


def _plane_coordinates(P: np.ndarray) -> np.ndarray:
    """Project points (k, 3) on their best-fit (least-squares) plane: (k, 2)."""
    c = P - P.mean(axis=0)
    _, _, Vt = np.linalg.svd(c, full_matrices=False)
    return c @ Vt[:2].T


def _convex_boundary(V: np.ndarray, loop: np.ndarray) -> np.ndarray:
    """Positions on the convex hull of the projected boundary, one per loop vertex.

    The boundary loop is projected on its best-fit plane; the loop vertices
    that are corners of the hull keep their projected positions when they
    occur along the loop in the hull's cyclic order (the usual case), and
    the loop vertices between two corners are spread over the hull edge by
    arc length. Otherwise the whole loop is spread over the hull perimeter
    by arc length, starting at a corner. Either way the boundary is a convex
    polygon traversed once, in the loop's own sense of rotation.
    """
    from scipy.spatial import ConvexHull

    P = _plane_coordinates(V[loop])
    hull = ConvexHull(P).vertices  # counter-clockwise corners, indices into loop
    x, y = P[:, 0], P[:, 1]
    if np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) < 0:
        hull = hull[::-1]  # follow the hull in the loop's sense of rotation
    k = len(P)
    start = int(hull[0])
    order = np.roll(np.arange(k), -start)  # loop positions, starting at a corner
    seg = np.linalg.norm(P[np.roll(order, -1)] - P[order], axis=1)  # edge order[i] -> order[i+1]
    cl = np.r_[0.0, np.cumsum(seg)]  # arc length at order[i]; cl[k] = loop length
    ring = np.vstack([P[hull], P[hull[:1]]])
    rel = (hull - start) % k
    out = np.empty_like(P)
    if np.all(np.diff(rel) > 0):  # corners occur in loop order: pin them, spread the rest
        anchors = np.append(rel, k)
        for a in range(len(hull)):
            lo, hi = anchors[a], anchors[a + 1]
            frac = (cl[lo:hi] - cl[lo]) / (cl[hi] - cl[lo])
            out[order[lo:hi]] = ring[a] + frac[:, None] * (ring[a + 1] - ring[a])
        return out
    hl = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(ring, axis=0), axis=1))]
    s = cl[:-1] / cl[-1] * hl[-1]
    out[order, 0] = np.interp(s, hl, ring[:, 0])
    out[order, 1] = np.interp(s, hl, ring[:, 1])
    return out


def flatten_tutte(V, F, *, boundary: str = "circle", weights: str = "cotan", uv=None) -> np.ndarray:
    """Fixed-boundary (Tutte / Floater-style) parameterisation.

    The longest boundary loop is fixed on a convex curve and the interior
    solves a discrete Laplace equation, so with positive weights every
    interior vertex is a convex combination of its neighbours, as in
    Floater's shape-preserving map that the paper compares against
    (Section I, Fig. 13). Other boundary loops (holes) are left free.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        Vertex positions, x/y/z metres.
    F : ndarray, shape (m, 3), int64
        Triangles of a connected mesh with a boundary.
    boundary : {"circle", "convex"}, keyword-only
        ``"circle"``: the loop on a circle, spaced by its edge lengths
        (``igl.map_vertices_to_circle``). ``"convex"``: the loop on the convex
        hull of its projection on the best-fit plane (see the module code).
    weights : {"cotan", "uniform"}, keyword-only
        ``"cotan"``: the harmonic map (``igl.harmonic``; cotangent weights,
        which may be negative on obtuse triangles). ``"uniform"``: Tutte's
        barycentric map, each interior vertex the mean of its neighbours
        (never folds over with a convex boundary).
    uv : ndarray, shape (n, 2), optional, keyword-only
        Grid positions for the orientation (see :func:`fit_to_surface`).

    Returns
    -------
    ndarray, shape (n, 2), float64
        ``(s, t)`` metres, fitted by :func:`fit_to_surface`.
    """
    igl = require_igl()
    V, F = _check_vf(V, F)
    if boundary not in ("circle", "convex"):
        raise ValueError(f"boundary: expected 'circle' or 'convex', got {boundary!r}")
    if weights not in ("cotan", "uniform"):
        raise ValueError(f"weights: expected 'cotan' or 'uniform', got {weights!r}")
    loop = _boundary_loop(igl, F)
    if boundary == "circle":
        bc = np.asarray(igl.map_vertices_to_circle(np.asfortranarray(V), loop.astype(np.int32)), dtype=np.float64)
    else:
        bc = _convex_boundary(V, loop)
    if weights == "cotan":
        ST = np.asarray(igl.harmonic(V, F, loop, np.ascontiguousarray(bc), 1), dtype=np.float64)
    else:
        ST = _uniform_harmonic(igl, F, len(V), loop, bc)
    return fit_to_surface(V, F, ST, uv=uv)


def _uniform_harmonic(igl, F: np.ndarray, n: int, loop: np.ndarray, bc: np.ndarray) -> np.ndarray:
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve

    A = sp.csr_matrix(igl.adjacency_matrix(F), dtype=np.float64)
    L = sp.diags(np.asarray(A.sum(axis=1)).ravel()) - A
    free = np.setdiff1d(np.arange(n), loop)
    ST = np.empty((n, 2))
    ST[loop] = bc
    if len(free):
        Lff = L[free][:, free].tocsc()
        rhs = -(L[free][:, loop] @ bc)
        ST[free] = np.column_stack([spsolve(Lff, rhs[:, k]) for k in range(2)])
    return ST


def flatten_lscm(V, F, *, uv=None) -> np.ndarray:
    """Least-squares conformal map with two pinned boundary vertices (``igl.lscm``).

    The two pinned vertices are the boundary vertices farthest apart in 3D
    (of a sample along the longest loop), placed at ``(0, 0)`` and
    ``(|p1 - p0|, 0)``; with two pins LSCM's minimiser is unique and its
    shape does not depend on which two are chosen (up to similarity).

    Parameters
    ----------
    V, F, uv
        As in :func:`flatten_tutte`.

    Returns
    -------
    ndarray, shape (n, 2), float64
        ``(s, t)`` metres, fitted by :func:`fit_to_surface`.
    """
    igl = require_igl()
    V, F = _check_vf(V, F)
    loop = _boundary_loop(igl, F)
    a = int(loop[0])
    b = int(loop[np.argmax(np.linalg.norm(V[loop] - V[a], axis=1))])
    a = int(loop[np.argmax(np.linalg.norm(V[loop] - V[b], axis=1))])
    pins = np.array([a, b], dtype=np.int64)
    bc = np.array([[0.0, 0.0], [float(np.linalg.norm(V[b] - V[a])), 0.0]])
    ST, _ = igl.lscm(V, F, pins, bc)
    ST = np.asarray(ST, dtype=np.float64)
    if ST.shape != (len(V), 2) or not np.isfinite(ST).all():
        raise ValueError("F: LSCM failed on this mesh (is it connected and manifold?)")
    return fit_to_surface(V, F, ST, uv=uv)


def flatten_arap(V, F, *, iterations: int = 50, uv=None) -> np.ndarray:
    """As-rigid-as-possible parameterisation, started from the harmonic circle map.

    Local/global iterations of ``igl.arap_solve`` in 2D with per-triangle
    rotations (libigl's tutorial 503), from :func:`flatten_tutte` with a
    circle boundary; one vertex (nearest the start's centroid) is pinned
    to fix the translation, which leaves the shape free.

    Parameters
    ----------
    V, F, uv
        As in :func:`flatten_tutte`.
    iterations : int, keyword-only
        Local/global iterations (``ARAPData.max_iter``).

    Returns
    -------
    ndarray, shape (n, 2), float64
        ``(s, t)`` metres, fitted by :func:`fit_to_surface`.
    """
    igl = require_igl()
    V, F = _check_vf(V, F)
    if isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)) or iterations < 1:
        raise ValueError(f"iterations: expected an integer >= 1, got {iterations!r}")
    start = flatten_tutte(V, F, boundary="circle")
    data = igl.ARAPData()
    data.max_iter = int(iterations)
    data.with_dynamics = False
    data.energy = igl.ARAPEnergyType.ARAP_ENERGY_TYPE_ELEMENTS  # per-triangle rotations (Liu et al.)
    # One vertex pinned where it starts removes the translation (the system is singular without it).
    pin = np.array([int(np.argmin(np.linalg.norm(start, axis=1)))], dtype=np.int32)
    igl.arap_precomputation(V, F, 2, pin, data)
    ST = np.asarray(igl.arap_solve(np.ascontiguousarray(start[pin]), data, np.ascontiguousarray(start)),
                    dtype=np.float64)
    if ST.shape != (len(V), 2) or not np.isfinite(ST).all():
        raise ValueError("F: ARAP failed on this mesh (is it connected and manifold?)")
    return fit_to_surface(V, F, ST, uv=uv)


def flatten_slim(V, F, *, max_iter: int = 100, tol: float = 1e-5, uv=None) -> np.ndarray:
    """SLIM (libigl): symmetric Dirichlet energy, free boundary, locally injective.

    Started from Tutte's embedding with the longest loop on a circle and the
    holes filled (:func:`flatscan.core.refine.start.tutte_start`, fold-free on a
    disk with holes); one ``igl.slim_solve`` iteration at a time until the
    area-weighted mean symmetric Dirichlet energy (4 for an isometry) falls
    by less than ``tol`` times itself in one iteration, or ``max_iter``
    iterations.

    Parameters
    ----------
    V, F, uv
        As in :func:`flatten_tutte`.
    max_iter : int, keyword-only
    tol : float, keyword-only

    Returns
    -------
    ndarray, shape (n, 2), float64
        ``(s, t)`` metres, fitted by :func:`fit_to_surface`.
    """
    from flatscan.core.refine import _kernels
    from flatscan.core.refine.injective import rest_frames
    from flatscan.core.refine.start import tutte_start

    igl = require_igl()
    V, F = _check_vf(V, F)
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise ValueError(f"max_iter: expected an integer >= 1, got {max_iter!r}")
    start = tutte_start(V, F)
    R, A = rest_frames(V, F)
    w = A / A.sum()
    data = igl.slim_precompute(np.asfortranarray(V), np.asfortranarray(F.astype(np.int32)), np.asfortranarray(start),
                               igl.MappingEnergyType.SYMMETRIC_DIRICHLET, np.zeros(0, np.int32), np.zeros((0, 2)), 0.0)
    energy = np.inf
    for _ in range(int(max_iter)):
        ST = np.ascontiguousarray(igl.slim_solve(data, 1), dtype=np.float64)
        e = _kernels.barrier_energy(ST, F, R, w, 0.0, 1.0) + 4.0  # sum w = 1
        if not np.isfinite(ST).all() or not energy - e > tol * abs(e):
            break
        energy = e
    if ST.shape != (len(V), 2) or not np.isfinite(ST).all():
        raise ValueError("F: SLIM failed on this mesh (is it connected and manifold?)")
    return fit_to_surface(V, F, ST, uv=uv)


def flatten_uv_grid(V, F, *, uv=None) -> np.ndarray:
    """The range image's own ``(u, v)`` grid as the flat map, at the best global scale.

    Parameters
    ----------
    V, F
        As in :func:`flatten_tutte`.
    uv : ndarray, shape (n, 2), float64, keyword-only
        ``(u, v) = (col, row)`` of every vertex (required).

    Returns
    -------
    ndarray, shape (n, 2), float64
        ``uv`` scaled so its area equals the surface area (the least-squares
        pixel footprint in the area sense), centred; s along u, t along v.
    """
    V, F = _check_vf(V, F)
    if uv is None:
        raise ValueError("uv: the uv-grid baseline needs the vertices' (u, v) grid positions")
    uv = np.asarray(uv, dtype=np.float64)
    if uv.shape != (len(V), 2):
        raise ValueError(f"uv: expected shape ({len(V)}, 2), got {uv.shape}")
    return fit_to_surface(V, F, uv)


#: Baseline method names for :mod:`flatscan.compare` and their functions (all ``f(V, F, *, uv)``).
BASELINES = {
    "tutte-circle": lambda V, F, *, uv=None: flatten_tutte(V, F, boundary="circle", uv=uv),
    "tutte-convex": lambda V, F, *, uv=None: flatten_tutte(V, F, boundary="convex", uv=uv),
    "lscm": flatten_lscm,
    "arap": flatten_arap,
    "slim": flatten_slim,
    "uv-grid": flatten_uv_grid,
}
