"""The one input of the core: a :class:`Surface`, whatever the front end read.

A range capture (sidecar -> capture -> clean-up -> grid mesh) and a mesh file
(OBJ/PLY -> clean-up) both become a :class:`Surface`: vertices, triangles, a
colour source and, for a capture, its pixel :class:`Grid`. The core asks only
``surface.grid is not None`` to choose the grid's landmarks, bilinear
patches, orientation and multi-resolution level (paper Sections IV and VI)
over farthest-point landmarks and landmark MDS (Section VI, Fig. 12).

Frames
------
``V`` x/y/z metres. ``F`` in the package winding: counter-clockwise in the
flat ``(s, t)`` picture drawn with ``t`` down -- for a grid, counter-clockwise
in ``(u, v) = (col, row)`` (see :mod:`flatscan.core.geometry`). Pixels are
``(row, col)``; texture positions are ``(row, col)`` pixels of the texture
image (pixel centres at integers).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flatscan.core.geometry import check_mesh
from flatscan.core.provenance import CaptureInfo, MeshFileInfo

__all__ = ["Cleaning", "Colors", "Grid", "Surface"]


def _set(obj, name: str, value) -> None:
    object.__setattr__(obj, name, value)


@dataclass(frozen=True, eq=False)
class Grid:
    """The pixel grid of a range capture that a surface was triangulated on.

    Attributes
    ----------
    vertex_pixel : ndarray, shape (n, 2), int64
        ``(row, col)`` pixel of each vertex.
    pixel_vertex : ndarray, shape (H, W), int64
        Vertex of each pixel, ``-1`` where the pixel is not a vertex.
    footprint : ndarray, shape (H, W), float64, optional
        Pixel footprint, metres (the depth-jump rule of a coarse level,
        :func:`flatscan.core.mesh.decimate.coarse_level`); estimated there
        when None.
    jump_factor : float
        The depth-jump rule the grid was triangulated with (a coarse level
        is triangulated by the same rule).

    Examples
    --------
    >>> import numpy as np
    >>> from flatscan import Grid
    >>> from flatscan.core.mesh import triangulate_grid
    >>> r, c = np.mgrid[0:3, 0:4] * 0.01
    >>> m = triangulate_grid(np.stack([c, r, np.ones_like(r)], -1), np.ones((3, 4), bool))
    >>> g = Grid(m.vertex_pixel, m.pixel_vertex)
    >>> g.shape, g.n_vertices
    ((3, 4), 12)
    """

    vertex_pixel: np.ndarray
    pixel_vertex: np.ndarray
    footprint: np.ndarray | None = None
    jump_factor: float = 5.0

    def __post_init__(self):
        vp = np.asarray(self.vertex_pixel)
        pv = np.asarray(self.pixel_vertex)
        if vp.ndim != 2 or vp.shape[1] != 2 or not np.issubdtype(vp.dtype, np.integer):
            raise ValueError(f"vertex_pixel: expected an integer array of shape (n, 2), got {vp.dtype} {vp.shape}")
        if pv.ndim != 2 or not np.issubdtype(pv.dtype, np.integer):
            raise ValueError(f"pixel_vertex: expected an integer array of shape (H, W), got {pv.dtype} {pv.shape}")
        vp, pv = vp.astype(np.int64, copy=False), pv.astype(np.int64, copy=False)
        H, W = pv.shape
        if len(vp) and (vp.min() < 0 or vp[:, 0].max() >= H or vp[:, 1].max() >= W):
            raise ValueError(f"vertex_pixel: pixels must lie inside the grid {(H, W)}")
        if not np.array_equal(pv[vp[:, 0], vp[:, 1]], np.arange(len(vp))):
            raise ValueError("pixel_vertex: does not map vertex_pixel back to the vertex ids")
        if self.footprint is not None:
            fp = np.asarray(self.footprint, dtype=np.float64)
            if fp.shape != (H, W):
                raise ValueError(f"footprint: expected shape {(H, W)}, got {fp.shape}")
            _set(self, "footprint", fp)
        _set(self, "vertex_pixel", vp)
        _set(self, "pixel_vertex", pv)

    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape ``(H, W)``."""
        return tuple(int(x) for x in self.pixel_vertex.shape)

    @property
    def n_vertices(self) -> int:
        return int(len(self.vertex_pixel))


@dataclass(frozen=True, eq=False)
class Colors:
    """Where a surface's colours come from (the flat texture's source, paper Section VI).

    One of three kinds:

    * ``"texture"``: an image and the texture position of every vertex
      (``vertex_rc``; a range capture, whose texture is registered to its
      grid) or of every triangle corner (``corner_rc``; a mesh file's UVs,
      which may have seams);
    * ``"vertex_colors"``: one RGB per vertex;
    * ``"shading"``: nothing; a grey shading of the normals is drawn.

    Attributes
    ----------
    texture : ndarray, shape (Ht, Wt, 3), float, optional
        RGB in [0, 1].
    texture_mask : ndarray, shape (Ht, Wt), bool, optional
        Texture pixels that hold colour (others are not sampled).
    vertex_rc : ndarray, shape (n, 2), float64, optional
        ``(row, col)`` texture position of each vertex.
    corner_rc : ndarray, shape (m, 3, 2), float64, optional
        ``(row, col)`` texture position of each triangle corner (``F`` order).
    vertex_rgb : ndarray, shape (n, 3), float64, optional
        RGB in [0, 1] per vertex.
    """

    texture: np.ndarray | None = None
    texture_mask: np.ndarray | None = None
    vertex_rc: np.ndarray | None = None
    corner_rc: np.ndarray | None = None
    vertex_rgb: np.ndarray | None = None

    def __post_init__(self):
        if self.texture is not None:
            t = np.asarray(self.texture)
            if t.ndim != 3 or t.shape[2] != 3:
                raise ValueError(f"texture: expected shape (H, W, 3), got {t.shape}")
            if (self.vertex_rc is None) == (self.corner_rc is None):
                raise ValueError("vertex_rc, corner_rc: a texture needs exactly one of them")
            if self.texture_mask is not None and np.shape(self.texture_mask) != t.shape[:2]:
                raise ValueError(f"texture_mask: expected shape {t.shape[:2]}, got {np.shape(self.texture_mask)}")
        elif self.vertex_rc is not None or self.corner_rc is not None or self.texture_mask is not None:
            raise ValueError("texture: texture positions or a mask are given without a texture")
        if self.vertex_rgb is not None and self.texture is not None:
            raise ValueError("vertex_rgb: give a texture or vertex colours, not both")
        for name, shape in (("vertex_rc", (2,)), ("corner_rc", (3, 2)), ("vertex_rgb", (3,))):
            a = getattr(self, name)
            if a is not None:
                a = np.asarray(a, dtype=np.float64)
                if a.shape[1:] != shape:
                    raise ValueError(f"{name}: expected shape (..., {', '.join(map(str, shape))}), got {a.shape}")
                _set(self, name, a)

    @property
    def kind(self) -> str:
        """``"texture"``, ``"vertex_colors"`` or ``"shading"``."""
        if self.texture is not None:
            return "texture"
        return "vertex_colors" if self.vertex_rgb is not None else "shading"


@dataclass(frozen=True)
class Cleaning:
    """What a front end removed before the surface was flattened.

    Each input fills the counts that apply to it and leaves the others None.

    Attributes
    ----------
    depth_jump_triangles : int or None
        Range captures: triangles cut at depth jumps
        (:func:`flatscan.core.mesh.triangulate_grid`).
    dropped_component_sizes : tuple of int
        Vertex counts of the connected components that were not kept,
        largest first.
    cut_plane_triangles, nonmanifold_triangles, degenerate_triangles, duplicate_triangles, unreferenced_vertices : int or None
        Mesh files (:class:`flatscan.core.mesh.checks.MeshReport`).
    nonmanifold_vertices, hinged_pieces, hinged_triangles, fan_triangles : int or None
        Both inputs: vertices where several triangle fans met, resolved by
        dropping the pieces hinged there (and their triangles) and the
        smaller fans (:mod:`flatscan.core.mesh.manifold`).
    messages : tuple of str
        One line per finding.
    details : dict
        The front end's own JSON-ready report (a range capture's clean-up
        filters; a mesh file's whole ``MeshReport``).
    """

    depth_jump_triangles: int | None = None
    dropped_component_sizes: tuple[int, ...] = ()
    cut_plane_triangles: int | None = None
    nonmanifold_triangles: int | None = None
    degenerate_triangles: int | None = None
    duplicate_triangles: int | None = None
    unreferenced_vertices: int | None = None
    nonmanifold_vertices: int | None = None
    hinged_pieces: int | None = None
    hinged_triangles: int | None = None
    fan_triangles: int | None = None
    messages: tuple[str, ...] = ()
    details: dict = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class Surface:
    """A triangulated surface ready to flatten, from any front end.

    Attributes
    ----------
    name : str
        The scan's name (in summaries and errors).
    V : ndarray, shape (n, 3), float64
        Vertex positions, x/y/z metres.
    F : ndarray, shape (m, 3), int64
        Triangles in the package winding (module docstring); one connected
        component with a boundary.
    colors : Colors
        The colour source of the flat texture.
    grid : Grid or None
        The capture's pixel grid; None for a mesh file.
    cleaning : Cleaning
        What the front end removed.
    orient_to : ndarray, shape (n, 2), float64, optional
        Without a grid: reference positions ``(x right, y down)`` the flat
        map is rotated towards (e.g. the mesh's texture layout, ``(col,
        row)`` pixels; :func:`flatscan.core.orient.orient_general`). None:
        ``s`` along the surface's x axis.
    start_vertex : int, optional
        Without a grid: the vertex farthest-point sampling starts from.
    info : CaptureInfo or MeshFileInfo, optional
        What the front end read (:mod:`flatscan.core.provenance`; the
        ``grid.capture`` or ``mesh_file`` section of ``metrics.json``).
    vertex_file : ndarray, shape (n,), int64, optional
        A mesh file's vertex index of each surface vertex (a capture's map
        to its pixels is ``grid.vertex_pixel``).
    V_file : ndarray, shape (n, 3), float64, optional
        The vertices in the file's own coordinates and units (the output
        meshes are written in them); with ``vertex_file``.
    warnings : tuple of str
        What the front end could not do as the file asked (a named ``.mtl``
        or texture that is missing): reasons of the quality verdict.

    Examples
    --------
    A unit square of two triangles (no grid: flattened like a mesh file):

    >>> import numpy as np
    >>> from flatscan import Surface
    >>> V = np.array([[0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1.0]])
    >>> s = Surface("square", V, np.array([[0, 1, 2], [0, 2, 3]]))
    >>> s.n_vertices, s.n_triangles, s.grid is None
    (4, 2, True)
    """

    name: str
    V: np.ndarray
    F: np.ndarray
    colors: Colors = field(default_factory=Colors)
    grid: Grid | None = None
    cleaning: Cleaning = field(default_factory=Cleaning)
    orient_to: np.ndarray | None = None
    start_vertex: int | None = None
    info: CaptureInfo | MeshFileInfo | None = None
    vertex_file: np.ndarray | None = None
    V_file: np.ndarray | None = None
    warnings: tuple[str, ...] = ()

    def __post_init__(self):
        V, F = check_mesh(self.V, self.F)
        _set(self, "V", V)
        _set(self, "F", F)
        n, m = len(V), len(F)
        if self.grid is not None and self.grid.n_vertices != n:
            raise ValueError(f"grid: has {self.grid.n_vertices} vertices, the surface {n}")
        c = self.colors
        for name, a, want in (("colors.vertex_rc", c.vertex_rc, n), ("colors.vertex_rgb", c.vertex_rgb, n),
                              ("colors.corner_rc", c.corner_rc, m)):
            if a is not None and len(a) != want:
                raise ValueError(f"{name}: expected {want} rows, got {len(a)}")
        if self.orient_to is not None:
            P = np.asarray(self.orient_to, dtype=np.float64)
            if P.shape != (n, 2):
                raise ValueError(f"orient_to: expected shape ({n}, 2), got {P.shape}")
            _set(self, "orient_to", P)
        if self.start_vertex is not None and not 0 <= int(self.start_vertex) < n:
            raise ValueError(f"start_vertex: expected a vertex in [0, {n}), got {self.start_vertex}")
        if (self.vertex_file is None) != (self.V_file is None):
            raise ValueError("vertex_file, V_file: give both (a mesh file's index map and coordinates) or neither")
        if self.vertex_file is not None:
            vf, Vf = np.asarray(self.vertex_file), np.asarray(self.V_file, dtype=np.float64)
            if vf.shape != (n,) or not np.issubdtype(vf.dtype, np.integer):
                raise ValueError(f"vertex_file: expected an integer array of shape ({n},), got {vf.dtype} {vf.shape}")
            if Vf.shape != (n, 3):
                raise ValueError(f"V_file: expected shape ({n}, 3), got {Vf.shape}")
            _set(self, "vertex_file", vf.astype(np.int64, copy=False))
            _set(self, "V_file", Vf)

    @property
    def n_vertices(self) -> int:
        return int(len(self.V))

    @property
    def n_triangles(self) -> int:
        return int(len(self.F))

    def grid_mesh(self):
        """The surface as a :class:`flatscan.core.mesh.GridMesh` (grid surfaces only).

        Raises
        ------
        ValueError
            Without a grid.
        """
        from flatscan.core.mesh import GridMesh

        if self.grid is None:
            raise ValueError(f"{self.name}: the surface has no pixel grid")
        sizes = (self.n_vertices,) + tuple(self.cleaning.dropped_component_sizes)
        return GridMesh(V=self.V, F=self.F, vertex_pixel=self.grid.vertex_pixel, pixel_vertex=self.grid.pixel_vertex,
                        component_sizes=sizes, cut_triangles=int(self.cleaning.depth_jump_triangles or 0))
