"""Batch config validation: every branch with its exact message, file and line."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from flatscan.batch.config import (
    BatchConfigError, ExecutorConfig, default_workers, load_batch_config, parse_batch_config,
)
from flatscan.config.loader import YamlError, loads_yaml
from flatscan.config.settings import LandmarkSettings, Settings

SIDECAR = "range: range.exr\ntexture: texture.png\ncamera: {pixel_pitch: [0.002, 0.002]}\n"


@pytest.fixture
def root(tmp_path):
    """scans/a, scans/b (sidecars only: validation opens no range file) and bare/ without one."""
    for name in ("a", "b"):
        (tmp_path / "scans" / name).mkdir(parents=True)
        (tmp_path / "scans" / name / "scan.yaml").write_text(SIDECAR)
    (tmp_path / "bare").mkdir()
    return tmp_path


def load(root: Path, text: str, **kw):
    path = root / "batch.yaml"
    path.write_text(text)
    return load_batch_config(path, **kw)


def problems(root: Path, text: str, **kw) -> list[str]:
    """The error's lines, with the temporary folder taken out of the paths."""
    with pytest.raises(BatchConfigError) as ei:
        load(root, text, **kw)
    return str(ei.value).replace(str(root) + "/", "").replace(str(root), ".").splitlines()


OK = "scans: [scans/a]\nout: out\n"


# --- a valid config ---------------------------------------------------------------------------------

def test_one_folder_may_hold_several_captures(root):
    # two frames in one folder, each its own scan through an inline sidecar
    cam = "      camera: {fx: 500, fy: 500, cx: 10, cy: 10}\n"
    cfg = load(root, "scans:\n"
                     "  - path: bare\n    name: frame-0\n    sidecar:\n      range: f0.png\n      depth_scale: 0.001\n" + cam +
                     "  - path: bare\n    name: frame-2\n    sidecar:\n      range: f2.png\n      depth_scale: 0.001\n" + cam + "out: out\n")
    assert [(j.name, j.source.range.name) for j in cfg.scans] == [("frame-0", "f0.png"), ("frame-2", "f2.png")]


def test_valid_config_resolves_paths_settings_and_executor(root):
    cfg = load(root, "scans:\n  - scans/*/\n  - path: bare\n    name: bare-scan\n    sidecar:\n"
                     "      range: r.exr\n      camera: {fx: 500, fy: 500, cx: 10, cy: 10}\n"
                     "    landmarks: {grid: 8}\nout: results\nexecutor: {type: serial}\n"
                     "defaults:\n  refine: smacof\n  landmarks: {grid: [5, 7]}\n")
    assert [j.name for j in cfg.scans] == ["a", "b", "bare-scan"]
    assert cfg.out == root / "results"
    assert cfg.executor == ExecutorConfig(type="serial")
    a, _, bare = cfg.scans
    assert a.folder == root / "scans" / "a" and not a.inline
    assert a.source.range == root / "scans" / "a" / "range.exr"
    assert a.settings == Settings(refine="smacof", landmarks=LandmarkSettings(grid=(5, 7)))
    assert bare.inline and bare.source.range == root / "bare" / "r.exr"
    assert bare.source.camera.fx == 500.0 and bare.source.name == "bare-scan"
    assert bare.settings == Settings(refine="smacof", landmarks=LandmarkSettings(grid=(8, 8)))  # entry over defaults
    assert cfg.defaults == Settings(refine="smacof", landmarks=LandmarkSettings(grid=(5, 7)))


def test_overrides_merge_over_scan_yaml_key_by_key(root):
    (root / "scans" / "a" / "scan.yaml").write_text(
        "range: range.exr\ncamera: {fx: 500, fy: 500, cx: 10, cy: 10}\ninvalid: {zero: false, max_depth: 2.0}\n")
    cfg = load(root, "scans:\n  - path: scans/a\n    camera: {fx: 600}\n    invalid: {max_depth: 1.5}\n"
                     "    depth_scale: 1.0e-3\nout: out\n")
    sc = cfg.scans[0].source
    assert (sc.camera.fx, sc.camera.fy, sc.camera.cx) == (600.0, 500.0, 10.0)
    assert (sc.invalid.zero, sc.invalid.max_depth) == (False, 1.5)
    assert sc.depth_scale == 0.001


def test_out_option_overrides_and_replaces_a_missing_out(root, tmp_path):
    assert load(root, OK, out=tmp_path / "elsewhere").out == tmp_path / "elsewhere"
    assert load(root, "scans: [scans/a]\n", out="rel").out == Path("rel").absolute()


def test_executor_forms_and_default_workers(root):
    assert load(root, OK).executor == ExecutorConfig()
    assert load(root, OK).executor.n_workers == default_workers() >= 1
    assert load(root, OK + "executor: serial\n").executor.type == "serial"
    ex = load(root, OK + "executor: {type: processes, workers: 3}\n").executor
    assert ex == ExecutorConfig(type="processes", workers=3) and ex.n_workers == 3
    if importlib.util.find_spec("distributed") is not None:
        ex = load(root, OK + "executor: {type: dask, address: tcp://10.0.0.5:8786}\n").executor
        assert ex == ExecutorConfig(type="dask", address="tcp://10.0.0.5:8786")
        assert load(root, OK + "executor: {type: dask, address: 'sched:8786'}\n").executor.address == "sched:8786"


def test_sidecar_file_paths_and_globs_of_sidecars(root):
    (root / "scans" / "a" / "second.yaml").write_text("name: a2\n" + SIDECAR)
    cfg = load(root, "scans:\n  - scans/a/second.yaml\n  - scans/b/*.yaml\nout: out\n")
    assert [(j.name, j.folder.name) for j in cfg.scans] == [("a2", "a"), ("b", "b")]


def test_glob_leaves_out_the_output_root(root):
    (root / "scans" / "results").mkdir()  # an output root among the scans has no scan.yaml
    cfg = load(root, "scans: [scans/*/]\nout: scans/results\n")
    assert [j.name for j in cfg.scans] == ["a", "b"]


def test_yaml_12_numbers_and_strings(root):
    cfg = load(root, "scans: [scans/a]\nout: no\ndefaults:\n  smacof: {tol: 1e-3}\n")
    assert cfg.out == root / "no"  # `no` is a string, not false
    assert cfg.defaults.smacof.tol == 0.001  # `1e-3` is a number


# --- the file as a whole ---------------------------------------------------------------------------------

def test_empty_file(root):
    assert problems(root, "# nothing\n") == [
        "batch.yaml: the file is empty: expected a mapping with `scans:` (see configs/reference.yaml)"]


def test_not_a_mapping(root):
    assert problems(root, "- scans/a\n") == ["batch.yaml:1: expected a mapping, got a list"]


def test_duplicate_keys_are_a_yaml_error(root):
    with pytest.raises(YamlError, match=r"batch\.yaml: line 3: duplicate key 'out' \(first given on line 2\)"):
        load(root, "scans: [scans/a]\nout: a\nout: b\n")


def test_missing_file_is_a_yaml_error(root):
    with pytest.raises(YamlError, match=r"nope\.yaml: file not found"):
        load_batch_config(root / "nope.yaml")


def test_unknown_top_level_key_names_the_closest(root):
    assert problems(root, "scan: [scans/a]\nout: out\n") == [
        "batch.yaml:1: scan: unknown key (did you mean `scans`?)",
        "batch.yaml:1: scans: required key is missing"]


def test_unknown_top_level_key_without_a_close_one_lists_the_keys(root):
    assert problems(root, OK + "zzz: 1\n") == [
        "batch.yaml:3: zzz: unknown key (valid keys: allow_outside_paths, defaults, executor, out, scans, "
        "storage_options)"]


def test_settings_at_top_level_belong_under_defaults(root):
    assert problems(root, OK + "landmarks: {grid: 10}\n") == [
        "batch.yaml:3: landmarks: `landmarks` is a setting: put it under `defaults:` (or in a scan entry)"]


def test_all_problems_together_in_line_order(root):
    (root / "scans" / "a" / "scan.yaml").write_text("range: range.exr\ncamera: {fx: abc, fy: 1, cx: 0, cy: 0}\n")
    assert problems(root, "scans:\n  - scans/a\n  - missing\nexecutor: {type: process}\n"
                          "defaults:\n  landmark: {grid: 5}\n") == [
        "batch.yaml:1: out: required key is missing (the output root; or give --out DIR)",
        "batch.yaml:3: scans[1]: 'missing' does not exist (looked for missing)",
        "batch.yaml:4: executor.type: expected one of `processes`, `serial`, `dask`, got 'process' "
        "(did you mean `processes`?)",
        "batch.yaml:6: defaults.landmark: unknown key (did you mean `landmarks`?)",
        "scans/a/scan.yaml:2: camera.fx: expected a positive number, got 'abc'"]


# --- executor --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("text, expected", [
    ("executor: proceses\n",
     "batch.yaml:3: executor: expected one of `processes`, `serial`, `dask`, got 'proceses' "
     "(did you mean `processes`?)"),
    ("executor: 4\n",
     "batch.yaml:3: executor: expected one of `processes`, `serial`, `dask` or a mapping "
     "{type, workers, address}, got 4"),
    ("executor: {type: serial, worker: 2}\n",
     "batch.yaml:3: executor.worker: unknown key (did you mean `workers`?)"),
    ("executor: {type: true}\n",
     "batch.yaml:3: executor.type: expected one of `processes`, `serial`, `dask`, got true"),
    ("executor: {workers: 0}\n", "batch.yaml:3: executor.workers: expected an integer >= 1, got 0"),
    ("executor: {workers: two}\n", "batch.yaml:3: executor.workers: expected an integer, got 'two'"),
    ("executor: {type: dask, address: 'not an address'}\n",
     "batch.yaml:3: executor.address: expected a scheduler address like tcp://host:8786, got 'not an address'"),
    ("executor: {type: dask, address: 5}\n",
     "batch.yaml:3: executor.address: expected a non-empty string, got 5"),
    ("executor: {type: processes, address: 'tcp://h:8786'}\n",
     "batch.yaml:3: executor.address: only used with `type: dask` (the type is `processes`)"),
    ("executor:\n  type: dask\n  address: tcp://h:8786\n  workers: 2\n",
     "batch.yaml:6: executor.workers: an existing cluster (`address:`) brings its own workers; "
     "remove `workers:`"),
])
def test_executor_problems(root, text, expected):
    if "dask" in text and importlib.util.find_spec("distributed") is None:
        pytest.skip("dask is not installed")
    assert problems(root, OK + text) == [expected]


def test_dask_without_the_extra_is_a_config_error(root, monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "distributed" else real(name, *a))
    assert problems(root, OK + "executor: dask\n") == [
        "batch.yaml:3: executor: `dask` needs the optional extra: pip install 'flatscan[dask]'"]


# --- defaults and out ------------------------------------------------------------------------------------

@pytest.mark.parametrize("text, expected", [
    ("defaults: [1]\n", "batch.yaml:3: defaults: expected a mapping, got a list"),
    ("defaults:\n  landmark: {grid: 5}\n", "batch.yaml:4: defaults.landmark: unknown key (did you mean `landmarks`?)"),
    ("defaults:\n  landmarks: {grid: [5, 1]}\n",
     "batch.yaml:4: defaults.landmarks.grid[1]: expected an integer >= 2, got 1"),
    ("defaults:\n  geodesic: {method: no}\n",
     "batch.yaml:4: defaults.geodesic.method: expected one of `fmm`, `dijkstra`, got 'no'"),
])
def test_defaults_problems(root, text, expected):
    assert problems(root, OK + text) == [expected]


@pytest.mark.parametrize("text, expected", [
    ("scans: [scans/a]\n", "batch.yaml:1: out: required key is missing (the output root; or give --out DIR)"),
    ("scans: [scans/a]\nout: [a]\n", "batch.yaml:2: out: expected a non-empty string, got a list"),
    ("scans: [scans/a]\nout: \"a\\tb\"\n", "batch.yaml:2: out: control characters in the path 'a\\tb'"),
])
def test_out_problems(root, text, expected):
    assert problems(root, text) == [expected]


# --- scans -----------------------------------------------------------------------------------------------

@pytest.mark.parametrize("text, expected", [
    ("scans: scans/a\n", "batch.yaml:1: scans: expected a list of scan folders (or mappings with `path:`), "
                         "got 'scans/a'"),
    ("scans: []\n", "batch.yaml:1: scans: expected at least one scan folder"),
    ("scans: [5]\n", "batch.yaml:1: scans[0]: expected a scan folder (string) or a mapping with `path:`, got 5"),
    ("scans:\n  - {path: scans/a, landmark: {grid: 5}}\n",
     "batch.yaml:2: scans[0].landmark: unknown key (did you mean `landmarks`?)"),
    ("scans:\n  - name: x\n", "batch.yaml:2: scans[0].path: required key is missing"),
    ("scans:\n  - path: [scans/a]\n", "batch.yaml:2: scans[0].path: expected a non-empty string, got a list"),
    ("scans:\n  - \"scans/\\na\"\n", "batch.yaml:2: scans[0]: control characters in the path 'scans/\\na'"),
    ("scans: [nothing/*/]\n", "batch.yaml:1: scans[0]: 'nothing/*/' matches no scan folder (looked in .)"),
    ("scans:\n  - path: scans/c\n", "batch.yaml:2: scans[0].path: 'scans/c' does not exist (looked for scans/c)"),
    ("scans: [bare]\n", "batch.yaml:1: scans[0]: bare has no scan.yaml (add one, or describe the capture with "
                        "an inline `sidecar:`)"),
    ("scans:\n  - path: scans/a/scan.yaml\n    sidecar: {range: r.exr}\n",
     "batch.yaml:2: scans[0].path: with an inline `sidecar:`, `path` must be a scan folder; "
     "scans/a/scan.yaml is not a folder"),
    ("scans:\n  - path: bare\n    sidecar: r.exr\n",
     "batch.yaml:3: scans[0].sidecar: expected a mapping of sidecar keys, got 'r.exr'"),
    ("scans:\n  - path: bare\n    sidecar:\n      texture: t.png\n",
     "batch.yaml:4: scans[0].sidecar.range: required key is missing"),
    ("scans:\n  - path: bare\n    sidecar:\n      range: r.exr\n      camrea: {fx: 1}\n",
     "batch.yaml:5: scans[0].sidecar.camrea: unknown key (did you mean `camera`?)"),
    ("scans:\n  - path: scans/*\n    name: one\n",
     "batch.yaml:3: scans[0].name: one name for the 2 folders that 'scans/*' matches; drop `name:` or list the "
     "folders one by one"),
    ("scans: [scans/a, scans/*/]\n",
     "batch.yaml:1: scans[1]: scans/a is already listed by scans[0] (line 1); list a capture once (to give one "
     "scan of a glob its own settings, list it on its own and narrow the glob)"),
    ("scans:\n  - scans/a\n  - {path: scans/b, name: a}\n",
     "batch.yaml:3: scans[1]: duplicate scan name 'a' (scans/b; scans[0] on line 2 already names scans/a); "
     "give one of them its own `name:`"),
    ("scans:\n  - scans/a\n  - {path: scans/b, name: A}\n",
     "batch.yaml:3: scans[1]: scan names 'a' and 'A' differ only in case (one output folder on "
     "case-insensitive file systems); rename one with `name:`"),
    ("scans:\n  - {path: scans/a, name: .hidden}\n",
     "batch.yaml:2: scans[0]: scan name '.hidden' cannot start with '.' (the output root keeps hidden "
     "temporary folders)"),
    ("scans:\n  - {path: scans/a, name: x/y}\n",
     "batch.yaml:2: scans[0]: scan name 'x/y' must be a single folder name (no '/', '\\' or control characters)"),
    ("scans:\n  - {path: scans/a, name: summary.csv}\n",
     "batch.yaml:2: scans[0]: scan name 'summary.csv' is a file the batch writes in the output root "
     "(summary.csv, summary.json, flatscan.log)"),
    ("scans:\n  - {path: scans/a, name: " + "n" * 201 + "}\n",
     "batch.yaml:2: scans[0]: scan name '" + "n" * 201 + "' is too long for a folder name (over 200 bytes)"),
    ("scans:\n  - {path: scans/a, name: 7}\n", "batch.yaml:2: scans[0].name: expected a non-empty string, got 7"),
])
def test_scan_entry_problems(root, text, expected):
    assert problems(root, text + "out: out\n") == [expected]


def test_unknown_entry_key_and_missing_path_together(root):
    assert problems(root, "scans:\n  - {paht: scans/a}\nout: out\n") == [
        "batch.yaml:2: scans[0].paht: unknown key (did you mean `path`?)",
        "batch.yaml:2: scans[0].path: required key is missing"]


def test_camera_override_of_the_other_model_replaces_the_sidecars(root):
    cfg = load(root, "scans:\n  - path: scans/a\n    camera: {fx: 500, fy: 500, cx: 10, cy: 12}\nout: out\n")
    cam = cfg.scans[0].source.camera
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == (500.0, 500.0, 10.0, 12.0)
    (root / "scans" / "b" / "scan.yaml").write_text("range: r.exr\ncamera: {fx: 1, fy: 1, cx: 0, cy: 0}\n")
    cfg = load(root, "scans:\n  - path: scans/b\n    camera: {pixel_pitch: [0.5, 0.25]}\nout: out\n")
    assert (cfg.scans[0].source.camera.dx, cfg.scans[0].source.camera.dy) == (0.5, 0.25)


def test_glob_of_folders_without_sidecars_says_so(root):
    (root / "scans" / "c").mkdir()
    assert problems(root, "scans: [scans/*/]\nout: out\n") == [
        "batch.yaml:1: scans[0]: scans/c has no scan.yaml (a glob's folders must all be scans, or describe the "
        "capture with an inline `sidecar:`)"]


def test_unreadable_path_is_a_problem_not_a_crash(root):
    long = "x" * 5000
    assert problems(root, f"scans: [{long}]\nout: out\n") == [
        f"batch.yaml:1: scans[0]: cannot look up '{long}': File name too long"]


# --- problems in the scans' sidecars: the file they are in ----------------------------------------------

def test_override_problems_point_at_the_batch_file(root):
    # The issue's example: the third scan's camera override.
    (root / "scans" / "c").mkdir()
    (root / "scans" / "c" / "scan.yaml").write_text(SIDECAR)
    assert problems(root, "scans:\n  - scans/a\n  - scans/b\n  - path: scans/c\n"
                          "    camera: {fx: abc, fy: 1, cx: 0, cy: 0}\nout: out\n") == [
        "batch.yaml:5: scans[2].camera.fx: expected a positive number, got 'abc'"]


def test_merged_camera_problem_goes_to_the_file_of_the_bad_value(root):
    (root / "scans" / "a" / "scan.yaml").write_text(
        "range: range.exr\ncamera:\n  fx: 500\n  fy: -1\n  cx: 0\n  cy: 0\n")
    assert problems(root, "scans:\n  - path: scans/a\n    camera: {fx: zero}\nout: out\n") == [
        "batch.yaml:3: scans[0].camera.fx: expected a positive number, got 'zero'",
        "scans/a/scan.yaml:4: camera.fy: expected a positive number, got -1"]


def test_sidecar_problems_point_at_the_sidecar(root):
    (root / "scans" / "a" / "scan.yaml").write_text("range: range.exr\ndepth_is: rays\nroi: {rows: [5, 2]}\n")
    assert problems(root, OK) == [
        "scans/a/scan.yaml:2: depth_is: expected one of `z`, `ray`, got 'rays' (did you mean `ray`?)",
        "scans/a/scan.yaml:3: roi.cols: required key is missing",
        "scans/a/scan.yaml:3: roi.rows: stop (2) must be larger than start (5)"]


def test_sidecar_yaml_errors_are_collected(root):
    (root / "scans" / "a" / "scan.yaml").write_text("range: a.exr\nrange: b.exr\n")
    (root / "scans" / "b" / "scan.yaml").write_text("range: [unclosed\n")
    lines = problems(root, "scans: [scans/*/]\nout: out\nexecutor: x\n")
    assert lines[0] == ("batch.yaml:3: executor: expected one of `processes`, `serial`, `dask`, got 'x'")
    assert lines[1] == "scans/a/scan.yaml: line 2: duplicate key 'range' (first given on line 1)"
    assert lines[2].startswith("scans/b/scan.yaml: line 2: invalid YAML: ")
    assert len(lines) == 3


def test_empty_sidecar(root):
    (root / "scans" / "a" / "scan.yaml").write_text("")
    assert problems(root, OK) == ["scans/a/scan.yaml: expected a mapping, got nothing (null)"]


def test_inline_sidecar_problem_paths(root):
    assert problems(root, "scans:\n  - path: bare\n    sidecar:\n      range: r.exr\n      depth_scale: -2\n"
                          "    camera: {pixel_pitch: [1]}\nout: out\n") == [
        "batch.yaml:5: scans[0].sidecar.depth_scale: expected a positive number, got -2",
        "batch.yaml:6: scans[0].camera.pixel_pitch: expected a list of 2 numbers, got a list"]


def test_problems_are_not_repeated_for_each_folder_of_a_glob(root):
    assert problems(root, "scans:\n  - path: scans/*/\n    roi: {rows: [0, 1]}\nout: out\n") == [
        "batch.yaml:3: scans[0].roi.cols: required key is missing"]


def test_error_object_lists_sources_and_problems(root):
    (root / "scans" / "a" / "scan.yaml").write_text("range: 5\n")
    with pytest.raises(BatchConfigError) as ei:
        load(root, "scans: [scans/a]\n")
    err = ei.value
    assert isinstance(err, ValueError)
    assert [(Path(s).name, p.path, p.line) for s, p in err.items] == [("batch.yaml", "out", 1),
                                                                       ("scan.yaml", "range", 1)]
    assert err.problems == [p for _, p in err.items]


def test_parse_from_a_mapping(root):
    raw = loads_yaml("scans: [scans/a]\nout: out\n")
    assert parse_batch_config(raw, root / "any.yaml").scans[0].name == "a"


def test_misspelt_setting_at_the_top_names_it_and_defaults(root):
    assert problems(root, "scans: [scans/a]\nout: out\nlandmark: {grid: 5}\n") == [
        "batch.yaml:3: landmark: unknown key (did you mean `landmarks`? settings go under `defaults:`)"]


def test_an_executor_key_at_the_top_level_points_to_the_executor_mapping(tmp_path):
    """Issue 25 item 12: the README's comment led users to write `address:` at the top level."""
    import pytest

    from flatscan.batch import BatchConfigError, load_batch_config

    (tmp_path / "s").mkdir()
    cfg = tmp_path / "b.yaml"
    cfg.write_text("scans: [s]\nexecutor: dask\naddress: tcp://10.0.0.5:8786\n")
    with pytest.raises(BatchConfigError) as info:
        load_batch_config(cfg)
    assert (f"{cfg}:3: address: `address` belongs to the executor: write `executor: {{type: dask, address: "
            "tcp://HOST:8786}` (or `{type: processes, workers: 4}`)") in str(info.value).splitlines()
    assert "unknown key" not in str(info.value)
