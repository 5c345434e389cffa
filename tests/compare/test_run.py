"""Tests of flatscan.compare: the expected facts of the comparison on a cylinder and a face-like capture."""

from __future__ import annotations

import csv

import cv2
import numpy as np
import pytest

from flatscan.cli import main
from flatscan.compare import FLATSCAN_METHODS, METHODS, compare_methods, comparison_rows, format_table
from flatscan.config.settings import settings_from
from flatscan.sources.range import capture_from_sidecar, read_sidecar
from flatscan.core.mesh import triangulate_grid
from flatscan.synthetic import cylinder, face, write_scan_folder

SMALL = settings_from({"landmarks": {"grid": [8, 8]}, "metrics": {"pair_samples": 2000}})
TUTTE = ("tutte-circle", "tutte-convex")


def capture_mesh(scan, folder):
    cap = capture_from_sidecar(read_sidecar(write_scan_folder(scan, folder)))
    return triangulate_grid(cap.points, cap.mask, footprint=cap.footprint)


@pytest.fixture(scope="module")
def cylinder_cmp(tmp_path_factory):
    mesh = capture_mesh(cylinder(40), tmp_path_factory.mktemp("cyl") / "cylinder")
    return mesh, compare_methods(mesh, SMALL)


@pytest.fixture(scope="module")
def face_cmp(tmp_path_factory):
    mesh = capture_mesh(face(40), tmp_path_factory.mktemp("face") / "face")
    return mesh, compare_methods(mesh, SMALL)


def metric(cmp, key):
    return {r.name: r.metrics[key] for r in cmp.results}


def test_every_method_is_measured_on_the_same_pairs(cylinder_cmp):
    mesh, cmp = cylinder_cmp
    assert [r.name for r in cmp.results] == list(METHODS)
    assert len(cmp.landmark_vertex) == 64
    assert 1500 <= len(cmp.pair_i) <= 2000 and (cmp.pair_i != cmp.pair_j).all()
    assert np.isfinite(cmp.pair_delta).all() and (cmp.pair_delta > 0).all()
    for r in cmp.results:
        assert r.ST.shape == (mesh.n_vertices, 2) and np.isfinite(r.ST).all()
        assert r.metrics["seconds"] >= 0 and r.metrics["n_triangles"] == mesh.n_triangles
    # flatscan's variants count the shared geodesics in their time
    assert all(cmp[m].metrics["seconds"] >= cmp.geodesic_seconds for m in FLATSCAN_METHODS)


def test_cylinder_flatscan_is_isometric(cylinder_cmp):
    _, cmp = cylinder_cmp
    for m in ("classical+landmark", "classical+landmark+smacof"):
        assert cmp[m].metrics["stretch_l2"] == pytest.approx(1.0, abs=1e-6)
        assert cmp[m].metrics["stress1_pairs"] < 1e-6 and cmp[m].metrics["stress1_landmarks"] < 1e-6
    # the paper's bilinear patches are exact at the landmarks, close in between
    b = cmp["classical+bilinear"].metrics
    assert b["stress1_landmarks"] < 1e-6 and b["stretch_l2"] == pytest.approx(1.0, abs=0.05)


@pytest.mark.parametrize("which", ["cylinder", "face"])
def test_lscm_has_the_lowest_angle_distortion(which, cylinder_cmp, face_cmp):
    _, cmp = cylinder_cmp if which == "cylinder" else face_cmp
    angle = metric(cmp, "angle_distortion_mean_deg")
    others = min(v for k, v in angle.items() if k != "lscm")
    assert angle["lscm"] <= others + 1e-6  # on the developable cylinder several methods are exact
    if which == "face":
        assert angle["lscm"] < 0.5 * others


@pytest.mark.parametrize("which", ["cylinder", "face"])
def test_tutte_has_the_largest_area_distortion(which, cylinder_cmp, face_cmp):
    _, cmp = cylinder_cmp if which == "cylinder" else face_cmp
    area = metric(cmp, "area_distortion_mean")
    # among the flattenings (the raw (u, v) grid is a projection: no flattening at all)
    assert min(area[m] for m in TUTTE) > max(v for k, v in area.items() if k not in TUTTE + ("uv-grid",))


def test_face_flatscan_beats_tutte_and_lscm_on_stress(face_cmp):
    _, cmp = face_cmp
    s = metric(cmp, "stress1_pairs")
    assert s["classical+landmark"] < min(s["tutte-circle"], s["tutte-convex"], s["lscm"])
    assert s["classical+landmark+smacof"] <= s["classical+landmark"]


@pytest.mark.parametrize("which", ["cylinder", "face"])
def test_every_method_is_oriented_like_flatscan(which, cylinder_cmp, face_cmp):
    mesh, cmp = cylinder_cmp if which == "cylinder" else face_cmp
    A = np.c_[mesh.vertex_pixel[:, ::-1], np.ones(mesh.n_vertices)]
    for r in cmp.results:
        J = np.linalg.lstsq(A, r.ST, rcond=None)[0][:2]
        assert J[0, 0] > 0 and J[1, 1] > 0 and np.linalg.det(J) > 0, r.name


def test_table_lists_every_method(cylinder_cmp):
    _, cmp = cylinder_cmp
    text = format_table(comparison_rows(cmp))
    lines = text.splitlines()
    assert lines[0].split()[:4] == ["method", "L2", "L2_rest", "Linf"]
    assert [ln.split()[0] for ln in lines[1:1 + len(METHODS)]] == list(METHODS)
    notes = lines[1 + len(METHODS):]  # one per row whose stretch figures were set aside, then a legend
    noted = [r["method"] for r in comparison_rows(cmp) if r["stretch_note"]]
    assert [ln.split(":")[0] for ln in notes[:len(noted)]] == noted
    assert len(notes) == (len(noted) + 1 if noted else 0)


def test_a_stretch_carried_by_collapsed_triangles_is_no_figure(cylinder_cmp):
    # 35 slivers made the classical+landmark row of a real scene read L2 = 1.09e+12: as in metrics.json,
    # such a figure is set aside (NaN, with a note) and the L2 over the other triangles is given.
    from flatscan.compare.run import _measure

    mesh, cmp = cylinder_cmp
    surface = cmp.mesh
    good = cmp["classical+landmark"]
    ST = good.ST.copy()
    a, b, c = surface.F[len(surface.F) // 2]
    ST[c] = ST[a] + 1e-9 * (ST[b] - ST[a])  # the triangle collapses to a sliver of ~1e-9 of its area
    pairs = (cmp.pair_i, cmp.pair_j, cmp.pair_delta)
    D = np.linalg.norm(ST[cmp.landmark_vertex][:, None] - ST[cmp.landmark_vertex][None], axis=-1)
    row = _measure(surface, ST, cmp.landmark_vertex, D, pairs, 0.0, 1e-3)
    assert np.isnan(row["stretch_l2"]) and "collapsed triangles" in row["stretch_note"]
    assert row["stretch_l2_uncollapsed"] == pytest.approx(good.metrics["stretch_l2"], rel=0.01)
    assert good.metrics["stretch_note"] == "" and good.metrics["stretch_l2_uncollapsed"] == pytest.approx(
        good.metrics["stretch_l2"], rel=1e-6)
    text = format_table([{"method": "m", **row}])
    assert text.splitlines()[-2].startswith("m: stretch ") and "L2_rest" in text.splitlines()[-1]


def test_methods_validation(cylinder_cmp):
    mesh, _ = cylinder_cmp
    with pytest.raises(ValueError, match="methods: unknown 'floater'; choose from classical"):
        compare_methods(mesh, SMALL, methods=["lscm", "floater"])
    with pytest.raises(ValueError, match="methods: expected at least one method"):
        compare_methods(mesh, SMALL, methods=[])
    with pytest.raises(ValueError, match="methods: a method is listed twice"):
        compare_methods(mesh, SMALL, methods=["lscm", "lscm"])
    with pytest.raises(ValueError, match="mesh: expected a GridMesh, got tuple"):
        compare_methods((mesh.V, mesh.F), SMALL)


def test_compare_cli_writes_table_and_figure(tmp_path, capsys):
    scan = write_scan_folder(cylinder(40), tmp_path / "cyl")
    (tmp_path / "small.yaml").write_text("landmarks: {grid: 8}\nmetrics: {pair_samples: 1000}\n")
    out = tmp_path / "out"
    assert main(["compare", str(scan), "--out", str(out), "--config", str(tmp_path / "small.yaml"),
                 "--methods", "classical+landmark", "tutte-circle", "lscm"]) == 0
    printed = capsys.readouterr().out
    assert "classical+landmark" in printed and "tutte-circle" in printed
    with open(out / "compare.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["method"] for r in rows] == ["classical+landmark", "tutte-circle", "lscm"]
    assert float(rows[0]["stretch_l2"]) == pytest.approx(1.0, abs=1e-6)
    assert float(rows[1]["area_distortion_mean"]) > 0.05
    img = cv2.imread(str(out / "compare.png"))
    assert img is not None and img.shape[1] >= 3 * 300 and img.std() > 20
    assert (out / "compare.json").is_file()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".tmp-")] == []  # atomic


def test_compare_cli_rejects_unknown_method(tmp_path, capsys):
    scan = write_scan_folder(cylinder(20), tmp_path / "cyl")
    with pytest.raises(SystemExit):
        main(["compare", str(scan), "--out", str(tmp_path / "o"), "--methods", "floater"])
    assert "invalid choice: 'floater'" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_compare_follows_the_multiresolution_path(cylinder_cmp):
    mesh, _ = cylinder_cmp
    s = settings_from({"geodesic": {"max_vertices": 500}}, base=SMALL)
    cmp = compare_methods(mesh, s, methods=["classical+landmark", "classical+bilinear", "lscm"])
    assert len(cmp.landmark_vertex) == 64 and cmp.landmark_vertex.max() < mesh.n_vertices
    for r in cmp.results:
        assert r.ST.shape == (mesh.n_vertices, 2)
    m = cmp["classical+landmark"].metrics
    assert m["stress1_pairs"] < 0.01 and m["stretch_l2"] == pytest.approx(1.0, abs=0.02)


def test_compare_cli_takes_a_scan_from_a_batch_config(tmp_path, capsys):
    data = write_scan_folder(cylinder(30), tmp_path / "data")
    (data / "scan.yaml").unlink()  # described inline by the batch config, as for read-only captures
    cfg = tmp_path / "batch.yaml"
    dx = 2 * 0.1 * np.sin(np.radians(70)) / 29
    cfg.write_text(f"scans:\n  - path: data\n    name: cyl\n    sidecar:\n      range: range.exr\n"
                   f"      texture: texture.png\n      camera: {{pixel_pitch: [{dx}, {dx}]}}\n"
                   f"out: out\ndefaults:\n  landmarks: {{grid: 6}}\n  metrics: {{pair_samples: 500}}\n")
    out = tmp_path / "cmp"
    assert main(["compare", "cyl", "--batch", str(cfg), "--out", str(out), "--methods", "classical+landmark",
                 "lscm"]) == 0
    with open(out / "compare.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["method"] for r in rows] == ["classical+landmark", "lscm"]
    assert float(rows[0]["stress1_landmarks"]) < 1e-3
    assert main(["compare", "nope", "--batch", str(cfg), "--out", str(out)]) == 2
    assert "no scan named 'nope' (the config has cyl)" in capsys.readouterr().err


def test_stress_is_reported_at_both_scales_as_in_metrics_json(cylinder_cmp, face_cmp):
    # compare.csv and metrics.json measure Stress-1 the same way: the map's own metres, and after the
    # least-squares scale (never larger); on the cylinder flatscan's map is metric, so both agree.
    for _, cmp in (cylinder_cmp, face_cmp):
        for r in cmp.results:
            m = r.metrics
            for key in ("stress1_landmarks", "stress1_pairs"):
                assert m[key + "_best_scale"] <= m[key] + 1e-15, (r.name, key)
    m = cylinder_cmp[1]["classical+landmark"].metrics
    assert m["stress1_pairs_best_scale"] == pytest.approx(m["stress1_pairs"], abs=1e-9)


def test_injective_row_on_a_surface_refined_on_its_coarse_level(tmp_path):
    # Over injective.max_vertices with a level within it: flatscan flatten refines the level's map, then
    # upsamples; the comparison's row must do the same (it used to fail with an AttributeError).
    from flatscan.compare.run import INJECTIVE
    from flatscan.core.flatten import flatten, geodesic_level
    from flatscan.core.geodesic import make_solver

    mesh = capture_mesh(face(60), tmp_path / "face")
    s = settings_from({"geodesic": {"max_vertices": 1200}, "injective": {"max_vertices": 2000}}, base=SMALL)
    assert mesh.n_vertices > 2000
    cmp = compare_methods(mesh, s, methods=["classical+landmark", INJECTIVE])
    row = cmp[INJECTIVE].metrics
    assert row["status"] == "ok" and row["foldovers"] == 0
    surface = cmp.mesh  # the cleaned surface every method ran on
    level = geodesic_level(surface, s)
    assert level is not None and level.mesh.n_vertices <= 2000
    want = flatten(surface, settings_from({"refine": "injective"}, base=s),
                   make_solver(s.geodesic.method, level.mesh.V, level.mesh.F), level=level)
    assert want.refinement.on == "geodesic level"
    np.testing.assert_allclose(cmp[INJECTIVE].ST, want.ST, rtol=0, atol=1e-9 * np.ptp(want.ST))
