"""Triangle meshes from OBJ and PLY files, with their texture or vertex colours.

The general-mesh pipeline (:mod:`flatscan.general`, the paper's Section VI and
Fig. 12) flattens any disk-like mesh, so the reader must hand over the file's
vertices *exactly* as stored: one row of ``V`` per ``v`` line (OBJ) or vertex
element (PLY), in file order, never merged or reordered, unreferenced ones
included (:func:`flatscan.core.mesh.checks.clean_mesh` reports and drops them,
with index maps back to the file).

Readers
-------
* **PLY** through ``plyfile`` (a maintained, thin reader that returns the
  elements as stored): ``x, y, z``; optional per-vertex colours
  ``red, green, blue`` (8-bit or float) and texture coordinates (``s, t``,
  ``u, v``, ``texture_u, texture_v`` or ``texture_s, texture_t``); faces as
  ``vertex_indices`` / ``vertex_index`` lists, optionally with MeshLab's
  per-corner ``texcoord`` list; the texture image from a
  ``comment TextureFile NAME`` header line.
* **OBJ** by a small strict parser here. trimesh 5.2 (the obvious maintained
  reader) cannot do both things at once: with ``process=False,
  maintain_order=True`` it drops the texture coordinates of the RealSense
  face mesh in ``../shared/scans`` (``visual`` comes back ``None``), and
  without ``maintain_order`` it merges that file's 18722 vertices into 18715
  and warns (``RuntimeWarning: All-NaN slice``); with ``maintain_order`` it
  also drops unreferenced vertices and leaves negative (relative) face
  indices negative. The parser keeps ``v``
  (optionally ``v x y z r g b`` vertex colours), ``vt`` and ``f`` with
  ``v``, ``v/vt``, ``v//vn``, ``v/vt/vn`` corners and negative (relative)
  indices, ``mtllib``/``usemtl`` and the materials' ``map_Kd``; normals,
  groups, smoothing groups, lines and points are ignored. Its vertices and
  triangles agree with trimesh's ``maintain_order=True`` load (tested).

Polygons are split into triangle fans ``(p0, p_i, p_i+1)``, keeping the
file's winding; ``polygon`` maps every triangle to its polygon.

Frames and conventions
----------------------
``V`` is in the file's units and frame (the caller scales it to metres).
``UV`` are the file's texture coordinates ``(u, v)``, ``(0, 0)`` at the
*bottom-left* of the texture image (OBJ/PLY convention); texture pixel
``(row, col) = ((1 - v) H - 1/2, u W - 1/2)`` (see
:func:`uv_to_pixel`). Face winding is the file's: OBJ and PLY faces are
counter-clockwise seen from the front (normals point at the viewer), the
opposite of the package's grid convention (:class:`flatscan.core.mesh.GridMesh`).
"""

from __future__ import annotations

import os
import shlex
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["MeshFile", "read_mesh", "uv_to_pixel", "write_ply", "MESH_SUFFIXES", "read_obj_tables", "load_ply",
           "excerpt"]

MESH_SUFFIXES = (".obj", ".ply")


@dataclass(frozen=True, eq=False)
class MeshFile:
    """A triangle mesh as read from a file.

    Attributes
    ----------
    path : Path
        The mesh file.
    V : ndarray, shape (n, 3), float64
        Vertex positions in the file's units and frame, in file order.
    F : ndarray, shape (m, 3), int64
        Triangles (indices into ``V``), winding as in the file
        (counter-clockwise seen from the front).
    polygon : ndarray, shape (m,), int64
        Index of the file's face (polygon) each triangle comes from.
    UV : ndarray, shape (k, 2), float64, or None
        Texture coordinates ``(u, v)``, ``v = 0`` at the bottom image row.
    F_uv : ndarray, shape (m, 3), int64, or None
        Index into ``UV`` of each triangle corner (a vertex on a texture
        seam has different ``UV`` in different triangles).
    texture : ndarray, shape (H, W, 3), float32, or None
        The texture image, RGB in [0, 1], ``(row, col)`` frame.
    texture_path : Path or None
        Where ``texture`` was read from.
    colors : ndarray, shape (n, 3), float64, or None
        Per-vertex RGB in [0, 1].
    notes : tuple of str
        What the reader noticed (ignored elements, texture choice ...).
    """

    path: Path
    V: np.ndarray
    F: np.ndarray
    polygon: np.ndarray
    UV: np.ndarray | None
    F_uv: np.ndarray | None
    texture: np.ndarray | None
    texture_path: Path | None
    colors: np.ndarray | None
    notes: tuple[str, ...]

    @property
    def n_vertices(self) -> int:
        return int(self.V.shape[0])

    @property
    def n_triangles(self) -> int:
        return int(self.F.shape[0])

    @property
    def n_polygons(self) -> int:
        return int(self.polygon.max()) + 1 if len(self.polygon) else 0


def uv_to_pixel(UV: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Texture coordinates to float ``(row, col)`` pixels of a texture image.

    Parameters
    ----------
    UV : ndarray, shape (..., 2), float64
        ``(u, v)`` with ``(0, 0)`` the bottom-left corner and ``(1, 1)`` the
        top-right corner of the image.
    shape : (H, W)
        Image size.

    Returns
    -------
    ndarray, shape (..., 2), float64
        ``(row, col) = ((1 - v) H - 0.5, u W - 0.5)``: pixel centres on
        integers, row 0 at the top (the convention of
        :func:`flatscan.core.texture.sample_image`).
    """
    UV = np.asarray(UV, dtype=np.float64)
    if UV.shape[-1:] != (2,):
        raise ValueError(f"UV: expected shape (..., 2), got {UV.shape}")
    H, W = (int(x) for x in shape[:2])
    return np.stack([(1.0 - UV[..., 1]) * H - 0.5, UV[..., 0] * W - 0.5], axis=-1)


def read_mesh(path: str | Path, *, texture: str | Path | None = None) -> MeshFile:
    """Read a triangle mesh (OBJ or PLY) with its texture or vertex colours.

    Parameters
    ----------
    path : str or Path
        ``.obj`` or ``.ply`` file.
    texture : str or Path, optional, keyword-only
        Texture image to use instead of the one the file names (the OBJ's
        ``map_Kd`` or the PLY's ``TextureFile`` comment); relative paths are
        taken relative to the mesh file's folder.

    Returns
    -------
    MeshFile

    Raises
    ------
    FileNotFoundError
        If ``path`` or the ``texture`` override does not exist.
    ValueError
        On an unknown suffix, a malformed file (naming the file and line), a
        face index out of range, or several textures in one OBJ.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: file not found")
    suffix = path.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise ValueError(f"{path}: unsupported mesh format {path.suffix!r} (expected .obj or .ply)")
    override = None
    if texture is not None:
        override = Path(texture)
        if not override.is_absolute():
            override = path.parent / override
        if not override.is_file():
            raise FileNotFoundError(f"texture: {override}: file not found")
    raw = _read_obj(path) if suffix == ".obj" else _read_ply(path)
    V, F, polygon, UV, F_uv, colors, tex_names, notes = raw
    _refuse_unwelded(path, V, F)
    notes = list(notes)
    tex_path = None
    if override is not None:
        tex_path = override
        if tex_names:
            notes.append(f"texture override {override.name} used instead of {', '.join(tex_names)}")
    elif len(tex_names) > 1:
        raise ValueError(f"{path}: the faces use {len(tex_names)} textures ({', '.join(tex_names)}); "
                         "only one texture per mesh is supported (pass texture= to choose one)")
    elif tex_names:
        cand = path.parent / tex_names[0]
        if cand.is_file():
            tex_path = cand
        else:
            notes.append(f"texture {tex_names[0]} not found beside the mesh; ignored")
    image = None
    if tex_path is not None:
        from flatscan.formats.images import read_color

        image = read_color(tex_path)
        if UV is None:
            notes.append(f"texture {tex_path.name} ignored: the mesh has no texture coordinates")
            image, tex_path = None, None
    return MeshFile(path=path, V=V, F=F, polygon=polygon, UV=UV, F_uv=F_uv, texture=image,
                    texture_path=tex_path, colors=colors, notes=tuple(notes))


def excerpt(text: str, limit: int = 120) -> str:
    """At most ``limit`` characters of ``text`` on one line (errors never echo a whole file)."""
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _refuse_unwelded(path: Path, V: np.ndarray, F: np.ndarray) -> None:
    """A "triangle soup" (no two triangles share a vertex, corners coincide) would fall apart into
    single triangles; say so and suggest welding instead of reporting a 3-vertex component."""
    if len(F) < 2 or np.bincount(F.ravel()).max() > 1:
        return
    used = V[np.unique(F.ravel())]
    distinct = len(np.unique(used, axis=0))
    if distinct < len(used):
        raise ValueError(
            f"{path}: the mesh is not welded: its {len(F)} triangles share no vertex (each has its own "
            f"3 corners; {distinct} distinct positions among {len(used)} corners), so it falls apart into "
            "single triangles; weld coincident vertices first (e.g. trimesh's merge_vertices, or MeshLab's "
            "Merge Close Vertices) and save the mesh again")


# --- OBJ -----------------------------------------------------------------------------------------

_OBJ_IGNORED = {"vn", "vp", "o", "g", "s", "l", "p", "mg", "cstype", "deg", "bmat", "step", "curv", "curv2",
                "surf", "parm", "trim", "hole", "scrv", "sp", "end", "con", "lod", "bevel", "c_interp",
                "d_interp", "shadow_obj", "trace_obj", "ctech", "stech", "maplib", "usemap"}


def _floats(path: Path, ln: int, parts: list[str], k: int, what: str) -> list[float]:
    try:
        return [float(x) for x in parts[:k]]
    except ValueError:
        raise ValueError(f"{path}:{ln}: malformed {what} line (expected {k} numbers)") from None


def _obj_index(path: Path, ln: int, token: str, count: int, what: str) -> int:
    try:
        i = int(token)
    except ValueError:
        raise ValueError(f"{path}:{ln}: malformed face corner {token!r}") from None
    if i > 0:
        j = i - 1
    elif i < 0:
        j = count + i
    else:
        raise ValueError(f"{path}:{ln}: {what} index 0 (OBJ indices start at 1)")
    if not 0 <= j < count:
        raise ValueError(f"{path}:{ln}: {what} index {i} out of range (the file has {count} so far)")
    return j


def read_obj_tables(path: Path):
    """The OBJ parser shared by the mesh reader and the grid-OBJ range reader.

    Returns
    -------
    V : ndarray, shape (n, 3), float64
    F : ndarray, shape (m, 3), int64
        Triangle fans of the faces, file winding.
    polygon : ndarray, shape (m,), int64
    UV : ndarray, shape (k, 2), float64, or None
    F_uv : ndarray, shape (m, 3), int64, or None
    colors : ndarray, shape (n, 3), float64, or None
    texture_names : list of str
        ``map_Kd`` files of the materials the faces use.
    notes : list of str
    """
    return _read_obj(path)


def _read_obj(path: Path):
    verts: list[list[float]] = []
    cols: list[list[float] | None] = []
    tcs: list[list[float]] = []
    poly_v: list[list[int]] = []
    poly_t: list[list[int] | None] = []
    poly_mtl: list[str | None] = []
    mtllibs: list[str] = []
    ignored: dict[str, int] = {}
    material = None
    with open(path, encoding="utf-8", errors="replace") as fh:
        for ln, raw in enumerate(fh, 1):
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            parts = line.split()
            key = parts[0]
            if key == "v":
                if len(parts) < 4:
                    raise ValueError(f"{path}:{ln}: malformed v line (expected x y z)")
                verts.append(_floats(path, ln, parts[1:], 3, "v"))
                cols.append(_floats(path, ln, parts[4:], 3, "v colour") if len(parts) >= 7 else None)
            elif key == "vt":
                if len(parts) < 2:
                    raise ValueError(f"{path}:{ln}: malformed vt line (expected u [v])")
                uv = _floats(path, ln, parts[1:], min(2, len(parts) - 1), "vt")
                tcs.append(uv if len(uv) == 2 else [uv[0], 0.0])
            elif key == "f":
                corners = parts[1:]
                if len(corners) < 3:
                    raise ValueError(f"{path}:{ln}: a face needs at least 3 corners, got {len(corners)}")
                vi, ti = [], []
                for c in corners:
                    sub = c.split("/")
                    vi.append(_obj_index(path, ln, sub[0], len(verts), "vertex"))
                    if len(sub) > 1 and sub[1]:
                        ti.append(_obj_index(path, ln, sub[1], len(tcs), "texture coordinate"))
                if ti and len(ti) != len(vi):
                    raise ValueError(f"{path}:{ln}: some corners of the face have texture coordinates and some not")
                poly_v.append(vi)
                poly_t.append(ti or None)
                poly_mtl.append(material)
            elif key == "mtllib":
                rest = line[len("mtllib"):].strip()
                mtllibs.extend(_split_names(rest))
            elif key == "usemtl":
                material = line[len("usemtl"):].strip() or None
            else:  # normals, groups, curves ... (unknown keywords are noted below)
                ignored[key] = ignored.get(key, 0) + 1
    if not verts:
        raise ValueError(f"{path}: no vertices (v lines)")
    if not poly_v:
        raise ValueError(f"{path}: no faces (f lines)")
    notes = []
    for key in ("l", "p"):
        if key in ignored:
            notes.append(f"{ignored[key]} '{key}' elements ignored (not triangles)")
    unknown = sorted(k for k in ignored if k not in _OBJ_IGNORED)
    if unknown:
        notes.append(f"unknown OBJ keywords ignored: {', '.join(unknown)}")
    V = np.asarray(verts, dtype=np.float64)
    colors = None
    have_c = [c is not None for c in cols]
    if all(have_c):
        colors = np.asarray(cols, dtype=np.float64)
        if colors.max(initial=0.0) > 1.0:
            colors = colors / 255.0
        colors = np.clip(colors, 0.0, 1.0)
    elif any(have_c):
        notes.append("vertex colours ignored: only some v lines have them")
    F, polygon = _fan(poly_v)
    UV = F_uv = None
    with_t = [t is not None for t in poly_t]
    if all(with_t) and tcs:
        UV = np.asarray(tcs, dtype=np.float64)
        F_uv, _ = _fan(poly_t)
    elif any(with_t):
        notes.append(f"texture coordinates ignored: {with_t.count(False)} of {len(with_t)} faces have none")
    # Textures of the materials the faces use.
    used = sorted({m for m in poly_mtl if m is not None})
    maps = _read_mtl_maps(path, mtllibs, notes)
    if None in poly_mtl and len(maps) == 1:
        # Faces before any usemtl have no material by the letter of the format, but some
        # exporters (Matlab's Write Wobj) put the only usemtl after the faces.
        only = next(iter(maps))
        if only not in used:
            notes.append(f"faces without usemtl given the only material {only!r}")
            used.append(only)
    names = []
    for m in used:
        if m in maps and maps[m] not in names:
            names.append(maps[m])
    if UV is None and names:
        notes.append(f"texture {', '.join(names)} ignored: the faces have no texture coordinates")
        names = []
    return V, F, polygon, UV, F_uv, colors, names, notes


def _split_names(rest: str) -> list[str]:
    try:
        return shlex.split(rest)
    except ValueError:
        return rest.split()


def _read_mtl_maps(path: Path, mtllibs: list[str], notes: list[str]) -> dict[str, str]:
    """``{material: map_Kd file name}`` from the OBJ's material libraries."""
    maps: dict[str, str] = {}
    for lib in mtllibs:
        p = path.parent / lib
        if not p.is_file():
            notes.append(f"material library {lib} not found")
            continue
        current = None
        with open(p, encoding="utf-8", errors="replace") as fh:
            for raw in fh:
                line = raw.split("#", 1)[0].strip()
                if not line:
                    continue
                key, _, rest = line.partition(" ")
                rest = rest.strip()
                if key == "newmtl":
                    current = rest
                elif key == "map_Kd" and current is not None and rest:
                    maps[current] = _map_file(path.parent, rest)
    return maps


def _map_file(folder: Path, rest: str) -> str:
    """The file name of a ``map_Kd`` statement (options such as ``-s 1 1 1`` skipped)."""
    if (folder / rest).is_file():
        return rest
    tokens = rest.split()
    return tokens[-1] if tokens else rest


def _fan(polys) -> tuple[np.ndarray, np.ndarray]:
    """Triangle fans ``(p0, p_i, p_i+1)`` of polygons; with the polygon of each triangle."""
    sizes = np.fromiter((len(p) for p in polys), dtype=np.int64, count=len(polys))
    if (sizes == 3).all():
        return np.asarray(polys, dtype=np.int64).reshape(-1, 3), np.arange(len(polys), dtype=np.int64)
    flat = np.fromiter((i for p in polys for i in p), dtype=np.int64, count=int(sizes.sum()))
    start = np.zeros(len(polys), np.int64)
    np.cumsum(sizes[:-1], out=start[1:])
    n_tri = sizes - 2
    polygon = np.repeat(np.arange(len(polys), dtype=np.int64), n_tri)
    k = np.arange(int(n_tri.sum())) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri)  # 0 .. n_tri-1 per polygon
    s = start[polygon]
    F = np.stack([flat[s], flat[s + k + 1], flat[s + k + 2]], axis=1)
    return F, polygon


# --- PLY -----------------------------------------------------------------------------------------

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


def _read_ply(path: Path):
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
    polys = [np.asarray(f, dtype=np.int64) for f in face[key]]
    if not polys:
        raise ValueError(f"{path}: no faces")
    for i, p in enumerate(polys):
        if len(p) < 3:
            raise ValueError(f"{path}: face {i} has {len(p)} corners (at least 3 needed)")
        if p.min() < 0 or p.max() >= n:
            raise ValueError(f"{path}: face {i} has a vertex index out of range [0, {n})")
    F, polygon = _fan([p.tolist() for p in polys])
    UV = F_uv = None
    for su, sv in _PLY_UV:
        if su in props and sv in props:
            UV = np.stack([np.asarray(vert[su], dtype=np.float64), np.asarray(vert[sv], dtype=np.float64)], axis=1)
            F_uv = F.copy()
            break
    if UV is None and "texcoord" in fprops:
        tc = [np.asarray(t, dtype=np.float64) for t in face["texcoord"]]
        if all(len(t) == 2 * len(p) for t, p in zip(tc, polys)):
            corner_uv = np.concatenate(tc).reshape(-1, 2)
            sizes = [len(p) for p in polys]
            corner_ids = np.split(np.arange(len(corner_uv)), np.cumsum(sizes)[:-1])
            F_uv, _ = _fan([c.tolist() for c in corner_ids])
            UV = corner_uv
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
