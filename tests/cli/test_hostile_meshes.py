"""Issue 25: mesh files as hostile as captures, through ``flatscan flatten`` (exit code, message, tree kept)."""

from __future__ import annotations

import json
import os
import shutil

import pytest

from flatscan.cli import main
from tests.cli.hostile import changed, snapshot
from tests.sources.mesh.planes import textured_plane, write_texture

FAST = ["--landmarks", "12"]


@pytest.fixture(autouse=True)
def _fast_config(tmp_path):
    (tmp_path / "fast.yaml").write_text("outputs: [metrics, flat_texture]\nmetrics: {pair_samples: 200}\n")


def _flatten(tmp_path, obj, *extra):
    cfg = tmp_path / "fast.yaml"
    return main(["flatten", str(obj), "--out", str(tmp_path / "out"), "--config", str(cfg), *FAST, *extra])


def _refused(tmp_path, capsys, obj, message):
    before = snapshot(tmp_path)
    assert _flatten(tmp_path, obj) == 2  # refused as given (flatten exits 2 for a refused input)
    err = capsys.readouterr().err
    assert err.strip().endswith(message), err
    assert changed(before, snapshot(tmp_path)) == [] and not (tmp_path / "out").exists()


HINT = ("copy the file beside the mesh, or allow it with `allow_outside_paths: true` in the batch config "
        "(flatscan flatten --allow-outside-paths)")


def test_mtllib_up_the_tree_is_refused(tmp_path, capsys):
    obj = textured_plane(tmp_path / "m", mtllib="../../../../../../../../etc/passwd")
    _refused(tmp_path, capsys, obj, f"{obj}:1: mtllib ../../../../../../../../etc/passwd leads outside the "
                                    f"mesh's folder {obj.parent} (it resolves to /etc/passwd); {HINT}")


def test_an_mtl_linked_out_of_the_folder_is_refused(tmp_path, capsys):
    obj = textured_plane(tmp_path / "m", mtllib="link.mtl")
    (tmp_path / "elsewhere.mtl").write_text("newmtl skin\nmap_Kd skin.png\n")
    (obj.parent / "link.mtl").symlink_to(tmp_path / "elsewhere.mtl")
    _refused(tmp_path, capsys, obj, f"{obj}:1: mtllib link.mtl leads outside the mesh's folder {obj.parent} "
                                    f"(it resolves to {tmp_path / 'elsewhere.mtl'}); {HINT}")


def test_map_kd_absolute_is_refused_unopened(tmp_path, capsys):
    obj = textured_plane(tmp_path / "m", map_kd="/etc/shadow")
    _refused(tmp_path, capsys, obj, f"{obj.parent / 'plane.mtl'}:3: map_Kd /etc/shadow leads outside the mesh's "
                                    f"folder {obj.parent} (it resolves to /etc/shadow); {HINT}")


def test_map_kd_up_one_folder_is_refused_then_allowed_and_recorded(tmp_path, capsys):
    write_texture(tmp_path / "outside.png", rgb=(10, 200, 30))
    obj = textured_plane(tmp_path / "m", map_kd="../outside.png")
    _refused(tmp_path, capsys, obj, f"{obj.parent / 'plane.mtl'}:3: map_Kd ../outside.png leads outside the "
                                    f"mesh's folder {obj.parent} (it resolves to {tmp_path / 'outside.png'}); {HINT}")
    before = snapshot(tmp_path)
    assert _flatten(tmp_path, obj, "--allow-outside-paths") == 0
    assert changed(before, snapshot(tmp_path), own="out") == []
    mf = json.loads((tmp_path / "out" / "metrics.json").read_text())["mesh_file"]
    assert mf["resolved_paths"] == {"mesh": str(obj), "mtl": str(obj.parent / "plane.mtl"),
                                    "texture": str(tmp_path / "outside.png")}
    assert json.loads((tmp_path / "out" / "metrics.json").read_text())["texture"]["source"] == "texture"


def test_a_batch_refuses_it_unless_it_allows_outside_paths(tmp_path, capsys):
    write_texture(tmp_path / "outside.png")
    obj = textured_plane(tmp_path / "m", map_kd="../outside.png")
    cfg = tmp_path / "batch.yaml"
    body = ("scans: [m/plane.obj]\nout: o\nexecutor: serial\n"
            "defaults: {outputs: [metrics], metrics: {pair_samples: 200}, landmarks: {count: 12}}\n")
    cfg.write_text(body)
    before = snapshot(tmp_path)
    assert main(["run", str(cfg)]) == 1
    assert "map_Kd ../outside.png leads outside the mesh's folder" in capsys.readouterr().err
    assert changed(before, snapshot(tmp_path), own="o") == []
    cfg.write_text(body + "allow_outside_paths: true\n")
    assert main(["run", str(cfg), "--force"]) == 0
    mf = json.loads((tmp_path / "o" / "plane" / "metrics.json").read_text())["mesh_file"]
    assert mf["resolved_paths"]["texture"] == str(tmp_path / "outside.png")


def _metrics(tmp_path):
    return json.loads((tmp_path / "out" / "metrics.json").read_text())


def test_a_plane_with_an_unwelded_seam_is_flattened_whole(tmp_path):
    from tests.sources.mesh.planes import obj_text, seamed_plane

    V, F = seamed_plane(20, 20, seam=10)
    obj = tmp_path / "m" / "seam.obj"
    obj.parent.mkdir()
    obj.write_text(obj_text(V, F))
    before = snapshot(tmp_path)
    assert _flatten(tmp_path, obj) == 0
    assert changed(before, snapshot(tmp_path), own="out") == []
    m = _metrics(tmp_path)
    assert m["summary"]["n_vertices"] == 400 and m["surface"]["dropped_component_sizes"] == []
    assert m["mesh_file"]["clean_report"]["welded_vertices"] == 20
    assert m["quality"]["verdict"] == "ok", m["quality"]["reasons"]


def test_two_equal_disks_keep_one_with_a_warning_naming_the_share(tmp_path):
    from tests.sources.mesh.planes import obj_text, plane_grid, triangles

    V, quads, _ = plane_grid(12, 12)
    F = triangles(quads)
    obj = tmp_path / "m" / "twice.obj"
    obj.parent.mkdir()
    obj.write_text(obj_text(list(V) + list(V), F + [[a + len(V), b + len(V), c + len(V)] for a, b, c in F]))
    assert _flatten(tmp_path, obj) == 0
    q = _metrics(tmp_path)["quality"]
    assert q["verdict"] == "warning" and q["dropped_fraction"] == 0.5
    assert ("dropped: 50.0 % of the vertices (144 of 288) lie in 1 separate piece left out of the flattening "
            "(limit 5 %); only the largest is flattened") in q["reasons"]


def test_a_quad_mesh_with_a_t_junction_octagon_has_no_hole(tmp_path):
    from tests.sources.mesh.planes import obj_text, plane_with_octagon

    V, polys, centre, UV = plane_with_octagon()
    obj = tmp_path / "m" / "octagon.obj"
    obj.parent.mkdir()
    obj.write_text(obj_text(V, polys, UV))
    before = snapshot(tmp_path)
    assert _flatten(tmp_path, obj) == 0
    assert changed(before, snapshot(tmp_path), own="out") == []
    m = _metrics(tmp_path)
    assert m["surface"]["boundary_loops"] == 1 and m["quality"]["verdict"] == "ok", m["quality"]
    assert m["summary"]["n_vertices"] == 80 and m["summary"]["n_triangles"] == 2 * (64 - 4) + 6  # the centre unused
    assert m["mesh_file"]["clean_report"]["degenerate_triangles"] == 0
    assert ("1 polygons with collinear corners or concave triangulated by ear clipping (a fan would make zero-area "
            "or overlapping triangles)") in m["mesh_file"]["notes"]


def test_a_plane_with_every_third_triangle_reversed_is_repaired(tmp_path):
    from tests.sources.mesh.planes import obj_text, plane_grid, triangles

    V, quads, UV = plane_grid(20, 20)
    F = [t if k % 3 else [t[0], t[2], t[1]] for k, t in enumerate(triangles(quads))]
    obj = tmp_path / "m" / "reversed.obj"
    obj.parent.mkdir()
    obj.write_text(obj_text(V, F, UV))
    before = snapshot(tmp_path)
    assert _flatten(tmp_path, obj) == 0
    assert changed(before, snapshot(tmp_path), own="out") == []
    m = _metrics(tmp_path)
    report = m["mesh_file"]["clean_report"]
    assert report["inconsistent_edges"] > 400 and report["reoriented_triangles"] == 722 // 3 + 1
    assert m["summary"]["foldovers"] == 0 and m["quality"]["verdict"] == "ok", m["quality"]
    assert m["distortion"]["stretch_l2"] < 1.01


@pytest.mark.parametrize("missing", ["mtl", "texture"])
def test_a_missing_mtl_or_texture_is_said_on_stderr_and_in_the_verdict(tmp_path, capsys, missing):
    obj = textured_plane(tmp_path / "m")
    gone = obj.parent / ("plane.mtl" if missing == "mtl" else "skin.png")
    gone.unlink()
    assert _flatten(tmp_path, obj) == 0
    err = capsys.readouterr().err
    said = (f"{gone} (mtllib, plane.obj:1) not found" if missing == "mtl"
            else f"{gone} (the texture map_Kd) not found") + ": the flat texture shows grey shading instead"
    assert f"flatscan flatten: warning: {said}" in err, err
    m = _metrics(tmp_path)
    assert m["quality"]["verdict"] == "warning" and m["quality"]["reasons"] == [said]
    assert m["texture"]["source"] == "shading"
    from flatscan.cli import main as cli
    assert cli(["report", str(tmp_path / "out")]) == 0
    import html

    assert html.escape(said) in (tmp_path / "out" / "report.html").read_text()


@pytest.mark.parametrize("frames", ["[m/plane.obj, m/plane.obj]", "m/*.obj"])
def test_a_mesh_file_as_a_sequence_frame_is_told_it_is_not_supported(tmp_path, capsys, frames):
    textured_plane(tmp_path / "m")
    cfg = tmp_path / "seq.yaml"
    cfg.write_text(f"sequence: {frames}\nout: o\n")
    before = snapshot(tmp_path)
    assert main(["sequence", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert ("sequence frames are range captures (scan folders with a scan.yaml), mesh files are not supported as "
            "frames: flatten each with `flatscan flatten MESH --out ...` or list them under a batch's `scans:`") in err
    assert "has no scan.yaml" not in err and "matches no scan folder" not in err
    assert changed(before, snapshot(tmp_path)) == []


def test_a_batch_out_beside_a_mesh_file_is_accepted_as_flatten_accepts_it(tmp_path, capsys):
    obj = textured_plane(tmp_path / "m")
    cfg = tmp_path / "batch.yaml"
    cfg.write_text("scans: [m/plane.obj]\nout: m/out\nexecutor: serial\n"
                   "defaults: {outputs: [metrics], metrics: {pair_samples: 200}, landmarks: {count: 12}}\n")
    before = snapshot(tmp_path)
    assert main(["validate", str(cfg)]) == 0
    assert main(["run", str(cfg)]) == 0
    assert (obj.parent / "out" / "plane" / "metrics.json").is_file()
    assert changed(before, snapshot(tmp_path), own="m/out") == []
    cfg.write_text(cfg.read_text().replace("out: m/out", "out: m/plane.obj"))
    assert main(["validate", str(cfg)]) == 2  # the mesh file itself still is an input
    assert "is the input" in capsys.readouterr().err


@pytest.mark.parametrize("which", ["mesh", "mtl", "texture"])
def test_a_fifo_mesh_mtl_or_texture_is_refused_not_waited_on_or_called_missing(tmp_path, capsys, which):
    obj = textured_plane(tmp_path / "m")
    fifo = {"mesh": tmp_path / "m" / "f.obj", "mtl": obj.parent / "plane.mtl", "texture": obj.parent / "skin.png"}[which]
    fifo.unlink(missing_ok=True)
    os.mkfifo(fifo)
    before = snapshot(tmp_path)
    assert _flatten(tmp_path, fifo if which == "mesh" else obj) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.endswith(f"{fifo}: not a regular file (a FIFO); only regular files are read"), err
    assert changed(before, snapshot(tmp_path)) == []


def test_several_textures_name_the_flag_that_chooses_one(tmp_path, capsys):
    """Photogrammetry exports (several texture atlases): the hint names --texture, not a Python argument."""
    from tests.sources.mesh.planes import obj_text, plane_grid, triangles

    V, quads, UV = plane_grid(6, 6)
    F = triangles(quads)
    folder = tmp_path / "m"
    folder.mkdir()
    for name in ("a.png", "b.png"):
        write_texture(folder / name)
    (folder / "two.mtl").write_text("newmtl A\nmap_Kd a.png\nnewmtl B\nmap_Kd b.png\n")
    text = obj_text(V, [], UV, head=["mtllib two.mtl"]).rstrip("\n").split("\n")
    text += ["usemtl A"] + ["f " + " ".join(f"{i + 1}/{i + 1}" for i in f) for f in F[:25]]
    text += ["usemtl B"] + ["f " + " ".join(f"{i + 1}/{i + 1}" for i in f) for f in F[25:]]
    (folder / "two.obj").write_text("\n".join(text) + "\n")
    assert _flatten(tmp_path, folder / "two.obj") == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.endswith("the faces use 2 textures (a.png, b.png); only one texture per mesh is supported "
                        "(choose one with --texture FILE; in a batch: mesh_options: {texture: FILE})"), err
    assert _flatten(tmp_path, folder / "two.obj", "--texture", str(folder / "b.png")) == 0
