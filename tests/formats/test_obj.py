"""OBJ writer: the vectorised formatting writes exactly what Python's per-line % formatting writes."""

from __future__ import annotations

import re

import numpy as np
import pytest

from flatscan.formats.obj import obj_body, write_obj_materials, write_textured_obj


def reference(V, F, VT):
    v = "".join("v %.7g %.7g %.7g\n" % tuple(p) for p in V.tolist())
    vt = "".join("vt %.7f %.7f\n" % tuple(p) for p in VT.tolist())
    f = "".join("f %d/%d %d/%d %d/%d\n" % (a, a, b, b, c, c) for a, b, c in (F + 1).tolist())
    return (v + vt).encode(), f.encode()


def awkward_values(rng, n):
    """Metres of every magnitude, exact ties of 7 digits, powers of ten, signed zeros."""
    V = rng.standard_normal((n, 3)) * 10.0 ** rng.integers(-12, 12, (n, 3))
    V[:50] = np.round(V[:50], 3)
    V[50:60] = 0.0
    V[60:70] = -0.0
    V[70:100] = 10.0 ** rng.integers(-8, 9, (30, 3)).astype(float)
    V[100:110] = 9999999.5  # rounds up to 1e+07
    V[110:120] = 0.00012345675
    V[120:130] = 1.2345675e-05
    V[130:140] = 9.9999995
    V[140:150] = -0.5
    V[150:160] = 1e-300
    V[160:170] = 1.5e300
    V[170:180] = 0.0001  # fixed notation down to 1e-4
    V[180:190] = 123456.75
    return V


def test_body_matches_python_formatting():
    rng = np.random.default_rng(0)
    n = 3000
    V = awkward_values(rng, n)
    VT = rng.random((n, 2))
    VT[:20] = np.round(VT[:20], 7) + 5e-8  # near-ties of the 7th decimal
    VT[20:30] = -1e-9  # "-0.0000000"
    VT[30:40] = -0.0
    VT[40:50] = 1.0
    VT[50:60] = rng.standard_normal((10, 2)) * 1000
    F = rng.integers(0, 10 ** 7, (n, 3))
    F[:10] = 0
    F[10:20] = 9
    F[20:30] = 99
    got = obj_body(V, F, VT)
    want = reference(V, F, VT)
    assert got[0] == want[0]
    assert got[1] == want[1]


def test_non_finite_values_fall_back_to_python():
    V = np.array([[np.nan, np.inf, -np.inf], [1.0, 2.0, 3.0]])
    VT = np.array([[np.nan, 0.5], [1e12, 0.25]])
    F = np.array([[0, 1, 1]])
    assert obj_body(V, F, VT) == reference(V, F, VT)
    V = np.array([[5e-324, 1e-310, 1.7e308], [1.0, 2.0, 3.0]])  # subnormal and huge
    assert obj_body(V, F, VT) == reference(V, F, VT)


def test_file_layout(tmp_path):
    V = np.array([[0.0, 0.0, 1.0], [0.001, 0.0, 1.0], [0.0, 0.001, 1.25]])
    F = np.array([[0, 2, 1]])
    VT = np.array([[0.0, 1.0], [1.0, 1.0], [0.0, 0.0]])
    write_textured_obj(tmp_path / "m.obj", V, F, VT, "tex.png", material="skin")
    assert (tmp_path / "m.obj").read_text() == (
        "# flatscan textured mesh: 3 vertices, 1 triangles\nmtllib m.mtl\no scan\n"
        "v 0 0 1\nv 0.001 0 1\nv 0 0.001 1.25\n"
        "vt 0.0000000 1.0000000\nvt 1.0000000 1.0000000\nvt 0.0000000 0.0000000\n"
        "usemtl skin\ns off\nf 1/1 3/3 2/2\n")
    assert (tmp_path / "m.mtl").read_text().endswith("map_Kd tex.png\n")
    # a body formatted once serves several files
    body = obj_body(V, F, VT)
    write_textured_obj(tmp_path / "b.obj", V, F, VT, "board.png", material="board", body=body)
    assert (tmp_path / "b.obj").read_text().replace("b.mtl", "m.mtl").replace("usemtl board", "usemtl skin") \
        == (tmp_path / "m.obj").read_text()


def test_vt_shape_checked(tmp_path):
    with pytest.raises(ValueError, match=r"VT: expected shape \(3, 2\), got \(2, 2\)"):
        write_textured_obj(tmp_path / "m.obj", np.zeros((3, 3)), np.zeros((1, 3), int), np.zeros((2, 2)), "t.png")


def _mesh():
    V = np.array([[0.0, 0.0, 1.0], [0.001, 0.0, 1.0], [0.0, 0.001, 1.25], [0.001, 0.001, 1.5]])
    F = np.array([[0, 2, 1], [1, 2, 3]])
    VT = np.array([[0.0, 1.0], [1.0, 1.0], [0.0, 0.0], [1.0, 0.0]])
    return V, F, VT


def test_one_obj_with_two_materials_writes_the_geometry_once(tmp_path):
    V, F, VT = _mesh()
    files = write_obj_materials(tmp_path / "mesh.obj", V, F, VT,
                                [("flatscan", "flat_texture.png"), ("chessboard", "flat_chessboard.png")])
    assert files == [tmp_path / "mesh.obj", tmp_path / "mesh.mtl"]
    write_textured_obj(tmp_path / "single.obj", V, F, VT, "flat_texture.png")
    single = (tmp_path / "single.obj").read_text().replace("single.mtl", "mesh.mtl")
    # the single-texture file plus one usemtl line naming the second material (no faces of its own)
    assert (tmp_path / "mesh.obj").read_text() == single + "usemtl chessboard\n"
    mtl = (tmp_path / "mesh.mtl").read_text()
    assert mtl == (tmp_path / "single.mtl").read_text() + (
        "newmtl chessboard\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nd 1\nillum 1\nmap_Kd flat_chessboard.png\n")
    lines = (tmp_path / "mesh.obj").read_text().splitlines()
    assert sum(ln.startswith("v ") for ln in lines) == 4 and sum(ln.startswith("f ") for ln in lines) == 2


def test_separate_mtl_files_define_the_same_material_name(tmp_path):
    V, F, VT = _mesh()
    files = write_obj_materials(tmp_path / "mesh.obj", V, F, VT,
                                [("flatscan", "flat_texture.png"), ("chessboard", "flat_chessboard.png")],
                                separate_mtl=True)
    assert files == [tmp_path / "mesh.obj", tmp_path / "mesh.mtl", tmp_path / "mesh_chessboard.mtl"]
    write_textured_obj(tmp_path / "single.obj", V, F, VT, "flat_texture.png")
    assert (tmp_path / "mesh.obj").read_text() == (tmp_path / "single.obj").read_text().replace("single.mtl", "mesh.mtl")
    assert (tmp_path / "mesh.mtl").read_text() == (tmp_path / "single.mtl").read_text()
    board = (tmp_path / "mesh_chessboard.mtl").read_text()
    assert board.startswith("newmtl flatscan\n") and board.endswith("map_Kd flat_chessboard.png\n")


@pytest.mark.parametrize("textures, message", [
    ([], "textures: expected at least one (material, texture) pair"),
    ([("a", "x.png"), ("a", "y.png")], "textures: material names must be distinct words, got ['a', 'a']"),
    ([("two words", "x.png")], "textures: material names must be distinct words, got ['two words']"),
])
def test_materials_validated(tmp_path, textures, message):
    V, F, VT = _mesh()
    with pytest.raises(ValueError, match=re.escape(message)):
        write_obj_materials(tmp_path / "m.obj", V, F, VT, textures)
