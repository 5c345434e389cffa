"""PLY reading and writing through ``plyfile``: the one PLY reader of the mesh and range-grid front ends."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from flatscan.formats.headers import excerpt
from flatscan.formats.objread import polygon_triangles

__all__ = ["load_ply", "read_ply_tables", "write_ply"]

_PLY_UV = (("s", "t"), ("u", "v"), ("texture_u", "texture_v"), ("texture_s", "texture_t"))


def load_ply(path: Path):
    """Parse a PLY file with ``plyfile`` (the one PLY reader of the mesh and range-grid front ends).

    Returns
    -------
    plyfile.PlyData

    Raises
    ------
    ValueError
        Not a PLY, or corrupt (the message quotes at most a short excerpt).
    """
    import warnings

    from plyfile import PlyData

    path = Path(path)
    with open(path, "rb") as fh:
        if fh.read(3) != b"ply":
            raise ValueError(f"{path}: not a readable PLY file (it does not start with 'ply')")
    try:
        with warnings.catch_warnings():
            # plyfile's ASCII list parsing warns on every empty ("0") range_grid entry
            warnings.simplefilter("ignore", UserWarning)
            return PlyData.read(str(path))
    except Exception as exc:  # plyfile raises several types for corrupt files
        raise ValueError(f"{path}: not a readable PLY file ({excerpt(exc)})") from None


def read_ply_tables(path: Path):
    ply = load_ply(path)
    names = [e.name for e in ply.elements]
    if "vertex" not in names:
        raise ValueError(f"{path}: no 'vertex' element")
    if "face" not in names:
        raise ValueError(f"{path}: no 'face' element (a point cloud cannot be flattened)")
    vert = ply["vertex"].data
    props = vert.dtype.names or ()
    for p in ("x", "y", "z"):
        if p not in props:
            raise ValueError(f"{path}: the vertex element has no '{p}' property")
    V = np.stack([np.asarray(vert[p], dtype=np.float64) for p in ("x", "y", "z")], axis=1)
    n = len(V)
    notes: list[str] = []
    colors = None
    for trio in (("red", "green", "blue"), ("r", "g", "b"), ("diffuse_red", "diffuse_green", "diffuse_blue")):
        if all(p in props for p in trio):
            c = np.stack([np.asarray(vert[p]) for p in trio], axis=1)
            if np.issubdtype(c.dtype, np.integer):
                c = c.astype(np.float64) / (65535.0 if c.dtype.itemsize == 2 else 255.0)
            colors = np.clip(c.astype(np.float64), 0.0, 1.0)
            break
    face = ply["face"].data
    fprops = face.dtype.names or ()
    key = "vertex_indices" if "vertex_indices" in fprops else "vertex_index" if "vertex_index" in fprops else None
    if key is None:
        raise ValueError(f"{path}: the face element has no 'vertex_indices' list")
    if any(c in fprops for c in ("red", "r", "diffuse_red")):
        notes.append("per-face colours ignored (a mesh file is coloured by its vertices or its texture)")
    polys = [np.asarray(f, dtype=np.int64) for f in face[key]]
    if not polys:
        raise ValueError(f"{path}: no faces")
    for i, p in enumerate(polys):
        if len(p) < 3:
            raise ValueError(f"{path}: face {i} has {len(p)} corners (at least 3 needed)")
        if p.min() < 0 or p.max() >= n:
            raise ValueError(f"{path}: face {i} has a vertex index out of range [0, {n})")
    F, polygon, corners = polygon_triangles(V, [p.tolist() for p in polys], notes)
    UV = F_uv = None
    for su, sv in _PLY_UV:
        if su in props and sv in props:
            UV = np.stack([np.asarray(vert[su], dtype=np.float64), np.asarray(vert[sv], dtype=np.float64)], axis=1)
            F_uv = F.copy()  # per-vertex texture coordinates
            break
    if UV is None and "texcoord" in fprops:
        tc = [np.asarray(t, dtype=np.float64) for t in face["texcoord"]]
        if all(len(t) == 2 * len(p) for t, p in zip(tc, polys)):
            UV = np.concatenate(tc).reshape(-1, 2)
            F_uv = corners  # per-corner texture coordinates, in the order of the corners
        else:
            notes.append("per-face texcoord ignored: its length does not match the corners")
    tex_names = []
    for c in ply.comments:
        parts = c.split(None, 1)
        if len(parts) == 2 and parts[0].lower() == "texturefile":
            tex_names.append(parts[1].strip())
    if UV is None and tex_names:
        notes.append(f"texture {', '.join(tex_names)} ignored: the mesh has no texture coordinates")
        tex_names = []
    return V, F, polygon, UV, F_uv, colors, tex_names[:1] if len(set(tex_names)) == 1 else tex_names, notes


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

    from flatscan.formats.atomic import atomic_path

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
