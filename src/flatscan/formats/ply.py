"""PLY output: a binary little-endian PLY with per-vertex properties (read back by
:func:`flatscan.sources.mesh.meshfile.read_mesh`, MeshLab and Blender)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

__all__ = ["write_ply"]


def write_ply(path: str | Path, V: np.ndarray, F: np.ndarray, *, vertex_properties: dict | None = None,
              texture: str | None = None, comments: tuple[str, ...] = ()) -> None:
    """Write a binary little-endian PLY (through ``plyfile``), atomically.

    Parameters
    ----------
    path : str or Path
    V : ndarray, shape (n, 3), float
        Vertex positions, stored as double ``x, y, z``.
    F : ndarray, shape (m, 3), int
        Triangles, written as given (the caller chooses the winding).
    vertex_properties : dict of str to ndarray (n,), optional, keyword-only
        Extra per-vertex properties, stored as double (e.g. ``s, t``).
    texture : str, optional, keyword-only
        Texture file name written as ``comment TextureFile NAME`` (the
        MeshLab convention for per-vertex ``s, t`` texture coordinates).
    comments : tuple of str, keyword-only
        More header comments.
    """
    from plyfile import PlyData, PlyElement

    from flatscan.formats.images import atomic_path

    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    if V.ndim != 2 or V.shape[1] != 3:
        raise ValueError(f"V: expected shape (n, 3), got {V.shape}")
    if F.ndim != 2 or F.shape[1] != 3:
        raise ValueError(f"F: expected shape (m, 3), got {F.shape}")
    props = dict(vertex_properties or {})
    fields = [("x", "f8"), ("y", "f8"), ("z", "f8")] + [(k, "f8") for k in props]
    vert = np.empty(len(V), dtype=fields)
    vert["x"], vert["y"], vert["z"] = V.T
    for k, a in props.items():
        a = np.asarray(a, dtype=np.float64)
        if a.shape != (len(V),):
            raise ValueError(f"vertex_properties[{k!r}]: expected shape ({len(V)},), got {a.shape}")
        vert[k] = a
    face = np.empty(len(F), dtype=[("vertex_indices", "i4", (3,))])
    face["vertex_indices"] = F
    com = list(comments) + ([f"TextureFile {texture}"] if texture else [])
    data = PlyData([PlyElement.describe(vert, "vertex"), PlyElement.describe(face, "face")],
                   text=False, byte_order="<", comments=com)
    with atomic_path(path) as tmp:
        data.write(os.fspath(tmp))
