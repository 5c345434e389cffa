"""Mesh files as a :class:`~flatscan.core.surface.Surface`: the mesh front end (paper Section VI, Fig. 12).

OBJ/PLY (:func:`flatscan.sources.mesh.meshfile.read_mesh`) -> checks and the
largest disk-like component (:func:`flatscan.core.mesh.checks.clean_mesh`) ->
:class:`Surface` in metres and in the package winding, with the file's
texture (through its UVs, per triangle corner) or vertex colours, and no
pixel grid.

Winding convention
------------------
The package's triangles are counter-clockwise in the ``(s, t)`` plane drawn
with ``t`` *down* (image rows), so a faithful flattening has positive signed
``(s, t)`` area (:mod:`flatscan.core.geometry`). OBJ/PLY faces are
counter-clockwise seen from the front. :func:`surface_from_mesh_file`
reverses the file's winding for the core (``surface.F[:, [0, 2, 1]]`` is the
file's again, on the vertices ``surface.vertex_file``), so the flat texture shows the surface as seen from its front, not
mirrored; the output meshes are written with the file's winding again.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flatscan.config.mesh_options import MeshOptions, mesh_options_to_dict, parse_mesh_options
from flatscan.core import CleanMesh, clean_mesh
from flatscan.core import Cleaning, Colors, MeshFileInfo, Surface
from flatscan.sources.mesh.meshfile import MeshFile, read_mesh, uv_to_pixel

__all__ = ["MeshSource", "surface_from_mesh_file"]

# Fewer kept vertices than this cannot hold a landmark set worth flattening.
_MIN_VERTICES = 9


@dataclass(frozen=True)
class MeshSource:
    """A mesh file as a scan to run: the file, its scan name and its options.

    The counterpart of a :class:`~flatscan.sources.range.RangeSource` for
    mesh files (batch entries with ``mesh_options:``, ``flatscan flatten
    mesh.obj``): :meth:`read` is the pipeline's ``read`` stage and
    :meth:`surface` its ``mesh`` stage.
    """

    path: Path
    name: str
    options: MeshOptions = MeshOptions()
    allow_outside_paths: bool = False  # mtllib / map_Kd / TextureFile may lead out of the mesh's folder

    def read(self) -> MeshFile:
        """The file as read (its ``texture`` option overriding the file's)."""
        opts = parse_mesh_options(self.options)
        return read_mesh(self.path, texture=opts.texture, allow_outside_paths=self.allow_outside_paths)

    def surface(self, mf: MeshFile, settings=None) -> Surface:
        """The file cleaned into a :class:`Surface` (:func:`surface_from_mesh_file`; a closed one kept for an
        atlas unless ``settings.atlas.mode`` is ``never``)."""
        keep = settings is not None and settings.atlas.mode != "never"  # a closed surface gets an atlas
        return surface_from_mesh_file(mf, self.options, name=self.name, closed="keep" if keep else "error")


def _vertex_uv_pixels(corner_rc: np.ndarray, F: np.ndarray, n: int) -> np.ndarray:
    """Per-vertex texture position ``(col, row)`` in pixels (mean over the vertex's corners)."""
    acc = np.zeros((n, 2))
    cnt = np.zeros(n)
    np.add.at(acc, F.reshape(-1), corner_rc.reshape(-1, 2)[:, ::-1])
    np.add.at(cnt, F.reshape(-1), 1.0)
    return acc / np.maximum(cnt, 1.0)[:, None]


def _colors(mf: MeshFile, clean: CleanMesh, F_uv) -> Colors:
    if mf.texture is not None and F_uv is not None:
        rc = uv_to_pixel(mf.UV[F_uv].reshape(-1, 2), mf.texture.shape[:2]).reshape(-1, 3, 2)
        return Colors(texture=mf.texture, corner_rc=rc)
    if mf.colors is not None:
        return Colors(vertex_rgb=mf.colors[clean.vertex_old])
    return Colors()


def _cleaning(clean: CleanMesh) -> Cleaning:
    rep = clean.report
    return Cleaning(dropped_component_sizes=tuple(rep.component_sizes[1:]), cut_plane_triangles=rep.cut_triangles,
                    nonmanifold_triangles=rep.nonmanifold_triangles, degenerate_triangles=rep.degenerate_triangles,
                    duplicate_triangles=rep.duplicate_triangles, unreferenced_vertices=rep.unreferenced_vertices,
                    nonmanifold_vertices=rep.nonmanifold_vertices_resolved, hinged_pieces=rep.hinged_pieces,
                    hinged_triangles=rep.hinged_triangles, fan_triangles=rep.fan_triangles,
                    messages=rep.messages, details=rep.to_dict())


def surface_from_mesh_file(mf: MeshFile, options=None, *, name: str | None = None,
                           closed: str = "error") -> Surface:
    """Clean a mesh file and make it a :class:`Surface` (metres, package winding).

    Parameters
    ----------
    mf : MeshFile
    options : MeshOptions or dict, optional
        ``units``, ``nonmanifold``, ``cut_plane``, ``orientation``,
        ``start_vertex`` are used here (see
        :func:`flatscan.config.mesh_options.parse_mesh_options`).
    name : str, optional, keyword-only
        The scan's name (default: the file name).
    closed : {"error", "keep"}, keyword-only
        A closed surface: refused, or kept (it gets an atlas,
        :mod:`flatscan.core.atlas`); see :func:`flatscan.core.mesh.checks.clean_mesh`.

    Returns
    -------
    Surface
        ``V`` in metres; ``F`` reversed from the file's winding; the texture
        through per-corner positions, or vertex colours, or nothing
        (shading); ``orient_to`` the texture layout when ``orientation:
        uv``; ``start_vertex`` the kept index of the file's start vertex;
        ``vertex_file`` and ``V_file`` the kept vertices' file indices and
        file coordinates; ``info`` the file's :class:`MeshFileInfo`.

    Raises
    ------
    ValueError
        From the clean-up (closed surface, non-manifold edges ...), when
        fewer than 9 vertices are kept, a start vertex is not kept, or
        ``orientation: uv`` is asked of a mesh without texture coordinates.
    """
    opts = parse_mesh_options(options)
    clean = clean_mesh(mf.V, mf.F, nonmanifold=opts.nonmanifold, cut_plane=opts.cut_plane, closed=closed)
    if clean.report.kept_vertices < _MIN_VERTICES:
        raise ValueError(f"the kept component has only {clean.report.kept_vertices} vertices")
    Fp = clean.F[:, [0, 2, 1]]  # package winding
    F_uv = None
    if mf.F_uv is not None:
        F_uv = mf.F_uv[clean.face_old]
        if clean.flipped is not None:  # the corners of triangles the clean-up re-oriented
            F_uv[clean.flipped] = F_uv[clean.flipped][:, [0, 2, 1]]
        F_uv = F_uv[:, [0, 2, 1]]
    start = None
    if opts.start_vertex is not None:
        if not 0 <= opts.start_vertex < mf.n_vertices or clean.vertex_new[opts.start_vertex] < 0:
            raise ValueError(f"start_vertex: file vertex {opts.start_vertex} is not in the kept component")
        start = int(clean.vertex_new[opts.start_vertex])
    align = None
    if opts.orientation == "uv":
        if mf.UV is None:
            raise ValueError("orientation: 'uv' needs texture coordinates, and the mesh has none")
        shape = mf.texture.shape[:2] if mf.texture is not None else (1, 1)
        align = _vertex_uv_pixels(uv_to_pixel(mf.UV[F_uv].reshape(-1, 2), shape), Fp, len(clean.V))
    path = Path(mf.path)
    cut = None if opts.cut_plane is None else (*map(float, opts.cut_plane[0]), float(opts.cut_plane[1]))
    cleaning = _cleaning(clean)
    info = MeshFileInfo(file=str(path), format=path.suffix.lower().lstrip("."), vertices=mf.n_vertices,
                        triangles=mf.n_triangles, polygons=mf.n_polygons, units_m=float(opts.units),
                        texture=str(mf.texture_path) if mf.texture_path else None, has_uv=mf.UV is not None,
                        has_vertex_colors=mf.colors is not None, notes=tuple(mf.notes), cut_plane=cut,
                        resolved_paths=dict(mf.resolved_paths),
                        options=mesh_options_to_dict(opts), clean_report=dict(cleaning.details))
    return Surface(name=str(name) if name is not None else path.name, V=clean.V * opts.units, F=Fp,
                   colors=_colors(mf, clean, F_uv), cleaning=cleaning, orient_to=align, start_vertex=start,
                   info=info, vertex_file=clean.vertex_old, V_file=mf.V[clean.vertex_old],
                   warnings=tuple(f"{m}: the flat texture shows grey shading instead" for m in mf.missing))
