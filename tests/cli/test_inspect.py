"""``flatscan inspect``."""

from __future__ import annotations

from flatscan import synthetic
from flatscan.cli import main


def test_inspect_prints_grid_and_mesh(tmp_path, capsys):
    scan = synthetic.write_scan_folder(synthetic.face(60), tmp_path / "f")
    assert main(["inspect", str(scan)]) == 0
    out = capsys.readouterr().out
    assert "grid        60 x 60 (rows x cols)" in out
    assert "components  1" in out


def test_inspect_missing_folder_exits_1(tmp_path, capsys):
    assert main(["inspect", str(tmp_path / "nope")]) == 1
    assert "flatscan inspect: error:" in capsys.readouterr().err


def test_inspect_reads_a_mesh_file_as_a_mesh(tmp_path, capsys):
    """Issue 25 item 12: a mesh file was read as a sidecar."""
    from tests.cli.hostile import changed, snapshot
    from tests.sources.mesh.planes import obj_text, seamed_plane

    V, F = seamed_plane(6, 6, seam=3)
    obj = tmp_path / "seam.obj"
    obj.write_text(obj_text(V, F, head=["mtllib gone.mtl"]))
    before = snapshot(tmp_path)
    assert main(["inspect", str(obj)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"mesh file   {obj} [obj]"
    assert "stored      42 vertices, 50 polygons -> 50 triangles" in out
    assert f"missing     {tmp_path / 'gone.mtl'} (mtllib, seam.obj:1) not found" in out
    assert "kept        36 vertices, 50 triangles, 1 boundary loop, Euler characteristic 1" in out
    assert "clean-up    6 coincident boundary vertices welded, joining 2 pieces into 1" in out
    assert changed(before, snapshot(tmp_path)) == []
