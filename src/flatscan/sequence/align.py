"""Rigid (+ small dense residual) alignment of flat textures into one (s, t) plane.

Every frame of a capture sequence is flattened on its own (Sections II-VI of
the paper), so its (s, t) plane is a rigid motion of any other frame's: the
maps are metric (geodesic distances are kept), hence no scale. This module
finds that motion from the flat textures alone and applies it:

1. :func:`angle_candidates` -- in-plane angles from log-polar phase
   correlation of the textures' magnitude spectra (translation-invariant;
   Reddy & Chatterji's Fourier-Mellin method with the scale fixed to 1);
2. :func:`align_rigid` -- OpenCV's ``findTransformECC`` (``MOTION_EUCLIDEAN``,
   the alpha masks as template and input masks, coarse to fine) from the
   best of the candidate angles;
3. :func:`residual_flow` -- optionally a dense residual by OpenCV's DIS
   optical flow, smoothed and bounded, for the small non-rigid difference
   between two flattenings of a moving face.

Frames
------
Both images are on one *canvas* and the motions are
:class:`~flatscan.sequence.transform.RigidST` (``st_ref = R(angle) st_frame +
shift``) and :class:`~flatscan.sequence.transform.Residual`, defined with the
canvas convention in :mod:`flatscan.sequence.transform` (re-exported here).

The ECC correlation reported (:func:`masked_ecc`) is the zero-mean
normalised cross-correlation of the grey levels on the pixels both masks
cover -- the quantity ``findTransformECC`` maximises (Evangelidis & Psarakis
2008) -- in [-1, 1].
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from flatscan.sequence.transform import (
    Residual, RigidST, canvas_centers, frame_to_reference, reference_to_frame, resample_rgba, rigid_from_warp,
)

__all__ = ["RigidST", "Residual", "RigidFit", "gray_and_mask", "masked_ecc", "initial_angle", "angle_candidates",
           "align_rigid", "residual_flow", "rigid_from_warp", "frame_to_reference", "reference_to_frame",
           "resample_rgba", "canvas_centers"]


@dataclass(frozen=True, eq=False)
class RigidFit:
    """Result of :func:`align_rigid` on one canvas.

    Attributes
    ----------
    warp : ndarray, shape (2, 3), float64
        ``findTransformECC``'s matrix: reference canvas pixel ``(x, y) =
        (col, row)`` -> the frame's canvas pixel.
    angle_deg : float
        Rotation of the frame into the reference (the RigidST angle).
    initial_angle_deg : float
        The start chosen from the log-polar candidates.
    ecc_before, ecc_after : float
        :func:`masked_ecc` with the identity and with ``warp``.
    converged : bool
        False when ECC failed at the finest level (the start is kept then).
    """

    warp: np.ndarray
    angle_deg: float
    initial_angle_deg: float
    ecc_before: float
    ecc_after: float
    converged: bool


def gray_and_mask(rgba: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Grey level (float32 in [0, 1], Rec. 601) and coverage (alpha > 127) of an RGBA uint8 image."""
    rgba = np.asarray(rgba)
    if rgba.ndim != 3 or rgba.shape[2] != 4 or rgba.dtype != np.uint8:
        raise ValueError(f"rgba: expected an (h, w, 4) uint8 image, got {rgba.shape} {rgba.dtype}")
    g = (0.299 * rgba[..., 0] + 0.587 * rgba[..., 1] + 0.114 * rgba[..., 2]).astype(np.float32) / 255.0
    return g, rgba[..., 3] > 127


def masked_ecc(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> float:
    """Zero-mean normalised cross-correlation of ``a`` and ``b`` (same shape) on ``mask``; NaN if < 16 pixels."""
    m = np.asarray(mask, bool)
    if m.sum() < 16:
        return float("nan")
    x = a[m].astype(np.float64) - a[m].mean()
    y = b[m].astype(np.float64) - b[m].mean()
    den = np.sqrt((x * x).sum() * (y * y).sum())
    return float((x * y).sum() / den) if den > 0 else float("nan")


def _filled(gray: np.ndarray, mask: np.ndarray, sigma: float = 4.0) -> np.ndarray:
    """``gray`` with the uncovered pixels filled by a normalised-convolution blur (no black rim)."""
    m = mask.astype(np.float32)
    num = cv2.GaussianBlur(gray * m, (0, 0), sigma)
    den = cv2.GaussianBlur(m, (0, 0), sigma)
    mean = float(gray[mask].mean()) if mask.any() else 0.5
    fill = np.where(den > 1e-3, num / np.maximum(den, 1e-3), mean)
    return np.where(mask, gray, fill).astype(np.float32)


def _erode(mask: np.ndarray, px: int) -> np.ndarray:
    if px <= 0:
        return mask
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * px + 1, 2 * px + 1))
    return cv2.erode(mask.astype(np.uint8), k).astype(bool)


def _log_polar_spectrum(gray: np.ndarray, mask: np.ndarray, n_angle: int, n_radius: int) -> np.ndarray:
    """High-passed log magnitude spectrum in log-polar coordinates: rows = angle over 360 degrees,
    columns = log radius over the band of wavelengths 3..48 pixels."""
    w = cv2.GaussianBlur(_erode(mask, 2).astype(np.float32), (0, 0), 3.0)
    g = (gray - (gray[mask].mean() if mask.any() else 0.0)) * w
    n = cv2.getOptimalDFTSize(max(g.shape))
    pad = np.zeros((n, n), np.float32)
    pad[:g.shape[0], :g.shape[1]] = g
    F = np.abs(np.fft.fftshift(np.fft.fft2(pad))).astype(np.float32)
    fy, fx = np.meshgrid(np.fft.fftshift(np.fft.fftfreq(n)), np.fft.fftshift(np.fft.fftfreq(n)), indexing="ij")
    X = np.cos(np.pi * fx) * np.cos(np.pi * fy)
    F = np.log1p(F) * ((1.0 - X) * (2.0 - X)).astype(np.float32)  # Reddy & Chatterji's high-pass
    lp = cv2.warpPolar(F, (n_radius, n_angle), (n / 2.0, n / 2.0), n / 2.0, cv2.WARP_POLAR_LOG | cv2.INTER_LINEAR)
    r = np.exp(np.arange(n_radius) * np.log(n / 2.0) / n_radius)  # warpPolar's log radius of each column
    band = (r >= n / 48.0) & (r <= n / 3.0)
    lp = lp[:, band]
    return (lp - lp.mean(axis=0)) / (lp.std(axis=0) + 1e-6)


def angle_candidates(ref_gray: np.ndarray, ref_mask: np.ndarray, gray: np.ndarray, mask: np.ndarray, *,
                     n_angle: int = 720, n_radius: int = 256, peaks: int = 3) -> list[float]:
    """In-plane angles of a frame against the reference by log-polar phase correlation, degrees.

    Magnitude spectra ignore translation; in log-polar coordinates a rotation
    is a cyclic shift along the angle axis. With the scale known (1, the
    maps are metric) only that shift is searched: the cross-power spectrum
    along the angle axis, summed over the radius band and partially whitened
    (divided by the square root of its magnitude: full whitening, classical
    phase correlation, let the noise of the sparse skin spectrum win in
    trials on the synthetic faces), whose inverse transform peaks at the shift. The
    spectrum of a real image is point-symmetric, so each angle is known
    modulo 180 degrees: the caller tries ``a`` and ``a + 180``.

    Returns
    -------
    list of float
        The ``peaks`` best RigidST angles (frame -> reference) in [-90, 90), best first.
    """
    A = np.fft.fft(_log_polar_spectrum(ref_gray, ref_mask, n_angle, n_radius), axis=0)
    B = np.fft.fft(_log_polar_spectrum(gray, mask, n_angle, n_radius), axis=0)
    X = (A * np.conj(B)).sum(axis=1)
    corr = np.real(np.fft.ifft(X / np.sqrt(np.abs(X) + 1e-12)))
    corr = corr[: n_angle // 2] + corr[n_angle // 2:]  # 180-degree period
    order = [int(k) for k in np.argsort(corr)[::-1]]
    out, step = [], 360.0 / n_angle
    for k in order:  # distinct local maxima, at least 3 degrees apart
        a = ((k * step) + 90.0) % 180.0 - 90.0
        if all(abs(((a - b) + 90.0) % 180.0 - 90.0) > 3.0 for b in out):
            out.append(a)
        if len(out) == peaks:
            break
    return out


def initial_angle(ref_gray: np.ndarray, ref_mask: np.ndarray, gray: np.ndarray, mask: np.ndarray,
                  **kw) -> float:
    """The best of :func:`angle_candidates`, degrees in [-90, 90)."""
    return angle_candidates(ref_gray, ref_mask, gray, mask, **kw)[0]


def _rot_about(angle_deg: float, c_ref: np.ndarray, c_frm: np.ndarray) -> np.ndarray:
    """Canvas warp ref pixel -> frame pixel: turn by ``-angle`` about ``c_ref``, then move it onto ``c_frm``."""
    a = np.radians(angle_deg)
    A = np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])  # R(angle)^T
    return np.hstack([A, (c_frm - A @ c_ref)[:, None]])


def _warp_gray(gray, mask, W, shape):
    h, w = shape
    g = cv2.warpAffine(gray, W, (w, h), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                       borderMode=cv2.BORDER_REPLICATE)
    m = cv2.warpAffine(mask.astype(np.float32), W, (w, h), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP) > 0.99
    return g, m


def _ecc_level(T, I, Tm, Im, W, max_iter, eps):
    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, max_iter, eps)
    if hasattr(cv2, "findTransformECCWithMask"):  # recent OpenCV (the 5.x wheel here): both masks
        _, W = cv2.findTransformECCWithMask(T, I, Tm, Im, W, cv2.MOTION_EUCLIDEAN, crit, 5)
    else:
        _, W = cv2.findTransformECC(T, I, W, cv2.MOTION_EUCLIDEAN, crit, Im, 5)
    return W


def align_rigid(ref_rgba: np.ndarray, rgba: np.ndarray, *, levels: int | None = None, max_iter: int = 200,
                eps: float = 1e-6, erode_px: int = 2) -> RigidFit:
    """Rigid alignment of a frame's flat texture to the reference's on one canvas.

    Parameters
    ----------
    ref_rgba, rgba : ndarray, shape (h, w, 4), uint8
        The reference's and the frame's flat textures on the same canvas
        (alpha = coverage).
    levels : int, optional, keyword-only
        Pyramid levels for ECC (halving each); by default down to ~40 px.
    max_iter, eps : keyword-only
        ECC termination per level.
    erode_px : int, keyword-only
        Masks are eroded by this many pixels (the texture's edge is sampled
        from the capture's silhouette and least reliable).

    Returns
    -------
    RigidFit

    Raises
    ------
    ValueError
        If the images differ in shape or either covers fewer than 64 pixels.
    """
    T, Tm = gray_and_mask(ref_rgba)
    I, Im = gray_and_mask(rgba)
    if T.shape != I.shape:
        raise ValueError(f"rgba: expected the reference's canvas {T.shape}, got {I.shape}")
    Tm, Im = _erode(Tm, erode_px), _erode(Im, erode_px)
    if Tm.sum() < 64 or Im.sum() < 64:
        raise ValueError(f"rgba: too little coverage to align ({int(Tm.sum())} and {int(Im.sum())} pixels)")
    Tf, If = _filled(T, Tm), _filled(I, Im)
    ecc_before = masked_ecc(Tf, If, Tm & Im)

    def centroid(m):
        r, c = np.nonzero(m)
        return np.array([c.mean(), r.mean()])

    if levels is None:
        levels = max(1, int(np.floor(np.log2(min(T.shape) / 40.0))) + 1)
    best = None
    # Every start runs ECC coarse to fine and the best correlation wins: a start's own
    # correlation is too weak a test on skin (the 180-degree twin can score higher).
    starts = [c + k for c in angle_candidates(T, Tm, I, Im) for k in (0.0, 180.0)] + [0.0]
    for a in starts:  # the spectrum's 180-degree ambiguity, and no rotation at all
        W, converged = _ecc_pyramid(Tf, If, Tm, Im, _rot_about(a, centroid(Tm), centroid(Im)), levels, max_iter, eps)
        g, m = _warp_gray(If, Im, W, T.shape)
        score = masked_ecc(Tf, g, Tm & m)
        if best is None or (np.isfinite(score) and not score <= best[0]):
            best = (score, a, W, converged)
    ecc_after, a_init, W, converged = best
    angle = float(np.degrees(np.arctan2(W[0, 1], W[0, 0])))
    return RigidFit(warp=W, angle_deg=angle, initial_angle_deg=float((a_init + 180) % 360 - 180),
                    ecc_before=ecc_before, ecc_after=ecc_after, converged=converged)


def _ecc_pyramid(Tf, If, Tm, Im, W, levels, max_iter, eps):
    """ECC (MOTION_EUCLIDEAN, both masks) from ``W`` over a pyramid of ``levels`` halvings."""
    converged = True
    for k in reversed(range(levels)):
        f = 0.5 ** k
        S = np.diag([f, f, 1.0])
        S[:2, 2] = 0.5 * f - 0.5  # pixel centres: x_coarse = (x + 0.5) f - 0.5
        size = (max(1, round(Tf.shape[1] * f)), max(1, round(Tf.shape[0] * f)))
        def rs(x, interp=cv2.INTER_AREA, size=size, k=k):
            return cv2.resize(x, size, interpolation=interp) if k else x
        Wk = (S @ np.vstack([W, [0, 0, 1]]) @ np.linalg.inv(S))[:2].astype(np.float32)
        Tmk = (rs(Tm.astype(np.uint8) * 255, cv2.INTER_NEAREST) > 127).astype(np.uint8) * 255
        Imk = (rs(Im.astype(np.uint8) * 255, cv2.INTER_NEAREST) > 127).astype(np.uint8) * 255
        try:
            Wk = _ecc_level(rs(Tf), rs(If), Tmk, Imk, Wk, max_iter, eps)
        except cv2.error:
            converged = k > 0 and converged
            continue
        W = (np.linalg.inv(S) @ np.vstack([Wk.astype(np.float64), [0, 0, 1]]) @ S)[:2]
    return W, converged


def residual_flow(ref_rgba: np.ndarray, aligned_rgba: np.ndarray, bounds, *, sigma: float = 4.0,
                  max_px: float = 3.0) -> Residual:
    """Dense non-rigid residual between the reference and a rigidly aligned frame (same canvas).

    OpenCV's DIS optical flow (preset MEDIUM) from the reference to the
    frame, kept on the pixels both cover, smoothed by a normalised Gaussian
    of ``sigma`` pixels, faded to 0 outside the overlap and bounded to
    ``max_px`` pixels of magnitude.

    Parameters
    ----------
    ref_rgba, aligned_rgba : ndarray, shape (h, w, 4), uint8
    bounds : (s0, t0, s1, t1)
        The canvas (metres per pixel for the result).
    sigma, max_px : float, keyword-only

    Returns
    -------
    Residual
        ``d`` in metres; ``st_frame = rigid^-1(st_ref + d)``.
    """
    if not (sigma > 0 and max_px > 0):
        raise ValueError(f"sigma, max_px: expected positive numbers, got {sigma!r}, {max_px!r}")
    T, Tm = gray_and_mask(ref_rgba)
    I, Im = gray_and_mask(aligned_rgba)
    if T.shape != I.shape:
        raise ValueError(f"aligned_rgba: expected the reference's canvas {T.shape}, got {I.shape}")
    both = _erode(Tm & Im, 2)
    u8 = lambda g, m: np.round(_filled(g, m) * 255).astype(np.uint8)  # noqa: E731
    dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM)
    flow = dis.calc(u8(T, Tm), u8(I, Im), None)
    m = both.astype(np.float32)
    den = cv2.GaussianBlur(m, (0, 0), sigma)
    fl = np.stack([cv2.GaussianBlur(flow[..., k] * m, (0, 0), sigma) for k in range(2)], -1)
    fl = np.where(den[..., None] > 0.05, fl / np.maximum(den, 1e-6)[..., None], 0.0)
    fl *= np.clip(den / 0.5, 0, 1)[..., None]  # fade out beyond the overlap
    mag = np.linalg.norm(fl, axis=-1)
    fl *= np.minimum(1.0, max_px / np.maximum(mag, 1e-12))[..., None]
    h, w = T.shape
    s0, t0, s1, t1 = bounds
    d = fl * np.array([(s1 - s0) / w, (t1 - t0) / h], np.float32)
    return Residual(d=d.astype(np.float32), bounds=tuple(bounds), size=(h, w))
