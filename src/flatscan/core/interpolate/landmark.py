"""Place every vertex from its geodesic distances to the landmarks (landmark MDS).

Beyond the paper (which interpolates bilinearly between landmarks, Section
VI): landmark MDS (de Silva and Tenenbaum, "Global versus local methods in
nonlinear dimensionality reduction", NIPS 2003) places a point with squared
geodesic distances ``delta`` (k,) to the ``k`` landmarks at

    x = -1/2 L# (delta - mean_delta)

where ``L# = Lambda+^(-1/2) Q+'`` and ``mean_delta`` come from the classical
scaling of the landmarks (Section IV). Every vertex gets its own position
from distances the fast marching already computed: no patch seams, no
interpolation in (u, v). A landmark lands exactly on its classical-scaling
position (``q' B e_i = lambda q_i`` because ``q' 1 = 0``), and on a flat
surface every vertex lands exactly on its flat position.
"""

from __future__ import annotations

import numpy as np
from flatscan.core._threads import one_blas_thread

from flatscan.core.mds.classical import ClassicalScaling

__all__ = ["landmark_st"]

# Columns of D_all processed per block (bounds the temporary D_all**2). The block boundaries decide
# which BLAS kernel sums each column (OpenBLAS takes another path for small products), so they are
# kept as they were: the same bits.
_BLOCK = 8192
# Relative residual below which the map from classical to final positions is affine.
_AFFINE_RTOL = 1e-9


def _classical_positions(D_all: np.ndarray, cs: ClassicalScaling) -> np.ndarray:
    n = D_all.shape[1]
    out = np.empty((n, cs.dim))
    # One BLAS thread (as classical_scaling): OpenBLAS's second thread on a busy 2-core machine
    # made these (dim, k) x (k, block) products 2-3 times slower (issue 15), and the sums no
    # longer depend on the machine's core count.
    # One buffer for the squared blocks: a fresh (k, 8192) temporary per block is page-faulted in again.
    k = D_all.shape[0]
    buf = np.empty(k * min(_BLOCK, n))
    with one_blas_thread():
        offset = cs.pinv @ cs.mean_sq
        for a in range(0, n, _BLOCK):
            w = min(_BLOCK, n - a)
            sq = buf[: k * w].reshape(k, w)  # contiguous, as D_all[:, a:a + w] ** 2 was
            np.square(D_all[:, a : a + w], out=sq)
            out[a : a + w] = (-0.5 * (cs.pinv @ sq - offset[:, None])).T
    return out


def landmark_st(D_all, cs: ClassicalScaling, *, X=None, vertex=None) -> np.ndarray:
    """Flat (s, t) position of every vertex by landmark MDS.

    Each vertex is first placed in the frame of the classical scaling
    ``cs.X`` by ``x = -1/2 L# (delta_x - mean_delta)`` (de Silva and
    Tenenbaum 2003). When the landmarks' final positions ``X`` differ from
    ``cs.X`` (oriented by :func:`flatscan.core.mds.orient`, refined by
    :func:`flatscan.core.mds.smacof`), the same transform is carried over to every
    vertex as follows:

    * the least-squares affine map ``cs.X -> X`` is fitted; when it is exact
      (relative residual <= 1e-9, e.g. a rotation, reflection or
      translation, which is what ``orient`` does) it is applied as is;
    * otherwise (SMACOF) the landmarks' residuals from that affine map are
      interpolated over the classical (s, t) plane by a thin-plate spline
      (``scipy.interpolate.RBFInterpolator``, no smoothing) and added, so the
      result is smooth and every landmark lands exactly on its row of ``X``.

    Parameters
    ----------
    D_all : array_like, shape (k, n), float64
        Geodesic distance from each landmark (rows, in the order of ``cs``)
        to every mesh vertex (metres).
    cs : ClassicalScaling
        Classical scaling of the landmarks' mutual distances.
    X : array_like, shape (k, dim), float64, optional, keyword-only
        Final landmark positions (s, t); default ``cs.X``.
    vertex : array_like, shape (k,), int, optional, keyword-only
        Mesh vertex id of each landmark (``Landmarks.vertex``). When given,
        the landmarks' own columns of ``D_all`` are replaced by the
        symmetrised distances ``cs.D`` that were scaled, so the landmarks
        land exactly on ``X`` even when the fast marching distances are
        slightly asymmetric.

    Returns
    -------
    ST : ndarray, shape (n, dim), float64
        Flat position of every vertex, (s, t) in the units of ``D_all``.

    Raises
    ------
    ValueError
        If the shapes disagree or the values are not finite and non-negative.
    """
    if not isinstance(cs, ClassicalScaling):
        raise ValueError(f"cs: expected a ClassicalScaling, got {type(cs).__name__}")
    D_all = np.asarray(D_all, dtype=np.float64)
    k = cs.k
    if D_all.ndim != 2 or D_all.shape[0] != k:
        raise ValueError(f"D_all: expected shape ({k}, n), got {D_all.shape}")
    # min and max propagate NaN and catch the infinities: two passes, no (k, n) temporaries
    lo, hi = (float(D_all.min()), float(D_all.max())) if D_all.size else (0.0, 0.0)
    if not (np.isfinite(lo) and np.isfinite(hi)):
        raise ValueError("D_all: expected finite distances (is every vertex reachable?)")
    if lo < 0:
        raise ValueError("D_all: expected non-negative distances")
    if vertex is not None:
        vertex = np.asarray(vertex)
        if vertex.shape != (k,) or not np.issubdtype(vertex.dtype, np.integer):
            raise ValueError(f"vertex: expected an integer array of shape ({k},), got {vertex.dtype} {vertex.shape}")
        if vertex.size and (vertex.min() < 0 or vertex.max() >= D_all.shape[1]):
            raise ValueError(f"vertex: expected ids in [0, {D_all.shape[1]}), got range [{vertex.min()}, {vertex.max()}]")
    ST = _classical_positions(D_all, cs)
    if vertex is not None:
        ST[vertex] = _classical_positions(cs.D, cs)
    if X is None:
        return ST
    X = np.asarray(X, dtype=np.float64)
    if X.shape != cs.X.shape:
        raise ValueError(f"X: expected shape {cs.X.shape}, got {X.shape}")
    if not np.isfinite(X).all():
        raise ValueError("X: expected finite values")
    Xc = np.hstack([cs.X, np.ones((k, 1))])
    W, *_ = np.linalg.lstsq(Xc, X, rcond=None)
    resid = X - Xc @ W
    extent = max(float(np.ptp(X, axis=0).max()), np.finfo(float).tiny)
    out = ST @ W[:-1] + W[-1]
    if np.abs(resid).max() <= _AFFINE_RTOL * extent:
        return out
    from scipy.interpolate import RBFInterpolator  # only after SMACOF; scipy.interpolate costs ~70 ms to import

    tps = RBFInterpolator(cs.X, resid, kernel="thin_plate_spline", degree=1, smoothing=0.0)
    return out + tps(ST)
