"""The minimiser of the injective refinement: preconditioned L-BFGS with an injective step bound.

Used by :func:`flatscan.core.refine.refine_injective` (see its module for the
energy). Every step is cut below the first zero signed area of a positive
triangle (:func:`flatscan.core.refine._kernels.max_step`); the untangling phase
regularises the barrier (Garanzha et al. 2021) until no triangle is folded.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from flatscan.core.refine import _kernels as K
from flatscan.core.geometry import signed_areas

__all__ = ["Energy", "lbfgs", "preconditioner", "untangle"]

_MEMORY = 8  # L-BFGS pairs kept
_STEP_FRACTION = 0.8  # of the distance to the first zero area
_ARMIJO = 1e-4


class _Pinned:
    """``M[free, free]^-1`` on the free rows, zero on the pinned ones (the L-BFGS steps then never move them)."""

    def __init__(self, M, free):
        self.free = free
        Mf = M.tocsr()[free][:, free]
        reg = 1e-9 * float(np.abs(Mf.diagonal()).mean())  # a free piece touching no pinned vertex
        self.lu = splu((Mf + sp.identity(len(free)) * reg).tocsc(), permc_spec="COLAMD")

    def solve(self, G):
        out = np.zeros_like(G)
        out[self.free] = self.lu.solve(np.ascontiguousarray(G[self.free]))
        return out


def preconditioner(F, R, Aw, lv, n, w, free=None):
    """Factorised ``M = 2 w diag(pair counts) + 4 L_barrier`` (an SPD stand-in for the Hessian).

    With ``free`` (vertex ids), only those rows move: its ``solve`` is zero on the others.
    """
    g = np.empty((len(F), 3, 2))
    g[:, 1] = R[:, 0]
    g[:, 2] = R[:, 1]
    g[:, 0] = -R[:, 0] - R[:, 1]
    vals = 4.0 * Aw[:, None, None] * np.einsum("tik,tjk->tij", g, g)
    rows = np.repeat(F, 3, axis=1).ravel()
    cols = np.tile(F, (1, 3)).ravel()
    L = sp.coo_matrix((vals.ravel(), (rows, cols)), shape=(n, n))
    count = np.full(n, float(len(lv)))
    np.add.at(count, lv, n - 2.0)
    M = (L + sp.diags(2.0 * w * count)).tocsc()
    return splu(M, permc_spec="COLAMD") if free is None else _Pinned(M, np.asarray(free, np.int64))


class Energy:
    """E(X) and its gradient for fixed data.

    ``barrier="dirichlet"``: ``mu sum_t a_t (|J|^2 + |J^-1|^2 - 4)`` with
    ``a_t = A_t / sum A``. ``"sander"``: ``mu (L2^2 - 1)`` with Sander's
    squared L2 stretch after the best global scale, ``L2^2 = (sum_t a_t
    |J^-1|^2 / 2) (flat area / surface area)`` -- scale-invariant, so the
    stress alone sets the scale. ``eps > 0`` switches the barrier to the
    regularised untangling energy (:func:`flatscan.core.refine._kernels.barrier_energy`).

    ``Fa`` (default ``F``) are the triangles whose flat area the Sander
    barrier's scale counts, ``area_scale`` one over their surface area:
    the triangles of non-negligible barrier weight
    (:func:`flatscan.core.refine.weights.barrier_weights`), so that ``L2`` is
    that of the surface they sample and 1 exactly at its isometry.
    ``a_untangle`` (default ``a``) weighs the triangles while untangling:
    their surface areas, so that no triangle of small weight stays folded.
    """

    def __init__(self, F, R, a, lv, D, w, mu, barrier):
        self.F, self.R, self.a, self.lv, self.D, self.w = F, R, a, lv, D, w
        self.mu, self.sander = mu, barrier == "sander"
        self.T = np.empty((len(F), 3, 2))
        self.eps = 0.0
        self.area_scale = 1.0  # 1 / surface area of Fa (set by the caller)
        self.Fa = F
        self.a_untangle = a  # the weights while untangling (eps > 0): every triangle must come out positive

    def _barrier(self, X, G):
        """Barrier energy; adds its gradient to ``G`` unless ``G`` is None."""
        F, R, mu = self.F, self.R, self.mu
        if self.eps > 0 or not self.sander:
            aw = mu * (self.a_untangle if self.eps > 0 else self.a)
            if G is None:
                return K.barrier_energy(X, F, R, aw, self.eps, 1.0)
            return K.barrier_grad(X, F, R, aw, G, self.T, self.eps, 1.0)
        half = 0.5 * self.a
        G1 = np.zeros_like(X)
        b1 = K.barrier_grad(X, F, R, half, G1, self.T, 0.0, 0.0) + 1.0  # sum a |J^-1|^2 / 2
        if not np.isfinite(b1):
            return np.inf
        G2 = np.zeros_like(X)
        b2 = K.area_grad(X, self.Fa, self.area_scale, G2)  # flat area / surface area
        if G is not None:
            G += mu * (b2 * G1 + b1 * G2)
        return mu * (b1 * b2 - 1.0)

    def __call__(self, X):
        b = self._barrier(X, None)
        return np.inf if not np.isfinite(b) else b + K.stress_energy(X, self.lv, self.D, self.w)

    def grad(self, X):
        G = np.zeros_like(X)
        b = self._barrier(X, G)
        if not np.isfinite(b):
            return np.inf, G
        return b + K.stress_grad(X, self.lv, self.D, self.w, G), G


def _lbfgs_direction(G, S, Y, lu):
    """Two-loop recursion with ``H0 = gamma M^-1`` (``S, Y``: lists of (n, 2) arrays, oldest first)."""
    if not S:
        return -lu.solve(G)
    Sa, Ya = np.stack(S), np.stack(Y)
    rho = np.array([1.0 / K.dot(y, s) for s, y in zip(S, Y)])
    alpha = np.empty(len(S))
    q = K.two_loop_first(G, Sa, Ya, rho, alpha)
    r = lu.solve(q)
    My = lu.solve(Y[-1])
    r *= K.dot(S[-1], Y[-1]) / K.dot(Y[-1], My)
    return -K.two_loop_second(r, Sa, Ya, rho, alpha)


def _line_search(X, E, G, P, energy: Energy, F, bounded: bool):
    """Backtracking Armijo step along ``P``, below the first zero area when ``bounded``."""
    slope = K.dot(G, P)
    t = min(1.0, _STEP_FRACTION * K.max_step(X, P, F)) if bounded else 1.0
    limited = t < 1.0
    Xn = X + t * P
    En, Gn = energy.grad(Xn)
    while not En <= E + _ARMIJO * t * slope and t > 1e-14:
        t *= 0.5
        Xn = X + t * P
        En = energy(Xn)
        Gn = None
    if Gn is None and En < E:
        En, Gn = energy.grad(Xn)
    return Xn, En, Gn, limited


def lbfgs(X, energy: Energy, lu, F, max_iter, tol, *, bounded, stop=None, patient=False):
    """Preconditioned L-BFGS; with ``bounded`` every step stays below the first zero signed area.

    With ``patient``, a step cut short by the area bound does not count for
    the relative-energy stop (it says nothing about convergence). Returns
    X, the energies, the min signed areas of the iterates, converged, reason.
    """
    E, G = energy.grad(X)
    hist, amin = [E], [float(signed_areas(X, F).min())]
    S, Y = [], []
    reason, converged = f"max_iter ({max_iter}) reached", False
    for _ in range(max_iter):
        P = _lbfgs_direction(G, S, Y, lu)
        if not K.dot(G, P) < 0:  # not a descent direction: restart from the preconditioned gradient
            S, Y = [], []
            P = -lu.solve(G)
        Xn, En, Gn, limited = _line_search(X, E, G, P, energy, F, bounded)
        if not En < E:
            reason, converged = "the line search made no progress", True
            break
        S.append(Xn - X)
        Y.append(Gn - G)
        if K.dot(S[-1], Y[-1]) <= 1e-16 * K.dot(S[-1], S[-1]):
            S, Y = S[:-1], Y[:-1]
        if len(S) > _MEMORY:
            S, Y = S[1:], Y[1:]
        rel = (E - En) / max(abs(E), 1e-300)
        X, E, G = Xn, En, Gn
        hist.append(E)
        amin.append(float(signed_areas(X, F).min()))
        if stop is not None and stop(X):
            reason, converged = "stop condition met", True
            break
        if rel < tol and not (patient and limited):
            reason, converged = f"relative energy decrease {rel:.2e} < tol {tol:g}", True
            break
    return X, np.asarray(hist), np.asarray(amin), converged, reason


def untangle(X, energy: Energy, lu, F, R, max_iter, *, bounded=True, eps=1.0, inner=20, inner_tol=1e-3, patience=3):
    """Remove the folds of ``X`` by minimising E with a regularised barrier, shrinking ``eps``.

    The schedule of Garanzha et al. (2021): after each inner minimisation
    (at most ``inner`` L-BFGS steps, to a relative energy decrease
    ``inner_tol``), ``mu = (1 - sigma) chi(d_min, eps)`` with ``sigma`` the
    relative energy decrease (clamped to [0.1, 0.9]), and
    ``eps = 2 sqrt(mu (mu - d_min))`` while ``d_min < mu``; ``eps`` starts
    at ``eps`` (1 suits a map at the surface's scale, where det J is near 1).
    Steps are bounded so no positive triangle flips; it gives up when
    ``patience`` rounds in a row do not lower the number of folds.
    With ``bounded=False`` the steps are not cut: a positive triangle may
    flip on the way (the regularised energy is finite there), which a
    patch whose folds wrap around its free border needs.
    Returns the first fold-free iterate, or None, and the iterations used.
    """
    used, stuck, best = 0, 0, np.inf
    energy.eps = eps
    ok = lambda Z: K.min_det(Z, F, R) > 0
    try:
        while used < max_iter and stuck < patience:
            E0 = energy(X)
            X, hist, _, _, _ = lbfgs(X, energy, lu, F, min(inner, max_iter - used), inner_tol, bounded=bounded,
                                     stop=ok)
            used += len(hist) - 1
            n_bad = int((signed_areas(X, F) <= 0).sum())
            stuck = stuck + 1 if n_bad >= best else 0
            best = min(best, n_bad)
            dmin = K.min_det(X, F, R)
            if dmin > 0:
                return X, used
            sigma = min(max(1.0 - hist[-1] / E0, 0.1), 0.9)  # E may be < 0 (the -4 offset): clamp
            if not np.isfinite(dmin):
                break
            chi = 0.5 * (dmin + np.sqrt(energy.eps ** 2 + dmin ** 2))
            mu = (1.0 - sigma) * chi
            energy.eps = 2.0 * np.sqrt(mu * (mu - dmin)) if dmin < mu else 1e-8
        return None, used
    finally:
        energy.eps = 0.0
