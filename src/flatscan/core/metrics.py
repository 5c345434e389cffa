"""Distortion of a flattening: per-triangle measures, summaries and Stress-1.

For any mesh ``(V, F)`` and flat positions ``ST`` this module measures how far
the map from the surface to the plane is from an isometry -- the property the
paper's geodesic flattening aims for (Section IV; Fig. 5 compares geodesic
and flat distances; Fig. 13 compares the distortion with Floater's method).

Direction and scale conventions
-------------------------------
Per triangle, ``J`` is the Jacobian of the affine map from the triangle in
3D (expressed in an orthonormal frame of its own plane, metres) to its image
in ``(s, t)`` (metres); ``sigma1 >= sigma2 >= 0`` are its singular values,
so ``sigma > 1`` means the flattening *stretches* the surface.

Sander's stretch (Sander, Snyder, Gortler, Hoppe, "Texture mapping
progressive meshes", SIGGRAPH 2001) is defined for the opposite direction,
the map from the texture plane to the surface, whose singular values are
``Gamma = 1 / sigma2 >= gamma = 1 / sigma1``: per triangle
``L2 = sqrt((Gamma^2 + gamma^2) / 2)`` and ``Linf = Gamma``. The mesh norm
``L2 = sqrt(sum A_3d L2^2 / sum A_3d)`` is area-weighted over the surface.

Every measure is computed after the best global scale: unless
``normalize=False``, ``ST`` is first multiplied by
``c = sqrt(sum A_3d / sum |A_st|)`` so the flat and surface areas agree
(this is Sander's normalisation of the L2 norm). Hence an isometry, or an
isometry followed by any uniform scaling, scores stretch 1.0, conformal
factor 1.0 and zero area and angle distortion.

A triangle is *flipped* when its signed area in ``(s, t)`` is negative
(``F`` of a grid mesh is counter-clockwise in ``(u, v)``, so a faithful
flattening has positive areas everywhere; see
:func:`flatscan.core.texture.signed_areas`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

__all__ = [
    "PairStress",
    "TriangleDistortion",
    "distortion_summary",
    "pair_sample",
    "sample_pairs_stress",
    "stress1",
    "stress1_pairs",
    "triangle_distortion",
    "triangle_values_to_pixels",
]


@dataclass(frozen=True, eq=False)
class TriangleDistortion:
    """Per-triangle distortion of a flattening (see the module docstring).

    All arrays have one entry per triangle of ``F``; triangles with zero
    surface area (degenerate in 3D) have NaN everywhere and ``flipped``
    False.

    Attributes
    ----------
    sigma1, sigma2 : ndarray, shape (m,), float64
        Singular values ``sigma1 >= sigma2`` of the surface -> plane
        Jacobian, after the global scale.
    area_surface : ndarray, shape (m,), float64
        3D area, square metres.
    area_flat : ndarray, shape (m,), float64
        Unsigned ``(s, t)`` area after the global scale, square metres.
    area_ratio : ndarray, shape (m,), float64
        ``area_flat / area_surface`` (= ``sigma1 * sigma2``).
    angle_diff : ndarray, shape (m, 3), float64
        Flat minus surface angle at each corner (in ``F``'s vertex order),
        degrees.
    stretch_l2, stretch_linf : ndarray, shape (m,), float64
        Sander's L2 and L-infinity stretch of the plane -> surface map:
        ``sqrt((1/sigma1^2 + 1/sigma2^2) / 2)`` and ``1 / sigma2``
        (``inf`` for a triangle collapsed in the plane).
    conformal : ndarray, shape (m,), float64
        ``sigma1 / sigma2 >= 1`` (1 for a similarity), the same in either
        direction.
    flipped : ndarray, shape (m,), bool
        Triangles whose orientation is reversed in ``(s, t)``.
    scale : float
        The global scale ``c`` applied to ``ST`` (1.0 when not normalised).
    """

    sigma1: np.ndarray
    sigma2: np.ndarray
    area_surface: np.ndarray
    area_flat: np.ndarray
    area_ratio: np.ndarray
    angle_diff: np.ndarray
    stretch_l2: np.ndarray
    stretch_linf: np.ndarray
    conformal: np.ndarray
    flipped: np.ndarray
    scale: float

    @property
    def valid(self) -> np.ndarray:
        """Triangles with a positive surface area, shape (m,), bool."""
        return np.isfinite(self.sigma1)


def _check_mesh(V, F, ST) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    V = np.asarray(V, dtype=np.float64)
    if V.ndim != 2 or V.shape[1] != 3:
        raise ValueError(f"V: expected shape (n, 3), got {V.shape}")
    ST = np.asarray(ST, dtype=np.float64)
    if ST.ndim != 2 or ST.shape[1] != 2:
        raise ValueError(f"ST: expected shape (n, 2), got {ST.shape}")
    if len(ST) != len(V):
        raise ValueError(f"ST: expected {len(V)} rows (one per vertex), got {len(ST)}")
    F = np.asarray(F)
    if F.ndim != 2 or F.shape[1] != 3:
        raise ValueError(f"F: expected shape (m, 3), got {F.shape}")
    if not np.issubdtype(F.dtype, np.integer):
        raise ValueError(f"F: expected an integer array, got dtype {F.dtype}")
    F = F.astype(np.int64)
    if len(F) == 0:
        raise ValueError("F: expected at least one triangle")
    if F.min() < 0 or F.max() >= len(V):
        raise ValueError(f"F: vertex indices must lie in [0, {len(V)}), got [{F.min()}, {F.max()}]")
    return V, F, ST


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (m, 3) arrays (faster than np.cross here)."""
    return np.stack(
        [a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2], a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]],
        axis=1,
    )


def _corner_angles(e01: np.ndarray, e02: np.ndarray, double_area: np.ndarray) -> np.ndarray:
    """Angles (radians) at the 3 corners of triangles with edges ``e01, e02 (m, d)``.

    ``double_area`` (m,) is twice the unsigned area, which equals
    ``|a x b|`` for the two edges at every corner, so each angle is
    ``atan2(2 A, a . b)`` (accurate for small and obtuse angles alike).
    """
    e12 = e02 - e01
    dot = lambda a, b: np.einsum("ij,ij->i", a, b)
    out = np.empty((len(e01), 3))
    out[:, 0] = np.arctan2(double_area, dot(e01, e02))
    out[:, 1] = np.arctan2(double_area, -dot(e01, e12))
    out[:, 2] = np.arctan2(double_area, dot(e02, e12))
    return out


def triangle_distortion(
    V: np.ndarray,
    F: np.ndarray,
    ST: np.ndarray,
    *,
    normalize: bool = True,
    orientation: str = "uv",
) -> TriangleDistortion:
    """Per-triangle distortion of the map from the surface to the plane.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        Vertex positions, x/y/z metres.
    F : ndarray, shape (m, 3), int64
        Triangles, counter-clockwise in ``(u, v)``.
    ST : ndarray, shape (n, 2), float64
        Flat positions, ``(s, t)`` metres (or any unit when normalised).
    normalize : bool, keyword-only
        Apply the best global scale first (default); False measures ``ST``
        as it is, so ``ST = diag(a, b)`` applied to a plane scores
        ``sigma = (a, b)`` exactly.
    orientation : {"uv", "majority"}, keyword-only
        What counts as flipped: negative signed area (``"uv"``, the grid
        mesh convention) or the orientation opposite to that of the larger
        total area (``"majority"``; for parameterisations that may come out
        globally mirrored, e.g. from another library).

    Returns
    -------
    TriangleDistortion

    Raises
    ------
    ValueError
        On bad shapes, indices out of range, non-finite coordinates, zero
        total area, or an unknown ``orientation``.
    """
    V, F, ST = _check_mesh(V, F, ST)
    if orientation not in ("uv", "majority"):
        raise ValueError(f"orientation: expected 'uv' or 'majority', got {orientation!r}")
    P = V[F]  # (m, 3, 3)
    Q = ST[F]  # (m, 3, 2)
    if not (np.isfinite(P).all() and np.isfinite(Q).all()):
        raise ValueError("V, ST: vertices used by F must have finite coordinates")
    e1 = P[:, 1] - P[:, 0]
    e2 = P[:, 2] - P[:, 0]
    n = _cross3(e1, e2)
    A3 = 0.5 * np.linalg.norm(n, axis=1)
    f1 = Q[:, 1] - Q[:, 0]
    f2 = Q[:, 2] - Q[:, 0]
    signed = 0.5 * (f1[:, 0] * f2[:, 1] - f1[:, 1] * f2[:, 0])
    valid = A3 > 0
    if not valid.any():
        raise ValueError("V: every triangle has zero surface area")
    total_flat = np.abs(signed[valid]).sum()
    if not total_flat > 0:
        raise ValueError("ST: the flattening has zero total area")
    c = float(np.sqrt(A3[valid].sum() / total_flat)) if normalize else 1.0

    # Local orthonormal frame of each 3D triangle: x along e1, y in-plane.
    l1 = np.linalg.norm(e1, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        ex = e1 / l1[:, None]
        ey = _cross3(n / (2 * A3)[:, None], ex)
        q2x = np.einsum("ij,ij->i", e2, ex)
        q2y = np.einsum("ij,ij->i", e2, ey)  # = 2 A3 / l1 > 0
        # J [q1 q2] = [f1 f2] with q1 = (l1, 0), q2 = (q2x, q2y).
        j11 = c * f1[:, 0] / l1
        j21 = c * f1[:, 1] / l1
        j12 = (c * f2[:, 0] - j11 * q2x) / q2y
        j22 = (c * f2[:, 1] - j21 * q2x) / q2y
    # Stable closed-form singular values of a 2x2 matrix.
    plus = np.hypot(j11 + j22, j12 - j21)
    minus = np.hypot(j11 - j22, j12 + j21)
    s1 = 0.5 * (plus + minus)
    s2 = 0.5 * np.abs(plus - minus)  # plus and minus swap roles when det J < 0
    with np.errstate(divide="ignore", invalid="ignore"):
        l2 = np.sqrt(0.5 * (1.0 / s1**2 + 1.0 / s2**2))
        linf = 1.0 / s2
        conformal = s1 / s2
        area_flat = c * c * np.abs(signed)
        ratio = area_flat / A3
    angle_diff = np.degrees(_corner_angles(f1, f2, 2 * np.abs(signed)) - _corner_angles(e1, e2, 2 * A3))

    from flatscan.core.texture.raster import flipped_triangles

    if orientation == "uv" or signed[valid].sum() >= 0:
        flipped = flipped_triangles(signed)
    else:
        flipped = flipped_triangles(-signed)
    flipped &= valid
    nan = ~valid
    for arr in (s1, s2, l2, linf, conformal, area_flat, ratio):
        arr[nan] = np.nan
    angle_diff[nan] = np.nan
    A3 = A3.copy()
    return TriangleDistortion(
        sigma1=s1,
        sigma2=s2,
        area_surface=A3,
        area_flat=area_flat,
        area_ratio=ratio,
        angle_diff=angle_diff,
        stretch_l2=l2,
        stretch_linf=linf,
        conformal=conformal,
        flipped=flipped,
        scale=c,
    )


def distortion_summary(V: np.ndarray, F: np.ndarray, ST: np.ndarray, *, orientation: str = "uv") -> dict:
    """Distortion of a flattening in a few numbers (after the best global scale).

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        Vertex positions, x/y/z metres.
    F : ndarray, shape (m, 3), int64
        Triangles, counter-clockwise in ``(u, v)``.
    ST : ndarray, shape (n, 2), float64
        Flat positions.
    orientation : {"uv", "majority"}, keyword-only
        As in :func:`triangle_distortion`.

    Returns
    -------
    dict
        Plain Python numbers (JSON-ready), over triangles with positive
        surface area (95th percentiles are nearest-rank, so they are
        values that occur and stay defined when some are infinite):

        ``stretch_l2``
            Sander's area-weighted L2 stretch norm; 1.0 for an isometry.
        ``stretch_linf``
            Largest per-triangle Sander L-infinity stretch ``1 / sigma2``.
        ``area_distortion_mean``, ``area_distortion_p95``
            Mean and 95th percentile over triangles of
            ``|log(flat area / surface area)|``.
        ``angle_distortion_mean_deg``, ``angle_distortion_p95_deg``
            Mean and 95th percentile of ``|flat - surface angle|`` over all
            triangle corners, degrees.
        ``conformal_mean``, ``conformal_p95``
            Of ``sigma1 / sigma2`` over triangles.
        ``foldovers``
            Number of flipped triangles.
        ``scale``
            The global scale applied to ``ST``.
        ``n_triangles``, ``n_degenerate``
            Triangles in ``F``, and those skipped for zero surface area.
    """
    d = triangle_distortion(V, F, ST, orientation=orientation)
    ok = d.valid
    A = d.area_surface[ok]
    with np.errstate(divide="ignore"):
        log_area = np.abs(np.log(d.area_ratio[ok]))
    ang = np.abs(d.angle_diff[ok]).ravel()
    conf = d.conformal[ok]
    return {
        "stretch_l2": float(np.sqrt(np.sum(A * d.stretch_l2[ok] ** 2) / np.sum(A))),
        "stretch_linf": float(np.max(d.stretch_linf[ok])),
        "area_distortion_mean": float(np.mean(log_area)),
        "area_distortion_p95": float(np.percentile(log_area, 95, method="inverted_cdf")),
        "angle_distortion_mean_deg": float(np.mean(ang)),
        "angle_distortion_p95_deg": float(np.percentile(ang, 95, method="inverted_cdf")),
        "conformal_mean": float(np.mean(conf)),
        "conformal_p95": float(np.percentile(conf, 95, method="inverted_cdf")),
        "foldovers": int(d.flipped.sum()),
        "scale": float(d.scale),
        "n_triangles": int(len(ok)),
        "n_degenerate": int((~ok).sum()),
    }


def _stress(delta: np.ndarray, d: np.ndarray, best_scale: bool) -> float:
    den = float(np.sum(delta**2))
    if not den > 0:
        raise ValueError("delta: all reference distances are zero")
    if best_scale:
        dd = float(np.sum(d * d))
        k = float(np.sum(d * delta)) / dd if dd > 0 else 0.0
        d = k * d
    return float(np.sqrt(np.sum((d - delta) ** 2) / den))


def stress1(D: np.ndarray, X: np.ndarray, *, best_scale: bool = False) -> float:
    """Kruskal's Stress-1 of a configuration against reference distances.

    ``sqrt(sum_{i<j} (d_ij - delta_ij)^2 / sum_{i<j} delta_ij^2)`` with
    ``delta`` the reference (geodesic) distances and ``d`` the Euclidean
    distances between rows of ``X``. 0 for a perfect embedding.

    Parameters
    ----------
    D : ndarray, shape (L, L), float64
        Reference distances, e.g. geodesic distances between landmarks in
        metres; symmetrised as ``(D + D.T) / 2`` (fast marching is not
        exactly symmetric).
    X : ndarray, shape (L, k), float64
        Configuration, e.g. the landmarks' ``(s, t)``.
    best_scale : bool, keyword-only
        Scale ``d`` by the least-squares factor ``sum d delta / sum d^2``
        first, for configurations of arbitrary scale (e.g. a unit disk).

    Returns
    -------
    float
    """
    D = np.asarray(D, dtype=np.float64)
    if D.ndim != 2 or D.shape[0] != D.shape[1]:
        raise ValueError(f"D: expected a square (L, L) matrix, got shape {D.shape}")
    X = np.asarray(X, dtype=np.float64)
    if X.ndim != 2 or X.shape[0] != D.shape[0]:
        raise ValueError(f"X: expected shape ({D.shape[0]}, k), got {X.shape}")
    if D.shape[0] < 2:
        raise ValueError(f"D: expected at least 2 points, got {D.shape[0]}")
    if not np.isfinite(D).all():
        raise ValueError("D: contains non-finite distances")
    i, j = np.triu_indices(D.shape[0], 1)
    delta = 0.5 * (D[i, j] + D[j, i])
    d = np.linalg.norm(X[i] - X[j], axis=1)
    return _stress(delta, d, best_scale)


def pair_sample(n: int, *, count: int, seed: int = 0, n_sources: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A fixed random sample of distinct vertex pairs.

    Parameters
    ----------
    n : int
        Number of vertices (>= 2).
    count : int, keyword-only
        Number of pairs wanted (>= 1).
    seed : int, keyword-only
        Seed of :func:`numpy.random.default_rng`; the same arguments always
        give the same pairs.
    n_sources : int, optional, keyword-only
        Draw the first vertex of every pair from only this many distinct
        random vertices, so the geodesic distances of all pairs need just
        ``n_sources`` single-source solves (``np.unique(i)``).

    Returns
    -------
    i, j : ndarray, shape (p,), int64
        ``i != j``, no pair repeated (as an unordered pair). ``p = count``,
        or all pairs when fewer exist. Without ``n_sources`` pairs have
        ``i < j``; with it ``i`` is always a source, and a pair of two
        sources drawn both ways is kept once (so ``p`` may fall slightly
        short of ``count``).
    """
    n, count = _check_int(n, "n", 2), _check_int(count, "count", 1)
    rng = np.random.default_rng(seed)
    if n_sources is None:
        total = n * (n - 1) // 2
        if count >= total:
            i, j = np.triu_indices(n, 1)
            return i.astype(np.int64), j.astype(np.int64)
        k = np.sort(rng.choice(total, size=count, replace=False)).astype(np.int64)
        # Pair number k -> (i, j), i < j, ordered by j then i: k = j (j - 1) / 2 + i.
        j = np.floor((1.0 + np.sqrt(1.0 + 8.0 * k)) / 2.0).astype(np.int64)
        j -= (j * (j - 1) // 2) > k
        j += ((j + 1) * j // 2) <= k
        i = k - j * (j - 1) // 2
        return i, j
    n_sources = _check_int(n_sources, "n_sources", 1)
    n_sources = min(n_sources, n)
    src = np.sort(rng.choice(n, size=n_sources, replace=False)).astype(np.int64)
    # Pairs (src[a], v) with v != src[a]; numbered a * (n - 1) + b.
    total = n_sources * (n - 1)
    if count >= total:
        k = np.arange(total, dtype=np.int64)
    else:
        k = np.sort(rng.choice(total, size=count, replace=False)).astype(np.int64)
    a, b = k // (n - 1), k % (n - 1)
    i = src[a]
    j = b + (b >= i)
    # Both (x, y) and (y, x) can occur when x and y are both sources: keep one.
    key = np.minimum(i, j) * n + np.maximum(i, j)
    _, first = np.unique(key, return_index=True)
    first = np.sort(first)
    return i[first], j[first]


def _check_int(x, name: str, lo: int) -> int:
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or x < lo:
        raise ValueError(f"{name}: expected an integer >= {lo}, got {x!r}")
    return int(x)


def stress1_pairs(delta: np.ndarray, ST: np.ndarray, i: np.ndarray, j: np.ndarray, *, best_scale: bool = False) -> float:
    """Stress-1 over given vertex pairs.

    Parameters
    ----------
    delta : ndarray, shape (p,), float64
        Reference (geodesic) distance of each pair, metres.
    ST : ndarray, shape (n, k), float64
        Flat positions.
    i, j : ndarray, shape (p,), int64
        The pairs, e.g. from :func:`pair_sample`.
    best_scale : bool, keyword-only
        As in :func:`stress1`.

    Returns
    -------
    float
        ``sqrt(sum (|ST[i] - ST[j]| - delta)^2 / sum delta^2)``.
    """
    delta = np.asarray(delta, dtype=np.float64)
    ST = np.asarray(ST, dtype=np.float64)
    i, j = np.asarray(i), np.asarray(j)
    if delta.ndim != 1 or len(delta) == 0:
        raise ValueError(f"delta: expected shape (p,) with p >= 1, got {delta.shape}")
    if ST.ndim != 2:
        raise ValueError(f"ST: expected shape (n, k), got {ST.shape}")
    for name, idx in (("i", i), ("j", j)):
        if idx.shape != delta.shape:
            raise ValueError(f"{name}: expected shape {delta.shape}, got {idx.shape}")
        if not np.issubdtype(idx.dtype, np.integer):
            raise ValueError(f"{name}: expected an integer array, got dtype {idx.dtype}")
        if idx.min() < 0 or idx.max() >= len(ST):
            raise ValueError(f"{name}: indices must lie in [0, {len(ST)}), got [{idx.min()}, {idx.max()}]")
    if not np.isfinite(delta).all():
        raise ValueError("delta: contains non-finite distances")
    d = np.linalg.norm(ST[i] - ST[j], axis=1)
    return _stress(delta, d, best_scale)


@dataclass(frozen=True, eq=False)
class PairStress:
    """Stress-1 over a random sample of vertex pairs, with the sample.

    Attributes
    ----------
    stress : float
        Stress-1 (see :func:`stress1_pairs`).
    i, j : ndarray, shape (p,), int64
        The pairs.
    delta : ndarray, shape (p,), float64
        Their geodesic distances, metres.
    d : ndarray, shape (p,), float64
        Their flat distances ``|ST[i] - ST[j]|`` (not rescaled), metres; with
        ``delta``, the data of the paper's Fig. 5.
    dropped : int
        Sampled pairs left out because their geodesic distance was not
        finite (vertices unreachable from each other).
    """

    stress: float
    i: np.ndarray
    j: np.ndarray
    delta: np.ndarray
    d: np.ndarray
    dropped: int = 0


def sample_pairs_stress(
    distances_from: Callable[[np.ndarray], np.ndarray],
    ST: np.ndarray,
    *,
    count: int = 10_000,
    n_sources: int = 32,
    seed: int = 0,
    best_scale: bool = False,
) -> PairStress:
    """Stress-1 of the flattening over a fixed random sample of all vertex pairs.

    Pairs come from :func:`pair_sample` with ``n_sources`` source vertices,
    so ``distances_from`` is called once with those sources. Pairs whose
    distance comes back infinite or NaN (unreachable) are left out and
    counted in ``PairStress.dropped``.

    Parameters
    ----------
    distances_from : callable
        ``distances_from(sources (k,) int64) -> (k, n) float64``: geodesic
        distances in metres from each source to every vertex (e.g. a fast
        marching solver built once on the mesh).
    ST : ndarray, shape (n, 2), float64
        Flat positions, metres.
    count, n_sources, seed : int, keyword-only
        As in :func:`pair_sample`.
    best_scale : bool, keyword-only
        As in :func:`stress1`.

    Returns
    -------
    PairStress
    """
    ST = np.asarray(ST, dtype=np.float64)
    if ST.ndim != 2 or ST.shape[1] != 2:
        raise ValueError(f"ST: expected shape (n, 2), got {ST.shape}")
    i, j = pair_sample(len(ST), count=count, seed=seed, n_sources=n_sources)
    src, row = np.unique(i, return_inverse=True)
    D = np.asarray(distances_from(src), dtype=np.float64)
    if D.shape != (len(src), len(ST)):
        raise ValueError(f"distances_from: expected a ({len(src)}, {len(ST)}) array, got shape {D.shape}")
    delta = D[row, j]
    keep = np.isfinite(delta)
    if not keep.any():
        raise ValueError("distances_from: no sampled pair has a finite distance")
    i, j, delta = i[keep], j[keep], delta[keep]
    s = stress1_pairs(delta, ST, i, j, best_scale=best_scale)
    d = np.linalg.norm(ST[i] - ST[j], axis=1)
    return PairStress(stress=s, i=i, j=j, delta=delta, d=d, dropped=int((~keep).sum()))


def triangle_values_to_pixels(
    values: np.ndarray, F: np.ndarray, vertex_pixel: np.ndarray, shape: tuple[int, int]
) -> np.ndarray:
    """Show per-triangle values in the scanner's view.

    Each vertex pixel gets the mean of the finite values of the triangles
    around it (for :func:`flatscan.outputs.plots.plot_distortion_map`).

    Parameters
    ----------
    values : ndarray, shape (m,), float64
        One value per triangle (e.g. ``abs(log(area_ratio))``).
    F : ndarray, shape (m, 3), int64
        Triangles.
    vertex_pixel : ndarray, shape (n, 2), int64
        ``(row, col)`` of each vertex (``GridMesh.vertex_pixel``).
    shape : (H, W)
        Image size.

    Returns
    -------
    ndarray, shape (H, W), float64
        NaN at pixels that are not vertices or whose triangles have no
        finite value.
    """
    values = np.asarray(values, dtype=np.float64)
    F = np.asarray(F)
    vertex_pixel = np.asarray(vertex_pixel)
    if F.ndim != 2 or F.shape[1] != 3 or not np.issubdtype(F.dtype, np.integer):
        raise ValueError(f"F: expected an integer array of shape (m, 3), got {F.dtype} {F.shape}")
    if values.shape != (len(F),):
        raise ValueError(f"values: expected shape ({len(F)},), got {values.shape}")
    if vertex_pixel.ndim != 2 or vertex_pixel.shape[1] != 2:
        raise ValueError(f"vertex_pixel: expected shape (n, 2), got {vertex_pixel.shape}")
    H, W = (int(x) for x in shape)
    if len(F) and (F.min() < 0 or F.max() >= len(vertex_pixel)):
        raise ValueError(f"F: vertex indices must lie in [0, {len(vertex_pixel)}), got [{F.min()}, {F.max()}]")
    vp = vertex_pixel.astype(np.int64)
    if len(vp) and (vp.min() < 0 or vp[:, 0].max() >= H or vp[:, 1].max() >= W):
        raise ValueError(f"vertex_pixel: pixels must lie inside shape {(H, W)}")
    ok = np.isfinite(values)
    n = len(vp)
    tot = np.zeros(n)
    cnt = np.zeros(n)
    for k in range(3):
        np.add.at(tot, F[ok, k], values[ok])
        np.add.at(cnt, F[ok, k], 1.0)
    out = np.full((H, W), np.nan)
    has = cnt > 0
    out[vp[has, 0], vp[has, 1]] = tot[has] / cnt[has]
    return out
