"""Wavefront OBJ reading: the one OBJ parser of the mesh and grid-OBJ front ends.

A small strict parser (see :mod:`flatscan.sources.mesh.meshfile` for why not
trimesh): ``v`` (optionally ``v x y z r g b`` vertex colours), ``vt`` and
``f`` with ``v``, ``v/vt``, ``v//vn``, ``v/vt/vn`` corners and negative
(relative) indices, ``mtllib``/``usemtl`` and the materials' ``map_Kd``;
normals, groups, smoothing groups, lines and points are ignored. Vertices are
kept exactly as stored, in file order. Polygons are split into triangles
keeping the file's winding: fans ``(p0, p_i, p_i+1)``, or by ear clipping where
a fan would make zero-area or overlapping triangles (:func:`polygon_triangles`).
"""

from __future__ import annotations

import shlex
from itertools import chain
from pathlib import Path

import numpy as np

from flatscan.formats.paths import local_name, named_file

__all__ = ["read_obj_tables", "fan_triangles", "polygon_triangles"]

_OBJ_IGNORED = {"vn", "vp", "o", "g", "s", "l", "p", "mg", "cstype", "deg", "bmat", "step", "curv", "curv2",
                "surf", "parm", "trim", "hole", "scrv", "sp", "end", "con", "lod", "bevel", "c_interp",
                "d_interp", "shadow_obj", "trace_obj", "ctech", "stech", "maplib", "usemap"}


def _floats(path: Path, ln: int, parts: list[str], k: int, what: str, expect: str) -> list[float]:
    """The first ``k`` of ``parts`` as floats; else a message naming the token and the line's form."""
    for x in parts[:k]:
        try:
            float(x)
        except ValueError:
            raise ValueError(f"{path}:{ln}: malformed {what} line: {x[:20]!r} is not a number "
                             f"(expected {expect})") from None
    return [float(x) for x in parts[:k]]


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


def read_obj_tables(path: Path, *, allow_outside_paths: bool = False):
    """The OBJ parser shared by the mesh reader and the grid-OBJ range reader.

    ``mtllib`` and ``map_Kd`` names that lead out of the OBJ's folder (``..``,
    absolute, links) are refused unless ``allow_outside_paths``
    (:func:`flatscan.formats.paths.named_file`).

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
    files : dict
        ``{"mtl": [Path, ...], "missing": [str, ...]}``: the material
        libraries read, and a sentence for each one named but not found.
    """
    return _read_obj(path, allow_outside_paths)


class _Lines:
    """What the ``v``, ``vt``, ``f``, ``mtllib`` and ``usemtl`` lines of an OBJ hold, as lists."""

    def __init__(self):
        self.verts, self.cols, self.tcs = [], [], []
        self.poly_v, self.poly_t, self.poly_mtl = [], [], []
        self.mtllibs, self.ignored, self.material = [], {}, None  # mtllibs: (line, name)

    def face(self, path: Path, ln: int, corners: list[str]) -> None:
        if len(corners) < 3:
            raise ValueError(f"{path}:{ln}: a face needs at least 3 corners, got {len(corners)}")
        vi, ti = [], []
        for c in corners:
            sub = c.split("/")
            vi.append(_obj_index(path, ln, sub[0], len(self.verts), "vertex"))
            if len(sub) > 1 and sub[1]:
                ti.append(_obj_index(path, ln, sub[1], len(self.tcs), "texture coordinate"))
        if ti and len(ti) != len(vi):
            raise ValueError(f"{path}:{ln}: some corners of the face have texture coordinates and some not")
        self.poly_v.append(vi)
        self.poly_t.append(ti or None)
        self.poly_mtl.append(self.material)

    def line(self, path: Path, ln: int, line: str) -> None:
        parts = line.split()
        key = parts[0]
        if key == "v":
            if len(parts) < 4:
                raise ValueError(f"{path}:{ln}: malformed v line (expected x y z)")
            self.verts.append(_floats(path, ln, parts[1:], 3, "v", "v x y z [r g b]"))
            self.cols.append(_floats(path, ln, parts[4:], 3, "v", "v x y z [r g b]") if len(parts) >= 7 else None)
        elif key == "vt":
            if len(parts) < 2:
                raise ValueError(f"{path}:{ln}: malformed vt line (expected u [v])")
            uv = _floats(path, ln, parts[1:], min(2, len(parts) - 1), "vt", "vt u [v [w]]")
            self.tcs.append(uv if len(uv) == 2 else [uv[0], 0.0])
        elif key == "f":
            self.face(path, ln, parts[1:])
        elif key == "mtllib":
            rest = line[len("mtllib"):].strip()
            whole = (path.parent / rest).is_file()  # one name with spaces (Blender writes them unquoted)
            self.mtllibs.extend((ln, name) for name in ([rest] if whole else _split_names(rest)))
        elif key == "usemtl":
            self.material = line[len("usemtl"):].strip() or None
        else:  # normals, groups, curves ... (unknown keywords are noted)
            self.ignored[key] = self.ignored.get(key, 0) + 1


def _colors(cols: list, notes: list[str]) -> np.ndarray | None:
    have_c = [c is not None for c in cols]
    if all(have_c):
        colors = np.asarray(cols, dtype=np.float64)
        if colors.max(initial=0.0) > 1.0:
            colors = colors / 255.0
        return np.clip(colors, 0.0, 1.0)
    if any(have_c):
        notes.append("vertex colours ignored: only some v lines have them")
    return None


def _texture_names(path: Path, obj: _Lines, notes: list[str], allow_outside: bool, files: dict) -> list[str]:
    """Texture files of the materials the faces use."""
    used = sorted({m for m in obj.poly_mtl if m is not None})
    maps = _read_mtl_maps(path, obj.mtllibs, notes, allow_outside, files)
    if None in obj.poly_mtl and len(maps) == 1:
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
    return names


def _read_obj(path: Path, allow_outside: bool = False):
    obj = _Lines()
    with open(path, encoding="utf-8-sig", errors="replace") as fh:  # -sig: a byte-order mark is not a keyword
        held, start = "", 0
        for ln, raw in enumerate(fh, 1):
            line = raw.split("#", 1)[0].strip()
            if line.endswith("\\"):  # a statement continued on the next line
                held, start = held + line[:-1] + " ", start or ln
                continue
            line, held, at = (held + line).strip(), "", start or ln
            start = 0
            if line:
                obj.line(path, at, line)
    if not obj.verts:
        raise ValueError(f"{path}: no vertices (v lines)")
    if not obj.poly_v:
        raise ValueError(f"{path}: no faces (f lines)")
    notes = [f"{obj.ignored[k]} '{k}' elements ignored (not triangles)" for k in ("l", "p") if k in obj.ignored]
    unknown = sorted(k for k in obj.ignored if k not in _OBJ_IGNORED)
    if unknown:
        notes.append(f"unknown OBJ keywords ignored: {', '.join(unknown)}")
    V = np.asarray(obj.verts, dtype=np.float64)
    colors = _colors(obj.cols, notes)
    F, polygon, corners = polygon_triangles(V, obj.poly_v, notes)
    UV = F_uv = None
    with_t = [t is not None for t in obj.poly_t]
    if all(with_t) and obj.tcs:
        UV = np.asarray(obj.tcs, dtype=np.float64)
        F_uv = _corner_table(obj.poly_t)[corners]
    elif any(with_t):
        notes.append(f"texture coordinates ignored: {with_t.count(False)} of {len(with_t)} faces have none")
    files: dict = {"mtl": [], "missing": []}
    names = _texture_names(path, obj, notes, allow_outside, files)
    if UV is None and names:
        notes.append(f"texture {', '.join(names)} ignored: the faces have no texture coordinates")
        names = []
    return V, F, polygon, UV, F_uv, colors, names, notes, files


def _split_names(rest: str) -> list[str]:
    try:
        return shlex.split(rest)
    except ValueError:
        return rest.split()


def _read_mtl_maps(path: Path, mtllibs: list[tuple[int, str]], notes: list[str], allow_outside: bool,
                   files: dict) -> dict[str, str]:
    """``{material: map_Kd file name}`` from the OBJ's material libraries (kept inside its folder)."""
    from flatscan.formats.headers import require_regular_file

    maps: dict[str, str] = {}
    for ln, lib in mtllibs:
        lib = local_name(path.parent, lib, notes)
        p = named_file(path.parent, lib, what="mtllib", where=f"{path}:{ln}", allow_outside=allow_outside)
        if not p.exists():  # a FIFO or folder is refused below, not waited on or called missing
            notes.append(f"material library {lib} not found")
            files["missing"].append(f"{p} (mtllib, {path.name}:{ln}) not found")
            continue
        require_regular_file(p)
        files["mtl"].append(p)
        current = None
        with open(p, encoding="utf-8-sig", errors="replace") as fh:
            for mln, raw in enumerate(fh, 1):
                line = raw.split("#", 1)[0].strip()
                if not line:
                    continue
                key, rest = (line.split(None, 1) + [""])[:2]
                key, rest = key.lower(), rest.strip()  # `map_kd`, `Map_Kd`: exporters differ
                if key == "newmtl":
                    current = rest
                elif key == "map_kd" and current is not None and rest:
                    name = local_name(path.parent, _map_file(path.parent, rest), notes)
                    named_file(path.parent, name, what="map_Kd", where=f"{p}:{mln}", allow_outside=allow_outside)
                    maps[current] = name
    return maps


def _map_file(folder: Path, rest: str) -> str:
    """The file name of a ``map_Kd`` statement (options such as ``-s 1 1 1`` skipped)."""
    if (folder / rest).is_file() or (folder / rest.replace("\\", "/")).is_file():
        return rest
    tokens = rest.split()
    return tokens[-1] if tokens else rest


def _corner_table(polys) -> np.ndarray:
    """The polygons' indices concatenated (corner ``j`` of polygon ``p`` at ``start[p] + j``)."""
    return np.fromiter(chain.from_iterable(polys), dtype=np.int64, count=sum(map(len, polys)))


def polygon_triangles(V: np.ndarray, polys, notes: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(F, polygon, corners)``: the faces as triangles (:func:`flatscan.core.mesh.polygons.triangulate_polygons`).

    ``corners`` (m, 3) indexes the polygons' corners concatenated, so that a
    per-corner table (texture coordinates) follows the same triangles.
    """
    from flatscan.core.mesh.polygons import triangulate_polygons

    if all(len(p) == 3 for p in polys):
        F = np.asarray(polys, dtype=np.int64).reshape(-1, 3)
        return F, np.arange(len(F), dtype=np.int64), np.arange(3 * len(F), dtype=np.int64).reshape(-1, 3)
    corners, polygon, redone = triangulate_polygons(V, polys)
    if redone:
        notes.append(f"{redone} polygons with collinear corners or concave triangulated by ear clipping "
                     "(a fan would make zero-area or overlapping triangles)")
    return _corner_table(polys)[corners], polygon, corners


def fan_triangles(polys) -> tuple[np.ndarray, np.ndarray]:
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
