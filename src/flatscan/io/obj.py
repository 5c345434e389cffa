"""Textured mesh output: Wavefront OBJ + MTL with one UV per vertex."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flatscan.io.outputs import write_text

__all__ = ["write_textured_obj"]


def _obj_text(V: np.ndarray, F: np.ndarray, VT: np.ndarray, mtl: str, material: str) -> str:
    lines = [f"# flatscan textured mesh: {len(V)} vertices, {len(F)} triangles",
             f"mtllib {mtl}", "o scan"]
    v = "\n".join("v %.7g %.7g %.7g" % tuple(p) for p in V)
    vt = "\n".join("vt %.7f %.7f" % tuple(p) for p in VT)
    f1 = F + 1
    f = "\n".join("f %d/%d %d/%d %d/%d" % (a, a, b, b, c, c) for a, b, c in f1)
    return "\n".join(lines + [v, vt, f"usemtl {material}", "s off", f]) + "\n"


def write_textured_obj(path: str | Path, V: np.ndarray, F: np.ndarray, VT: np.ndarray, texture: str,
                       *, material: str = "flatscan") -> None:
    """Write ``path`` (.obj) and its ``.mtl`` beside it, atomically.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        Vertex positions, x/y/z metres (scanner frame).
    F : ndarray, shape (m, 3), int
        Triangles; written as given (the caller chooses the winding).
    VT : ndarray, shape (n, 2), float64
        Texture coordinates in [0, 1], ``v = 0`` at the bottom image row
        (OBJ convention); vertex ``i`` uses ``vt`` ``i``.
    texture : str
        File name of the texture image, relative to the OBJ's folder
        (written as ``map_Kd``).
    """
    path = Path(path)
    V, F, VT = np.asarray(V, float), np.asarray(F, np.int64), np.asarray(VT, float)
    if VT.shape != (len(V), 2):
        raise ValueError(f"VT: expected shape ({len(V)}, 2), got {VT.shape}")
    mtl = path.with_suffix(".mtl")
    write_text(mtl, f"newmtl {material}\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nd 1\nillum 1\nmap_Kd {texture}\n")
    write_text(path, _obj_text(V, F, VT, mtl.name, material))
