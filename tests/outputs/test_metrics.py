"""Tests of the metrics.json schema: round trip, versions, key-path errors, the input-specific sections."""

from __future__ import annotations

import dataclasses
import json

import pytest

from flatscan.outputs import metrics as M


def example(kind: str = "mesh") -> M.Metrics:
    summary = M.Summary(scan="s", input=kind, n_vertices=100, n_triangles=180, n_landmarks=20,
                        stress1_landmarks=0.01, stress1_pairs=0.02, spectrum_share=0.9, negative_mass=0.01,
                        foldovers=0, flat_texture_size=(64, 80), geodesic_step=1 if kind == "range" else None,
                        seconds=1.5)
    grid = M.GridInfo(capture=M.CaptureInfo(grid=(10, 10), valid_pixels=100, depth_range_m=(0.5, 0.6),
                                            footprint_median_m=0.001)) if kind == "range" else None
    mesh = M.MeshFileInfo(file="a.obj", format="obj", vertices=103, triangles=181, polygons=181, units_m=0.001,
                          cut_plane=(0.0, 0.0, 1.0, 0.5)) if kind == "mesh" else None
    return M.Metrics(
        summary=summary, surface=M.SurfaceCounts(vertices=100, triangles=180, components=2,
                                                 dropped_component_sizes=(3,)),
        cleaning=M.CleaningCounts(dropped_components=1, cut_plane_triangles=1 if kind == "mesh" else None),
        landmarks=M.LandmarkInfo(count=20, kind="farthest points"),
        mds=M.Mds(eigenvalues=(3.0, 2.0, 0.1), spectrum_share=0.9, negative_mass=0.01, refine="smacof",
                  smacof=M.Smacof(stress1_before=0.03, stress1_after=0.02, iterations=12, converged=True)),
        stress1=M.Stress1(landmark_pairs=0.01, vertex_pairs=0.02, vertex_pairs_count=1000, seed=0),
        distortion=M.Distortion(stretch_l2=None, stretch_linf=None, area_distortion_mean=0.1,
                                area_distortion_p95=0.2, angle_distortion_mean_deg=1.0,
                                angle_distortion_p95_deg=2.0, conformal_mean=1.1, conformal_p95=1.2, foldovers=0,
                                scale=1.0, n_triangles=180, n_degenerate=0, collapsed_triangles=3,
                                collapsed_area_fraction=0.001, stretch_note="not finite (3 collapsed triangles)"),
        texture=M.TextureInfo(source="shading", pixel_size_m=0.001, size=(64, 80), bounds_st_m=(0, 0, 0.08, 0.064),
                              foldover_triangles=0),
        quality=M.Quality(verdict="warning", reasons=("x",)), settings={"refine": "smacof"},
        seconds={"total": 1.5}, grid=grid, mesh_file=mesh)


@pytest.mark.parametrize("kind", ["range", "mesh"])
def test_round_trip_through_json(kind):
    m = example(kind)
    doc = json.loads(json.dumps(m.to_dict()))
    assert list(doc)[0] == "schema_version" and doc["schema_version"] == M.SCHEMA_VERSION == 3
    assert M.Metrics.from_dict(doc) == m
    assert ("geodesic_step" in doc["summary"]) == (kind == "range")  # a grid-only column
    assert (doc["grid"] is None) == (kind == "mesh") and (doc["mesh_file"] is None) == (kind == "range")


def test_non_finite_values_are_written_as_null():
    m = example()
    m = dataclasses.replace(m, stress1=dataclasses.replace(m.stress1, vertex_pairs=float("inf")))
    assert m.to_dict()["stress1"]["vertex_pairs"] is None


def test_documents_that_do_not_follow_the_schema_are_refused_by_key_path():
    doc = example().to_dict()
    cases = [
        ({**doc, "schema_version": 4}, "schema_version 4 is not supported; this flatscan reads version 3; "
                                       "run the scan again"),
        ({**doc, "schema_version": [2]}, "schema_version [2] is not supported; this flatscan reads version 3; "),
        ({k: v for k, v in doc.items() if k != "schema_version"},
         "no schema_version: written by a flatscan older than the metrics schema (version 1); "
         "this flatscan reads version 3, run the scan again"),
        ({**doc, "extra": 1}, "metrics.json: unknown key 'extra' (expected one of summary, "),
        ({**doc, "surface": {**doc["surface"], "vertices": "many"}}, "surface.vertices: expected int, got str"),
        ({**doc, "mds": {**doc["mds"], "smacof": {**doc["mds"]["smacof"], "converged": 1}}},
         "mds.smacof.converged: expected bool, got int"),
        ({**doc, "quality": {"reasons": []}}, "quality.verdict: missing"),
        ({**doc, "texture": {**doc["texture"], "pixel_size_m": None}}, "texture.pixel_size_m: expected a value, got null"),
    ]
    for bad, message in cases:
        with pytest.raises(M.MetricsSchemaError) as err:
            M.Metrics.from_dict(bad)
        assert str(err.value).startswith(message), str(err.value)
    with pytest.raises(M.MetricsSchemaError, match="^expected a JSON object, got list$"):
        M.Metrics.from_dict([])


def test_the_input_decides_the_specific_section():
    m = example("mesh")
    with pytest.raises(ValueError, match="^grid: a range capture has a grid section and a mesh file has none$"):
        dataclasses.replace(m, summary=dataclasses.replace(m.summary, input="range"))
    with pytest.raises(ValueError, match="^summary.input: expected 'range' or 'mesh', got 'cad'$"):
        dataclasses.replace(m, summary=dataclasses.replace(m.summary, input="cad"))
    with pytest.raises(ValueError, match="^mesh_file: a mesh file has a mesh_file section"):
        dataclasses.replace(m, mesh_file=None)


def test_the_injective_refinement_round_trips():
    m = example()
    ref = M.Refinement(method="injective", start="untangled", iterations=40, untangle_iterations=2,
                       stress1_before=0.04, stress1_after=0.03, fold_free=True, folded_triangles=0, converged=True,
                       reason="relative energy decrease 5e-07 < tol 1e-06", landmarks=64, seconds=1.2)
    m = dataclasses.replace(m, mds=dataclasses.replace(m.mds, refine="injective", smacof=None, refinement=ref))
    doc = json.loads(json.dumps(m.to_dict()))
    assert doc["mds"]["refinement"]["start"] == "untangled"
    assert M.Metrics.from_dict(doc) == m


def test_a_version_2_document_is_refused_saying_what_version_3_added():
    doc = {k: v for k, v in example("range").to_dict().items() if k != "sequence"}
    with pytest.raises(M.MetricsSchemaError) as err:
        M.Metrics.from_dict({**doc, "schema_version": 2})
    assert str(err.value) == ("schema_version 2 is not supported; this flatscan reads version 3 (version 3 added the "
                              "'sequence' section (a sequence frame's motion into the reference plane; null for a "
                              "single scan), the 'atlas' section, mds.refinement.boundary_overlaps, "
                              "quality.dropped_fraction and mesh_file.resolved_paths); run the scan again")
    assert M.Metrics.from_dict({**doc, "schema_version": 3}).sequence is None  # the section is optional


def test_a_sequence_frame_round_trips_and_its_section_is_checked():
    m = dataclasses.replace(example("range"), sequence=M.SequenceAlignment(
        reference="frame_000", angle_deg=-12.5, shift_st_m=(0.001, -0.002), residual=True, status="ok",
        ecc_before=0.7, ecc_after=0.98, own_bounds_st_m=(-0.05, -0.04, 0.05, 0.06), own_size=(100, 100)))
    doc = json.loads(json.dumps(m.to_dict()))
    assert doc["sequence"]["rule"].startswith("st_ref = R(angle) st_own + shift")
    assert M.Metrics.from_dict(doc) == m
    bad = {**doc, "sequence": {**doc["sequence"], "angle": 1.0}}
    with pytest.raises(M.MetricsSchemaError, match="^sequence: unknown key 'angle' "):
        M.Metrics.from_dict(bad)
    bad = {**doc, "sequence": {k: v for k, v in doc["sequence"].items() if k != "own_size"}}
    with pytest.raises(M.MetricsSchemaError, match="^sequence.own_size: missing$"):
        M.Metrics.from_dict(bad)


def test_the_capture_texture_coverage_is_a_share():
    m = example("range")
    cap = dataclasses.replace(m.grid.capture, texture_coverage=0.99)
    m = dataclasses.replace(m, grid=dataclasses.replace(m.grid, capture=cap))
    assert M.Metrics.from_dict(json.loads(json.dumps(m.to_dict()))).grid.capture.texture_coverage == 0.99
