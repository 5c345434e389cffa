"""Numba kernels of the fast marching solver (see :mod:`flatscan.core.geodesic.solver`).

Two groups of kernels:

* build time, once per mesh: :func:`build_stencils` turns every triangle
  corner into one or two *update stencils* -- the corner's vertex ``C`` at the
  origin of a 2D frame and two vertices ``A``, ``B`` at their (possibly
  unfolded) positions in that frame. Obtuse corners are split by the
  Kimmel-Sethian unfolding. :func:`build_records` regroups them by support
  vertex into the sweep's 40-byte update records (geometry in float32).
* solve time: :func:`march_rows` runs the fast marching from a range of
  sources, writing each distance map straight into its row of the output
  (records prefetched into L2 as their vertex is updated on the front and
  into L1 as it becomes the heap's root);
  :func:`march_parallel` runs chunks of sources on all numba threads.

All kernels are ``njit(cache=True, nogil=True)`` so the compiled code is cached
on disk and the threads of a ``ThreadPoolExecutor`` can run them concurrently.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from llvmlite.binding import llvm_version_info
from numba import njit, prange, types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["build_stencils", "build_records", "march_rows", "march_parallel", "MAX_UNFOLD", "REC_WORDS"]

#: Maximum number of triangles unfolded to split one obtuse corner.
MAX_UNFOLD = 32

# Relative slack of the "characteristic crosses the edge" test; continuity of
# the update across the test's boundary makes the exact value unimportant.
_EDGE_SLACK = 1e-9


# --------------------------------------------------------------------------
# Build time
# --------------------------------------------------------------------------


@njit(cache=True, nogil=True)
def _unfold_point(px, py, qx, qy, d_p, d_q, sx, sy):
    """Point R of the plane with |R-P| = d_p, |R-Q| = d_q on the side of line
    PQ away from (sx, sy). Returns (rx, ry, ok)."""
    ex = qx - px
    ey = qy - py
    L2 = ex * ex + ey * ey
    if L2 <= 0.0:
        return 0.0, 0.0, False
    L = np.sqrt(L2)
    ux = ex / L
    uy = ey / L
    a = (d_p * d_p - d_q * d_q + L2) / (2.0 * L)
    h2 = d_p * d_p - a * a
    if h2 < 0.0:
        h2 = 0.0
    h = np.sqrt(h2)
    nx = -uy
    ny = ux
    if nx * (sx - px) + ny * (sy - py) > 0.0:
        nx = -nx
        ny = -ny
    return px + a * ux + h * nx, py + a * uy + h * ny, True


@njit(cache=True, nogil=True, inline="always")
def _put(sc, sa, sb, sg, k, c, a, b, ax, ay, bx, by):
    """Store stencil ``k`` (target ``c``, supports ``a``, ``b``, their 2D frame positions); return ``k + 1``."""
    sc[k] = c
    sa[k] = a
    sb[k] = b
    sg[k, 0] = ax
    sg[k, 1] = ay
    sg[k, 2] = bx
    sg[k, 3] = by
    return k + 1


@njit(cache=True, nogil=True)
def build_stencils(V, F, opp, max_unfold):
    """Update stencils of every triangle corner.

    Parameters
    ----------
    V : (n, 3) float64
        Vertex positions, metres.
    F : (m, 3) int64
        Triangles.
    opp : (m, 3) int64
        ``opp[t, k]`` is the triangle across the edge of ``t`` opposite to its
        corner ``k``, ``-1`` on the boundary.
    max_unfold : int
        Unfolding steps tried before an obtuse corner is left unsplit.

    Returns
    -------
    sc, sa, sb : (k,) int64
        Target vertex ``C`` and the two support vertices of each stencil;
        ``sb = -1`` marks an edge-only stencil (degenerate triangle).
    sg : (k, 4) float64
        ``(ax, ay, bx, by)``: positions of ``A`` and ``B`` in a 2D frame with
        ``C`` at the origin, metres.
    n_obtuse, n_split : int
        Obtuse corners found and obtuse corners split by unfolding.
    """
    m = F.shape[0]
    cap = 6 * m
    sc = np.empty(cap, np.int64)
    sa = np.empty(cap, np.int64)
    sb = np.empty(cap, np.int64)
    sg = np.empty((cap, 4), np.float64)
    k_out = 0
    n_obtuse = 0
    n_split = 0
    for t in range(m):
        for k in range(3):
            c = F[t, k]
            a = F[t, (k + 1) % 3]
            b = F[t, (k + 2) % 3]
            cax = V[a, 0] - V[c, 0]
            cay = V[a, 1] - V[c, 1]
            caz = V[a, 2] - V[c, 2]
            cbx = V[b, 0] - V[c, 0]
            cby = V[b, 1] - V[c, 1]
            cbz = V[b, 2] - V[c, 2]
            la = np.sqrt(cax * cax + cay * cay + caz * caz)
            lb = np.sqrt(cbx * cbx + cby * cby + cbz * cbz)
            dot = cax * cbx + cay * cby + caz * cbz
            # |CA x CB|
            xx = cay * cbz - caz * cby
            xy = caz * cbx - cax * cbz
            xz = cax * cby - cay * cbx
            cr = np.sqrt(xx * xx + xy * xy + xz * xz)
            if la <= 0.0 or lb <= 0.0 or cr <= 1e-14 * la * lb:
                # Degenerate triangle: only its edges carry distance.
                k_out = _put(sc, sa, sb, sg, k_out, c, a, -1, la, 0.0, 0.0, 0.0)
                k_out = _put(sc, sa, sb, sg, k_out, c, b, -1, lb, 0.0, 0.0, 0.0)
                continue
            # Frame: C at the origin, A on +x, B in the upper half-plane.
            ax = la
            ay = 0.0
            bx = dot / la
            by = cr / la
            if dot >= 0.0:
                k_out = _put(sc, sa, sb, sg, k_out, c, a, b, ax, ay, bx, by)
                continue
            # Obtuse at C: unfold across AB until a vertex R falls in the acute
            # section {dot(R, A) > 0 and dot(R, B) > 0}  (Kimmel-Sethian 1998).
            n_obtuse += 1
            bisx = ax / la + bx / lb
            bisy = ay / la + by / lb
            p = a
            q = b
            px = ax
            py = ay
            qx = bx
            qy = by
            sx = 0.0  # third vertex of the current triangle (C at first)
            sy = 0.0
            cur = t
            e_opp = k  # local corner of `cur` opposite to edge (p, q)
            found = False
            rx = 0.0
            ry = 0.0
            r = -1
            for _step in range(max_unfold):
                nt = opp[cur, e_opp]
                if nt < 0:
                    break
                # third vertex of nt (not p, not q)
                r = -1
                for kk in range(3):
                    v = F[nt, kk]
                    if v != p and v != q:
                        r = v
                if r < 0 or r == c:
                    break
                dpx = V[r, 0] - V[p, 0]
                dpy = V[r, 1] - V[p, 1]
                dpz = V[r, 2] - V[p, 2]
                dqx = V[r, 0] - V[q, 0]
                dqy = V[r, 1] - V[q, 1]
                dqz = V[r, 2] - V[q, 2]
                d_p = np.sqrt(dpx * dpx + dpy * dpy + dpz * dpz)
                d_q = np.sqrt(dqx * dqx + dqy * dqy + dqz * dqz)
                rx, ry, ok = _unfold_point(px, py, qx, qy, d_p, d_q, sx, sy)
                if not ok:
                    break
                # (a right angle at C is fine: >= with a rounding slack)
                lr = np.sqrt(rx * rx + ry * ry)
                if rx * ax + ry * ay >= -1e-12 * lr * la and rx * bx + ry * by >= -1e-12 * lr * lb:
                    found = True
                    break
                # The acute section lies wholly on one side of the ray C->R;
                # continue across the edge of nt that the section crosses.
                cur = nt
                if rx * bisy - ry * bisx > 0.0:
                    # bisector counter-clockwise of R: towards q's side
                    # new edge (r, q); the vertex left behind is p
                    for kk in range(3):
                        if F[nt, kk] == p:
                            e_opp = kk
                    sx = px
                    sy = py
                    p = r
                    px = rx
                    py = ry
                else:
                    for kk in range(3):
                        if F[nt, kk] == q:
                            e_opp = kk
                    sx = qx
                    sy = qy
                    q = r
                    qx = rx
                    qy = ry
            if found:
                n_split += 1
                k_out = _put(sc, sa, sb, sg, k_out, c, a, r, ax, ay, rx, ry)
                k_out = _put(sc, sa, sb, sg, k_out, c, r, b, rx, ry, bx, by)
            else:
                k_out = _put(sc, sa, sb, sg, k_out, c, a, b, ax, ay, bx, by)
    return sc[:k_out], sa[:k_out], sb[:k_out], sg[:k_out], n_obtuse, n_split


@njit(cache=True, nogil=True)
def build_records(sc, sa, sb, sg, n, rec_words):
    """Regroup the stencils as update entries keyed by support vertex.

    A stencil ``(C; A, B)`` is used when A or B is accepted, so it is listed
    under both (items: every stencil under ``A``, then those with a ``B``
    under ``B``, in stencil order). Items are ordered by ``(X, C)``, stably
    (a counting sort by X, then an insertion sort by C inside each X), and
    items with the same ``(X, C)`` are packed two triangles per entry.

    Returns
    -------
    indptr : (n + 1,) int64
        CSR offsets of the entries by support vertex X.
    rec : (P, rec_words) float32
        The records of :func:`march_rows` (int32 fields in words 0-2). The
        geometry is computed in float64 and rounded once to float32 (at most
        2**-24 relative): the sweep reads 40 instead of 72 bytes per record,
        4 % faster on 40,000 vertices and 13 % on 160,000 than with float64
        records, for distances within 1e-7 relative of a float64 table.
    """
    k = sc.shape[0]
    n_two = 0
    for i in range(k):
        if sb[i] >= 0:
            n_two += 1
    K = k + n_two
    X = np.empty(K, np.int64)
    item = np.empty(K, np.int64)  # stencil index, + k for the swapped (listed under B) copy
    j = k
    for i in range(k):
        X[i] = sa[i]
        item[i] = i
        if sb[i] >= 0:
            X[j] = sb[i]
            item[j] = i + k
            j += 1
    # stable counting sort by X
    start = np.zeros(n + 1, np.int64)
    for i in range(K):
        start[X[i] + 1] += 1
    for v in range(n):
        start[v + 1] += start[v]
    fill = start[:-1].copy()
    order = np.empty(K, np.int64)
    for i in range(K):
        order[fill[X[i]]] = i
        fill[X[i]] += 1
    # stable insertion sort by C inside each X
    for v in range(n):
        for q in range(start[v] + 1, start[v + 1]):
            it = order[q]
            cv = sc[item[it] % k]
            r = q
            while r > start[v] and sc[item[order[r - 1]] % k] > cv:
                order[r] = order[r - 1]
                r -= 1
            order[r] = it
    # entries: a new one at every other item of a (X, C) group
    P = 0
    prev_x = -1
    prev_c = -1
    rank = 0
    for q in range(K):
        it = order[q]
        c = sc[item[it] % k]
        if X[it] != prev_x or c != prev_c:
            rank = 0
            prev_x = X[it]
            prev_c = c
        if rank % 2 == 0:
            P += 1
        rank += 1
    flat = np.zeros(P * rec_words, np.float32)
    flati = flat.view(np.int32)
    indptr = np.zeros(n + 1, np.int64)
    e = -1
    prev_x = -1
    prev_c = -1
    rank = 0
    for q in range(K):
        it = order[q]
        st = item[it] % k
        swapped = item[it] >= k
        x = X[it]
        c = sc[st]
        if x != prev_x or c != prev_c:
            rank = 0
            prev_x = x
            prev_c = c
        slot = rank % 2
        rank += 1
        if swapped:
            o = sa[st]
            ax, ay, bx, by = sg[st, 2], sg[st, 3], sg[st, 0], sg[st, 1]
        else:
            o = sb[st]
            ax, ay, bx, by = sg[st, 0], sg[st, 1], sg[st, 2], sg[st, 3]
        # Triangle X, O, C with X at the origin and O on +x; C = (d_c, -h_c).
        ex = bx - ax
        ey = by - ay
        L = np.hypot(ex, ey)
        ux = ex / L if L != 0.0 else np.nan
        uy = ey / L if L != 0.0 else np.nan
        base = 0
        if slot == 0:
            e += 1
            indptr[x + 1] += 1
            base = e * rec_words
            flati[base] = c
            flati[base + 1] = -1
            flati[base + 2] = -1
            flat[base + 3] = np.hypot(ax, ay)
        base = e * rec_words
        # an edge-only stencil (degenerate triangle, o = -1) keeps its slot empty
        flati[base + 1 + slot] = o
        flat[base + 4 + 3 * slot] = L
        flat[base + 5 + 3 * slot] = -(ux * ax + uy * ay)
        flat[base + 6 + 3 * slot] = abs(ux * ay - uy * ax)
    for v in range(n):
        indptr[v + 1] += indptr[v]
    return indptr, flat.reshape(P, rec_words)


# --------------------------------------------------------------------------
# Solve time
# --------------------------------------------------------------------------


# The heap is 4-ary: half the depth of a binary heap, and on this kernel about
# a third faster (fewer cache lines touched per sift). A node is one int64: the
# bits of the float64 distance (for non-negative floats the integer order is the
# float order) with the vertex index in its ``b`` lowest bits (``mask``,
# ``2**b >= n``). One load per child, integer compares and the vertex carried
# along: the sweep is about 20 % faster than with separate float64 key and int32
# vertex arrays. Two distances are popped in their order unless they agree in all
# but those lowest bits (a relative difference below 2**(b - 52): 1.5e-11 for
# 40,000 vertices, 2.3e-10 for a million); such near-ties are popped in vertex
# order, which changes distances at the level of rounding only (and is still
# deterministic). Both functions are inlined into the sweep.


@njit(cache=True, nogil=True, inline="always")
def _heap_push(h, pos, size, v, key, mask):
    """Insert vertex ``v`` with ``key`` (its bits in ``key & mask``) or decrease its key; returns the new size.

    ``h[:size]`` is a 4-ary min-heap of keys, ``pos[v]`` the node of ``v``
    (negative when not in the heap).
    """
    i = pos[v]
    if i < 0:
        i = size
        size += 1
    while i > 0:
        p = (i - 1) >> 2
        kp = h[p]
        if kp <= key:
            break
        h[i] = kp
        pos[kp & mask] = i
        i = p
    h[i] = key
    pos[v] = i
    return size


@njit(cache=True, nogil=True, inline="always")
def _heap_pop(h, pos, size, mask):
    """Remove the minimum; returns ``(vertex, new size)``.

    ``pos`` of the vertex removed is left for the caller to set (one store
    less per accept, a few % of the sweep). The smallest of four children is
    found by a branch-free tournament: about 8 % faster than a scan's
    data-dependent branches.
    """
    v = h[0] & mask
    size -= 1
    if size > 0:
        key = h[size]
        i = 0
        while True:
            c0 = 4 * i + 1
            if c0 + 3 < size:
                k0 = h[c0]
                k1 = h[c0 + 1]
                k2 = h[c0 + 2]
                k3 = h[c0 + 3]
                a = c0 if k0 <= k1 else c0 + 1
                ka = min(k0, k1)
                b = c0 + 2 if k2 <= k3 else c0 + 3
                kb = min(k2, k3)
                m = a if ka <= kb else b
                km = min(ka, kb)
            elif c0 < size:
                m = c0
                km = h[c0]
                for ch in range(c0 + 1, size):
                    kc = h[ch]
                    if kc < km:
                        km = kc
                        m = ch
            else:
                break
            if km >= key:
                break
            h[i] = km
            pos[km & mask] = i
            i = m
        h[i] = key
        pos[key & mask] = i
    return v, size


@njit(cache=True, nogil=True, error_model="numpy")
def _two_point(L, d_c, h_c, ta, tb):
    """Virtual-source update of C from the accepted A and B.

    The triangle is in its plane with A at the origin, B at ``(L, 0)`` and C
    at ``(d_c, -h_c)``, ``h_c > 0``. The virtual source is
    ``S = (d, h)`` with ``|S - A| = ta``, ``|S - B| = tb`` and ``h >= 0`` (the
    far side of AB from C). Returns ``|S - C|`` when the segment S -> C
    crosses the edge AB, else ``inf``.
    """
    d = (ta * ta - tb * tb + L * L) / (2.0 * L)
    h2 = ta * ta - d * d
    if h2 < 0.0:
        if h2 < -1e-12 * L * L:
            return np.inf
        h2 = 0.0
    h = np.sqrt(h2)
    # crossing parameter t_p = (d h_c + h d_c) / (h + h_c) must lie in [0, L]
    num = d * h_c + h * d_c
    den = h + h_c
    slack = _EDGE_SLACK * L * den
    if num < -slack or num > L * den + slack:
        return np.inf
    dx = d - d_c
    dy = h + h_c
    return np.sqrt(dx * dx + dy * dy)


_DONE = -2

#: 4-byte words (int32 or float32) per update entry of the sweep's record table (see :func:`march_rows`).
REC_WORDS = 10
_LINE_WORDS = 16  # 4-byte words per 64-byte cache line
# Lines prefetched from the start of a vertex's records: 320 bytes, 8 records
# (6-7 on a grid mesh). A fixed count without a test of "first reached" or a
# read of the records' end: branch-free, about 8 % faster than prefetching
# exactly the vertex's lines once; longer lists are caught by the hardware's
# sequential prefetcher.
_PREFETCH_LINES = 5


# The intrinsic's name mangles the pointer type: "p0i8" with typed pointers
# (LLVM before 17), "p0" with opaque ones.
_PREFETCH_NAME = "llvm.prefetch.p0" if llvm_version_info >= (17,) else "llvm.prefetch.p0i8"


def _prefetch_intrinsic(locality: int, doc: str):
    """An intrinsic ``f(arr, idx)`` hinting the CPU to fetch the cache line of ``arr[idx]`` (1-D).

    ``locality`` is LLVM's: 3 keeps the line in L1, 2 in L2. No effect on
    results; an address past the end is harmless (prefetches do not fault).
    """

    def prefetch(typingctx, arr, idx):
        sig = types.void(arr, idx)

        def codegen(context, builder, signature, args):
            aryty = signature.args[0]
            ary = context.make_array(aryty)(context, builder, args[0])
            ptr = cgutils.get_item_pointer(context, builder, aryty, ary, [args[1]], wraparound=False,
                                           boundscheck=False)
            i8p = ir.IntType(8).as_pointer()
            i32 = ir.IntType(32)
            fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]),
                                                _PREFETCH_NAME)
            # read, `locality`, data cache
            builder.call(fn, [builder.bitcast(ptr, i8p), i32(0), i32(locality), i32(1)])
            return context.get_dummy_value()

        return sig, codegen

    prefetch.__doc__ = doc
    return intrinsic(prefetch)


#: Into L2: a vertex's records as it joins the front, hundreds of accepts before
#: its own accept (the front's records stay in L2 until they are popped).
_prefetch = _prefetch_intrinsic(2, "Prefetch the line of ``arr[idx]`` into L2.")
#: Into L1: the records of the next vertex to accept (the heap's new root),
#: while the current one's are processed.
_prefetch_l1 = _prefetch_intrinsic(3, "Prefetch the line of ``arr[idx]`` into L1.")


@njit(cache=True, nogil=True, error_model="numpy")
def march_rows(sources, out, reached, lo, hi, indptr, rec, reci):
    """Fast marching from ``sources[lo:hi]`` into ``out[lo:hi]``.

    Parameters
    ----------
    sources : (L,) int64
        Source vertex indices.
    out : (L, n) float64
        Output; rows ``lo:hi`` are overwritten.
    reached : (L,) int64
        Output: vertices reached from each source (``n`` when all are), so
        that no pass over ``out`` is needed to find unreachable ones.
    lo, hi : int
        Row range.
    indptr : (n + 1,) int64
        CSR offsets of the update entries by support vertex X.
    rec : (P, REC_WORDS) float32, C-contiguous
        One 40-byte record per entry, a vertex's entries contiguous (one
        stream of memory per vertex, prefetched as a block): words 0-2 hold
        int32s (see ``reci``), word 3 ``|XC|``, words 4-6 and 7-9
        ``(L, d_c, h_c)`` of the two slots: the triangle ``X, O, C`` laid
        with X at the origin, O at ``(L, 0)`` and C at ``(d_c, -h_c)``,
        metres; read as float64 and computed in float64.
    reci : (P, REC_WORDS) int32
        ``rec`` viewed as int32: column 0 the target C (a neighbour of X,
        possibly through an unfolded virtual edge), columns 1 and 2 the
        second support vertex O of up to two triangles (real or unfolded)
        with edge XC, ``-1`` for an unused slot.

    Notes
    -----
    The records of a vertex are read once per source, when it is accepted,
    at a place in memory the hardware cannot predict; on meshes larger than
    the caches that latency dominated (per-source time grew 1.5-3x faster
    than n log n). They are prefetched into L2 whenever the vertex gets a
    new tentative value, hundreds of accepts before they are needed, and
    into L1 when it becomes the heap's root, one accept ahead (that second
    prefetch alone made the sweep about 10 % faster).

    A target at or below the current ``tx`` is skipped on ``T`` alone
    (accepted, or a near-tie that no update could lower), without reading
    ``pos``.
    """
    n = out.shape[1]
    flat = rec.reshape(-1)
    h = np.empty(n, np.int64)
    pos = np.empty(n, np.int32)
    mask = 0  # the vertex bits of a heap key
    while mask < n - 1:
        mask = 2 * mask + 1
    for row in range(lo, hi):
        T = out[row]
        Tbits = T.view(np.int64)
        T[:] = np.inf
        pos[:] = -1
        s = sources[row]
        T[s] = 0.0
        size = _heap_push(h, pos, 0, s, s, mask)
        count = 0
        while size > 0:
            x, size = _heap_pop(h, pos, size, mask)
            if size > 0:  # the likely next accept: its records into L1 while x's are read
                q = REC_WORDS * indptr[h[0] & mask]
                for k in range(_PREFETCH_LINES):
                    _prefetch_l1(flat, q + k * _LINE_WORDS)
            pos[x] = _DONE
            count += 1
            tx = T[x]
            for e in range(indptr[x], indptr[x + 1]):
                c = reci[e, 0]
                tc = T[c]
                # Every update gives at least tx: c at or below it (accepted, or
                # a near-tie still in the heap) cannot be lowered. No read of pos.
                if tc <= tx:
                    continue
                best = tx + np.float64(rec[e, 3])
                o = reci[e, 1]
                if o >= 0 and pos[o] == _DONE:
                    t2 = _two_point(np.float64(rec[e, 4]), np.float64(rec[e, 5]), np.float64(rec[e, 6]), tx, T[o])
                    # monotone: tx is the largest accepted value (popped last, up to near-ties)
                    if t2 < best and t2 >= tx:
                        best = t2
                o = reci[e, 2]
                if o >= 0 and pos[o] == _DONE:
                    t2 = _two_point(np.float64(rec[e, 7]), np.float64(rec[e, 8]), np.float64(rec[e, 9]), tx, T[o])
                    if t2 < best and t2 >= tx:
                        best = t2
                if best < tc:
                    # c is on the front: fetch its records ahead of its accept
                    q = REC_WORDS * indptr[c]
                    for k in range(_PREFETCH_LINES):
                        _prefetch(flat, q + k * _LINE_WORDS)
                    T[c] = best
                    size = _heap_push(h, pos, size, c, (Tbits[c] & ~mask) | c, mask)
        reached[row] = count


@njit(cache=True, nogil=True, parallel=True)
def march_parallel(sources, out, reached, n_chunks, indptr, rec, reci):
    """:func:`march_rows` over ``n_chunks`` contiguous chunks in a prange."""
    L = sources.shape[0]
    for j in prange(n_chunks):
        lo = (L * j) // n_chunks
        hi = (L * (j + 1)) // n_chunks
        march_rows(sources, out, reached, lo, hi, indptr, rec, reci)
