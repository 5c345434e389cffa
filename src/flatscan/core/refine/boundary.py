"""A boundary barrier that keeps a free boundary from running over itself in ``(s, t)``.

A fold-free map of a disk is injective exactly when its boundary loops stay
simple (:mod:`flatscan.core.refine.overlap`). On the real captures of
``configs/real.yaml`` the paper's landmark map already has boundary crossings
where its border folds (pairs of crossing boundary edges: biwi-face-2 13,
bunny-bun000 38, primesense-person-face 13; 41-277 on the geodesic levels of
the three room scenes), all small curls or the two sides of a narrow slit:
the edges that cross lie 2-9 edges apart along their loop. The local repair
of the folds leaves some (1, 8, 16), and the refinement, whose lazy guard
binds only from a start without crossings, added more (3, 11, 28).

Two pieces, after Smith and Schaefer ("Bijective parameterization with free
boundaries", SIGGRAPH 2015):

* :func:`separate_boundary`: the fold-free start's crossings are uncurled
  one at a time. The vertices within 2, 4, 8 or 16 edge rings of the two
  crossing edges are freed (the rest pinned); on the loops of that patch
  each run of free boundary vertices is laid on a circular arc over the
  chord between its pinned neighbours (of the run's 3D length, else the
  shallowest, else bowed inward), the free inner vertices at their Floater
  mean-value positions (a convex-combination map: no curl survives it),
  the folds that leaves untangled, then a few projected-Newton steps on the
  patch's symmetric Dirichlet energy with the barrier on. A try is kept
  when the map then has fewer crossings and no fold. (Relaxing the patch's
  distortion alone kept every curl: the surface's own border has boundary
  vertices of 3D angle over 270 degrees, whose isometric flattening curls.)
* :class:`BoundaryBarrier`: for every boundary vertex ``p`` and boundary edge
  ``e`` (not one of ``p``'s own, nor the edge of an ear triangle at ``p``)
  closer than ``eps``, the term ``lam (eps / d - 1)^2`` in the distance ``d``
  from ``p`` to ``e``: zero beyond ``eps``, infinite at contact. ``eps`` is
  :data:`BARRIER_EPS` times the shortest flat boundary edge at ``p`` or
  ``e`` at the start, so a border squeezed a thousandfold has its own scale.
  Candidate pairs come from shapely's STRtree over the boundary's boxes,
  rebuilt at every evaluation: while no part of the boundary comes near
  another the term is zero and costs one tree query. Its Hessian is the
  Gauss-Newton ``f''(d) grad d grad d^T`` (positive semi-definite), in the
  Newton matrix as a 6 x 6 block for the pairs within a few edges at the
  start (:meth:`BoundaryBarrier.pattern_triangles`), else as three times its
  diagonal 2 x 2 blocks (an upper bound). :meth:`BoundaryBarrier.max_step`
  cuts a step below the first time a boundary vertex would touch a boundary
  edge (in the plane two disjoint segments first meet where an end of one
  touches the other), so no step jumps over the barrier.

The pairs among edges that still cross after :func:`separate_boundary` are
left out of the barrier (it would hold them crossed); every other pair is
kept apart, so the refinement adds no crossing.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from flatscan.core.geometry import folded_triangles, signed_areas
from flatscan.core.mesh.topology import boundary_edges
from flatscan.core.refine.overlap import crossing_edges

__all__ = ["BARRIER_EPS", "BarrierEnergy", "BoundaryBarrier", "crossing_edges", "separate_boundary"]

#: The barrier's reach as a fraction of the shortest flat length of the edge and the vertex's two boundary
#: edges at the start
BARRIER_EPS = 0.1
# A run of free boundary vertices goes on a circular arc of its own 3D length over its chord, bowed outward
# at least this much (a fraction of the chord: no three of them collinear, an ear among them keeps its area)
_BULGE = 0.1
# The runs' shapes tried in turn: an arc of the run's length; the shallowest arc; the shallowest bowed into
# the patch (a run facing another part of the boundary across a narrow slit: the bunny's range grid)
_SHAPES = ("arc", "shallow", "inward")
# Pairs within this many times their reach / BARRIER_EPS (a few edge lengths) at the start have their
# coupled Hessian block in the Newton matrix
_PATTERN_REACH = 3.0


def _ear_vertex(F, E):
    """For each boundary half-edge ``E[k] = (a, b)``, the third vertex of its triangle, shape (b,), int64."""
    F = np.asarray(F, np.int64)
    n = int(F.max()) + 1
    a = F.ravel()
    b = F[:, [1, 2, 0]].ravel()
    c = F[:, [2, 0, 1]].ravel()
    key = a * n + b
    order = np.argsort(key, kind="stable")
    at = order[np.searchsorted(key[order], E[:, 0] * n + E[:, 1])]
    return c[at]


@njit(cache=True)
def _pairs_energy(X, P, E, eps_v, eps_e, lam, G, B, slot, Hb, scale):
    """``sum lam (eps / d - 1)^2`` over the vertex-edge pairs ``(P[k, 0], E[P[k, 1]])`` within reach.

    Adds the gradient to ``G (n, 2)`` and the pair's Gauss-Newton Hessian ``f''(d) g g^T`` (positive
    semi-definite; ``g`` the gradient of ``d`` over the dofs of ``p, a, b``) times ``scale`` to
    ``Hb[slot[k]] (6, 6)`` when ``slot[k] >= 0``, else three times its diagonal 2 x 2 blocks (an upper
    bound) to ``B (n, 2, 2)``. ``G`` / ``B`` of shape (0, ...) are skipped. Returns inf at contact.
    """
    total = 0.0
    grad = G.shape[0] > 0
    hess = B.shape[0] > 0
    g = np.empty(6)
    for k in range(P.shape[0]):
        p, e = P[k, 0], P[k, 1]
        a, b = E[e, 0], E[e, 1]
        eps = min(eps_v[p], eps_e[e])
        ux, uy = X[b, 0] - X[a, 0], X[b, 1] - X[a, 1]
        wx, wy = X[p, 0] - X[a, 0], X[p, 1] - X[a, 1]
        uu = ux * ux + uy * uy
        s = (wx * ux + wy * uy) / uu if uu > 0 else 0.0
        s = min(1.0, max(0.0, s))
        dx, dy = wx - s * ux, wy - s * uy
        d = np.sqrt(dx * dx + dy * dy)
        if d >= eps:
            continue
        if not d > 0:
            return np.inf
        r = eps / d - 1.0
        total += lam * r * r
        if not (grad or hess):
            continue
        nx, ny = dx / d, dy / d
        g[0], g[1] = nx, ny
        g[2], g[3] = -(1.0 - s) * nx, -(1.0 - s) * ny
        g[4], g[5] = -s * nx, -s * ny
        if grad:
            f1 = -2.0 * lam * r * eps / (d * d)
            G[p, 0] += f1 * g[0]
            G[p, 1] += f1 * g[1]
            G[a, 0] += f1 * g[2]
            G[a, 1] += f1 * g[3]
            G[b, 0] += f1 * g[4]
            G[b, 1] += f1 * g[5]
        if hess:
            f2 = lam * (2.0 * eps * eps / d ** 4 + 4.0 * r * eps / d ** 3)
            if slot[k] >= 0:
                h = f2 * scale
                for i in range(6):
                    for j in range(6):
                        Hb[slot[k], i, j] += h * g[i] * g[j]
            else:
                for q in range(3):
                    v = p if q == 0 else (a if q == 1 else b)
                    for i in range(2):
                        for j in range(2):
                            B[v, i, j] += 3.0 * f2 * g[2 * q + i] * g[2 * q + j]
    return total


@njit(cache=True)
def _pairs_contact(X, D, P, E, tmax):
    """The first ``t`` in ``(0, tmax]`` at which a vertex of a pair touches its edge along ``X + t D`` (else tmax)."""
    best = tmax
    for k in range(P.shape[0]):
        p, e = P[k, 0], P[k, 1]
        a, b = E[e, 0], E[e, 1]
        ux, uy = X[b, 0] - X[a, 0], X[b, 1] - X[a, 1]
        dux, duy = D[b, 0] - D[a, 0], D[b, 1] - D[a, 1]
        wx, wy = X[p, 0] - X[a, 0], X[p, 1] - X[a, 1]
        dwx, dwy = D[p, 0] - D[a, 0], D[p, 1] - D[a, 1]
        # cross(u + t du, w + t dw) = c0 + c1 t + c2 t^2: zero when p is on the edge's line
        c0 = ux * wy - uy * wx
        c1 = ux * dwy - uy * dwx + dux * wy - duy * wx
        c2 = dux * dwy - duy * dwx
        roots = np.empty(2)
        nr = 0
        scale = abs(c0) + abs(c1) + abs(c2)
        if scale == 0.0:
            continue
        if abs(c2) <= 1e-12 * scale:
            if c1 != 0.0:
                roots[0] = -c0 / c1
                nr = 1
        else:
            disc = c1 * c1 - 4.0 * c2 * c0
            if disc >= 0.0:
                sq = np.sqrt(disc)
                q = -0.5 * (c1 + (sq if c1 >= 0 else -sq))
                roots[0] = q / c2
                roots[1] = c0 / q if q != 0.0 else roots[0]
                nr = 2
        for i in range(nr):
            t = roots[i]
            if not (0.0 <= t < best):
                continue
            Ux, Uy = ux + t * dux, uy + t * duy
            Wx, Wy = wx + t * dwx, wy + t * dwy
            uu = Ux * Ux + Uy * Uy
            s = (Wx * Ux + Wy * Uy) / uu if uu > 0 else -1.0
            if 0.0 <= s <= 1.0:
                best = t
    return best


class BoundaryBarrier:
    """The boundary barrier of one mesh, its reach set from a start map.

    A start whose boundary crosses itself (what :func:`separate_boundary`
    could not uncurl) keeps those crossings: the pairs among the crossing
    edges and their vertices are left out, every other pair is kept apart.

    Parameters
    ----------
    F : ndarray, shape (m, 3), int64
        Triangles in the package winding.
    X0 : ndarray, shape (n, 2), float64
        The start, ``(s, t)`` metres: the reach ``eps`` of each pair is
        :data:`BARRIER_EPS` times the shortest of its edge's flat length and
        the flat lengths of the vertex's two boundary edges here (a hull's
        short edge beside a long one keeps its vertex out of the long one's reach).
    weight : float
        ``lam``, the weight of one pair's term.
    """

    def __init__(self, F, X0, weight, *, fraction=BARRIER_EPS, edges=None):
        self.E = np.ascontiguousarray(boundary_edges(F) if edges is None else edges, dtype=np.int64)
        self.ear = _ear_vertex(F, self.E)
        # the edges that cross at the start and their vertices: no barrier between them (it would hold the
        # crossing in place from either side); every other pair is kept apart
        crossing = np.unique(crossing_edges(X0, self.E))
        self.loose_e = np.zeros(len(self.E), bool)
        self.loose_e[crossing] = True
        self.loose_v = np.zeros(len(X0), bool)
        self.loose_v[self.E[crossing].ravel()] = True
        n = len(X0)
        length = np.linalg.norm(X0[self.E[:, 1]] - X0[self.E[:, 0]], axis=1)
        shortest = np.full(n, np.inf)
        np.minimum.at(shortest, self.E.ravel(), np.repeat(length, 2))
        self.eps_v = fraction * np.where(np.isfinite(shortest), shortest, 0.0)
        self.eps_e = fraction * length
        self.verts = np.unique(self.E)
        self.lam = float(weight)
        self._none2 = np.zeros((0, 2))
        self._none22 = np.zeros((0, 2, 2))
        self._none66 = np.zeros((0, 6, 6))
        # the pairs within a few edges of each other at the start: their Hessian blocks get a place in the
        # Newton matrix (pattern_triangles), so a pair pressed together can still slide as one
        pv = X0[self.verts]
        r = (_PATTERN_REACH / fraction * self.eps_v[self.verts])[:, None]
        a, b = X0[self.E[:, 0]], X0[self.E[:, 1]]
        self.pattern = self._candidates(np.hstack([pv - r, pv + r]), np.hstack([np.minimum(a, b), np.maximum(a, b)]))
        self._keys = self.pattern[:, 0] * len(self.E) + self.pattern[:, 1]
        self._order = np.argsort(self._keys)

    def pattern_triangles(self):
        """``(p, a, b)`` of each pair with a place in the Newton matrix, shape (k, 3), int64."""
        return np.ascontiguousarray(np.c_[self.pattern[:, 0], self.E[self.pattern[:, 1]]], dtype=np.int64)

    def _slots(self, P):
        """The row of each pair of ``P`` in :attr:`pattern` (-1: none)."""
        if len(self._keys) == 0:
            return np.full(len(P), -1, np.int64)
        key = P[:, 0] * len(self.E) + P[:, 1]
        at = np.minimum(np.searchsorted(self._keys[self._order], key), len(self._keys) - 1)
        rows = self._order[at]
        return np.where(self._keys[rows] == key, rows, -1).astype(np.int64)

    def _candidates(self, boxes_v, boxes_e):
        """Vertex-edge pairs whose boxes meet, the edge's own vertices and its ear vertex left out, (k, 2) int64."""
        import shapely

        tree = shapely.STRtree(shapely.box(*boxes_e.T))
        iv, ie = tree.query(shapely.box(*boxes_v.T), predicate="intersects")
        p = self.verts[iv]
        E = self.E
        keep = (p != E[ie, 0]) & (p != E[ie, 1]) & (p != self.ear[ie]) & ~(self.loose_v[p] & self.loose_e[ie])
        return np.ascontiguousarray(np.stack([p[keep], ie[keep]], axis=1), dtype=np.int64)

    def near_pairs(self, X):
        """Pairs within reach (their boxes inflated by it), shape (k, 2), int64: (vertex id, edge row)."""
        pv = X[self.verts]
        r = self.eps_v[self.verts][:, None]
        bv = np.hstack([pv - r, pv + r])
        a, b = X[self.E[:, 0]], X[self.E[:, 1]]
        be = np.hstack([np.minimum(a, b), np.maximum(a, b)])
        return self._candidates(bv, be)

    def energy(self, X, G=None, B=None, Hb=None, scale=1.0):
        """The barrier at ``X``; adds its gradient to ``G`` and its Hessian to ``Hb`` (pattern pairs, times
        ``scale``) and ``B`` (per-vertex blocks of the others) when given."""
        P = self.near_pairs(X)
        if len(P) == 0:
            return 0.0
        # (a Hessian without the pattern's blocks, e.g. a patch's: every pair on the diagonal blocks)
        placed = Hb is not None and len(Hb) == len(self.pattern)
        slot = self._slots(P) if placed else np.full(len(P), -1, np.int64)
        Hb = Hb if placed else None
        return _pairs_energy(X, P, self.E, self.eps_v, self.eps_e, self.lam,
                             self._none2 if G is None else G, self._none22 if B is None else B,
                             slot, self._none66 if Hb is None else Hb, float(scale))

    def max_step(self, X, D, tmax=1.0):
        """The largest ``t <= tmax`` for which no boundary vertex touches a boundary edge along ``X + t D``."""
        pv0, pv1 = X[self.verts], X[self.verts] + tmax * D[self.verts]
        bv = np.hstack([np.minimum(pv0, pv1), np.maximum(pv0, pv1)])
        ends = [X[self.E[:, k]] + s * tmax * D[self.E[:, k]] for k in (0, 1) for s in (0.0, 1.0)]
        be = np.hstack([np.minimum.reduce(ends), np.maximum.reduce(ends)])
        P = self._candidates(bv, be)
        if len(P) == 0:
            return float(tmax)
        return float(_pairs_contact(X, D, P, self.E, float(tmax)))


class BarrierEnergy:
    """An :class:`flatscan.core.refine._solver.Energy` with the boundary barrier added.

    Every attribute not defined here is the wrapped energy's (the Newton
    Hessian reads them); :meth:`add_hessian` and :meth:`max_step` are the
    two hooks :func:`flatscan.core.refine._newton.newton` calls when present.
    """

    def __init__(self, energy, barrier: BoundaryBarrier):
        self.inner, self.barrier = energy, barrier

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def __call__(self, X):
        e = self.inner(X)
        return e if not np.isfinite(e) else e + self.barrier.energy(X)

    def grad(self, X):
        e, G = self.inner.grad(X)
        if not np.isfinite(e):
            return e, G
        return e + self.barrier.energy(X, G), G

    def add_hessian(self, X, B, Hb=None, scale=1.0):
        """Add the barrier's Hessian: ``Hb (k, 6, 6)`` the blocks of :meth:`BoundaryBarrier.pattern_triangles`
        (times ``scale``; zeroed first), ``B (n, 2, 2)`` the per-vertex blocks of the other pairs."""
        if Hb is not None:
            Hb[:] = 0.0
        self.barrier.energy(X, np.zeros((len(X), 2)), B, Hb, scale)

    def max_step(self, X, P, tmax):
        """The largest ``t <= tmax`` along ``P`` from ``X`` with no boundary vertex on a boundary edge."""
        return self.barrier.max_step(X, P, tmax)


def separate_boundary(V, F, X, *, rings=(2, 4, 8, 16), max_iter: int = 20):
    """Uncurl the boundary crossings of a fold-free map locally, the rest pinned.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        x/y/z metres.
    F : ndarray, shape (m, 3), int64
    X : ndarray, shape (n, 2), float64
        A fold-free map, ``(s, t)`` metres.
    rings : sequence of int
        Neighbourhoods of the crossing edges' vertices tried in turn for
        each cluster of crossings (the first that clears it is kept).
    max_iter : int
        Projected-Newton steps per try.

    Returns
    -------
    X : ndarray, shape (n, 2), float64
        The map with fewer crossings (never more, never a fold; ``X`` itself
        when no try helped).
    before, after : int
        Crossing pairs of boundary edges of the given map and of the result.
    """
    from flatscan.core.mesh.manifold import vertex_rings

    E = boundary_edges(F)
    cross = crossing_edges(X, E)
    before = len(cross)
    out, tried = X, set()
    # one crossing at a time (its two edges' vertices seed the patch), until none is left or every one
    # left was tried: a patch over a cluster of them was more often not a disk
    while len(cross):
        todo = [c for c in map(tuple, E[cross].reshape(-1, 4)) if c not in tried]
        if not todo:
            break
        tried.add(todo[0])
        seed = np.unique(np.asarray(todo[0]))
        for r, shape in ((r, shape) for r in rings for shape in _SHAPES):
            free = vertex_rings(F, len(V), seed, int(r))
            Y = _separate_patch(V, F, out, free, E, max_iter, shape)
            if Y is None:
                continue
            after = crossing_edges(Y, E)
            if len(after) < len(cross) and len(folded_triangles(Y, F)) == 0:
                out, cross = Y, after
                break
    return out, before, len(cross)


def _separate_patch(V, F, X, free, E, max_iter, shape="arc"):
    """``X`` with the vertices ``free`` re-embedded so the boundary among them no longer crosses (None: not reached).

    The patch (the triangles touching ``free``) is a disk whose loop holds pinned vertices and runs of
    free boundary vertices: each run is laid on the straight segment between its pinned neighbours on
    the loop (by 3D arc length), every other free vertex goes to its Floater mean-value position
    (a convex-combination map: no curl survives it), then projected Newton on the patch's symmetric
    Dirichlet energy with the boundary barrier on, the loop's pinned vertices fixed.
    """
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    from flatscan.core.mesh.topology import boundary_loops
    from flatscan.core.refine._newton import Hessian, newton
    from flatscan.core.refine._solver import Energy
    from flatscan.core.refine.injective import rest_frames
    from flatscan.core.refine.start import mean_value_weights

    tri = np.flatnonzero(free[F].any(axis=1))
    verts, Fp = np.unique(F[tri], return_inverse=True)
    Fp = np.ascontiguousarray(Fp.reshape(-1, 3), dtype=np.int64)
    loops = boundary_loops(Fp)
    fl = free[verts]
    Vp = V[verts]
    Y = np.ascontiguousarray(X[verts]).copy()
    on_loop = np.zeros(len(verts), bool)
    for loop in loops:
        on_loop[loop] = True
        if fl[loop].all():  # a hole inside the patch: it stays
            continue
        # each run of free loop vertices on an arc over the chord between the pinned loop vertices around it
        k = len(loop)
        order = np.roll(loop, -int(np.flatnonzero(~fl[loop])[0]))
        run = []
        for idx in range(1, k + 1):
            v = order[idx % k]
            if fl[v]:
                run.append(v)
                continue
            if run:
                a, b = order[idx - len(run) - 1], v
                chain = np.r_[a, run, b]
                seg = np.linalg.norm(np.diff(Vp[chain], axis=0), axis=1)
                frac = np.cumsum(seg)[:-1] / seg.sum()
                if not np.linalg.norm(Y[b] - Y[a]) > 0:  # one pinned vertex on the loop: no chord
                    return None
                Y[run] = _arc(Y[a], Y[b], float(seg.sum()) if shape == "arc" else 0.0, frac, shape == "inward")
                run = []
    W = mean_value_weights(Vp, Fp)
    L = (sp.diags(np.asarray(W.sum(axis=1)).ravel()) - W).tocsr()
    inner = np.flatnonzero(fl & ~on_loop)
    fixed = np.setdiff1d(np.arange(len(verts)), inner)
    if len(inner):
        lu = splu(L[inner][:, inner].tocsc())
        Y[inner] = lu.solve(np.ascontiguousarray(-(L[inner][:, fixed] @ Y[fixed])))
    R, A = rest_frames(Vp, Fp)
    if not (A > 0).all():
        return None
    plain = Energy(Fp, R, A / A.sum(), np.zeros(0, np.int64), np.zeros((0, len(verts))), 0.0, 1.0, "dirichlet")
    if not (signed_areas(Y, Fp) > 0).all():  # a loop far from convex: its folds untangled, the arcs moving too
        Y = _untangle(Y, Fp, R, A / A.sum(), np.flatnonzero(fl), plain, 20 * max_iter)
        if Y is None:
            return None
    local = np.full(len(V), -1, np.int64)
    local[verts] = np.arange(len(verts))
    Ep = local[E]
    Ep = Ep[(Ep >= 0).all(axis=1)]
    Bp = boundary_edges(Fp)
    Ep = np.ascontiguousarray(Bp[np.isin(Bp[:, 0] * len(verts) + Bp[:, 1], Ep[:, 0] * len(verts) + Ep[:, 1])])
    if len(crossing_edges(Y, Ep)):
        return None
    barrier = BoundaryBarrier(Fp, Y, 1.0 / len(Fp), edges=Ep)
    hess = Hessian(Fp, len(verts), free=np.flatnonzero(fl))
    Y, *_ = newton(Y, BarrierEnergy(plain, barrier), Fp, max_iter, 1e-4, hessian=hess)
    out = X.copy()
    out[verts] = Y
    return out


def _arc(a, b, length, frac, inward=False):
    """Points at arc-length fractions ``frac`` of the circular arc from ``a`` to ``b`` of ``length``, bowed
    to the right of ``b - a``, shape (len(frac), 2); at most a 0.95 turn, at least :data:`_BULGE` deep."""
    from scipy.optimize import brentq

    c = float(np.linalg.norm(b - a))
    u = (b - a) / c
    o = np.array([u[1], -u[0]]) * (-1.0 if inward else 1.0)
    # half the arc's angle: sin(h) / h = chord / length, bowed at least _BULGE of the chord
    h_min = brentq(lambda h: (1 - np.cos(h)) / (2 * np.sin(h)) - _BULGE, 1e-6, np.pi / 2)
    top = 0.95 * np.pi
    ratio = max(c / max(length, c), np.sin(top) / top * (1 + 1e-9))
    h = h_min if np.sin(h_min) / h_min <= ratio else brentq(lambda h: np.sin(h) / h - ratio, h_min, top)
    rho = c / (2 * np.sin(h))
    centre = 0.5 * (a + b) - o * rho * np.cos(h)
    phi = -h + 2 * h * np.asarray(frac)
    return centre + rho * (np.sin(phi)[:, None] * u + np.cos(phi)[:, None] * o)


def _untangle(Y, Fp, R, a, free, energy, max_iter):
    """The patch ``Y`` with its folds removed by the refinement's untangling, ``free`` moving (None: not)."""
    from flatscan.core.refine._solver import preconditioner, untangle

    lu = preconditioner(Fp, R, a, np.zeros(0, np.int64), len(Y), 0.0, free=free)
    det = np.abs(2.0 * signed_areas(Y, Fp) * np.linalg.det(R))
    med = float(np.median(det))
    for bounded in (True, False):
        Z, _ = untangle(Y.copy(), energy, lu, Fp, R, max_iter, bounded=bounded, eps=med if med > 0 else 1.0,
                        inner=100, inner_tol=1e-6, patience=20)
        if Z is not None:
            return Z
    return None
