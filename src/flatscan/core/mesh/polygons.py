"""Polygons of a mesh file into triangles, with no zero-area or overlapping triangle.

OBJ and PLY faces may have any number of corners. A triangle fan
``(p0, p_i, p_i+1)`` is right for a convex polygon, but exporters also write
polygons with *collinear* corners (a T-junction: an octagon whose sides carry
a midpoint each, where a quad meets two smaller quads) and concave ones; a fan
then makes zero-area triangles (which the clean-up deletes, opening a hole) or
triangles that overlap (a fold in the flat map).

:func:`triangulate_polygons` keeps the fan of every polygon whose fan
triangles all have positive area along the polygon's normal (a polygon
star-shaped from its first corner: all triangles and quads of a normal
mesh). The others are projected to their best-fit plane (Newell's normal),
their collinear corners set aside, triangulated by ear clipping
(``mapbox_earcut``, the maintained C++ earcut), and each collinear corner
put back by splitting the triangle on its side of the polygon from the
opposite corner. Every polygon of ``k`` corners gives ``k - 2`` triangles
using all of its corners, with the polygon's winding.

Frames: ``V`` in any length unit; the winding of each polygon is kept
(counter-clockwise about its Newell normal).
"""

from __future__ import annotations

from itertools import chain

import numpy as np

__all__ = ["triangulate_polygons"]

# A fan triangle with area below this fraction of its polygon's squared perimeter is degenerate;
# a corner whose turn (sine of the angle) is below it is collinear.
_RTOL = 1e-9


def _fan(sizes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fan triangles as global corner indices, the polygon of each, and each polygon's first corner."""
    start = np.zeros(len(sizes), np.int64)
    np.cumsum(sizes[:-1], out=start[1:])
    n_tri = sizes - 2
    polygon = np.repeat(np.arange(len(sizes), dtype=np.int64), n_tri)
    k = np.arange(int(n_tri.sum())) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri)
    s = start[polygon]
    return np.stack([s, s + k + 1, s + k + 2], axis=1), polygon, start


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (k, 3) arrays (numpy's ``cross`` is several times slower on many rows)."""
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


def _newell(P: np.ndarray, sizes: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(p, 3) Newell normal of each polygon (twice its vector area; zero for a degenerate one), and the
    (corners,) index of each corner's successor in its polygon."""
    poly = np.repeat(np.arange(len(sizes)), sizes)
    nxt = np.arange(len(P)) + 1
    nxt[start + sizes - 1] = start
    c = _cross(P, P[nxt])
    N = np.stack([np.bincount(poly, weights=c[:, k], minlength=len(sizes)) for k in range(3)], axis=1)
    return N, nxt


def _ear_clip(Q: np.ndarray) -> np.ndarray | None:
    """(k - 2, 3) local corner indices triangulating the 2D polygon ``Q`` (k, 2), counter-clockwise.

    None when it cannot (every corner collinear, or a self-intersecting polygon).
    """
    import mapbox_earcut

    k = len(Q)
    e_in = Q - np.roll(Q, 1, axis=0)
    e_out = np.roll(Q, -1, axis=0) - Q
    cross = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
    dot = (e_in * e_out).sum(axis=1)
    lens = np.linalg.norm(e_in, axis=1) * np.linalg.norm(e_out, axis=1)
    straight = (np.abs(cross) <= _RTOL * lens) & (dot > 0)
    corners = np.flatnonzero(~straight)
    if len(corners) < 3:
        return None
    tri = mapbox_earcut.triangulate_float64(np.ascontiguousarray(Q[corners]), np.array([len(corners)], np.uint32))
    tri = corners[np.asarray(tri, np.int64).reshape(-1, 3)]
    if len(tri) != len(corners) - 2:
        return None
    a, b, c = Q[tri[:, 0]], Q[tri[:, 1]], Q[tri[:, 2]]
    cw = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]) < 0
    tri[cw] = tri[cw][:, [0, 2, 1]]
    tris = [tuple(t) for t in tri]
    for i, a in enumerate(corners):  # put the collinear corners between a and the next corner back
        b = corners[(i + 1) % len(corners)]
        between = [(a + j) % k for j in range(1, (b - a) % k)]
        if not between:
            continue
        t = next((t for t in tris if (t[0], t[1]) == (a, b) or (t[1], t[2]) == (a, b) or (t[2], t[0]) == (a, b)),
                 None)
        if t is None:
            return None
        c = sum(t) - a - b
        tris.remove(t)
        chain = [a, *between, b]
        tris += [(chain[j], chain[j + 1], c) for j in range(len(chain) - 1)]
    return np.array(tris, np.int64) if len(tris) == k - 2 else None


def triangulate_polygons(V: np.ndarray, polys) -> tuple[np.ndarray, np.ndarray, int]:
    """Triangles of polygons, as corner indices, with no zero-area or overlapping triangle where avoidable.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        Vertex positions.
    polys : sequence of sequences of int
        Each polygon's vertex indices (>= 3), in the file's winding.

    Returns
    -------
    corners : ndarray, shape (m, 3), int64
        Triangles as indices into the polygons' corners concatenated (corner
        ``j`` of polygon ``p`` is ``start[p] + j``): index a vertex table
        and a texture-coordinate table alike.
    polygon : ndarray, shape (m,), int64
        The polygon of each triangle (``k - 2`` triangles per polygon of ``k``
        corners, in polygon order).
    retriangulated : int
        Polygons triangulated by ear clipping instead of a fan (a polygon that
        cannot be, e.g. self-intersecting or all corners on a line, keeps its fan).
    """
    sizes = np.fromiter(map(len, polys), dtype=np.int64, count=len(polys))
    C, polygon, start = _fan(sizes)
    big = np.flatnonzero(sizes > 3)
    if not len(big):
        return C, polygon, 0
    flat = np.fromiter(chain.from_iterable(polys), dtype=np.int64, count=int(sizes.sum()))
    P = np.asarray(V, dtype=np.float64)[flat]
    N, nxt = _newell(P, sizes, start)
    rows = np.flatnonzero(sizes[polygon] > 3)
    a, b, c = P[C[rows, 0]], P[C[rows, 1]], P[C[rows, 2]]
    area = np.einsum("ij,ij->i", _cross(b - a, c - a), N[polygon[rows]])  # 2 area x |N| along the normal
    edge = np.linalg.norm(P - P[nxt], axis=1)
    perim = np.bincount(np.repeat(np.arange(len(sizes)), sizes), weights=edge, minlength=len(sizes))
    norm_n = np.linalg.norm(N, axis=1)
    bad = area <= _RTOL * perim[polygon[rows]] ** 2 * norm_n[polygon[rows]]
    redo = np.unique(polygon[rows[bad]])
    done = 0
    for p in redo:
        n = N[p] / norm_n[p] if norm_n[p] > 0 else None
        if n is None:
            continue
        u = np.cross(n, np.eye(3)[int(np.argmin(np.abs(n)))])
        u /= np.linalg.norm(u)
        w = np.cross(n, u)
        Pp = P[start[p]:start[p] + sizes[p]]
        local = _ear_clip(np.stack([Pp @ u, Pp @ w], axis=1))
        if local is None:
            continue
        first = int(np.searchsorted(polygon, p))
        C[first:first + sizes[p] - 2] = start[p] + local
        done += 1
    return C, polygon, done
