"""The generic dataclass-tree parser: every branch, with its exact message, key path and line."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from flatscan.config.loader import loads_yaml
from flatscan.config.schema import Problems
from flatscan.config.settings import OUTPUTS, Settings, load_settings, parse_settings, settings_to_dict
from flatscan.config.tree import parse_tree, tree_keys, tree_to_dict


@dataclass(frozen=True)
class Inner:
    flag: bool = False
    count: int = field(default=3, metadata={"min": 1, "max": 9})
    ratio: float = field(default=0.5, metadata={"positive": True})
    limit: float = field(default=1.0, metadata={"allow_inf": True, "positive": True})


@dataclass(frozen=True)
class Tree:
    inner: Inner = field(default_factory=Inner)
    name: str = "x"
    mode: str = field(default="a", metadata={"choices": ("alpha", "beta", "a")})
    file: Path | None = None
    size: int | None = field(default=10, metadata={"min": 5, "none": (0, "auto")})
    pair: tuple[float, float] = field(default=(1.0, 2.0), metadata={"broadcast": True})
    tags: tuple[str, ...] = field(default=("p", "q"), metadata={"choices": ("p", "q", "r"), "all": True})


def parse(text: str, *, base=None, base_dir=None):
    problems = Problems("t.yaml")
    out = parse_tree(Tree, loads_yaml(text), problems, base=base, base_dir=base_dir)
    return out, [p.format("t.yaml") for p in problems.items]


def test_keys_in_field_order():
    assert tree_keys(Tree) == ["inner", "name", "mode", "file", "size", "pair", "tags"]


def test_every_kind_of_leaf_parses(tmp_path):
    t, probs = parse("inner: {flag: true, count: 9, ratio: 2, limit: .inf}\nname: n\nmode: beta\nfile: f.png\n"
                     "size: 7\npair: [3, 4.5]\ntags: [r, p]\n", base_dir=tmp_path)
    assert probs == []
    assert t == Tree(inner=Inner(flag=True, count=9, ratio=2.0, limit=float("inf")), name="n", mode="beta",
                     file=tmp_path / "f.png", size=7, pair=(3.0, 4.5), tags=("p", "r"))
    assert isinstance(t.inner.ratio, float)


def test_none_meanings_broadcast_and_all():
    t, probs = parse("size: auto\npair: 2\ntags: [all]\n")
    assert probs == [] and (t.size, t.pair, t.tags) == (None, (2.0, 2.0), ("p", "q", "r"))
    assert parse("size: 0\n")[0].size is None
    assert parse("size: null\n")[0].size is None  # null on an optional field: None
    assert parse("name: null\nmode: null\n")[0] == Tree()  # null where None is not allowed: the base stays


def test_path_without_base_dir_stays_relative():
    assert parse("file: sub/f.png\n")[0].file == Path("sub/f.png")


def test_base_values_stay_where_the_yaml_is_silent():
    base = Tree(name="kept", inner=Inner(count=5))
    t, _ = parse("inner: {flag: true}\n", base=base)
    assert (t.name, t.inner.count, t.inner.flag) == ("kept", 5, True)


@pytest.mark.parametrize("text, message", [
    ("inner: {flag: 1}", "t.yaml:1: inner.flag: expected true or false, got 1"),
    ("inner: {count: 0}", "t.yaml:1: inner.count: expected an integer >= 1, got 0"),
    ("inner: {count: 10}", "t.yaml:1: inner.count: expected an integer <= 9, got 10"),
    ("inner: {count: 2.0}", "t.yaml:1: inner.count: expected an integer, got 2.0"),
    ("inner: {ratio: 0}", "t.yaml:1: inner.ratio: expected a positive number, got 0"),
    ("inner: {ratio: .inf}", "t.yaml:1: inner.ratio: expected a finite number, got inf"),
    ("inner: {ratio: '1'}", "t.yaml:1: inner.ratio: expected a positive number, got '1'"),
    ("inner: {cuont: 1}", "t.yaml:1: inner.cuont: unknown key (did you mean `count`?)"),
    ("inner: {zzz: 1}", "t.yaml:1: inner.zzz: unknown key (valid keys: count, flag, limit, ratio)"),
    ("inner: [1]", "t.yaml:1: inner: expected a mapping, got a list"),
    ("name: ''", "t.yaml:1: name: expected a non-empty string, got ''"),
    ("mode: alpah", "t.yaml:1: mode: expected one of `alpha`, `beta`, `a`, got 'alpah' (did you mean `alpha`?)"),
    ("file: 3", "t.yaml:1: file: expected a non-empty string, got 3"),
    ("size: 4", "t.yaml:1: size: expected an integer >= 5, got 4"),
    ("size: false", "t.yaml:1: size: expected an integer, got false"),
    ("pair: [1, 2, 3]", "t.yaml:1: pair: expected a list of 2 values, got a list of 3 items"),
    ("pair: true", "t.yaml:1: pair: expected a list of 2 values, got true"),
    ("pair: [1, x]", "t.yaml:1: pair[1]: expected a number, got 'x'"),
    ("tags: []", "t.yaml:1: tags: expected a list, got an empty list"),
    ("tags: r", "t.yaml:1: tags: expected a list, got 'r'"),
    ("tags: [p, s]", "t.yaml:1: tags[1]: expected one of `all`, `p`, `q`, `r`, got 's'"),
])
def test_each_problem_message(text, message):
    t, probs = parse(text + "\n")
    assert probs == [message]
    assert t == Tree()  # a key with a problem keeps its base value


def test_all_problems_at_once_each_with_its_line():
    _, probs = parse("inner:\n  count: 0\n  ratio: -1\nmode: z\ntags:\n  - p\n  - nope\nextra: 1\n")
    assert probs == [  # unknown keys first, then each value in field order
        "t.yaml:8: extra: unknown key (valid keys: file, inner, mode, name, pair, size, tags)",
        "t.yaml:2: inner.count: expected an integer >= 1, got 0",
        "t.yaml:3: inner.ratio: expected a positive number, got -1",
        "t.yaml:4: mode: expected one of `alpha`, `beta`, `a`, got 'z'",
        "t.yaml:7: tags[1]: expected one of `all`, `p`, `q`, `r`, got 'nope'",
    ]


def test_only_known_leaves_other_keys_to_the_caller():
    problems = Problems("t.yaml")
    t = parse_tree(Tree, {"name": "n", "path": "elsewhere"}, problems, only_known=True)
    assert t.name == "n" and not problems


def test_numpy_scalars_from_the_python_api():
    problems = Problems("api")
    t = parse_tree(Tree, {"inner": {"count": np.int64(4), "ratio": np.float32(0.25)}, "pair": [np.int32(1), 2]},
                   problems)
    assert not problems and (t.inner.count, t.inner.ratio, t.pair) == (4, 0.25, (1.0, 2.0))
    assert type(t.inner.count) is int


def test_dump_reads_back_to_the_same_tree(tmp_path):
    t = Tree(inner=Inner(flag=True, limit=float("inf")), file=tmp_path / "f.png", size=None, pair=(0.5, 1.0),
             tags=("r",))
    d = tree_to_dict(t)
    assert d["size"] == "auto" and d["file"] == str(tmp_path / "f.png") and d["pair"] == [0.5, 1.0]
    problems = Problems("dump")
    assert parse_tree(Tree, d, problems) == t and not problems


# --- the pipeline settings through the generic parser ------------------------------------------------

def test_settings_dump_is_the_yaml_layout():
    d = settings_to_dict(Settings())
    assert d["texture"] == {"pixel_size": "auto", "scale": 1.0, "max_size": 4096}
    assert d["landmarks"] == {"grid": [25, 25], "count": 625} and d["outputs"] == list(OUTPUTS)
    assert d["chessboard"] == {"square": 0.01, "image": None}


@pytest.mark.parametrize("text, message", [
    ("landmarks: {grid: 1}", "landmarks.grid[0]: expected an integer >= 2, got 1"),
    ("landmarks: {grid: [3, 300]}", "landmarks.grid[1]: expected an integer <= 200, got 300"),
    ("landmarks: {grid: true}", "landmarks.grid: expected an integer or [rows, cols], got true"),
    ("mesh: {jump_factor: 0}", "mesh.jump_factor: expected a positive number, got 0"),
    ("texture: {max_size: 8}", "texture.max_size: expected an integer >= 16, got 8"),
    ("texture: {pixel_size: big}", "texture.pixel_size: expected a positive number, got 'big'"),
    ("outputs: []", "outputs: expected a list of output names, got an empty list"),
    ("outputs: [mesh, meshes]", "outputs[1]: expected one of `all`, `flat_texture`"),
    ("refine: smacf", "refine: expected one of `none`, `smacof`, `injective`, got 'smacf' (did you mean `smacof`?)"),
    ("smacof: {tol: 0}", "smacof.tol: expected a positive number, got 0"),
    ("metrics: {pair_samples: 5}", "metrics.pair_samples: expected an integer >= 10, got 5"),
    ("metrics: {seed: -1}", "metrics.seed: expected an integer >= 0, got -1"),
    ("chessboard: {image: ''}", "chessboard.image: expected a non-empty string, got ''"),
    ("quality: {collapse_ratio: 0}", "quality.collapse_ratio: expected a positive number, got 0"),
    ("quality: {max_foldover: 0.1}", "quality.max_foldover: unknown key (did you mean `max_foldover_fraction`?)"),
])
def test_settings_messages(tmp_path, text, message):
    p = tmp_path / "s.yaml"
    p.write_text(text + "\n")
    with pytest.raises(ValueError, match=re.escape(f"s.yaml:1: {message}")):
        load_settings(p)


def test_settings_values_and_paths(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("mesh: {jump_factor: .inf}\nlandmarks: {grid: 7}\ntexture: {pixel_size: 0.001}\n"
                 "chessboard: {image: board.png}\noutputs: [mesh, flat_texture, mesh]\n")
    s = load_settings(p)
    assert s.mesh.jump_factor == float("inf") and s.landmarks.grid == (7, 7) and s.texture.pixel_size == 0.001
    assert s.chessboard.image == tmp_path / "board.png"
    assert s.outputs == ("flat_texture", "mesh")  # in catalogue order, once each
    assert parse_settings(settings_to_dict(s), Problems("x")) == s


# --- required keys, optional nested trees, switches, inline nodes, keys that are not the file's ----------

@dataclass(frozen=True)
class Window:
    width: float = field(metadata={"positive": True})  # no default: a required key
    size: int = field(default=3, metadata={"min": 1})

    @staticmethod
    def _tree_check(node, raw, path, problems, line):
        if node.size % 2 == 0:
            problems.add(f"{path}.size", f"expected an odd size, got {node.size}", line)
            return None
        return node


@dataclass(frozen=True)
class Filters:
    window: Window | None = None
    blur: Inner | None = field(default=None, metadata={"switch": True})
    island: int | None = field(default=None, metadata={"min": 1, "switch": 200})


@dataclass(frozen=True, kw_only=True)
class Scan:
    where: Path = field(metadata={"yaml": False})
    name: str
    units: str = field(default="m", metadata={"choices": ("m", "mm"), "required": True})
    filters: Filters = field(default_factory=Filters, metadata={"inline": True})


def parse_scan(text: str):
    problems = Problems("s.yaml")
    out = parse_tree(Scan, loads_yaml(text), problems, given={"where": Path("s.yaml")})
    return out, [p.format("s.yaml") for p in problems.items]


def test_inline_keys_sit_at_the_parent_level_and_not_yaml_fields_are_given():
    assert tree_keys(Scan) == ["name", "units", "window", "blur", "island"]
    s, probs = parse_scan("name: a\nunits: mm\nwindow: {width: 0.2}\nblur: true\nisland: true\n")
    assert probs == [] and s == Scan(where=Path("s.yaml"), name="a", units="mm",
                                     filters=Filters(window=Window(0.2), blur=Inner(), island=200))
    assert tree_to_dict(s) == {"name": "a", "units": "mm", "window": {"width": 0.2, "size": 3},
                               "blur": {"flag": False, "count": 3, "ratio": 0.5, "limit": 1.0}, "island": 200}
    assert tree_to_dict(parse_scan("name: b\nunits: m\nblur: false\n")[0], omit_none=True) == {"name": "b",
                                                                                            "units": "m"}


@pytest.mark.parametrize("text, messages", [
    ("units: m\n", ["s.yaml:1: name: required key is missing"]),
    ("name: a\n", ["s.yaml:1: units: required key is missing"]),  # a default for code, none for a file
    ("name: a\nunits: m\nwindow: {size: 5}\n", ["s.yaml:3: window.width: required key is missing"]),
    ("name: a\nunits: m\nwindow: {width: 1, size: 4}\n", ["s.yaml:3: window.size: expected an odd size, got 4"]),
    ("name: a\nunits: m\nwindow: true\n", ["s.yaml:3: window: expected a mapping, got true"]),  # no switch
    ("name: a\nunits: m\nisland: 0\n", ["s.yaml:3: island: expected an integer >= 1, got 0"]),
    ("name: a\nunits: m\nblur: {count: 0}\n", ["s.yaml:3: blur.count: expected an integer >= 1, got 0"]),
    ("name: a\nunits: m\nwhere: x\n", ["s.yaml:3: where: unknown key (valid keys: blur, island, name, units, "
                                       "window)"]),
])
def test_a_tree_with_required_keys_is_built_only_when_they_are_all_valid(text, messages):
    s, probs = parse_scan(text)
    assert s is None and probs == messages
