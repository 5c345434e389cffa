"""OBJ files as exporters write them (Blender, MeshLab, Windows tools): every variant reads the same plane."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.sources.mesh.meshfile import read_mesh
from tests.sources.mesh.planes import plane_grid, write_texture

V, QUADS, UV = plane_grid(5, 6)
VL = "".join(f"v {x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in V)
VTL = "".join(f"vt {u:.9g} {v:.9g}\n" for u, v in UV)
FQ = "".join("f " + " ".join(f"{i + 1}/{i + 1}/1" for i in q) + "\n" for q in QUADS)
BLENDER = ("# Blender v3.6 OBJ File: ''\n# www.blender.org\nmtllib NAME.mtl\no Plane\n" + VL + VTL
           + "vn 0.0000 0.0000 1.0000\nusemtl Material\ns off\n" + FQ)


def _read(tmp_path, name, obj: str | bytes, mtl: str | None = "newmtl Material\nmap_Kd skin.png\n",
          mtl_name: str | None = None):
    write_texture(tmp_path / "skin.png")
    p = tmp_path / f"{name}.obj"
    data = obj.replace("NAME", name) if isinstance(obj, str) else obj
    p.write_bytes(data.encode() if isinstance(data, str) else data)
    if mtl is not None:
        (tmp_path / (mtl_name or f"{name}.mtl")).write_text(mtl)
    return read_mesh(p)


def _same_plane(m, *, uv=True):
    assert m.n_vertices >= len(V) and m.n_triangles == 2 * len(QUADS)
    np.testing.assert_allclose(np.unique(m.V[m.F.ravel()], axis=0), np.unique(V, axis=0), atol=1e-9)
    if uv:  # each corner's texture coordinate is that of the grid vertex it sits on
        assert m.texture_path is not None and m.texture_path.name == "skin.png" and not m.missing
        k = np.rint(m.V[m.F] / 0.01).astype(int)
        np.testing.assert_allclose(m.UV[m.F_uv], np.stack([k[..., 0] / 5, k[..., 1] / 4], axis=-1), atol=1e-9)


@pytest.mark.parametrize("variant", ["lf", "crlf", "bom", "bom_crlf"])
def test_blender_obj_with_any_line_ending_and_a_byte_order_mark(tmp_path, variant):
    text = BLENDER.replace("\n", "\r\n") if "crlf" in variant else BLENDER
    text = "\ufeff" + text if "bom" in variant else text
    m = _read(tmp_path, variant, text, mtl="\ufeffnewmtl Material\r\nmap_Kd skin.png\r\n")
    _same_plane(m)
    assert m.notes == ()  # no 'unknown keyword \ufeff'


def test_negative_indices_groups_smoothing_and_materials(tmp_path):
    text = "mtllib NAME.mtl\ng left\nusemtl A\ns 1\n"
    for q in QUADS:
        text += "".join(f"v {V[k][0]:.9g} {V[k][1]:.9g} {V[k][2]:.9g}\nvt {UV[k][0]:.9g} {UV[k][1]:.9g}\n" for k in q)
        text += "f -4/-4 -3/-3 -2/-2 -1/-1\n"
    m = _read(tmp_path, "neg", text, mtl="newmtl A\nmap_Kd skin.png\n")
    assert m.n_vertices == 4 * len(QUADS)
    _same_plane(m)


def test_meshlab_vertex_colours_three_component_vt_normals_only_corners_and_lines(tmp_path):
    text = ("".join(f"v {x:.9g} {y:.9g} {z:.9g} 0.5 0.25 1\n" for x, y, z in V)
            + "".join(f"vt {u:.9g} {v:.9g} 0\n" for u, v in UV) + "vn 0 0 1\n"
            + "".join("f " + " ".join(f"{i + 1}//1" for i in q) + "\n" for q in QUADS) + "l 1 2 3\n")
    m = _read(tmp_path, "meshlab", text, mtl=None)
    _same_plane(m, uv=False)
    np.testing.assert_allclose(m.colors, np.tile([0.5, 0.25, 1.0], (len(V), 1)))
    assert m.notes == ("1 'l' elements ignored (not triangles)",)


@pytest.mark.parametrize("map_kd, note", [
    ("textures\\skin.png", "textures\\skin.png taken as skin.png beside the mesh (a path of the machine it was "
                           "exported on)"),
    ("C:\\Users\\me\\scan\\skin.png", "C:\\Users\\me\\scan\\skin.png taken as skin.png beside the mesh (a path "
                                      "of the machine it was exported on)"),
    ("-s 1 1 1 -o 0 0 skin.png", None),
])
def test_windows_paths_and_map_options(tmp_path, map_kd, note):
    m = _read(tmp_path, "win", BLENDER, mtl=f"newmtl Material\nmap_Kd {map_kd}\n")
    _same_plane(m)
    assert m.notes == ((note,) if note else ())


def test_lower_case_mtl_keywords_and_an_mtllib_with_spaces(tmp_path):
    text = BLENDER.replace("mtllib NAME.mtl", "mtllib my scan.mtl")
    m = _read(tmp_path, "spaces", text, mtl="NewMtl Material\nmap_kd skin.png\n", mtl_name="my scan.mtl")
    _same_plane(m)


def test_a_statement_continued_with_a_backslash(tmp_path):
    faces = "".join("f " + " ".join(f"{i + 1}/{i + 1}" for i in q[:2]) + " \\\n   "
                    + " ".join(f"{i + 1}/{i + 1}" for i in q[2:]) + "\n" for q in QUADS)
    m = _read(tmp_path, "cont", "mtllib NAME.mtl\n" + VL + VTL + "usemtl Material\n" + faces)
    _same_plane(m)


def test_latin1_comments_tabs_and_homogeneous_w(tmp_path):
    text = ("# caf\xe9\n" + "".join(f"v\t{x:.9g}\t{y:.9g}\t{z:.9g}\t1.0\n" for x, y, z in V)
            + "".join("f\t" + "\t".join(str(i + 1) for i in q) + "\n" for q in QUADS)).encode("latin-1")
    m = _read(tmp_path, "latin", text, mtl=None)
    _same_plane(m, uv=False)
    assert m.colors is None
