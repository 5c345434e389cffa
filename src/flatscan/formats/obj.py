"""Textured mesh output: Wavefront OBJ + MTL with one UV per vertex.

File content (byte for byte that of the first, per-line version, for a mesh with
vertices and triangles)::

    # flatscan textured mesh: <n> vertices, <m> triangles
    mtllib <name>.mtl
    o scan
    v %.7g %.7g %.7g          (one per vertex, x/y/z metres)
    vt %.7f %.7f              (one per vertex)
    usemtl <material>
    s off
    f a/a b/b c/c             (1-based; vertex i uses vt i)

A megapixel capture has over a million vertices and two million triangles,
where Python's per-line ``%`` formatting takes seconds per file. Here every
number is turned into its decimal digits by integer arithmetic (numpy), and
compiled kernels (numba, releasing the GIL, chunks of rows on all cores)
write the characters into byte buffers. The digits are exactly those of C's
``%.7g`` / ``%.7f`` (correct rounding of the binary value): a number whose
scaled value lies too close to a rounding tie for double arithmetic to
decide is re-rounded by Python's own formatting (a handful per million).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from flatscan.core import compute_threads
from numba import njit

from flatscan.formats.atomic import atomic_path, write_text

__all__ = ["mtl_text", "obj_body", "write_textured_obj", "write_obj_materials"]

# Rows formatted per chunk (bounds the temporary buffers to tens of MB).
_CHUNK = 1 << 17
# A scaled value whose fraction is within this of 1/2 is re-rounded by Python.
_TIE = 1e-6


def _rounded(y: np.ndarray, exact) -> np.ndarray:
    """``rint(y)`` as int64; entries too close to a tie for doubles get ``exact(i)``."""
    r = np.rint(y).astype(np.int64)
    for i in np.flatnonzero(np.abs(y - np.floor(y) - 0.5) < _TIE):
        r.flat[i] = exact(int(i))
    return r


def _fixed7(x: np.ndarray) -> np.ndarray:
    """``round(|x| * 1e7)``: the digits of ``%.7f`` (|x| < 1e11)."""
    a = np.abs(x)
    return _rounded(a * 1e7, lambda i: int(("%.7f" % a.flat[i]).replace(".", "")))


def _sig7(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(r, e)`` with ``|x| = r * 10**(e - 6)`` rounded to 7 significant digits (``%.6e``).

    ``r`` is in ``[10**6, 10**7)``; ``r = e = 0`` for zero.
    """
    a = np.abs(np.ascontiguousarray(x, dtype=np.float64))
    r, e, ties = _sig7_kernel(a.reshape(-1), _POW10)
    r, e = r.reshape(a.shape), e.reshape(a.shape)
    for i in ties:  # "%.6e" carries 9999999.5 into the exponent itself: 7 mantissa digits at most
        m, ex = ("%.6e" % a.flat[i]).split("e")
        r.flat[i], e.flat[i] = int(m.replace(".", "")), int(ex)
    return r, e


# 10**k for k in [-300, 300], index k + 300 (the finite range _body_parts lets through).
_POW10 = 10.0 ** np.arange(-300, 301, dtype=np.float64)


@njit(cache=True, nogil=True)
def _sig7_kernel(a, pow10):
    """One pass of :func:`_sig7` over ``a >= 0`` (flat); also the indices too close to a tie."""
    n = a.shape[0]
    r = np.zeros(n, np.int64)
    e = np.zeros(n, np.int64)
    ties = np.empty(n, np.int64)
    nt = 0
    for i in range(n):
        x = a[i]
        if x == 0.0:
            continue
        ex = int(np.floor(np.log10(x)))
        for _ in range(2):  # log10 may miss by one next to a power of ten
            y = x * pow10[306 - ex]
            if y < 1e6:
                ex -= 1
            elif y >= 1e7:
                ex += 1
        y = x * pow10[306 - ex]
        ri = int(np.rint(y))
        if abs(y - np.floor(y) - 0.5) < _TIE:
            ties[nt] = i
            nt += 1
        if ri >= 10_000_000:  # 9999999.5 rounds up to the next power of ten
            ri //= 10
            ex += 1
        r[i] = ri
        e[i] = ex
    return r, e, ties[:nt]


@njit(cache=True, nogil=True)
def _put_digits(buf, pos, x, width):
    """Write ``x >= 0`` zero-padded to ``width`` digits at ``buf[pos:]``; return the end."""
    for k in range(width - 1, -1, -1):
        buf[pos + k] = 48 + x % 10
        x //= 10
    return pos + width


@njit(cache=True, nogil=True)
def _ndigits(x):
    n = 1
    while x >= 10:
        x //= 10
        n += 1
    return n


@njit(cache=True, nogil=True)
def _put_g7(buf, pos, neg, r, e):
    """``%.7g`` of ``(-1)**neg * r * 10**(e - 6)`` (see :func:`_sig7`)."""
    if neg:
        buf[pos] = 45  # '-'
        pos += 1
    if r == 0:
        buf[pos] = 48
        return pos + 1
    if -4 <= e < 7:
        dec = 6 - e
        p = 1
        for _ in range(dec):
            p *= 10
        ip, frac = r // p, r % p
    else:
        dec = 6
        ip, frac = r // 1_000_000, r % 1_000_000
    pos = _put_digits(buf, pos, ip, _ndigits(ip))
    fw = dec
    while fw > 0 and frac % 10 == 0:
        frac //= 10
        fw -= 1
    if fw > 0:
        buf[pos] = 46  # '.'
        pos = _put_digits(buf, pos + 1, frac, fw)
    if not (-4 <= e < 7):
        buf[pos] = 101  # 'e'
        buf[pos + 1] = 45 if e < 0 else 43
        ae = -e if e < 0 else e
        pos = _put_digits(buf, pos + 2, ae, max(2, _ndigits(ae)))
    return pos


@njit(cache=True, nogil=True)
def _vertex_kernel(neg, r, e):
    n = r.shape[0]
    buf = np.empty(n * 64 + 1, np.uint8)
    pos = 0
    for i in range(n):
        buf[pos] = 118  # 'v'
        pos += 1
        for k in range(3):
            buf[pos] = 32
            pos = _put_g7(buf, pos + 1, neg[i, k], r[i, k], e[i, k])
        buf[pos] = 10
        pos += 1
    return buf[:pos]


@njit(cache=True, nogil=True)
def _texcoord_kernel(neg, r):
    n = r.shape[0]
    buf = np.empty(n * 56 + 1, np.uint8)
    pos = 0
    for i in range(n):
        buf[pos] = 118  # 'v'
        buf[pos + 1] = 116  # 't'
        pos += 2
        for k in range(2):
            buf[pos] = 32
            pos += 1
            if neg[i, k]:
                buf[pos] = 45
                pos += 1
            ip = r[i, k] // 10_000_000
            pos = _put_digits(buf, pos, ip, _ndigits(ip))
            buf[pos] = 46
            pos = _put_digits(buf, pos + 1, r[i, k] % 10_000_000, 7)
        buf[pos] = 10
        pos += 1
    return buf[:pos]


@njit(cache=True, nogil=True)
def _face_kernel(F1):
    n = F1.shape[0]
    # 1 + 3 * (1 + 2 * 19 + 1) + 1 bytes at most per line (int64 has 19 digits)
    buf = np.empty(n * 122 + 1, np.uint8)
    dig = np.empty(20, np.uint8)
    pos = 0
    for i in range(n):
        buf[pos] = 102  # 'f'
        pos += 1
        for k in range(3):
            x = F1[i, k]
            w = 0
            while True:  # digits once, least significant first; written twice ("a/a")
                dig[w] = 48 + x % 10
                x //= 10
                w += 1
                if x == 0:
                    break
            buf[pos] = 32
            for q in range(w):
                buf[pos + 1 + q] = dig[w - 1 - q]
            buf[pos + 1 + w] = 47  # '/'
            for q in range(w):
                buf[pos + 2 + w + q] = dig[w - 1 - q]
            pos += 2 + 2 * w
        buf[pos] = 10
        pos += 1
    return buf[:pos]


# The line builders return uint8 arrays; b"".join in obj_body reads them
# without a copy into bytes first.


def _vertex_lines(V: np.ndarray) -> np.ndarray:
    r, e = _sig7(V)
    return _vertex_kernel(np.signbit(V), r, e)


def _texcoord_lines(VT: np.ndarray) -> np.ndarray:
    return _texcoord_kernel(np.signbit(VT), _fixed7(VT))


def _face_lines(F1: np.ndarray) -> np.ndarray:
    return _face_kernel(np.ascontiguousarray(F1, dtype=np.int64))


def _python_lines(fmt: str, A: np.ndarray) -> bytes:
    """Fallback for arrays with non-finite or huge values: Python's formatting."""
    return "".join(fmt % tuple(p) for p in A.tolist()).encode()


def obj_body(V: np.ndarray, F: np.ndarray, VT: np.ndarray) -> tuple[bytes, bytes]:
    """The ``v``/``vt`` block and the ``f`` block of the OBJ text, as bytes.

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        Vertex positions, x/y/z metres.
    F : ndarray, shape (m, 3), int
        Triangles (0-based; written 1-based).
    VT : ndarray, shape (n, 2), float64
        Texture coordinates.

    Returns
    -------
    (vertices, faces) : tuple of bytes
        ``v %.7g %.7g %.7g`` lines then ``vt %.7f %.7f`` lines; and the
        ``f a/a b/b c/c`` lines; each line ends with a newline. Shared by
        OBJ files of the same mesh with different materials
        (:func:`write_textured_obj`'s ``body``).
    """
    vert, faces = _body_parts(V, F, VT)
    return b"".join(vert), b"".join(faces)


def _body_parts(V: np.ndarray, F: np.ndarray, VT: np.ndarray) -> tuple[list, list]:
    """:func:`obj_body` as two lists of byte buffers (uint8 arrays or bytes), not joined."""
    V, F, VT = np.asarray(V, float), np.asarray(F, np.int64), np.asarray(VT, float)
    jobs = []
    aV = np.abs(V)
    if np.isfinite(V).all() and (aV < 1e290).all() and ((aV > 1e-290) | (aV == 0)).all():
        jobs += [(_vertex_lines, V[a:a + _CHUNK]) for a in range(0, len(V), _CHUNK)]
    else:
        jobs.append((lambda A: _python_lines("v %.7g %.7g %.7g\n", A), V))
    if np.isfinite(VT).all() and (np.abs(VT) < 1e11).all():
        jobs += [(_texcoord_lines, VT[a:a + _CHUNK]) for a in range(0, len(VT), _CHUNK)]
    else:
        jobs.append((lambda A: _python_lines("vt %.7f %.7f\n", A), VT))
    n_vert = len(jobs)
    jobs += [(_face_lines, F[a:a + _CHUNK] + 1) for a in range(0, len(F), _CHUNK)]
    workers = min(compute_threads(), 4)
    if workers > 1 and len(jobs) > 1:  # the kernels release the GIL
        with ThreadPoolExecutor(max_workers=workers) as pool:
            parts = list(pool.map(lambda job: job[0](job[1]), jobs))
    else:
        parts = [fn(A) for fn, A in jobs]
    return parts[:n_vert], parts[n_vert:]


def mtl_text(material: str, texture: str) -> str:
    """The MTL text of one unlit material textured with ``texture`` (a file name beside the MTL)."""
    return f"newmtl {material}\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nd 1\nillum 1\nmap_Kd {texture}\n"


def _checked(V, F, VT):
    V, F, VT = np.asarray(V, float), np.asarray(F, np.int64), np.asarray(VT, float)
    if VT.shape != (len(V), 2):
        raise ValueError(f"VT: expected shape ({len(V)}, 2), got {VT.shape}")
    return V, F, VT


def _write_obj(path: Path, n: int, m: int, mtllib: str, body, material: str, tail: str = "") -> None:
    """``body``: (vertex block, face block), each bytes or a list of byte buffers."""
    head = f"# flatscan textured mesh: {n} vertices, {m} triangles\nmtllib {mtllib}\no scan\n"
    vert, faces = ([b] if isinstance(b, (bytes, bytearray, memoryview)) else b for b in body)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write(head.encode())
        for part in vert:
            fh.write(part)
        fh.write(f"usemtl {material}\ns off\n".encode())
        for part in faces:
            fh.write(part)
        fh.write(tail.encode())


def write_textured_obj(path: str | Path, V: np.ndarray, F: np.ndarray, VT: np.ndarray, texture: str,
                       *, material: str = "flatscan", body: tuple[bytes, bytes] | None = None) -> None:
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
    material : str, keyword-only
        Material name (``newmtl`` / ``usemtl``).
    body : (bytes, bytes), optional, keyword-only
        :func:`obj_body` of the same ``V, F, VT``, to write several OBJ files
        of one mesh without formatting it again.
    """
    path = Path(path)
    V, F, VT = _checked(V, F, VT)
    if body is None:
        body = _body_parts(V, F, VT)  # written block by block, never joined
    mtl = path.with_suffix(".mtl")
    write_text(mtl, mtl_text(material, texture))
    _write_obj(path, len(V), len(F), mtl.name, body, material)


def write_obj_materials(path: str | Path, V: np.ndarray, F: np.ndarray, VT: np.ndarray,
                        textures: list[tuple[str, str]], *, separate_mtl: bool = False,
                        body: tuple[bytes, bytes] | None = None) -> list[Path]:
    """One OBJ of the mesh with several textures to choose from; the geometry is written once.

    Two layouts, both read by Blender and MeshLab:

    * ``separate_mtl=False`` (default): ``<stem>.mtl`` defines every material
      (``newmtl`` per ``(material, texture)``). The faces use the first; each
      other material is named by a ``usemtl`` line after the last face, with no
      faces of its own: Blender's importer makes a material slot of every
      ``usemtl`` name (select all faces and *Assign* the other slot to switch),
      other readers skip a material without faces.
    * ``separate_mtl=True``: ``<stem>.mtl`` holds the first material and
      ``<stem>_<material>.mtl`` each other one, all under the first material's
      *name*: the OBJ is unchanged and shows another texture when its
      ``mtllib`` line (or the ``<stem>.mtl`` file) is swapped for another MTL.

    Parameters
    ----------
    path : str or Path
        The ``.obj`` file; the MTL files are written beside it.
    V : ndarray, shape (n, 3), float64
        Vertex positions, x/y/z metres (scanner frame).
    F : ndarray, shape (m, 3), int
        Triangles; written as given.
    VT : ndarray, shape (n, 2), float64
        Texture coordinates in [0, 1], ``v = 0`` at the bottom image row;
        vertex ``i`` uses ``vt`` ``i`` (all textures share them).
    textures : list of (str, str)
        ``(material, texture file)`` pairs, the texture relative to the OBJ's
        folder; the first is the one the faces use.
    separate_mtl : bool, keyword-only
        One MTL per texture instead of one MTL with every material.
    body : (bytes, bytes), optional, keyword-only
        :func:`obj_body` of the same ``V, F, VT``.

    Returns
    -------
    list of Path
        The files written: the OBJ, then the MTL file(s).

    Raises
    ------
    ValueError
        If ``VT`` has the wrong shape, ``textures`` is empty, or a material
        name is empty, contains white space or repeats.
    """
    path = Path(path)
    V, F, VT = _checked(V, F, VT)
    textures = [(str(m), str(t)) for m, t in textures]
    names = [m for m, _ in textures]
    if not textures:
        raise ValueError("textures: expected at least one (material, texture) pair")
    if any(not m or m.split() != [m] for m in names) or len(set(names)) != len(names):
        raise ValueError(f"textures: material names must be distinct words, got {names}")
    if body is None:
        body = _body_parts(V, F, VT)  # written block by block, never joined
    first = names[0]
    mtl = path.with_suffix(".mtl")
    if separate_mtl:
        mtls = [mtl] + [path.with_name(f"{path.stem}_{m}.mtl") for m in names[1:]]
        for file, (_, texture) in zip(mtls, textures):
            write_text(file, mtl_text(first, texture))
        tail = ""
    else:
        mtls = [mtl]
        write_text(mtl, "".join(mtl_text(m, t) for m, t in textures))
        tail = "".join(f"usemtl {m}\n" for m in names[1:])
    _write_obj(path, len(V), len(F), mtl.name, body, first, tail)
    return [path] + mtls
