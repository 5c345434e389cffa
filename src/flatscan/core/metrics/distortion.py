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

import numpy as np

from flatscan.core._threads import in_ranges, range_workers
from flatscan.core.geometry import check_faces, check_flat, check_mesh, flipped_triangles
from flatscan.core.metrics import _kernels

__all__ = ["TriangleDistortion", "distortion_summary", "log_area_ratio", "summarize_distortion",
           "triangle_distortion", "triangle_values_to_pixels"]

# Triangles below which one thread does the per-triangle pass (a pool costs ~1 ms).
_THREAD_MIN = 50_000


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
    # repeated vertices are allowed: such triangles have zero area and get NaN measures
    V, F = check_mesh(V, F, repeated="allow")
    return V, F, check_flat(ST, len(V))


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
    V, ST, F = (np.ascontiguousarray(x) for x in (V, ST, F))
    m = len(F)
    A3, signed = np.empty(m), np.empty(m)
    if not _kernels.areas(V, ST, F, A3, signed):
        raise ValueError("V, ST: vertices used by F must have finite coordinates")
    valid = A3 > 0
    if not valid.any():
        raise ValueError("V: every triangle has zero surface area")
    total_flat = np.abs(signed[valid]).sum()
    if not total_flat > 0:
        raise ValueError("ST: the flattening has zero total area")
    c = float(np.sqrt(A3[valid].sum() / total_flat)) if normalize else 1.0

    s1, s2, l2, linf, conformal, area_flat, ratio = (np.empty(m) for _ in range(7))
    angle_diff = np.empty((m, 3))
    # each triangle on its own: ranges of them on the compute threads
    in_ranges(_kernels.distortion_pass, m, V, ST, F, A3, signed, c, s1, s2, l2, linf, conformal, area_flat, ratio,
              angle_diff, workers=range_workers(m, _THREAD_MIN))

    if orientation == "uv" or signed[valid].sum() >= 0:
        flipped = flipped_triangles(signed)
    else:
        flipped = flipped_triangles(-signed)
    flipped &= valid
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
    return summarize_distortion(triangle_distortion(V, F, ST, orientation=orientation))


def summarize_distortion(d: TriangleDistortion) -> dict:
    """The numbers of :func:`distortion_summary` from an already computed :func:`triangle_distortion`."""
    ok = d.valid
    sel = slice(None) if ok.all() else ok  # no copies when every triangle counts (the same values)
    A = d.area_surface[sel]
    with np.errstate(divide="ignore"):
        log_area = np.log(d.area_ratio[sel])
    np.abs(log_area, out=log_area)
    ang = np.abs(d.angle_diff[sel]).ravel()
    conf = d.conformal[sel]
    out = {
        "stretch_l2": float(np.sqrt(np.sum(A * d.stretch_l2[sel] ** 2) / np.sum(A))),
        "stretch_linf": float(np.max(d.stretch_linf[sel])),
        "area_distortion_mean": float(np.mean(log_area)),
        "angle_distortion_mean_deg": float(np.mean(ang)),
        "conformal_mean": float(np.mean(conf)),
        "conformal_p95": float(np.percentile(conf, 95, method="inverted_cdf")),
    }
    # The means first: the percentiles below partition these two temporaries in place.
    out["area_distortion_p95"] = float(np.percentile(log_area, 95, method="inverted_cdf", overwrite_input=True))
    out["angle_distortion_p95_deg"] = float(np.percentile(ang, 95, method="inverted_cdf", overwrite_input=True))
    keys = ("stretch_l2", "stretch_linf", "area_distortion_mean", "area_distortion_p95", "angle_distortion_mean_deg",
            "angle_distortion_p95_deg", "conformal_mean", "conformal_p95")
    return {**{k: out[k] for k in keys}, "foldovers": int(d.flipped.sum()), "scale": float(d.scale),
            "n_triangles": int(len(ok)), "n_degenerate": int((~ok).sum())}


def log_area_ratio(V: np.ndarray, F: np.ndarray, ST: np.ndarray) -> np.ndarray:
    """``|log(area_ratio)|`` per triangle, as :func:`triangle_distortion` defines it.

    ``area_ratio = c**2 |A_st| / A_3d`` after the global scale
    ``c**2 = sum A_3d / sum |A_st|``. Only the two areas are computed, not
    the whole per-triangle analysis (for the distortion images).

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        x/y/z metres.
    F : ndarray, shape (m, 3), int64
    ST : ndarray, shape (n, 2), float64
        ``(s, t)`` metres.

    Returns
    -------
    ndarray, shape (m,), float64
        NaN for triangles of zero surface area.
    """
    V, F = np.asarray(V, np.float64), check_faces(F, len(V))
    if V.ndim != 2 or V.shape[1] != 3:
        raise ValueError(f"V: expected an array of shape (n, 3), got shape {V.shape}")
    ST = check_flat(ST, len(V))
    A3, A2 = np.empty(len(F)), np.empty(len(F))
    _kernels.areas(np.ascontiguousarray(V), np.ascontiguousarray(ST), F, A3, A2)  # non-finite areas stay NaN
    np.abs(A2, out=A2)
    return log_area_from_areas(A3, A2)


def log_area_from_areas(A3: np.ndarray, A2: np.ndarray) -> np.ndarray:
    """:func:`log_area_ratio` from the 3D and unsigned ``(s, t)`` areas of the triangles (no checks)."""
    ok = A3 > 0
    scale2 = A3[ok].sum() / A2[ok].sum()
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(ok, np.abs(np.log(scale2 * A2 / A3)), np.nan)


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
    vertex_pixel = np.asarray(vertex_pixel)
    F = np.asarray(F)
    if F.ndim == 2 and F.shape[1] == 3 and F.size and not np.issubdtype(F.dtype, np.integer):
        raise ValueError(f"F: expected an integer array, got dtype {F.dtype}")
    if values.shape != (len(F),):
        raise ValueError(f"values: expected shape ({len(F)},), got {values.shape}")
    if vertex_pixel.ndim != 2 or vertex_pixel.shape[1] != 2:
        raise ValueError(f"vertex_pixel: expected shape (n, 2), got {vertex_pixel.shape}")
    H, W = (int(x) for x in shape)
    F = check_faces(F, len(vertex_pixel), allow_empty=True)
    vp = vertex_pixel.astype(np.int64)
    if len(vp) and (vp.min() < 0 or vp[:, 0].max() >= H or vp[:, 1].max() >= W):
        raise ValueError(f"vertex_pixel: pixels must lie inside shape {(H, W)}")
    out = np.full((H, W), np.nan)
    # Corner k of every triangle, k = 0, 1, 2 in turn, summed in that order (as np.add.at did).
    _kernels.corner_means(np.ascontiguousarray(values), F, np.ascontiguousarray(vp), out)
    return out
