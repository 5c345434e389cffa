"""The face graph a chart segmentation grows on: dual edges, their lengths, bends and the curvature per face.

Frames: ``V`` x/y/z metres, ``F`` (m, 3) int64 in the package winding. Every
quantity here is a plain array; nothing depends on a chart.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flatscan.core.geometry import face_normals

__all__ = ["FaceGraph", "face_graph"]


@dataclass(frozen=True, eq=False)
class FaceGraph:
    """Triangles joined across their interior edges.

    Attributes
    ----------
    f1, f2 : ndarray, shape (e,), int64
        The two triangles of each interior (manifold) edge.
    a, b : ndarray, shape (e,), int64
        The edge's vertices.
    length : ndarray, shape (e,), float64
        Edge length, metres.
    bend : ndarray, shape (e,), float64
        Angle between the two triangles' normals, radians in [0, pi]
        (0: coplanar, pi / 2: a cube's edge).
    normal : ndarray, shape (m, 3), float64
        Unit normal of each triangle.
    area : ndarray, shape (m,), float64
        3D area of each triangle, square metres.
    centroid : ndarray, shape (m, 3), float64
    F : ndarray, shape (m, 3), int64
        The triangles.
    edge : ndarray, shape (m, 3), int64
        The interior edge (index into ``f1`` ...) at each triangle's edge
        slot ``j`` (from ``F[:, j]`` to ``F[:, j + 1]``), -1 on the mesh's
        boundary (and at a non-manifold edge).
    """

    f1: np.ndarray
    f2: np.ndarray
    a: np.ndarray
    b: np.ndarray
    length: np.ndarray
    bend: np.ndarray
    normal: np.ndarray
    area: np.ndarray
    centroid: np.ndarray
    F: np.ndarray
    edge: np.ndarray

    @property
    def n_faces(self) -> int:
        return int(len(self.area))


def face_graph(V: np.ndarray, F: np.ndarray) -> FaceGraph:
    """The dual graph of a triangle mesh (edges used by exactly two triangles).

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        x/y/z metres.
    F : ndarray, shape (m, 3), int64

    Returns
    -------
    FaceGraph
    """
    V = np.asarray(V, np.float64)
    F = np.asarray(F, np.int64)
    n, m = len(V), len(F)
    a = F.reshape(-1)
    b = F[:, [1, 2, 0]].reshape(-1)
    key = np.minimum(a, b) * n + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    k = key[order]
    start = np.flatnonzero(np.r_[True, k[1:] != k[:-1]])
    count = np.diff(np.r_[start, len(k)])
    two = start[count == 2]
    h1, h2 = order[two], order[two + 1]
    N = face_normals(V, F)
    nn = np.linalg.norm(N, axis=1)
    unit = N / np.where(nn > 0, nn, 1.0)[:, None]
    t1, t2 = h1 // 3, h2 // 3
    cosb = np.clip(np.einsum("ij,ij->i", unit[t1], unit[t2]), -1.0, 1.0)
    ea, eb = a[h1], b[h1]
    edge = np.full(3 * m, -1, np.int64)
    edge[h1] = edge[h2] = np.arange(len(h1))
    return FaceGraph(f1=t1, f2=t2, a=ea, b=eb, length=np.linalg.norm(V[ea] - V[eb], axis=1),
                     bend=np.arccos(cosb), normal=unit, area=0.5 * nn if m else np.zeros(0),
                     centroid=V[F].mean(axis=1), F=F, edge=edge.reshape(m, 3))

