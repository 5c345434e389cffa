"""OFF and STL triangle meshes through trimesh (a core dependency), as the mesh-file tables of
:func:`flatscan.sources.mesh.meshfile.read_mesh`.

* **OFF** (libigl's and Princeton's shape collections): read with
  ``process=False``, so the vertices are the file's, in file order, none
  merged or dropped; polygons are split into triangles by trimesh (the
  triangle -> polygon map is then not known: ``polygon`` is the triangle's
  own index). Colours are not read.
* **STL**: every triangle stores its own three corners, so the corners are
  welded into shared vertices (trimesh's ``merge_vertices``, ``process=True``)
  — without that the mesh would fall apart into single triangles — and the
  notes say so.

Winding as in the file (counter-clockwise seen from outside, as OBJ and PLY).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["OFF_STL_SUFFIXES", "read_off_stl_tables"]

OFF_STL_SUFFIXES = (".off", ".stl")


def read_off_stl_tables(path: Path):
    """``(V, F, polygon, UV, F_uv, colors, texture_names, notes)`` of an OFF or STL file (as ``read_obj_tables``).

    Returns
    -------
    V : ndarray, shape (n, 3), float64
        The file's units and frame.
    F : ndarray, shape (m, 3), int64
    polygon : ndarray, shape (m,), int64
        ``arange(m)``.
    UV, F_uv, colors : None
    texture_names : list
        Empty.
    notes : list of str

    Raises
    ------
    ValueError
        Naming the file: trimesh cannot parse it, or it holds no triangle.
    """
    import trimesh

    path = Path(path)
    kind = path.suffix.lower().lstrip(".")
    if kind not in ("off", "stl"):
        raise ValueError(f"{path}: not an OFF or STL file")
    try:
        mesh = trimesh.load(str(path), file_type=kind, process=kind == "stl", force="mesh")
    except Exception as exc:  # trimesh raises many kinds (ValueError, IndexError, struct.error ...) on bad files
        raise ValueError(f"{path}: not a readable {kind.upper()} file ({type(exc).__name__}: {exc})") from exc
    V = np.ascontiguousarray(np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=np.float64))
    F = np.ascontiguousarray(np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64))
    if F.ndim != 2 or F.shape[1] != 3 or len(F) == 0:
        raise ValueError(f"{path}: no triangles in the {kind.upper()} file")
    if not np.isfinite(V).all():
        raise ValueError(f"{path}: {int((~np.isfinite(V)).any(axis=1).sum())} vertices are not finite numbers")
    notes = []
    if kind == "stl":
        notes.append(f"STL: the {3 * len(F)} triangle corners welded into {len(V)} shared vertices "
                     "(trimesh merge_vertices)")
    return V, F, np.arange(len(F), dtype=np.int64), None, None, None, [], notes
