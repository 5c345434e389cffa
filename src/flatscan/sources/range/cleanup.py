"""Clean-up filters for real range grids, on the (row, col) depth grid.

The paper's laser range images (Section VI) are clean; consumer depth
sensors are not: flying pixels at silhouettes (cut at triangulation by the
depth-jump rule, and here optionally by a median test), small islands of
stray samples, small dropouts (a nostril, an eye's specular highlight) that
would cut the surface and bend geodesics around them, and depth quantisation
steps (Kinect v1: millimetre-scale terraces) that make geodesic distances
longer than those on the true surface. All functions are plain array
operations: depth ``(H, W) float64`` in metres and a validity ``mask
(H, W) bool`` on the (row, col) grid, row 0 at the top.

Why hand-written where scikit-image has a function (``benchmarks/cleanup.py``,
holes cut where the Biwi face's depth is known): :func:`harmonic_fill` fills
the sensor depth (the pipeline fills before it smooths) as well as
``skimage.restoration.inpaint_biharmonic`` or slightly better (RMS error 1.20
against 1.28 mm in 13-pixel holes, 1.18 against 1.22 mm in 29-pixel ones) in
less than half the time, and needs one ring of valid pixels where the
biharmonic stencil needs two (an enclosed hole beside the silhouette would
take in background values); biharmonic wins only on already-smoothed depth.
:func:`remove_islands` removes the same pixels as
``skimage.morphology.remove_small_objects`` in the same time and counts the
islands too; ``remove_small_holes`` also fills invalid regions that touch the
border (the outside of the surface), which :func:`enclosed_holes` must not.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.linalg import spsolve

__all__ = ["depth_window", "median_outliers", "remove_islands", "enclosed_holes", "harmonic_fill",
           "smooth_depth"]

_FOUR = ndimage.generate_binary_structure(2, 1)


def _check(depth, mask):
    depth = np.asarray(depth, dtype=np.float64)
    mask = np.asarray(mask, dtype=bool)
    if depth.ndim != 2:
        raise ValueError(f"depth: expected shape (H, W), got {depth.shape}")
    if mask.shape != depth.shape:
        raise ValueError(f"mask: expected shape {depth.shape}, got {mask.shape}")
    return depth, mask & np.isfinite(depth)


def depth_window(depth: np.ndarray, mask: np.ndarray, *, width: float,
                 near_percentile: float = 1.0) -> tuple[np.ndarray, float]:
    """Keep the slab ``near <= z <= near + width`` behind the nearest surface.

    Cuts a face out of a head-and-torso capture: the face is the nearest
    surface to the sensor. ``near`` is a low percentile of the valid depths
    rather than their minimum, so a few flying pixels in front do not move
    the window.

    Parameters
    ----------
    depth : ndarray, shape (H, W), float64
        z in metres.
    mask : ndarray, shape (H, W), bool
    width : float, keyword-only
        Metres kept behind ``near``.
    near_percentile : float, keyword-only
        Percentile (0-50) of the valid depths taken as the nearest surface.

    Returns
    -------
    mask : ndarray, shape (H, W), bool
        The input mask restricted to the window.
    near : float
        The nearest-surface depth used, metres (NaN when nothing is valid).
    """
    depth, mask = _check(depth, mask)
    if not width > 0:
        raise ValueError(f"width: expected a positive number, got {width!r}")
    if not 0 <= near_percentile <= 50:
        raise ValueError(f"near_percentile: expected a number in [0, 50], got {near_percentile!r}")
    if not mask.any():
        return mask, float("nan")
    near = float(np.percentile(depth[mask], near_percentile))
    with np.errstate(invalid="ignore"):
        keep = mask & (depth >= near) & (depth <= near + width)
    return keep, near


@njit(cache=True, nogil=True)
def _median_deviation(z, m, r):
    H, W = z.shape
    out = np.zeros((H, W))
    buf = np.empty((2 * r + 1) ** 2)
    for i in range(H):
        for j in range(W):
            if not m[i, j]:
                continue
            n = 0
            for a in range(max(i - r, 0), min(i + r + 1, H)):
                for b in range(max(j - r, 0), min(j + r + 1, W)):
                    if m[a, b]:
                        buf[n] = z[a, b]
                        n += 1
            s = np.sort(buf[:n])
            med = s[n // 2] if n % 2 == 1 else 0.5 * (s[n // 2 - 1] + s[n // 2])
            out[i, j] = abs(z[i, j] - med)
    return out


def median_outliers(depth: np.ndarray, mask: np.ndarray, *, size: int = 5,
                    threshold: float = 0.01) -> np.ndarray:
    """Pixels whose depth is far from the median of their valid neighbours.

    Parameters
    ----------
    depth : ndarray, shape (H, W), float64
        z in metres.
    mask : ndarray, shape (H, W), bool
    size : int, keyword-only
        Odd window side in pixels (the window is clipped at the border and
        only valid pixels, the centre included, enter the median).
    threshold : float, keyword-only
        Metres.

    Returns
    -------
    ndarray, shape (H, W), bool
        True for the outliers (a subset of ``mask``).
    """
    depth, mask = _check(depth, mask)
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 3 or size % 2 == 0:
        raise ValueError(f"size: expected an odd integer >= 3, got {size!r}")
    if not threshold > 0:
        raise ValueError(f"threshold: expected a positive number, got {threshold!r}")
    dev = _median_deviation(np.where(mask, depth, 0.0), mask, int(size) // 2)
    return mask & (dev > threshold)


def remove_islands(mask: np.ndarray, *, min_size: int) -> tuple[np.ndarray, int]:
    """Drop 4-connected valid regions smaller than ``min_size`` pixels.

    Returns
    -------
    mask : ndarray, shape (H, W), bool
    removed : int
        Number of islands removed.
    """
    mask = np.asarray(mask, dtype=bool)
    if mask.ndim != 2:
        raise ValueError(f"mask: expected shape (H, W), got {mask.shape}")
    if not min_size >= 1:
        raise ValueError(f"min_size: expected a positive integer, got {min_size!r}")
    labels, n = ndimage.label(mask, structure=_FOUR)
    if n == 0:
        return mask.copy(), 0
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    small = sizes < min_size
    small[0] = False
    return mask & ~small[labels], int(small.sum())


def enclosed_holes(mask: np.ndarray, *, max_area: int) -> tuple[np.ndarray, int, int]:
    """Holes to fill: 4-connected invalid regions not touching the border, up to ``max_area``.

    An invalid region that touches the image border is the outside of the
    surface, never a hole.

    Returns
    -------
    fill : ndarray, shape (H, W), bool
        Pixels of the holes of at most ``max_area`` pixels.
    n_small : int
        Holes selected.
    n_large : int
        Enclosed holes left open because they are larger than ``max_area``.
    """
    mask = np.asarray(mask, dtype=bool)
    if mask.ndim != 2:
        raise ValueError(f"mask: expected shape (H, W), got {mask.shape}")
    if not max_area >= 1:
        raise ValueError(f"max_area: expected a positive integer, got {max_area!r}")
    labels, n = ndimage.label(~mask, structure=_FOUR)
    if n == 0:
        return np.zeros_like(mask), 0, 0
    border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    enclosed = np.ones(n + 1, bool)
    enclosed[0] = False
    enclosed[border] = False
    small = enclosed & (sizes <= max_area)
    return small[labels], int(small.sum()), int((enclosed & ~small).sum())


def harmonic_fill(values: np.ndarray, fill: np.ndarray) -> np.ndarray:
    """Fill pixels by the discrete harmonic (Laplace) interpolation of their surroundings.

    Each pixel of ``fill`` becomes the mean of its four neighbours; pixels
    outside ``fill`` are the fixed boundary values. Every 4-neighbour of a
    filled pixel must lie inside the image (true for :func:`enclosed_holes`).
    A linear function of (row, col) is reproduced exactly.

    Parameters
    ----------
    values : ndarray, shape (H, W) or (H, W, C), float
        Known values outside ``fill`` (anything inside).
    fill : ndarray, shape (H, W), bool

    Returns
    -------
    ndarray, same shape as ``values``, float64
    """
    values = np.asarray(values, dtype=np.float64)
    fill = np.asarray(fill, dtype=bool)
    if values.shape[:2] != fill.shape or values.ndim not in (2, 3):
        raise ValueError(f"fill: expected shape {values.shape[:2]}, got {fill.shape}")
    H, W = fill.shape
    if fill[0].any() or fill[-1].any() or fill[:, 0].any() or fill[:, -1].any():
        raise ValueError("fill: pixels on the image border cannot be filled (they are not enclosed)")
    out = values.copy()
    if not fill.any():
        return out
    V = out.reshape(H, W, -1)
    idx = np.full((H, W), -1, np.int64)
    rows, cols = np.nonzero(fill)
    k = len(rows)
    idx[rows, cols] = np.arange(k)
    I, J, X = [np.arange(k)], [np.arange(k)], [np.full(k, 4.0)]
    b = np.zeros((k, V.shape[2]))
    for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        nr, nc = rows + dr, cols + dc
        nb = idx[nr, nc]
        inner = nb >= 0
        I.append(np.arange(k)[inner]); J.append(nb[inner]); X.append(-np.ones(inner.sum()))
        b[~inner] += V[nr[~inner], nc[~inner]]
    A = coo_matrix((np.concatenate(X), (np.concatenate(I), np.concatenate(J))), shape=(k, k)).tocsc()
    sol = spsolve(A, b)
    V[rows, cols] = sol.reshape(k, -1)
    return out


@njit(cache=True, nogil=True)
def _bilateral(z, m, sigma, dsig, r):
    H, W = z.shape
    out = z.copy()
    inv2s = 0.5 / (sigma * sigma)
    inv2d = 0.0 if not np.isfinite(dsig) else 0.5 / (dsig * dsig)
    for i in range(H):
        for j in range(W):
            if not m[i, j]:
                continue
            zc = z[i, j]
            num = 0.0
            den = 0.0
            for a in range(max(i - r, 0), min(i + r + 1, H)):
                for b in range(max(j - r, 0), min(j + r + 1, W)):
                    if m[a, b]:
                        d = z[a, b] - zc
                        w = np.exp(-((a - i) ** 2 + (b - j) ** 2) * inv2s - d * d * inv2d)
                        num += w * z[a, b]
                        den += w
            out[i, j] = num / den
    return out


def smooth_depth(depth: np.ndarray, mask: np.ndarray, *, sigma: float = 1.0,
                 depth_sigma: float = 0.01) -> np.ndarray:
    """Light edge-stopping smoothing of depth over valid pixels.

    A bilateral filter as normalised convolution: the new depth of a valid
    pixel is the weighted mean of the valid pixels within ``3 sigma``, with
    weights ``exp(-d^2 / 2 sigma^2) exp(-dz^2 / 2 depth_sigma^2)`` (``d`` in
    pixels, ``dz`` in metres). Invalid pixels never contribute, so the
    surface does not sag at its border, and the depth term keeps
    silhouettes and depth jumps sharp. ``depth_sigma = inf`` is a plain
    Gaussian restricted to valid pixels. A plane is left unchanged in the
    interior (and, with ``depth_sigma = inf``, wherever its valid
    neighbourhood is symmetric).

    Parameters
    ----------
    depth : ndarray, shape (H, W), float64
        z in metres.
    mask : ndarray, shape (H, W), bool
    sigma : float, keyword-only
        Spatial sigma in pixels.
    depth_sigma : float, keyword-only
        Range sigma in metres (``inf`` allowed).

    Returns
    -------
    ndarray, shape (H, W), float64
        Smoothed depth at valid pixels, the input elsewhere.
    """
    depth, mask = _check(depth, mask)
    if not sigma > 0 or not np.isfinite(sigma):
        raise ValueError(f"sigma: expected a positive number, got {sigma!r}")
    if not depth_sigma > 0:
        raise ValueError(f"depth_sigma: expected a positive number, got {depth_sigma!r}")
    r = max(int(np.ceil(3 * sigma)), 1)
    sm = _bilateral(np.where(mask, depth, 0.0), mask, float(sigma), float(depth_sigma), r)
    return np.where(mask, sm, depth)
