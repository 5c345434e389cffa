"""A fast path for ASCII Cyberware range-grid PLY files (``bun000.ply`` and the like).

plyfile parses an ASCII list property one element at a time through
``numpy.loadtxt``: 204,800 ``range_grid`` entries of a 512 x 400 grid took
2.6 s of a 40k-point scan. The layout these files have -- ``x y z`` float
vertices, one per line, then one line per grid cell holding ``0`` (no
sample) or ``1 <vertex>`` -- is read here with a few numpy passes over the
whole body. Anything else (binary, other vertex properties, a cell with more
than one index, comments in the body) returns None and the caller reads the
file with plyfile, which handles every PLY.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["read_ascii_range_grid"]


def _header(data: bytes):
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        return None
    body = data.find(b"\n", end) + 1
    lines = data[:end].decode("ascii", "replace").splitlines()
    if "format ascii 1.0" not in [ln.strip() for ln in lines]:
        return None
    elements, info = [], []
    for ln in lines:
        parts = ln.split()
        if not parts:
            continue
        if parts[0] == "element" and len(parts) == 3:
            elements.append((parts[1], int(parts[2]), []))
        elif parts[0] == "property" and elements:
            elements[-1][2].append(tuple(parts[1:]))
        elif parts[0] == "obj_info":
            info.append(ln.split(None, 1)[1] if len(parts) > 1 else "")
    return elements, info, body


def read_ascii_range_grid(path: Path):
    """``(xyz (n, 3) float64, index (num_cells,) int64 with -1 for no sample, obj_info lines)``, or None.

    ``index`` is in file order (row-major, the file's row 0 first), as the
    ``range_grid`` element lists it. None when the file is not an ASCII PLY
    of exactly ``element vertex`` (float x, y, z) then ``element range_grid``
    (one list property) with one element per line.
    """
    data = Path(path).read_bytes()
    head = _header(data)
    if head is None:
        return None
    elements, info, body = head
    if [e[0] for e in elements] != ["vertex", "range_grid"]:
        return None
    (_, nv, vprops), (_, ng, gprops) = elements
    if [p[-1] for p in vprops] != ["x", "y", "z"] or len(gprops) != 1 or gprops[0][0] != "list":
        return None
    kinds = {p[0] for p in vprops}
    if not kinds <= {"float", "float32", "double", "float64"} or len(kinds) != 1:
        return None
    # the declared precision, as plyfile gives it (float32 values, then float64)
    vtype = np.float32 if kinds <= {"float", "float32"} else np.float64
    lines = data[body:].replace(b"\r", b"").split(b"\n")
    if len(lines) < nv + ng or any(ln.strip() for ln in lines[nv + ng:]):
        return None
    try:
        xyz = np.array(b" ".join(lines[:nv]).split(), dtype=vtype).astype(np.float64)
        cells = lines[nv:nv + ng]
        tok = np.array(b" ".join(cells).split(), dtype=np.int64)
    except ValueError:
        return None
    if xyz.size != 3 * nv:
        return None
    # every cell is "0" or "1 <vertex>": its count is the first token of its line
    lens = np.array([c.split(None, 1)[0] if c.strip() else b"x" for c in cells], dtype="S8")
    if not np.isin(lens, [b"0", b"1"]).all():
        return None
    lens = (lens == b"1").astype(np.int64)
    start = np.arange(ng) + np.r_[0, np.cumsum(lens)[:-1]]
    if tok.size != ng + lens.sum() or not np.array_equal(tok[start], lens):
        return None
    index = np.full(ng, -1, np.int64)
    index[lens == 1] = tok[start[lens == 1] + 1]
    return xyz.reshape(nv, 3), index, info
