"""OBJ/PLY reading keeps the file's vertices as stored; UVs, textures and colours come along."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from flatscan.formats.images import write_png
from flatscan.sources.mesh.meshfile import read_mesh, uv_to_pixel, write_ply

QUAD_OBJ = """# two quads and a triangle, with normals, a group and a comment
mtllib m.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 2 0 0
v 2 1 0
v 9 9 9
vt 0 0
vt 0.5 0
vt 0.5 1
vt 0 1
vt 1 0
vt 1 1
vn 0 0 1
g patch
usemtl skin
f 1/1/1 2/2/1 3/3/1 4/4/1
f 2/2/1 5/5/1 6/6/1 3/3/1
f -6/-6 -2/-2 -3/-3
"""


def _write(folder, text, name="m.obj", mtl="newmtl skin\nKd 1 1 1\nmap_Kd tex.png\n", texture=True):
    (folder / name).write_text(text)
    if mtl is not None:
        (folder / "m.mtl").write_text(mtl)
    if texture:
        img = np.zeros((4, 8, 3), np.uint8)
        img[..., 0] = 200
        write_png(folder / "tex.png", img)
    return folder / name


def test_obj_quads_vt_negative_indices_and_texture(tmp_path):
    m = read_mesh(_write(tmp_path, QUAD_OBJ))
    assert m.V.shape == (7, 3) and m.V[6].tolist() == [9, 9, 9]  # unreferenced vertex kept, in file order
    np.testing.assert_array_equal(m.F, [[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2], [1, 5, 4]])  # -6 of 7 is 1
    np.testing.assert_array_equal(m.polygon, [0, 0, 1, 1, 2])
    assert m.n_polygons == 3
    np.testing.assert_array_equal(m.F_uv, [[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2], [0, 4, 3]])
    assert m.UV.shape == (6, 2)
    assert m.texture.shape == (4, 8, 3) and m.texture.dtype == np.float32
    assert m.texture[0, 0, 0] == pytest.approx(200 / 255)
    assert m.texture_path == tmp_path / "tex.png"
    assert m.colors is None and m.notes == ()


def test_obj_agrees_with_trimesh_keeping_the_order(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    # Without the unreferenced vertex and the negative indices, which trimesh 5.2 mishandles with
    # maintain_order=True (it drops the vertex and keeps the indices negative).
    path = _write(tmp_path, QUAD_OBJ.replace("v 9 9 9\n", "").replace("f -6/-6 -2/-2 -3/-3", "f 1/1 6/5 5/4"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # trimesh's own warnings are not ours to judge
        t = trimesh.load(path, process=False, maintain_order=True, force="mesh")
    m = read_mesh(path)
    np.testing.assert_array_equal(m.V, t.vertices)
    ours = {tuple(sorted(f)) for f in m.F.tolist()}
    theirs = {tuple(sorted(f)) for f in np.asarray(t.faces).tolist()}
    assert ours == theirs


def test_usemtl_after_the_faces_and_texture_override(tmp_path):
    text = QUAD_OBJ.replace("usemtl skin\n", "") + "usemtl skin\n"
    path = _write(tmp_path, text)
    m = read_mesh(path)
    assert m.notes == ("faces without usemtl given the only material 'skin'",)
    assert m.texture_path == tmp_path / "tex.png"
    write_png(tmp_path / "other.png", np.full((2, 2, 3), 7, np.uint8))
    m = read_mesh(path, texture="other.png")
    assert m.texture_path == tmp_path / "other.png" and m.texture.shape == (2, 2, 3)
    assert m.notes[-1] == "texture override other.png used instead of tex.png"
    with pytest.raises(FileNotFoundError, match="texture: .*nothere.png: file not found"):
        read_mesh(path, texture="nothere.png")


def test_obj_vertex_colours_and_missing_texture(tmp_path):
    text = "v 0 0 0 1 0 0\nv 1 0 0 0 255 0\nv 0 1 0 0 0 255\nf 1 2 3\n"
    m = read_mesh(_write(tmp_path, text, mtl=None, texture=False))
    np.testing.assert_allclose(m.colors, [[1 / 255, 0, 0], [0, 1, 0], [0, 0, 1]])  # 0-255 detected
    assert m.UV is None and m.texture is None
    text = "mtllib m.mtl\nusemtl skin\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\n"
    m = read_mesh(_write(tmp_path, text, texture=False))
    assert m.texture is None and m.notes == ("texture tex.png not found beside the mesh; ignored",)


def test_obj_errors_name_the_file_and_line(tmp_path):
    cases = [
        ("v 0 0 0\nv 1 0 0\nf 1 2 3\n", r"m\.obj:3: vertex index 3 out of range \(the file has 2 so far\)"),
        ("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 0 1 2\n", r"m\.obj:4: vertex index 0 \(OBJ indices start at 1\)"),
        ("v 0 0\n", r"m\.obj:1: malformed v line \(expected x y z\)"),
        ("v 0 0 a\n", r"m\.obj:1: malformed v line: 'a' is not a number \(expected v x y z \[r g b\]\)"),
        ("v 0 0 0\nvt abc\n", r"m\.obj:2: malformed vt line: 'abc' is not a number \(expected vt u \[v \[w\]\]\)"),
        ("v 0 0 0\nv 1 0 0\nf 1 2\n", r"m\.obj:3: a face needs at least 3 corners, got 2"),
        ("v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nf 1/1 2 3\n",
         r"m\.obj:5: some corners of the face have texture coordinates and some not"),
        ("v 0 0 0\n", r"m\.obj: no faces \(f lines\)"),
        ("# nothing\n", r"m\.obj: no vertices \(v lines\)"),
    ]
    for text, msg in cases:
        with pytest.raises(ValueError, match=msg):
            read_mesh(_write(tmp_path, text, mtl=None, texture=False))
    two = ("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nusemtl a\nf 1/1 2/1 3/1\nusemtl b\nf 3/1 2/1 1/1\n")
    mtl = "newmtl a\nmap_Kd a.png\nnewmtl b\nmap_Kd b.png\n"
    with pytest.raises(ValueError, match=r"the faces use 2 textures \(a\.png, b\.png\); only one texture per mesh"):
        read_mesh(_write(tmp_path, two, mtl=mtl, texture=False))
    (tmp_path / "m.stl").write_text("solid")  # an STL header and nothing else
    with pytest.raises(ValueError, match=r"m\.stl: no triangles in the STL file$"):
        read_mesh(tmp_path / "m.stl")
    with pytest.raises(FileNotFoundError, match="nope.obj: file not found"):
        read_mesh(tmp_path / "nope.obj")


def test_ply_round_trip_with_st_colours_and_polygons(tmp_path):
    from plyfile import PlyData, PlyElement

    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [5, 5, 5]], float)
    F = np.array([[0, 1, 2], [0, 2, 3]])
    st = V[:, :2] / 2
    write_ply(tmp_path / "a.ply", V, F, vertex_properties={"s": st[:, 0], "t": st[:, 1]}, texture="tex.png")
    write_png(tmp_path / "tex.png", np.zeros((2, 2, 3), np.uint8))
    m = read_mesh(tmp_path / "a.ply")
    np.testing.assert_array_equal(m.V, V)
    np.testing.assert_array_equal(m.F, F)
    np.testing.assert_array_equal(m.UV, st)
    np.testing.assert_array_equal(m.F_uv, F)
    assert m.texture_path == tmp_path / "tex.png"

    # A quad with 8-bit colours and MeshLab's per-corner texcoord.
    vert = np.array([(0, 0, 0, 255, 0, 0), (1, 0, 0, 0, 255, 0), (1, 1, 0, 0, 0, 255), (0, 1, 0, 0, 0, 0)],
                    dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("red", "u1"), ("green", "u1"), ("blue", "u1")])
    face = np.empty(1, dtype=[("vertex_indices", "O"), ("texcoord", "O")])
    face["vertex_indices"][0] = np.array([0, 1, 2, 3], np.int32)
    face["texcoord"][0] = np.array([0, 0, 1, 0, 1, 1, 0, 1], np.float32)
    PlyData([PlyElement.describe(vert, "vertex"), PlyElement.describe(face, "face")], text=True).write(
        str(tmp_path / "b.ply"))
    m = read_mesh(tmp_path / "b.ply")
    np.testing.assert_array_equal(m.F, [[0, 1, 2], [0, 2, 3]])
    np.testing.assert_array_equal(m.colors, [[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 0]])
    np.testing.assert_array_equal(m.UV, [[0, 0], [1, 0], [1, 1], [0, 1]])
    np.testing.assert_array_equal(m.F_uv, [[0, 1, 2], [0, 2, 3]])
    assert m.texture is None

    PlyData([PlyElement.describe(vert, "vertex")], text=True).write(str(tmp_path / "c.ply"))
    with pytest.raises(ValueError, match=r"c\.ply: no 'face' element \(a point cloud cannot be flattened\)"):
        read_mesh(tmp_path / "c.ply")


def test_uv_to_pixel_puts_corners_on_pixel_edges():
    rc = uv_to_pixel(np.array([[0.0, 1.0], [1.0, 0.0], [0.5, 0.5]]), (4, 8))
    np.testing.assert_allclose(rc, [[-0.5, -0.5], [3.5, 7.5], [1.5, 3.5]])


def test_obj_notes_what_it_ignores(tmp_path):
    text = ("v 0 0 0\nv 1 0 0\nv 0 1 0 0.5 0.5 0.5\nvn 0 0 1\ns 1\nl 1 2\nfoo bar\nvt 0 0\n"
            "f 1/1 2/1 3/1\nf 1 2 3\n")
    m = read_mesh(_write(tmp_path, text, mtl=None, texture=False))
    assert m.notes == ("1 'l' elements ignored (not triangles)", "unknown OBJ keywords ignored: foo",
                       "vertex colours ignored: only some v lines have them",
                       "texture coordinates ignored: 1 of 2 faces have none")
    assert m.UV is None and m.colors is None and m.F.shape == (2, 3)


def test_unwelded_obj_suggests_welding(tmp_path):
    """Issue 13 item 10: a triangle soup is named as such, not reported later as 'only 3 vertices'."""
    from flatscan.sources.mesh.meshfile import read_mesh

    lines, k = [], 0
    for r in range(3):
        for c in range(3):
            for tri in (((c, r), (c + 1, r), (c + 1, r + 1)), ((c, r), (c + 1, r + 1), (c, r + 1))):
                lines += [f"v {x} {y} 0" for x, y in tri] + [f"f {k + 1} {k + 2} {k + 3}"]
                k += 3
    p = tmp_path / "soup.obj"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError) as info:
        read_mesh(p)
    assert str(info.value) == (
        f"{p}: the mesh is not welded: its 18 triangles share no vertex (each has its own 3 corners; 16 distinct "
        "positions among 54 corners), so it falls apart into single triangles; weld coincident vertices first "
        "(e.g. trimesh's merge_vertices, or MeshLab's Merge Close Vertices) and save the mesh again")
    # two separate triangles that touch nowhere are not a soup: read as they are
    p.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 5 0\nv 6 5 0\nv 5 6 0\nf 1 2 3\nf 4 5 6\n")
    assert read_mesh(p).n_triangles == 2


def test_off_keeps_the_file_vertices_and_splits_polygons(tmp_path):
    # a quad, a triangle and an unreferenced vertex: the vertices stay the file's rows, in order
    (tmp_path / "q.off").write_text("OFF\n6 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n9 9 9\n2 0 0\n4 0 1 2 3\n3 1 5 2\n")
    m = read_mesh(tmp_path / "q.off")
    np.testing.assert_array_equal(m.V, [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [9, 9, 9], [2, 0, 0]])
    assert m.UV is None and m.texture is None and m.n_triangles == 3
    assert sorted(map(tuple, np.sort(m.F, axis=1))) == [(0, 1, 2), (0, 2, 3), (1, 2, 5)]
    # the file's winding: every triangle counter-clockwise seen from +z
    e1, e2 = m.V[m.F[:, 1]] - m.V[m.F[:, 0]], m.V[m.F[:, 2]] - m.V[m.F[:, 0]]
    assert (np.cross(e1, e2)[:, 2] > 0).all()


def test_stl_corners_are_welded_and_the_notes_say_so(tmp_path):
    import trimesh

    ico = trimesh.creation.icosphere(subdivisions=2)
    ico.export(tmp_path / "ball.stl")
    m = read_mesh(tmp_path / "ball.stl")
    assert (m.n_vertices, m.n_triangles) == (162, 320)
    assert m.notes == ("STL: the 960 triangle corners welded into 162 shared vertices (trimesh merge_vertices)",)
    assert np.isclose(np.linalg.norm(m.V, axis=1), 1.0).all()


def test_a_broken_off_file_is_named(tmp_path):
    (tmp_path / "bad.off").write_text("OFF\n3 1 0\n0 0 0\n1 0\n")
    with pytest.raises(ValueError, match=r"bad\.off: (not a readable OFF file|no triangles in the OFF file)"):
        read_mesh(tmp_path / "bad.off")
    (tmp_path / "m.stp").write_text("x")
    with pytest.raises(ValueError, match=r"m\.stp: unsupported mesh format '\.stp' \(expected \.obj, \.ply, \.off or \.stl\)$"):
        read_mesh(tmp_path / "m.stp")
