"""Classical scaling of landmark geodesic distances (the paper's Section IV).

``M = D o D`` (squared geodesic distances), ``B = -1/2 J M J`` with the
centring matrix ``J = I - 11'/k`` (Eq. 3), spectral decomposition
``B = Q Lambda Q'``, and the flat coordinates ``X = Q+ Lambda+^(1/2)``
(Eq. 6) from the ``dim`` largest eigenpairs. The whole spectrum says how far
the distances are from Euclidean: for a developable surface ``B`` has exactly
two non-zero eigenvalues (Section IV), so the share held by the kept two is
1 and the negative mass is 0.

The result also carries what landmark MDS needs to place every other vertex
from its distances to the landmarks (de Silva and Tenenbaum 2003; see
:func:`flatscan.core.interpolate.landmark_st`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import eigh, eigvalsh
from flatscan.core._threads import one_blas_thread

__all__ = ["ClassicalScaling", "check_distances", "classical_scaling"]


@dataclass(frozen=True, eq=False)
class ClassicalScaling:
    """Result of classical scaling on ``k`` landmarks.

    Attributes
    ----------
    X : ndarray, shape (k, dim), float64
        Flat coordinates ``Q+ Lambda+^(1/2)`` of the landmarks, (s, t) in the
        units of ``D`` (metres), centred on the origin, orientation as the
        eigenvectors came (sign-normalised); see :func:`orient`.
    eigenvalues : ndarray, shape (dim,), float64
        The kept eigenvalues of ``B``, largest first (all positive).
    spectrum : ndarray, shape (k,), float64
        All eigenvalues of ``B``, largest first.
    share : float
        Sum of the kept eigenvalues over the sum of ``|all eigenvalues|``.
    negative_mass : float
        Sum of ``|negative eigenvalues|`` over the sum of ``|all eigenvalues|``.
    D : ndarray, shape (k, k), float64
        The symmetrised landmark distances ``(D + D')/2`` that were scaled.
    mean_sq : ndarray, shape (k,), float64
        ``mean_delta``: the mean over landmarks of the squared distances to
        each landmark, ``M.mean(axis=0)``.
    pinv : ndarray, shape (dim, k), float64
        ``L# = Lambda+^(-1/2) Q+'``, the pseudo-inverse transform of landmark
        MDS: a point with squared landmark distances ``delta`` (k,) goes to
        ``-1/2 L# (delta - mean_sq)``.
    """

    X: np.ndarray
    eigenvalues: np.ndarray
    spectrum: np.ndarray
    share: float
    negative_mass: float
    D: np.ndarray
    mean_sq: np.ndarray
    pinv: np.ndarray

    @property
    def k(self) -> int:
        """Number of landmarks."""
        return int(self.X.shape[0])

    @property
    def dim(self) -> int:
        """Dimension of the embedding."""
        return int(self.X.shape[1])


def check_distances(D, name: str = "D") -> np.ndarray:
    """Validate a square distance matrix and return it symmetrised.

    Parameters
    ----------
    D : array_like, shape (k, k)
        Distances; must be finite and non-negative.
    name : str
        Parameter name used in error messages.

    Returns
    -------
    ndarray, shape (k, k), float64
        ``(D + D') / 2`` with a zero diagonal.

    Raises
    ------
    ValueError
        If ``D`` is not square, not finite or has negative entries.
    """
    D = np.asarray(D, dtype=np.float64)
    if D.ndim != 2 or D.shape[0] != D.shape[1]:
        raise ValueError(f"{name}: expected a square (k, k) array, got shape {D.shape}")
    if not np.isfinite(D).all():
        raise ValueError(f"{name}: expected finite distances, got {int((~np.isfinite(D)).sum())} non-finite entries")
    if (D < 0).any():
        raise ValueError(f"{name}: expected non-negative distances, got minimum {D.min():.6g}")
    S = 0.5 * (D + D.T)
    np.fill_diagonal(S, 0.0)
    return S


def _double_centre(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``B = -1/2 J M J`` without forming ``J``; also the column means of ``M``."""
    mean = M.mean(axis=0)
    grand = mean.mean()
    B = -0.5 * (M - mean[None, :] - mean[:, None] + grand)
    return 0.5 * (B + B.T), mean


def classical_scaling(D, *, dim: int = 2) -> ClassicalScaling:
    """Flatten landmarks by classical scaling of their geodesic distances.

    The paper's Section IV: ``M = D o D``, ``B = -1/2 J M J``, the ``dim``
    largest eigenpairs of ``B`` by a symmetric solver that extracts only
    those (``scipy.linalg.eigh`` with ``subset_by_index``; the paper uses the
    power method / Lanczos to the same end), and ``X = Q+ Lambda+^(1/2)``
    (Eq. 6). The full spectrum (``eigvalsh``, eigenvalues only) gives the
    share and the negative mass.

    Each eigenvector's sign is fixed so that its entry of largest magnitude
    is positive (first such entry on ties); use :func:`orient` to align the
    result with the (u, v) grid.

    Parameters
    ----------
    D : array_like, shape (k, k), float64
        Geodesic distances between landmarks (metres); symmetrised as
        ``(D + D') / 2`` first.
    dim : int, keyword-only
        Embedding dimension, ``1 <= dim < k``.

    Returns
    -------
    ClassicalScaling

    Raises
    ------
    ValueError
        If ``D`` is not a square finite non-negative matrix of at least
        ``dim + 1`` points, ``dim`` is not a positive integer, or ``B`` has
        fewer than ``dim`` clearly positive eigenvalues (e.g. collinear
        landmarks for ``dim=2``).
    """
    if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim < 1:
        raise ValueError(f"dim: expected a positive integer, got {dim!r}")
    dim = int(dim)
    S = check_distances(D)
    k = S.shape[0]
    if k <= dim:
        raise ValueError(f"D: expected more than dim={dim} points, got {k}")
    M = S * S
    B, mean_sq = _double_centre(M)
    # One BLAS thread: a k x k problem (k ~ 625) takes ~0.03 s on one core, but OpenBLAS's own
    # threads, started for it on a busy machine, spin and wait for seconds (5 s measured, issue 15).
    with one_blas_thread():
        spectrum = eigvalsh(B)[::-1]
        w, Q = eigh(B, subset_by_index=[k - dim, k - 1])
    w, Q = w[::-1], Q[:, ::-1]
    scale = max(abs(spectrum[0]), abs(spectrum[-1]), np.finfo(float).tiny)
    if not (w[-1] > 1e3 * k * np.finfo(float).eps * scale):
        raise ValueError(
            f"D: the distances are degenerate, eigenvalue {dim} of B is not clearly positive "
            f"({w[-1]:.3g}, largest {spectrum[0]:.3g})"
        )
    # Deterministic signs: the entry of largest magnitude of each eigenvector is positive.
    big = np.argmax(np.abs(Q), axis=0)
    Q = Q * np.sign(Q[big, np.arange(dim)])[None, :]
    root = np.sqrt(w)
    X = Q * root[None, :]
    absum = np.abs(spectrum).sum()
    share = float(w.sum() / absum)
    negative_mass = float(-spectrum[spectrum < 0].sum() / absum)
    return ClassicalScaling(
        X=X,
        eigenvalues=w.copy(),
        spectrum=spectrum.copy(),
        share=share,
        negative_mass=negative_mass,
        D=S,
        mean_sq=mean_sq,
        pinv=(Q / root[None, :]).T.copy(),
    )
