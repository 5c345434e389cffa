"""What the mesh clean-up (:func:`flatscan.core.mesh.checks.clean_mesh`) found, did and kept."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["CleanMesh", "MeshReport"]


@dataclass(frozen=True)
class MeshReport:
    """What :func:`clean_mesh` found and did.

    Attributes
    ----------
    n_vertices, n_triangles : int
        Size of the input.
    unreferenced_vertices : int
        Input vertices used by no valid (non-degenerate) triangle.
    degenerate_triangles : int
        Triangles dropped for a repeated vertex or zero area.
    duplicate_triangles : int
        Repeats of an earlier triangle (same vertex set) dropped.
    welded_vertices : int
        Boundary vertices of separate pieces merged into a coincident one
        (:func:`flatscan.core.mesh.weld.weld_boundary`).
    reoriented_triangles : int
        Triangles of the kept component flipped to one consistent winding
        (:func:`flatscan.core.mesh.winding.orient_consistently`); the
        ``inconsistent_edges`` are counted before.
    cut_triangles : int
        Triangles removed by ``cut_plane``.
    nonmanifold_edges : int
        Edges shared by more than two triangles (before any removal).
    nonmanifold_triangles : int
        Triangles removed because they lie on such an edge.
    component_sizes : tuple of int
        Vertex counts of the edge-connected components, largest first.
    nonmanifold_vertices_resolved : int
        Vertices whose triangles formed more than one fan (pieces hinged at
        one vertex, bow ties), resolved by dropping the hinged pieces and
        the smaller fans (:func:`flatscan.core.mesh.manifold.resolve_pinches`).
    hinged_pieces, hinged_triangles : int
        Edge-connected pieces sharing only vertices with the kept one that
        were dropped, and their triangles.
    fan_triangles : int
        Triangles of the smaller fans at a pinch vertex of the kept piece
        that were dropped.
    kept_vertices, kept_triangles : int
        Size of the kept component.
    boundary_edges, boundary_loops : int
        Edges of the kept component used by one triangle, and the connected
        chains they form (1 for a disk; one more per hole; chains that touch
        at a non-manifold vertex count once).
    euler_characteristic : int
        ``V - E + F`` of the kept component (1 for a disk).
    genus : int
        ``(2 - chi - loops) / 2`` (0 for a disk with holes).
    nonmanifold_vertices : int
        Kept vertices whose triangles form more than one fan (bow ties):
        none after the clean-up (a check).
    inconsistent_edges : int
        Interior edges whose two triangles traverse them in the same
        direction (the winding is not consistent there).
    messages : tuple of str
        One line per finding, in the order above.
    """

    n_vertices: int
    n_triangles: int
    unreferenced_vertices: int
    degenerate_triangles: int
    duplicate_triangles: int
    welded_vertices: int
    reoriented_triangles: int
    cut_triangles: int
    nonmanifold_edges: int
    nonmanifold_triangles: int
    component_sizes: tuple[int, ...]
    nonmanifold_vertices_resolved: int
    hinged_pieces: int
    hinged_triangles: int
    fan_triangles: int
    kept_vertices: int
    kept_triangles: int
    boundary_edges: int
    boundary_loops: int
    euler_characteristic: int
    genus: int
    nonmanifold_vertices: int
    inconsistent_edges: int
    messages: tuple[str, ...]

    def to_dict(self) -> dict:
        """Plain JSON-ready form."""
        from dataclasses import asdict

        d = asdict(self)
        d["component_sizes"] = list(self.component_sizes[:50])
        d["messages"] = list(self.messages)
        return d


@dataclass(frozen=True, eq=False)
class CleanMesh:
    """The kept disk-like component of a mesh, with index maps to the input.

    Attributes
    ----------
    V : ndarray, shape (n', 3), float64
        Kept vertices (input order preserved).
    F : ndarray, shape (m', 3), int64
        Kept triangles, indices into ``V``, winding as in the input (the
        triangles of ``flipped`` reversed to agree with the others).
    vertex_old : ndarray, shape (n',), int64
        Input vertex index of each kept vertex (``V == V_in[vertex_old]``).
    vertex_new : ndarray, shape (n,), int64
        Kept index of each input vertex, ``-1`` if dropped.
    face_old : ndarray, shape (m',), int64
        Input triangle index of each kept triangle.
    report : MeshReport
    flipped : ndarray, shape (m',), bool
        Kept triangles whose second and third corners were swapped for a
        consistent winding (a per-corner table, e.g. texture coordinates,
        swaps the same).
    """

    V: np.ndarray
    F: np.ndarray
    vertex_old: np.ndarray
    vertex_new: np.ndarray
    face_old: np.ndarray
    report: MeshReport
    flipped: np.ndarray | None = None
