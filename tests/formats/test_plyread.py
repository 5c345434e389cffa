"""PLY files as scanner software and MeshLab write them: binary either endian, extra properties, list types."""

from __future__ import annotations

import numpy as np
import pytest
from plyfile import PlyData, PlyElement

from flatscan.sources.mesh.meshfile import read_mesh
from tests.sources.mesh.planes import plane_grid, triangles, write_texture

V, QUADS, UV = plane_grid(5, 6)
XYZ = [("x", "f4"), ("y", "f4"), ("z", "f4")]


def _write(path, fields, values, *, faces=QUADS, lists=("u1", "i4"), text=False, order="<", comments=(),
           face_fields=(), name="vertex_indices"):
    vert = np.zeros(len(V), dtype=fields)
    for k, a in {"x": V[:, 0], "y": V[:, 1], "z": V[:, 2], **values}.items():
        vert[k] = a
    face = np.zeros(len(faces), dtype=[(name, "O"), *face_fields])
    face[name] = [np.array(f, dtype=lists[1]) for f in faces]
    PlyData([PlyElement.describe(vert, "vertex"),
             PlyElement.describe(face, "face", val_types={name: lists[1]}, len_types={name: lists[0]})],
            text=text, byte_order=order, comments=list(comments)).write(str(path))
    return read_mesh(path)


def _plane(m):
    assert m.n_vertices == len(V) and m.n_triangles == 2 * len(QUADS)
    np.testing.assert_allclose(m.V, V, atol=1e-6)
    np.testing.assert_array_equal(m.F, np.array(triangles(QUADS)))


@pytest.mark.parametrize("order, text", [("<", False), (">", False), ("=", True)])
def test_binary_little_and_big_endian_and_ascii(tmp_path, order, text):
    _plane(_write(tmp_path / "p.ply", XYZ, {}, order=order, text=text))


@pytest.mark.parametrize("lists", [("u1", "i4"), ("u1", "u4"), ("i4", "i4"), ("u4", "u4"), ("u1", "u2")])
def test_face_lists_of_any_integer_type(tmp_path, lists):
    _plane(_write(tmp_path / "p.ply", XYZ, {}, lists=lists))


def test_extra_vertex_properties_and_vertex_index(tmp_path):
    fields = XYZ + [("nx", "f4"), ("ny", "f4"), ("nz", "f4"), ("quality", "f4"), ("confidence", "f4"),
                    ("red", "u1"), ("green", "u1"), ("blue", "u1"), ("alpha", "u1")]
    m = _write(tmp_path / "p.ply", fields, {"nz": 1, "confidence": 0.5, "red": 255, "green": 51, "blue": 0,
                                            "alpha": 255}, name="vertex_index")
    _plane(m)
    np.testing.assert_allclose(m.colors, np.tile([1.0, 0.2, 0.0], (len(V), 1)))


@pytest.mark.parametrize("su, sv, texture", [("s", "t", "skin.png"), ("texture_u", "texture_v", "skin.png"),
                                             ("u", "v", "C:\\scans\\skin.png")])
def test_per_vertex_texture_coordinates_and_the_texture_file_comment(tmp_path, su, sv, texture):
    write_texture(tmp_path / "skin.png")
    m = _write(tmp_path / "p.ply", XYZ + [(su, "f4"), (sv, "f4")], {su: UV[:, 0], sv: UV[:, 1]},
               comments=[f"TextureFile {texture}"])
    _plane(m)
    assert m.texture_path == tmp_path / "skin.png" and not m.missing
    np.testing.assert_allclose(m.UV[m.F_uv], UV[m.F], atol=1e-6)


def test_meshlab_per_corner_texcoords_and_face_colours_noted(tmp_path):
    write_texture(tmp_path / "skin.png")
    tris = triangles(QUADS)
    vert = np.zeros(len(V), dtype=XYZ)
    vert["x"], vert["y"], vert["z"] = V.T
    face = np.zeros(len(tris), dtype=[("vertex_indices", "O"), ("texcoord", "O"), ("red", "u1")])
    face["vertex_indices"] = [np.array(t, "i4") for t in tris]
    face["texcoord"] = [np.array(UV[t].ravel(), "f4") for t in tris]
    PlyData([PlyElement.describe(vert, "vertex"),
             PlyElement.describe(face, "face", val_types={"vertex_indices": "i4", "texcoord": "f4"},
                                 len_types={"vertex_indices": "u1", "texcoord": "u1"})],
            comments=["TextureFile skin.png"]).write(str(tmp_path / "m.ply"))
    m = read_mesh(tmp_path / "m.ply")
    assert m.n_triangles == len(tris) and m.texture_path.name == "skin.png"
    np.testing.assert_allclose(m.UV[m.F_uv], UV[m.F], atol=1e-6)
    assert m.notes == ("per-face colours ignored (a mesh file is coloured by its vertices or its texture)",)


def test_a_missing_or_outside_texture_file(tmp_path):
    fields = XYZ + [("s", "f4"), ("t", "f4")]
    m = _write(tmp_path / "p.ply", fields, {"s": UV[:, 0], "t": UV[:, 1]}, comments=["TextureFile gone.png"])
    assert m.texture is None and m.missing == (f"{tmp_path / 'gone.png'} (the texture TextureFile) not found",)
    write_texture(tmp_path / "skin.png")
    (tmp_path / "m").mkdir()
    with pytest.raises(ValueError, match=r"texture \.\./skin\.png leads outside the mesh's folder"):
        _write(tmp_path / "m" / "p.ply", fields, {"s": UV[:, 0], "t": UV[:, 1]}, comments=["TextureFile ../skin.png"])
