"""Triangle meshes from OBJ, PLY, OFF and STL files, with their texture or vertex colours.

The general-mesh pipeline (:mod:`flatscan.general`, the paper's Section VI and
Fig. 12) flattens any disk-like mesh, so the reader must hand over the file's
vertices *exactly* as stored: one row of ``V`` per ``v`` line (OBJ) or vertex
element (PLY), in file order, never merged or reordered, unreferenced ones
included (:func:`flatscan.core.mesh.checks.clean_mesh` reports and drops them,
with index maps back to the file).

Readers
-------
The parsers are :mod:`flatscan.formats.ply` and :mod:`flatscan.formats.objread`,
shared with the range-grid PLY and grid-OBJ readers of :mod:`flatscan.sources.range`;
OFF and STL (no texture coordinates) come through trimesh (:mod:`flatscan.formats.offstl`).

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

Polygons are split into triangles keeping the file's winding: fans
``(p0, p_i, p_i+1)``, or by ear clipping where a fan would make zero-area or
overlapping triangles (collinear corners at a T-junction, concave polygons;
:mod:`flatscan.core.mesh.polygons`); ``polygon`` maps every triangle to its
polygon.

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
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flatscan.formats.headers import excerpt, require_regular_file
from flatscan.formats.objread import read_obj_tables
from flatscan.formats.offstl import OFF_STL_SUFFIXES, read_off_stl_tables
from flatscan.formats.paths import InputRefused, local_name, named_file
from flatscan.formats.ply import load_ply, read_ply_tables, write_ply

__all__ = ["MeshFile", "read_mesh", "uv_to_pixel", "write_ply", "MESH_SUFFIXES", "read_obj_tables", "load_ply",
           "excerpt"]

MESH_SUFFIXES = (".obj", ".ply", *OFF_STL_SUFFIXES)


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
    resolved_paths : dict
        ``{role: path}`` of the files read (``mesh``, ``mtl``, ``mtl2`` ...,
        ``texture``), links followed.
    missing : tuple of str
        The ``.mtl`` and texture files the mesh names that are not there,
        one sentence each (the run's verdict says them: the surface is then
        shaded, not textured).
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
    resolved_paths: dict = field(default_factory=dict)
    missing: tuple[str, ...] = ()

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


def read_mesh(path: str | Path, *, texture: str | Path | None = None, allow_outside_paths: bool = False) -> MeshFile:
    """Read a triangle mesh (OBJ, PLY, OFF or STL) with its texture or vertex colours.

    Parameters
    ----------
    path : str or Path
        ``.obj``, ``.ply``, ``.off`` or ``.stl`` file.
    texture : str or Path, optional, keyword-only
        Texture image to use instead of the one the file names (the OBJ's
        ``map_Kd`` or the PLY's ``TextureFile`` comment); relative paths are
        taken relative to the mesh file's folder (a name the caller gives:
        it may lie anywhere).
    allow_outside_paths : bool, keyword-only
        Accept ``mtllib``, ``map_Kd`` and ``TextureFile`` names that lead out
        of the mesh file's folder (``..``, absolute paths, links); refused by
        default (:func:`flatscan.formats.paths.named_file`).

    Returns
    -------
    MeshFile

    Raises
    ------
    FileNotFoundError
        If ``path`` or the ``texture`` override does not exist.
    ValueError
        On an unknown suffix, a malformed file (naming the file and line), a
        face index out of range, several textures in one OBJ, or a file name
        leading out of the mesh's folder.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: file not found")
    suffix = path.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise ValueError(f"{path}: unsupported mesh format {path.suffix!r} (expected .obj, .ply, .off or .stl)")
    override = None
    if texture is not None:
        override = Path(texture)
        if not override.is_absolute():
            override = path.parent / override
        if not override.is_file():
            raise FileNotFoundError(f"texture: {override}: file not found")
    if suffix == ".obj":
        V, F, polygon, UV, F_uv, colors, tex_names, notes, files = read_obj_tables(
            path, allow_outside_paths=allow_outside_paths)
    elif suffix in OFF_STL_SUFFIXES:
        (V, F, polygon, UV, F_uv, colors, tex_names, notes), files = (read_off_stl_tables(path),
                                                                      {"mtl": [], "missing": []})
    else:
        (V, F, polygon, UV, F_uv, colors, tex_names, notes), files = read_ply_tables(path), {"mtl": [], "missing": []}
    missing = list(files["missing"])
    _refuse_unwelded(path, V, F)
    notes = list(notes)
    tex_path = None
    if override is not None:
        tex_path = override
        if tex_names:
            notes.append(f"texture override {override.name} used instead of {', '.join(tex_names)}")
    elif len(tex_names) > 1:
        raise InputRefused(f"{path}: the faces use {len(tex_names)} textures ({', '.join(tex_names)}); "
                         "only one texture per mesh is supported (pass texture= to choose one)")
    elif tex_names:
        cand = named_file(path.parent, local_name(path.parent, tex_names[0], notes), what="texture",
                          where=str(path), allow_outside=allow_outside_paths)
        if cand.exists():
            require_regular_file(cand)  # a FIFO or folder: refused, not waited on

            tex_path = cand
        else:
            notes.append(f"texture {tex_names[0]} not found beside the mesh; ignored")
            missing.append(f"{cand} (the texture {'map_Kd' if suffix == '.obj' else 'TextureFile'}) not found")
    image = None
    if tex_path is not None:
        from flatscan.formats.images import read_color

        image = read_color(tex_path)
        if UV is None:
            notes.append(f"texture {tex_path.name} ignored: the mesh has no texture coordinates")
            image, tex_path = None, None
    resolved = {"mesh": os.path.realpath(path)}
    resolved.update({f"mtl{i or ''}": os.path.realpath(m) for i, m in enumerate(files["mtl"])})
    if tex_path is not None:
        resolved["texture"] = os.path.realpath(tex_path)
    return MeshFile(path=path, V=V, F=F, polygon=polygon, UV=UV, F_uv=F_uv, texture=image,
                    texture_path=tex_path, colors=colors, notes=tuple(notes), resolved_paths=resolved,
                    missing=tuple(missing))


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
