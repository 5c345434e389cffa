"""Checks and cleaning of a general triangle mesh before it is flattened.

The paper flattens range images (Sections II-VI) but also meshes that are not
(Section VI, Fig. 12). Geodesic flattening needs a connected surface with a
boundary -- a disk, possibly with holes: a closed surface (sphere, bunny)
has no isometric flattening and must be cut open first. A mesh from a file
may also carry defects that break the fast marching or the flat texture:

* **unreferenced vertices** (used by no valid triangle): dropped;
* **degenerate triangles** (a repeated vertex, or zero area): dropped;
* **duplicate triangles** (the same three vertices again): dropped;
* **unwelded seams** (pieces meeting along coincident boundary vertices):
  welded (:func:`flatscan.core.mesh.weld.weld_boundary`);
* **non-manifold edges** (shared by more than two triangles): an error, or
  with ``nonmanifold="remove"`` every triangle on such an edge is dropped;
* **several components** (joined across edges: pieces that share only a
  vertex are separate): the largest one *with a boundary* is kept (by
  triangle count; ties go to the one holding the lowest triangle index);
* **non-manifold vertices** (several triangle fans at one vertex, a bow
  tie): the smaller fans are dropped, as on the range path
  (:func:`flatscan.core.mesh.manifold.resolve_pinches`, ``pinch="drop"``);
* **inconsistent winding** (some triangles reversed): flipped to the winding
  of the majority when the kept component is orientable
  (:func:`flatscan.core.mesh.winding.orient_consistently`);
* **closed surface** (no boundary edge): an error, unless ``cut_plane``
  removes the triangles on one side of a plane to open it.

Everything done is reported (``MeshReport.messages``), with index maps from
the kept mesh back to the input, as in gpytoolbox's
``remove_unreferenced(..., return_maps=True)``.

Frames: ``V`` in the caller's units (x/y/z metres in the pipeline); the
winding of ``F`` is kept as given.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from flatscan.core.geometry import check_mesh, face_areas
from flatscan.core.mesh.manifold import _component_sizes, _edge_components, resolve_pinches
from flatscan.core.mesh.topology import boundary_pieces, edges
from flatscan.core.mesh.report import CleanMesh, MeshReport
from flatscan.core.mesh.weld import weld_boundary
from flatscan.core.mesh.winding import orient_consistently

__all__ = ["CleanMesh", "MeshReport", "clean_mesh"]

# Triangles with area below this fraction of the squared bounding-box diagonal are degenerate.
_AREA_RTOL = 1e-14


def _check_input(V, F) -> tuple[np.ndarray, np.ndarray]:
    # repeated vertices are allowed here: cleaning reports and drops those triangles
    return check_mesh(V, F, repeated="allow")


def _check_plane(cut_plane) -> tuple[np.ndarray, float] | None:
    if cut_plane is None:
        return None
    try:
        normal, offset = cut_plane
        n = np.asarray(normal, dtype=np.float64).reshape(-1)
        d = float(offset)
    except (TypeError, ValueError):
        raise ValueError(f"cut_plane: expected (normal (3,), offset), got {cut_plane!r}") from None
    if n.shape != (3,) or not np.isfinite(n).all() or not np.isfinite(d) or not np.linalg.norm(n) > 0:
        raise ValueError(f"cut_plane: expected a finite non-zero normal (3,) and a finite offset, got {cut_plane!r}")
    return n / np.linalg.norm(n), d / np.linalg.norm(n)


def clean_mesh(V, F, *, nonmanifold: str = "error", cut_plane=None, closed: str = "error") -> CleanMesh:
    """Check a triangle mesh and keep its largest disk-like component.

    Parameters
    ----------
    V : array_like, shape (n, 3), float
        Vertex positions (any consistent length unit).
    F : array_like, shape (m, 3), int
        Triangles (indices into ``V``); the winding is kept.
    nonmanifold : {"error", "remove"}, keyword-only
        What to do with edges shared by more than two triangles: raise, or
        drop every triangle on them (the rest may then fall apart into
        several components, of which the largest is kept).
    cut_plane : (normal, offset), optional, keyword-only
        Open a closed surface (or trim any mesh): triangles whose centroid
        ``c`` has ``normal . c < offset`` are removed before the components
        are found. ``normal`` (3,) need not be unit length; the plane is
        ``normal . x = offset`` in the units of ``V``.

    Returns
    -------
    CleanMesh

    Raises
    ------
    ValueError
        On bad arrays; when no non-degenerate triangle is left; on
        non-manifold edges with ``nonmanifold="error"``; when every
        component is a closed surface (no boundary edge); or when the cut
        plane removes every triangle.
    """
    if nonmanifold not in ("error", "remove"):
        raise ValueError(f"nonmanifold: expected 'error' or 'remove', got {nonmanifold!r}")
    if closed not in ("error", "keep"):
        raise ValueError(f"closed: expected 'error' or 'keep', got {closed!r}")
    plane = _check_plane(cut_plane)
    V, F = _check_input(V, F)
    n, m0 = len(V), len(F)
    msgs: list[str] = []
    face = np.arange(m0, dtype=np.int64)
    F, face, n_bad = _drop_degenerate(V, F, face, msgs)
    weld = weld_boundary(V, F)  # an unwelded seam between pieces joined again (core.mesh.weld)
    F, face = weld.F, face[weld.keep]
    msgs.extend([weld.message] if weld.message else [])
    F, face, n_dup = _drop_duplicates(F, face, msgs)
    # Unreferenced: used by no valid triangle (vertices of dropped degenerate ones included; welded ones not).
    n_unref = int(n - np.count_nonzero(np.bincount(F.ravel(), minlength=n))) - weld.welded
    F, face, n_cut = _cut(V, F, face, plane, msgs)
    F, face, n_nm_edges, n_nm_tri = _nonmanifold_edges(F, face, n, nonmanifold, msgs)
    F, face, vertex_old, sizes, pinch = _keep_component(F, face, n, msgs, need_boundary=closed == "error")
    vertex_new = np.full(n, -1, np.int64)
    vertex_new[vertex_old] = np.arange(len(vertex_old))
    Fk = vertex_new[F]
    Vk = V[vertex_old]
    if n_unref:
        msgs.insert(0, f"{n_unref} unreferenced vertices dropped")
    topo = _topology(Fk, len(Vk), msgs)  # the file's inconsistent edges are counted before they are repaired
    Fk, flipped, _ = orient_consistently(Fk, len(Vk))
    if flipped.any():
        msgs.append(f"{int(flipped.sum())} reversed triangles flipped to one consistent winding")
    report = MeshReport(
        n_vertices=n, n_triangles=m0, unreferenced_vertices=n_unref, degenerate_triangles=n_bad,
        duplicate_triangles=n_dup, welded_vertices=weld.welded, reoriented_triangles=int(flipped.sum()),
        cut_triangles=n_cut, nonmanifold_edges=n_nm_edges,
        nonmanifold_triangles=n_nm_tri, component_sizes=sizes, kept_vertices=len(Vk), kept_triangles=len(Fk),
        messages=tuple(msgs), **pinch, **topo)
    return CleanMesh(V=Vk, F=Fk, vertex_old=vertex_old.astype(np.int64), vertex_new=vertex_new,
                     face_old=face.astype(np.int64), report=report, flipped=flipped)


def _drop_degenerate(V, F, face, msgs):
    """Triangles with a repeated vertex, or zero area relative to the mesh size."""
    used = np.zeros(len(V), bool)
    used[F.ravel()] = True
    rep = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])
    area = face_areas(V, F)
    diag2 = float(np.sum(np.ptp(V[used], axis=0) ** 2))
    flat = ~rep & (area <= _AREA_RTOL * diag2)
    bad = rep | flat
    if bad.any():
        msgs.append(f"{int(bad.sum())} degenerate triangles dropped ({int(rep.sum())} repeat a vertex, "
                    f"{int(flat.sum())} have zero area)")
    F, face = F[~bad], face[~bad]
    if len(F) == 0:
        raise ValueError("F: no non-degenerate triangle (every triangle repeats a vertex or has zero area)")
    return F, face, int(bad.sum())


def _drop_duplicates(F, face, msgs):
    """Duplicate triangles (same vertex set, either winding): keep the first."""
    srt = np.sort(F, axis=1)
    _, first = np.unique(srt, axis=0, return_index=True)
    n_dup = len(F) - len(first)
    if n_dup:
        keep = np.zeros(len(F), bool)
        keep[first] = True
        F, face = F[keep], face[keep]
        msgs.append(f"{n_dup} duplicate triangles dropped")
    return F, face, int(n_dup)


def _cut(V, F, face, plane, msgs):
    """Triangles whose centroid lies on the removed side of the cut plane."""
    if plane is None:
        return F, face, 0
    normal, offset = plane
    side = V[F].mean(axis=1) @ normal >= offset
    n_cut = int((~side).sum())
    F, face = F[side], face[side]
    msgs.append(f"{n_cut} triangles removed by the cut plane")
    if len(F) == 0:
        raise ValueError("cut_plane: every triangle lies on the removed side (normal . centroid < offset)")
    return F, face, n_cut


def _nonmanifold_edges(F, face, n, nonmanifold, msgs):
    """Edges shared by more than two triangles: an error, or their triangles removed."""
    table = edges(F, n)
    nm = table.count > 2
    n_nm_edges = int(nm.sum())
    if not n_nm_edges:
        return F, face, 0, 0
    lo, hi = table.E[nm][0]
    if nonmanifold == "error":
        raise ValueError(
            f"F: {n_nm_edges} non-manifold edges (shared by more than 2 triangles), first between vertices "
            f"{lo} and {hi}; pass nonmanifold='remove' to drop the triangles on them")
    on = nm[table.EMAP].reshape(-1, 3).any(axis=1)
    n_nm_tri = int(on.sum())
    F, face = F[~on], face[~on]
    msgs.append(f"{n_nm_tri} triangles on {n_nm_edges} non-manifold edges removed")
    if len(F) == 0:
        raise ValueError("F: no triangle is left after removing those on non-manifold edges")
    return F, face, n_nm_edges, n_nm_tri


def _keep_component(F, face, n, msgs, need_boundary=True):
    """The largest edge-connected component (with a boundary), no pinch vertex left; its input vertex ids."""
    mm = resolve_pinches(F, n, np.arange(len(F)), pinch="drop", consistent=False, need_boundary=need_boundary)
    live = np.zeros(n, bool)
    live[F.ravel()] = True
    if mm is None:
        n_comp = len(_component_sizes_of(F, n))
        chi = int(live.sum()) - len(edges(F, n).E) + len(F)
        what = "the mesh is a closed surface" if n_comp == 1 else f"all {n_comp} components are closed surfaces"
        raise ValueError(
            f"F: {what} (no boundary edge; Euler characteristic {chi}); it cannot be flattened without a cut: "
            "pass cut_plane=(normal, offset) to cut it open")
    sizes, kept = mm.component_sizes, mm.kept_component
    if len(sizes) > 1:
        dropped = [s for i, s in enumerate(sizes) if i != kept]
        shown = ", ".join(str(s) for s in dropped[:10]) + (", ..." if len(dropped) > 10 else "")
        head = "" if kept == 0 else f" (the largest, {sizes[0]} vertices, is closed)"
        msgs.append(f"{len(sizes)} components: kept the largest with a boundary{head}, "
                    f"{sizes[kept]} of {int(live.sum())} vertices; dropped component sizes [{shown}]")
    if mm.nonmanifold_vertices:
        msgs.append(f"{mm.nonmanifold_vertices} non-manifold vertices (triangle fans touching at one vertex) "
                    f"resolved: {mm.hinged_pieces} hinged pieces ({mm.hinged_triangles} triangles) and "
                    f"{mm.dropped_fan_triangles} triangles of smaller fans dropped")
    pinch = dict(nonmanifold_vertices_resolved=mm.nonmanifold_vertices, hinged_pieces=mm.hinged_pieces,
                 hinged_triangles=mm.hinged_triangles, fan_triangles=mm.dropped_fan_triangles)
    return F[mm.face_old], face[mm.face_old], mm.vertex_old, sizes, pinch


def _component_sizes_of(F, n) -> tuple[int, ...]:
    """Vertex counts of the edge-connected components (any winding)."""
    _, label = _edge_components(F, n, consistent=False)
    return _component_sizes(F, n, label)[0]


def _topology(Fk, nk, msgs) -> dict:
    """Boundary loops, Euler characteristic, genus, winding consistency, bow ties of the kept mesh."""
    table = edges(Fk, nk)
    n_b = int((table.count == 1).sum())
    loops = boundary_pieces(Fk, nk, table=table)
    chi = nk - len(table.E) + len(Fk)
    genus = (2 - chi - loops) // 2
    if loops > 1:
        msgs.append(f"{loops} boundary loops (a disk with {loops - 1} holes)")
    if genus > 0:
        msgs.append(f"genus {genus}: the kept surface has handles (Euler characteristic {chi}, {loops} boundary loops)")
    # Winding consistency: an interior edge's two half-edges should run in opposite directions.
    tail = Fk.reshape(-1)
    inconsistent = int((tail[table.pairs[:, 0]] == tail[table.pairs[:, 1]]).sum())
    if inconsistent:
        msgs.append(f"{inconsistent} edges with inconsistent triangle orientation")
    nm_vertices = _nonmanifold_vertices(Fk, nk, table.pairs)
    if nm_vertices:
        msgs.append(f"{nm_vertices} non-manifold vertices (triangle fans touching at one vertex)")
    return dict(boundary_edges=n_b, boundary_loops=loops, euler_characteristic=int(chi), genus=int(genus),
                nonmanifold_vertices=nm_vertices, inconsistent_edges=inconsistent)


def _nonmanifold_vertices(F: np.ndarray, n: int, pairs: np.ndarray) -> int:
    """Vertices whose incident triangles form more than one edge-connected fan.

    Every triangle corner is a node; two corners at the same vertex are
    joined when their triangles share an edge through that vertex (the
    ``pairs`` of half-edges of :class:`~flatscan.core.mesh.topology.EdgeTable`:
    no edge of the kept mesh has more than two triangles). A manifold vertex
    has all its corners in one group.
    """
    m = len(F)
    a = F.reshape(-1)
    b = F[:, [1, 2, 0]].reshape(-1)
    h1, h2 = pairs[:, 0], pairs[:, 1]  # two half-edges on one edge
    t1, t2 = h1 // 3, h2 // 3

    def corner(t, v):
        return 3 * t + np.argmax(F[t] == v[:, None], axis=1)

    r = np.concatenate([corner(t1, a[h1]), corner(t1, b[h1])])
    c = np.concatenate([corner(t2, a[h1]), corner(t2, b[h1])])
    G = coo_matrix((np.ones(len(r), np.int8), (r, c)), shape=(3 * m, 3 * m))
    _, fan = connected_components(G, directed=False)
    pairs = np.unique(np.stack([a, fan], axis=1), axis=0)
    return int((np.bincount(pairs[:, 0], minlength=n) > 1).sum())
