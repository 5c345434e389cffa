"""Projected Newton on the injective refinement's energy (stress + barrier), from a fold-free start.

Every step solves ``H P = -G`` with ``H`` the energy's Hessian made positive
definite term by term: each triangle's barrier Hessian in closed form
(:func:`flatscan.core.refine._hessian.barrier_hessian`, Smith, de Goes and
Kim 2019) and the stress's per-vertex 2 x 2 blocks with the landmarks held
fixed (:func:`flatscan.core.refine._hessian.stress_hessian`). The step is cut
below the first zero signed area (Smith and Schaefer 2015, as the L-BFGS
minimiser does), then backtracked (Armijo). After every step the map is
scaled about its centroid by the factor that minimises the stress exactly
(the Sander barrier is scale-invariant, so this never raises the energy): the
one direction the per-vertex stress blocks do not see.

The landmarks: every vertex's stress couples it to the 64 landmarks, so the
exact Hessian has 128 dense rows and columns. Holding the landmark positions
fixed in it keeps the Hessian as sparse as the mesh (and it is the exact
Hessian of every other vertex); a landmark's own rows keep the sum of its
pairs' blocks. Measured on the Biwi face (11,863 vertices, from its
locally unfolded map), see the commit that introduced this module.

Factorisation: sparse Cholesky by cholespy (CHOLMOD) when it is installed,
else SuperLU in symmetric mode; the sparsity pattern (the mesh's vertex
adjacency, 2 x 2 blocks) is built once. cholespy redoes its symbolic analysis
with every factorisation (0.6 s at 77k unknowns, the bunny range grid), so a
factor serves many steps: each later step solves its own Hessian by
conjugate gradients preconditioned by the factor (an inexact Newton step,
relative residual ``_CG_RTOL``), and the Hessian is factorised again when CG
needs more than ``_CG_REFRESH`` iterations. On the bunny this took 13
factorisations in 20 steps (the lagged factor used as the Hessian) to 3 in
11, refine 23.1 s -> 9.4 s; Biwi face 0 6.6 s -> 3.0 s (same run, loaded
machine), the same Stress-1 and L2 to 4 digits.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import LinearOperator, cg

from flatscan.core._threads import one_blas_thread
from flatscan.core.refine import _hessian as H
from flatscan.core.refine import _kernels as K
from flatscan.core.geometry import signed_areas

__all__ = ["Hessian", "newton"]

_STEP_FRACTION = 0.8
_ARMIJO = 1e-4
# CG on a step's Hessian, preconditioned by an earlier step's factor: solved to this relative residual
# (an inexact Newton step), a refactorisation when it takes more than _CG_REFRESH iterations, and the
# exact factor when it does not converge in _CG_MAX. Counted in triangular solves (a factorisation ~ 50
# at 77k unknowns), 1e-1 would save some (OpenNI frame 573 against 993, bunny 223 against 260), but its
# steps lead a Tutte start of the Biwi face along another path, whose boundary meets itself where the
# overlap guard then stops it (Stress-1 0.185 against 0.0307 at 1e-2: test_overlap.py)
_CG_RTOL = 1e-2
_CG_REFRESH = 30
_CG_MAX = 80


def _factor(n, indptr, indices, data):
    """A solver for the SPD matrix in CSC arrays: cholespy (CHOLMOD) if importable, else SuperLU."""
    try:
        import cholespy
    except ImportError:  # pragma: no cover - cholespy is a core dependency; SuperLU keeps it working without
        cholespy = None
    if cholespy is not None:
        # Handed over as CSR (the same arrays: the matrix is symmetric): cholespy converts CSR and COO into
        # buffers of its own, but sorts a CSC matrix in the caller's arrays and realloc()s them (2.2.0,
        # cholesky_solver.cpp, csc_sum_duplicates): numpy memory that malloc did not hand out, e.g. an
        # unpickled array's, aborts the process ("realloc(): invalid pointer").
        s = cholespy.CholeskySolverD(n, indptr.astype(np.int32), indices.astype(np.int32),
                                     np.ascontiguousarray(data, dtype=np.float64), cholespy.MatrixType.CSR)

        def solve(b):
            x = np.zeros_like(b)
            s.solve(np.ascontiguousarray(b), x)
            return x
        return solve
    from scipy.sparse.linalg import splu

    lu = splu(sp.csc_matrix((data, indices, indptr), shape=(n, n)), permc_spec="MMD_AT_PLUS_A",
              options={"SymmetricMode": True})
    return lu.solve


def _pattern(F, n):
    """The CSC pattern of the 2 x 2-block Hessian over the triangles ``F`` and every vertex's own block.

    Returns ``slot`` (each value of ``Ht (m, 6, 6)`` then ``B (n, 2, 2)``, raveled: its position in
    ``data``), ``indices``, ``indptr`` (sorted CSC over the interleaved dofs ``2 v + (0: s, 1: t)``) and
    ``diag`` (the diagonal's positions). Built on the vertex pattern, a quarter of the dof pattern's
    entries (the megapixel level's 1.0 M: 0.43 s with ``np.unique`` over the dof entries).
    """
    m = len(F)
    a = np.r_[np.repeat(F, 3, axis=1).ravel(), np.arange(n)]  # row vertex of (t, i, j), then (v, v)
    b = np.r_[np.tile(F, (1, 3)).ravel(), np.arange(n)]  # column vertex
    uniq, vslot = np.unique(b * n + a, return_inverse=True)  # column-major: CSC order
    vrow, vcol = uniq % n, uniq // n
    vptr = np.searchsorted(vcol, np.arange(n + 1))
    count = np.diff(vptr)
    rank = np.arange(len(uniq)) - vptr[vcol]
    # dof entry (2 row + p, 2 col + q) of vertex entry e: column 2 col + q holds the rows 2 r + p of the
    # vertex column's rows r in order
    base = 4 * vptr[vcol] + 2 * rank  # (p, q) = (0, 0)
    step_q = 2 * count[vcol]

    def where(e, p, q):
        return base[e] + p + q * step_q[e]
    pq = np.array([[0, 0], [0, 1], [1, 0], [1, 1]])
    indices = np.empty(4 * len(uniq), np.int64)
    for p, q in pq:
        indices[where(np.arange(len(uniq)), p, q)] = 2 * vrow + p
    indptr = np.empty(2 * n + 1, np.int64)
    indptr[0:2 * n:2] = 4 * vptr[:-1]
    indptr[1:2 * n:2] = 4 * vptr[:-1] + 2 * count
    indptr[-1] = 4 * len(uniq)
    et = vslot[:9 * m].reshape(m, 3, 1, 3, 1)  # (t, i, p, j, q): Ht's (2 i + p, 2 j + q)
    P = np.arange(2).reshape(1, 1, 2, 1, 1)
    Q = np.arange(2).reshape(1, 1, 1, 1, 2)
    tri = (base[et] + P + Q * step_q[et]).reshape(-1)
    ev = vslot[9 * m:].reshape(n, 1, 1)
    blk = (base[ev] + np.arange(2).reshape(1, 2, 1) + np.arange(2).reshape(1, 1, 2) * step_q[ev]).reshape(-1)
    diag_e = np.flatnonzero(vrow == vcol)
    diag = np.sort(np.r_[where(diag_e, 0, 0), where(diag_e, 1, 1)])
    return np.r_[tri, blk], indices, indptr, diag


class Hessian:
    """The projected Hessian of :class:`flatscan.core.refine._solver.Energy` on one mesh, pattern built once.

    Dofs are interleaved, ``2 v + (0: s, 1: t)``.
    """

    def __init__(self, F, n, free=None, extra=None):
        self.n = n
        # free vertices only (the others pinned): their dofs
        self.free = None if free is None else (2 * np.asarray(free)[:, None] + np.arange(2)).ravel()
        # extra (k, 3) vertex triples: places for more 6 x 6 blocks (a boundary barrier's pairs)
        self.m = len(F)
        T = np.asarray(F, np.int64) if extra is None else np.vstack([np.asarray(F, np.int64), extra])
        self.slot, self.indices, self.indptr, self.diag = _pattern(T, n)
        self.nnz = len(self.indices)
        if self.free is not None:
            # the free dofs' submatrix pattern, and where each of its values sits in the whole matrix's data
            # (scipy's fancy indexing every step took 1.8 s of a room scene's 1,813 patch Hessians)
            pick = sp.csc_matrix((np.arange(1, self.nnz + 1, dtype=np.float64), self.indices, self.indptr),
                                 shape=(2 * n,) * 2)[self.free][:, self.free].tocsc()
            pick.sort_indices()
            self.sub = (pick.data.astype(np.int64) - 1, pick.indices, pick.indptr, pick.shape)
        self.Ht = np.zeros((len(T), 6, 6))
        self.B = np.empty((n, 2, 2))
        self.G = np.empty((n, 2))

    def matrix(self, X, energy):
        """``H(X)`` on the free dofs, CSC with sorted indices (None where the barrier is infinite)."""
        e = energy
        self.G[:] = 0.0
        if e.sander:
            scale = float(np.abs(signed_areas(X, e.Fa)).sum()) * e.area_scale  # flat / surface area
            b = H.barrier_hessian(X, e.F, e.R, e.a, 0.0, 0.5, self.G, self.Ht)
            w = e.mu * scale
        else:
            b = H.barrier_hessian(X, e.F, e.R, e.a, 1.0, 1.0, self.G, self.Ht)
            w = e.mu
        if not np.isfinite(b):
            return None
        H.stress_hessian(X, e.lv, e.D, e.w, self.B)
        if hasattr(e, "add_hessian"):  # a boundary barrier's blocks (flatscan.core.refine.boundary)
            e.add_hessian(X, self.B, self.Ht[self.m:], 1.0 / w)
        vals = np.r_[w * self.Ht.ravel(), self.B.ravel()]
        data = np.bincount(self.slot, weights=vals, minlength=self.nnz)
        data[self.diag] += 1e-10 * float(data[self.diag].max())  # a ridge: a vertex touching no landmark pair
        if self.free is not None:
            at, indices, indptr, shape = self.sub
            return sp.csc_matrix((data[at], indices, indptr), shape=shape)
        return sp.csc_matrix((data, self.indices, self.indptr), shape=(2 * self.n,) * 2)

    def solver(self, M):
        """A function ``(2n,) -> (2n,)`` applying ``M^-1`` (``M`` from :meth:`matrix`, zero on pinned dofs)."""
        sub = _factor(M.shape[0], M.indptr, M.indices, M.data)
        if self.free is None:
            return sub
        fd = self.free

        def solve(b):
            x = np.zeros_like(b)
            x[fd] = sub(b[fd])
            return x
        return solve

    def product(self, M):
        """A function ``(2n,) -> (2n,)`` applying ``M`` (from :meth:`matrix`) on the free dofs, zero elsewhere."""
        if self.free is None:
            return lambda v: M @ v
        fd = self.free

        def apply(v):
            out = np.zeros_like(v)
            out[fd] = M @ v[fd]
            return out
        return apply


def _pcg(apply, b, precond, rtol, maxiter):
    """``(x, iterations, converged)``: scipy's conjugate gradients on ``M x = b`` from 0, preconditioned.

    Every iterate from 0 of CG on an SPD matrix is a descent direction of the
    quadratic model, so a truncated solve is still a step downhill; with the
    exact factor as ``precond`` it is ``precond(b)`` after one iteration.
    """
    n = len(b)
    count = [0]

    def tick(_):
        count[0] += 1
    op = LinearOperator((n, n), matvec=apply, dtype=np.float64)
    pre = LinearOperator((n, n), matvec=precond, dtype=np.float64)
    x, info = cg(op, b, rtol=rtol, maxiter=maxiter, M=pre, callback=tick)
    return x, count[0], info == 0


def _rescale(X, energy):
    """``X`` scaled about its centroid by the factor minimising the stress (1 when there is no stress)."""
    if energy.w == 0.0 or len(energy.lv) == 0:
        return X
    s = H.stress_scale(X, energy.lv, energy.D)
    if not s > 0:
        return X
    c = X.mean(axis=0)
    return c + s * (X - c)


def newton(X, energy, F, max_iter, tol, *, hessian=None, reuse=0, admissible=None, lazy=False, far=False):
    """Projected Newton from a fold-free ``X``: every iterate keeps every signed area positive.

    Stops when a step lowers the energy by less than ``tol`` times it (a
    step not cut by the area bound, or one ``admissible`` shortened), or when the Newton decrement
    ``-G . P / 2`` falls below ``tol`` times the energy. With ``reuse``, a
    factorisation serves up to that many steps in a row: the later ones solve
    their own Hessian by CG preconditioned by it (refactorised when CG needs
    more than ``_CG_REFRESH`` iterations or does not converge). With ``admissible`` (a test of a map), a step it refuses
    is halved like one that does not lower the energy enough (the boundary
    overlap test, :mod:`flatscan.core.refine.overlap`). With ``lazy`` too,
    the test binds only when an admissible ``X`` would otherwise end
    inadmissible: the steps run unguarded (the test applied once to each
    accepted step), and when the end fails it the guarded search resumes
    from the iteration whose step last went from an admissible map to one
    that is not. When the path fails the test once, from there on, this is
    the result of running guarded from ``X`` (up to there the guarded run
    takes the same steps) without repeating their common start; a path that
    crosses itself on the way and clears again (a Tutte start's circle
    becoming the surface's outline) is guarded only where it ends: resuming
    at its first contact stopped the Biwi face's Tutte start at Stress-1
    0.189, L2 4.08 (from the last: 0.0307, 1.0041, against 0.0312, 1.0036
    from its repaired map). ``far``: ``X`` is far from the minimum (a Tutte
    start); once CG has failed, a step after a cut one is factorised at once.
    Returns X, the energies, the min signed areas of the iterates,
    converged, reason.
    """
    with one_blas_thread():
        return _newton(X, energy, F, max_iter, tol, hessian, reuse, admissible, lazy, far)


def _newton(X, energy, F, max_iter, tol, hessian, reuse, admissible, lazy, far):
    hess = hessian or Hessian(F, len(X))
    E, G = energy.grad(X)
    first = dict(X=X, E=E, G=G, k=0, n=1, age=reuse, solve=None, t=0.0, far=bool(far))
    hist, amin = [E], [float(signed_areas(X, F).min())]
    if not lazy or admissible is None:
        return _run(first, hist, amin, energy, F, max_iter, tol, hess, reuse, admissible, None)
    if not admissible(X):  # an inadmissible start is never guarded
        return _run(first, hist, amin, energy, F, max_iter, tol, hess, reuse, None, None)
    snap = []
    out = _run(dict(first), hist, amin, energy, F, max_iter, tol, hess, reuse, None, (admissible, snap))
    if admissible(out[0]):
        return out
    state = snap[0] if snap and snap[0] is not None else first
    hist, amin = hist[:state["n"]], amin[:state["n"]]
    return _run(state, hist, amin, energy, F, max_iter, tol, hess, reuse, admissible, None)


def _trial(X, P, t, E, slope, energy, admissible):
    """``(X + t P, its energy or None, accepted)``: Armijo's decrease and ``admissible``, the test first
    (a refused trial needs no energy; the verdict is the same in either order); accepted is None for a
    trial ``admissible`` refused."""
    Xn = X + t * P
    if admissible is not None and not admissible(Xn):
        return Xn, None, None
    En = energy(Xn)
    return Xn, En, bool(En <= E + _ARMIJO * t * slope)


def _run(state, hist, amin, energy, F, max_iter, tol, hess, reuse, admissible, watch):
    """The iterations of :func:`newton` from ``state`` on; ``watch = (test, snaps)`` keeps in ``snaps[0]``
    the state before the last iteration whose accepted step went from passing ``test`` to failing it
    (None while the latest accepted step passes)."""
    X, E, G, age, solve, t, far = (state[k] for k in ("X", "E", "G", "age", "solve", "t", "far"))
    reason, converged = f"max_iter ({max_iter}) reached", False
    failed = False  # CG on a lagged factor has failed: the Hessian changes fast (a Tutte start's first tens of steps)
    for k in range(state["k"], max_iter):
        here = dict(X=X, E=E, G=G, k=k, n=len(hist), age=age, solve=solve, t=t, far=far)
        M = hess.matrix(X, energy)
        if M is None:
            reason = "the barrier is infinite at the iterate"
            break
        # from a far start, once CG has failed, a step after one the area bound cut is factorised at once (the
        # map moves far, the lagged factor is stale): a Biwi face's Tutte start, 33 of 46 steps failing CG at 80
        # iterations each, 39 factorisations and 3,109 CG iterations -> 49 and 336 (on the OpenNI frame's
        # repaired start it took 41 steps against 35, L2 1.33398 against 1.33318: only for far starts)
        if age >= reuse or solve is None or (far and failed and t < 1.0):
            solve, age = hess.solver(M), 0
        age += 1
        if age == 1:
            P = -solve(G.ravel())
        else:
            # a lagged factor preconditions CG on this step's Hessian: the Newton step without a factorisation
            P, used, ok = _pcg(hess.product(M), -G.ravel(), solve, _CG_RTOL, _CG_MAX)
            if not ok:
                failed = True
                solve, age = hess.solver(M), 1
                P = -solve(G.ravel())
            elif used > _CG_REFRESH:
                age = reuse  # refactor at the next step
        P = P.reshape(-1, 2)
        slope = K.dot(G, P)
        if not slope < 0:
            reason, converged = "the Newton direction is not a descent direction", True
            break
        if -0.5 * slope <= tol * abs(E):
            reason, converged = f"Newton decrement {-0.5 * slope / abs(E):.2e} of the energy < tol {tol:g}", True
            break
        bound = _STEP_FRACTION * K.max_step(X, P, F)
        refused = False
        if hasattr(energy, "max_step"):  # nor a boundary vertex across a boundary edge (core.refine.boundary)
            area = min(bound, 1.0)
            bound = _STEP_FRACTION * energy.max_step(X, P, area / _STEP_FRACTION)
            refused = bound < area  # (a step the boundary cut: as one the guard refused, below)
        t = min(1.0, bound)
        Xn, En, good = _trial(X, P, t, E, slope, energy, admissible)
        refused = refused or good is None
        while not good and t > 1e-12:
            t *= 0.5
            Xn, En, good = _trial(X, P, t, E, slope, energy, admissible)
            refused = refused or good is None
        if En is None:  # (the last trial was refused before its energy was needed)
            En = energy(Xn)
        if not (En < E and good):
            reason, converged = ("the line search made no progress" if not En < E else
                                 "every shorter step ran the boundary over itself (it stops at the contact)"), True
            break
        if watch is not None:  # the state before the last step that went from admissible to not
            ok = watch[0](Xn)
            if not ok and (not watch[1] or watch[1][-1] is None):
                watch[1][:] = [here]
            elif ok and watch[1]:
                watch[1][-1] = None
        if hess.free is None:  # (a patch with pinned vertices is not rescaled)
            Xs = _rescale(Xn, energy)
            Es = energy(Xs)
            if Es < En:  # a uniform scale moves no boundary across another
                Xn, En = Xs, Es
        rel = (E - En) / max(abs(E), 1e-300)
        X = Xn
        E, G = energy.grad(X)
        hist.append(E)
        amin.append(float(signed_areas(X, F).min()))
        if rel < tol and (t >= 1.0 or refused):
            # (a step the guard shortened creeps along the contact: on biwi-face-0 13 more steps, each
            # with its factorisation, took the energy down by 1.3e-7 of itself)
            reason, converged = (f"relative energy decrease {rel:.2e} < tol {tol:g}"
                                 + (" along the boundary's contact with itself" if t < 1.0 else "")), True
            break
    return X, np.asarray(hist), np.asarray(amin), converged, reason
