"""The projected Newton minimiser's linear algebra: the factorisation, and the steps solved on a lagged one."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import scipy.sparse as sp

from flatscan.core.refine._newton import _factor


def grid_laplacian(k):
    """An SPD matrix with a mesh's pattern: the 5-point Laplacian of a k x k grid plus the identity, CSC."""
    T = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(k, k))
    return (sp.kronsum(T, T) + sp.identity(k * k)).tocsc()


def test_the_factorisation_solves_and_leaves_the_callers_arrays_alone():
    A = grid_laplacian(30)
    A.sort_indices()
    indptr, indices, data = A.indptr.astype(np.int64), A.indices.astype(np.int64), A.data.copy()
    before = (indptr.copy(), indices.copy(), data.copy())
    b = np.random.default_rng(0).standard_normal(A.shape[0])
    x = _factor(A.shape[0], indptr, indices, data)(b)
    assert np.linalg.norm(A @ x - b) <= 1e-10 * np.linalg.norm(b)
    for a, c in zip((indptr, indices, data), before):
        np.testing.assert_array_equal(a, c)


def test_arrays_that_malloc_did_not_allocate_do_not_abort_the_process():
    # cholespy 2.2.0 realloc()s the arrays of a CSC matrix it is given; an unpickled array's memory lies
    # inside a bytes object, and glibc aborts ("realloc(): invalid pointer"). Run in a child: an abort
    # would take pytest down with it.
    code = textwrap.dedent("""
        import pickle, numpy as np, scipy.sparse as sp
        from flatscan.core.refine._newton import _factor
        T = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(60, 60))
        A = (sp.kronsum(T, T) + sp.identity(3600)).tocsc()
        A.sort_indices()
        ip, ix, d = pickle.loads(pickle.dumps((A.indptr.astype(np.int64), A.indices.astype(np.int64), A.data)))
        b = np.ones(3600)
        x = _factor(3600, ip, ix, d)(b)
        print(float(np.abs(A @ x - b).max()))
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-500:]
    assert float(out.stdout.strip()) < 1e-9


def test_steps_on_a_lagged_factor_reach_the_exact_newton_minimum(monkeypatch):
    # the ear-and-hole bump of test_injective: every step factorised (reuse 0) against one factor serving
    # every step it can (the later ones solved by CG on their own Hessian): the same minimum, fewer factors
    from flatscan.core.refine import _newton, injective
    from flatscan.core.refine import refine_injective
    from tests.core.refine.test_injective import ear_and_hole, landmark_flattening

    mesh = ear_and_hole()
    flat = landmark_flattening(mesh)
    counts = []
    real = _newton._factor

    def counted(*a):
        counts[-1] += 1
        return real(*a)
    monkeypatch.setattr(_newton, "_factor", counted)
    out = {}
    for reuse in (0, 1000):
        monkeypatch.setattr(injective, "_REUSE", reuse)
        counts.append(0)
        out[reuse] = refine_injective(mesh.V, mesh.F, flat.ST, flat.D, flat.landmarks.vertex)
    exact, lagged = out[0], out[1000]
    assert exact.converged and lagged.converged and exact.fold_free and lagged.fold_free
    assert abs(lagged.energy[-1] - exact.energy[-1]) <= 1e-5 * exact.energy[-1]
    extent = np.ptp(exact.ST, axis=0).max()
    assert np.abs(lagged.ST - exact.ST).max() <= 1e-3 * extent
    assert counts[1] < counts[0]


def test_the_hessian_pattern_places_every_value_where_a_sparse_sum_does():
    # random triangles of a small irregular mesh (shared edges, vertices in several triangles): the
    # assembled CSC matrix equals scipy's sum of the 6 x 6 triangle and 2 x 2 vertex blocks
    from scipy.spatial import Delaunay
    from flatscan.core.refine._newton import _pattern

    rng = np.random.default_rng(3)
    P = rng.random((40, 2))
    F = Delaunay(P).simplices.astype(np.int64)
    n, m = len(P), len(F)
    slot, indices, indptr, diag = _pattern(F, n)
    Ht, B = rng.standard_normal((m, 6, 6)), rng.standard_normal((n, 2, 2))
    data = np.bincount(slot, weights=np.r_[Ht.ravel(), B.ravel()], minlength=len(indices))
    M = sp.csc_matrix((data, indices, indptr), shape=(2 * n, 2 * n))
    dof = (2 * F[:, :, None] + np.arange(2)).reshape(m, 6)
    vd = (2 * np.arange(n)[:, None] + np.arange(2)).reshape(n, 2)
    rows = np.r_[np.repeat(dof, 6, axis=1).ravel(), np.repeat(vd, 2, axis=1).ravel()]
    cols = np.r_[np.tile(dof, (1, 6)).ravel(), np.tile(vd, (1, 2)).ravel()]
    ref = sp.coo_matrix((np.r_[Ht.ravel(), B.ravel()], (rows, cols)), shape=(2 * n, 2 * n)).tocsc()
    assert M.has_sorted_indices and abs(M - ref).max() < 1e-12
    assert M.nnz == ref.nnz
    np.testing.assert_array_equal(indices[diag], np.repeat(np.arange(2 * n), np.diff(indptr))[diag])
    assert len(diag) == 2 * n


def test_the_barrier_hessian_of_a_sliver_of_positive_area_is_finite():
    # J = diag(1, 1e-17): det J > 0, but the singular value q - r of the closed-form SVD cancels to 0
    # (1 / s2^2 raised ZeroDivisionError in numba on a Tutte start of the libigl cow's charts)
    from flatscan.core.refine._hessian import barrier_hessian

    X = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1e-17]])
    F = np.array([[0, 1, 2]], np.int64)
    R = np.eye(2)[None].copy()
    G, Ht = np.zeros((3, 2)), np.empty((1, 6, 6))
    e = barrier_hessian(X, F, R, np.ones(1), 0.0, 0.5, G, Ht)
    assert np.isfinite(e) and e > 1e33  # 0.5 / s2^2 with s2 = det / s1 = 1e-17
    assert np.isfinite(Ht).all() and np.isfinite(G).all()
    assert np.linalg.eigvalsh(Ht[0]).min() >= -1e-9 * np.abs(Ht[0]).max()


def test_a_triangle_of_det_j_below_1e_100_is_collapsed_not_a_division_by_zero():
    # det J = 1e-120: det^3 underflows to 0 and the Hessian's 1 / det^3 raised ZeroDivisionError in numba;
    # the barrier is infinite there, as at det J <= 0 (energy, gradient and Hessian agree)
    from flatscan.core.refine._hessian import barrier_hessian
    from flatscan.core.refine._kernels import barrier_energy, barrier_grad

    X = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1e-120]])
    F = np.array([[0, 1, 2]], np.int64)
    R = np.eye(2)[None].copy()
    Aw = np.ones(1)
    for alpha in (0.0, 1.0):
        assert barrier_energy(X, F, R, Aw, 0.0, alpha) == np.inf
        assert barrier_grad(X, F, R, Aw, np.zeros((3, 2)), np.empty((1, 3, 2)), 0.0, alpha) == np.inf
    assert barrier_hessian(X, F, R, Aw, 0.0, 0.5, np.zeros((3, 2)), np.empty((1, 6, 6))) == np.inf
