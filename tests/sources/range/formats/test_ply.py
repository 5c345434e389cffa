"""Cyberware/Stanford range-grid PLY: the grid, the row order, the counts and the errors."""

from __future__ import annotations

import numpy as np
import pytest
from plyfile import PlyData, PlyElement

from flatscan.sources.range import read_capture
from flatscan.sources.range.formats.ply import read_range_grid_ply


def write_range_grid(path, xyz, index, *, text=True, info=True, rows=None, cols=None):
    """A range-grid PLY: ``index`` (rows, cols) of vertex ids (-1 = no sample), file row 0 first."""
    rows = index.shape[0] if rows is None else rows
    cols = index.shape[1] if cols is None else cols
    verts = np.array([tuple(p) for p in xyz], dtype=[("x", "f4"), ("y", "f4"), ("z", "f4")])
    lists = np.empty(index.size, dtype=object)
    for k, i in enumerate(index.ravel()):
        lists[k] = np.array([] if i < 0 else [i], dtype=np.int32)
    grid = np.empty(index.size, dtype=[("vertex_indices", object)])
    grid["vertex_indices"] = lists
    els = [PlyElement.describe(verts, "vertex"),
           PlyElement.describe(grid, "range_grid", val_types={"vertex_indices": "i4"},
                               len_types={"vertex_indices": "u1"})]
    obj_info = [f"num_cols {cols}", f"num_rows {rows}", "is_cyberware_data 1"] if info else []
    PlyData(els, text=text, obj_info=obj_info).write(str(path))


def _grid(rows=5, cols=7, holes=((1, 2), (3, 5), (4, 0))):
    index = np.arange(rows * cols).reshape(rows, cols)
    for r, c in holes:
        index[r, c] = -1
    ok = index >= 0
    index[ok] = np.arange(ok.sum())  # vertices numbered in file order, as the scanner writes them
    r, c = np.nonzero(ok)
    # a sine bump over a plane; y goes up with the file row (as in bun000.ply)
    xyz = np.stack([c * 0.001, r * 0.001, 0.5 + 0.01 * np.sin(c * 0.5) * np.cos(r * 0.3)], -1)
    return xyz.astype(np.float32), index


@pytest.mark.parametrize("text", [True, False])
def test_range_grid_points_counts_and_row_order(tmp_path, text):
    xyz, index = _grid()
    write_range_grid(tmp_path / "g.ply", xyz, index, text=text)
    data = read_range_grid_ply(tmp_path / "g.ply")
    assert data.shape == (5, 7) and data.depth is None
    ok = np.isfinite(data.points).all(-1)
    assert ok.sum() == len(xyz) == data.meta["vertices"] == data.meta["samples"]
    # row 0 of the result is the file's last row (the top of the scan)
    np.testing.assert_array_equal(ok, index[::-1] >= 0)
    np.testing.assert_array_equal(data.points[ok], xyz[index[::-1][ok]].astype(np.float64))
    assert np.all(np.diff(np.nanmean(data.points[..., 1], axis=1)) < 0)  # y falls down the rows
    # the same points, as a set
    got, want = data.points[ok], xyz.astype(np.float64)
    np.testing.assert_array_equal(got[np.lexsort(got.T)], want[np.lexsort(want.T)])


def test_range_grid_capture_needs_no_camera(make_scan, tmp_path):
    xyz, index = _grid()
    scan = make_scan(sidecar="range: g.ply\n")
    write_range_grid(scan / "g.ply", xyz, index)
    cap = read_capture(scan)
    assert cap.meta["range_kind"] == "ply_range_grid" and "camera" not in cap.meta
    assert cap.mask.sum() == len(xyz)
    np.testing.assert_allclose(np.nanmedian(cap.footprint), 0.001, rtol=0.2)
    scan = make_scan("mm", sidecar="range: g.ply\ndepth_scale: 0.001\n")
    write_range_grid(scan / "g.ply", xyz * 1000, index)
    np.testing.assert_allclose(read_capture(scan).points, cap.points, rtol=1e-6)


def test_range_grid_errors(tmp_path):
    xyz, index = _grid()
    p = tmp_path / "g.ply"
    write_range_grid(p, xyz, index, info=False)
    with pytest.raises(ValueError, match=r"g.ply: range-grid PLY needs `obj_info num_rows` and `obj_info num_cols`$"):
        read_range_grid_ply(p)
    write_range_grid(p, xyz, index, rows=6)
    with pytest.raises(ValueError, match=r"g.ply: range_grid: expected num_rows x num_cols = 6 x 7 = 42 entries, got 35$"):
        read_range_grid_ply(p)
    bad = index.copy()
    bad[0, 0] = 99
    write_range_grid(p, xyz, bad)
    with pytest.raises(ValueError, match=r"g.ply: range_grid: vertex index out of range \(the file has 32 vertices\)$"):
        read_range_grid_ply(p)
    verts = np.array([(0.0, 0.0, 0.0)], dtype=[("x", "f4"), ("y", "f4"), ("z", "f4")])
    PlyData([PlyElement.describe(verts, "vertex")], text=True).write(str(p))
    with pytest.raises(ValueError, match=r"g.ply: not a range-grid PLY \(elements vertex; flatscan reads range "
                                         r"images: a PLY needs `element range_grid` and num_rows/num_cols\)$"):
        read_range_grid_ply(p)
    p.write_text("not a ply\n")
    with pytest.raises(ValueError, match=r"g.ply: not a readable PLY file"):
        read_range_grid_ply(p)
    with pytest.raises(FileNotFoundError, match=r"nope.ply: file not found$"):
        read_range_grid_ply(tmp_path / "nope.ply")


def test_real_bunny_range_grid(shared_scans):
    path = shared_scans / "stanford-bunny-rangegrid" / "bun000.ply"
    header = path.read_bytes()[:2000].decode("ascii", "replace")
    n_header = int(header.split("element vertex ")[1].split()[0])
    data = read_range_grid_ply(path)
    ok = np.isfinite(data.points).all(-1)
    assert data.shape == (400, 512)
    assert ok.sum() == n_header == 40256
    # the points themselves, read straight from the ASCII vertex lines
    xyz = np.loadtxt(path, skiprows=header[:header.index("end_header")].count("\n") + 1, max_rows=n_header)
    got = data.points[ok]
    np.testing.assert_array_equal(got[np.lexsort(got.T)], xyz[np.lexsort(xyz.T)].astype(np.float32).astype(np.float64))
    # row 0 is the top: the ears (high y) are in the first rows, the base in the last
    y = data.points[..., 1]
    rows = np.nonzero(ok.any(1))[0]
    assert np.nanmean(y[rows[:20]]) > 0.15 > 0.06 > np.nanmean(y[rows[-20:]])


def test_the_ascii_fast_path_reads_what_plyfile_reads(tmp_path):
    from flatscan.formats.plygrid import read_ascii_range_grid
    from flatscan.sources.range.formats.ply import _read_plyfile

    xyz, index = _grid()
    write_range_grid(tmp_path / "t.ply", xyz, index, text=True)
    fast = read_ascii_range_grid(tmp_path / "t.ply")
    assert fast is not None
    got, cells, lines = fast
    np.testing.assert_array_equal(got, xyz.astype(np.float64))
    np.testing.assert_array_equal(cells, index.ravel())
    assert "num_rows 5" in lines and "num_cols 7" in lines
    _, points, _, _, _, _ = _read_plyfile(tmp_path / "t.ply")
    np.testing.assert_array_equal(read_range_grid_ply(tmp_path / "t.ply").points, points)
    # binary files, and a cell with two indices, go to plyfile
    write_range_grid(tmp_path / "b.ply", xyz, index, text=False)
    assert read_ascii_range_grid(tmp_path / "b.ply") is None
    text = (tmp_path / "t.ply").read_bytes()
    head, body = text.split(b"end_header\n")
    lines = body.split(b"\n")
    lines[len(xyz)] = b"2 0 1"
    (tmp_path / "two.ply").write_bytes(head + b"end_header\n" + b"\n".join(lines))
    assert read_ascii_range_grid(tmp_path / "two.ply") is None
    with pytest.raises(ValueError, match="entries hold at most one vertex index, got one with 2"):
        read_range_grid_ply(tmp_path / "two.ply")


def test_bun000_reads_the_same_through_the_fast_path(shared_scans):
    from flatscan.sources.range.formats.ply import _read_plyfile

    path = shared_scans / "stanford-bunny-rangegrid" / "bun000.ply"
    data = read_range_grid_ply(path)
    _, points, index, _, rows, cols = _read_plyfile(path)
    assert data.shape == (rows, cols) == (400, 512) and data.meta["samples"] == 40256 == (index >= 0).sum()
    np.testing.assert_array_equal(data.points, points)
