"""One textured surface of a registered sequence or multi-view capture: the frames' union, one (s, t).

After the 3D registration every frame's vertices lie in the reference's camera
frame with their (s, t) in the reference's plane
(:mod:`flatscan.sequence.align3d`). :func:`union_surface` joins them into one
mesh: the reference's surface, then from each further frame the triangles
that reach where no surface is yet -- a vertex farther than ``gate`` from
every vertex kept so far is new, and a triangle with a new corner is added
(so each added part overlaps what is there by one band of triangles, with the
same (s, t), rather than leaving a gap). Its texture is the sequence's
``mean.png`` on the common canvas, so the whole object has one flat texture.

The parts are not stitched into one connected mesh (no remeshing): a viewer
shows one surface; a tool that needs a watertight mesh should fuse the
registered frames (a TSDF or Poisson reconstruction) from ``surface.obj``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["union_surface"]


def union_surface(parts, *, gate: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Join registered surfaces with (s, t) into one mesh (see the module docstring).

    Parameters
    ----------
    parts : sequence of (V, F, ST)
        ``V`` (n, 3) x/y/z metres in one frame (the reference's first),
        ``F`` (m, 3) int64, ``ST`` (n, 2) metres in one plane (NaN: none;
        those vertices and their triangles are left out).
    gate : float, keyword-only
        Metres: a vertex farther than this from the surface so far is new.

    Returns
    -------
    V, F, ST : ndarray
        The union (vertices that no kept triangle uses are dropped).
    """
    from scipy.spatial import cKDTree

    if not gate > 0:
        raise ValueError(f"gate: expected a positive distance, got {gate!r}")
    Vs, Fs, Ss, n = [], [], [], 0
    tree = None
    for k, (V, F, ST) in enumerate(parts):
        V, F, ST = np.asarray(V, np.float64), np.asarray(F, np.int64), np.asarray(ST, np.float64)
        ok = np.isfinite(ST).all(1) & np.isfinite(V).all(1)
        F = F[ok[F].all(1)]
        if tree is not None:
            d, _ = tree.query(V, distance_upper_bound=gate)
            new = ~np.isfinite(d)
            F = F[new[F].any(1)]
        used = np.unique(F)
        remap = -np.ones(len(V), np.int64)
        remap[used] = n + np.arange(len(used))
        Vs.append(V[used])
        Ss.append(ST[used])
        Fs.append(remap[F])
        n += len(used)
        tree = cKDTree(np.concatenate(Vs))
    if not Vs:
        raise ValueError("parts: expected at least one surface")
    return np.concatenate(Vs), np.concatenate(Fs), np.concatenate(Ss)
