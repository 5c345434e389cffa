"""Mesh files built in code for the hostile-mesh tests (issue 25): planes, seams, n-gons, as exporters write them."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flatscan.formats.images import write_png


def plane_grid(rows: int = 12, cols: int = 14, pitch: float = 0.01):
    """A flat grid: V (rows*cols, 3) in metres, quads (list of 4 corners, counter-clockwise from +z), UV per vertex."""
    r, c = np.mgrid[0:rows, 0:cols]
    V = np.stack([c.ravel() * pitch, r.ravel() * pitch, np.zeros(rows * cols)], axis=1)
    idx = np.arange(rows * cols).reshape(rows, cols)
    quads = [[int(idx[i, j]), int(idx[i, j + 1]), int(idx[i + 1, j + 1]), int(idx[i + 1, j])]
             for i in range(rows - 1) for j in range(cols - 1)]
    UV = np.stack([c.ravel() / (cols - 1), r.ravel() / (rows - 1)], axis=1)
    return V, quads, UV


def triangles(quads) -> list[list[int]]:
    """Each quad split along its (0, 2) diagonal, winding kept."""
    return [t for a, b, c, d in quads for t in ([a, b, c], [a, c, d])]


def obj_text(V, faces, UV=None, *, head=(), newline: str = "\n") -> str:
    """OBJ text: ``head`` lines, ``v``, ``vt`` (one per vertex) and ``f`` lines (1-based, ``v/vt`` with UV)."""
    lines = list(head)
    lines += ["v %.9g %.9g %.9g" % tuple(p) for p in V]
    if UV is not None:
        lines += ["vt %.9g %.9g" % tuple(t) for t in UV]
        lines += ["f " + " ".join(f"{i + 1}/{i + 1}" for i in f) for f in faces]
    else:
        lines += ["f " + " ".join(str(i + 1) for i in f) for f in faces]
    return newline.join(lines) + newline


def write_texture(path: Path, H: int = 32, W: int = 32, rgb=(200, 40, 40)) -> Path:
    """A plain texture image (``rgb`` everywhere)."""
    img = np.zeros((H, W, 3), np.uint8)
    img[:] = rgb
    write_png(path, img)
    return path


def textured_plane(folder: Path, *, mtllib: str = "plane.mtl", map_kd: str = "skin.png", name: str = "plane.obj") -> Path:
    """A textured 12 x 14 plane: ``plane.obj`` naming ``mtllib`` whose material maps ``map_kd``."""
    folder.mkdir(parents=True, exist_ok=True)
    V, quads, UV = plane_grid()
    (folder / name).write_text(obj_text(V, triangles(quads), UV, head=[f"mtllib {mtllib}", "usemtl skin"]))
    if mtllib == "plane.mtl":
        (folder / "plane.mtl").write_text(f"newmtl skin\nKd 1 1 1\nmap_Kd {map_kd}\n")
    if map_kd == "skin.png":
        write_texture(folder / "skin.png")
    return folder / name


def seamed_plane(rows: int = 20, cols: int = 20, seam: int = 10):
    """The plane of :func:`plane_grid` with its vertices duplicated down column ``seam`` (an unwelded seam).

    The right part's triangles use the copies (indices ``rows*cols ...``): two pieces that share positions
    along the seam but no vertex. Returns ``V (rows*cols + rows, 3)``, triangles (list of 3 corners).
    """
    V, quads, _ = plane_grid(rows, cols)
    idx = np.arange(rows * cols).reshape(rows, cols)
    copy = {int(idx[i, seam]): rows * cols + i for i in range(rows)}
    F = []
    for t in triangles(quads):
        right = min(int(v) % cols for v in t) >= seam
        F.append([copy.get(v, v) if right else v for v in t])
    return np.vstack([V, V[idx[:, seam]]]), F


def plane_with_octagon(rows: int = 9, cols: int = 9, at: tuple[int, int] = (3, 3)):
    """Quads of a flat grid where a 2 x 2 block of quads is one polygon of 8 corners, three per side.

    Returns ``V``, the polygons (lists of vertex indices, counter-clockwise from +z) and the block's
    centre vertex (used by no polygon). The octagon's corner 0 is a corner of the block, so a fan from it
    has zero-area triangles along two sides.
    """
    V, quads, UV = plane_grid(rows, cols)
    idx = np.arange(rows * cols).reshape(rows, cols)
    i, j = at
    block = {(i + a, j + b) for a in (0, 1) for b in (0, 1)}
    keep = [q for (r, c), q in zip([(r, c) for r in range(rows - 1) for c in range(cols - 1)], quads)
            if (r, c) not in block]
    ring = [(i, j), (i, j + 1), (i, j + 2), (i + 1, j + 2), (i + 2, j + 2), (i + 2, j + 1), (i + 2, j), (i + 1, j)]
    return V, keep + [[int(idx[r, c]) for r, c in ring]], int(idx[i + 1, j + 1]), UV
