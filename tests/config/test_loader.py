"""YAML loading: YAML 1.1 traps handled, lines remembered."""

from __future__ import annotations

import math
import re

import pytest

from flatscan.config.loader import YamlError, load_yaml, loads_yaml


def test_yaml12_numbers_and_booleans():
    doc = loads_yaml("a: 1e-3\nb: 2.5E+2\nc: no\nd: yes\ne: true\nf: 010\ng: .inf\nh: 1_000\ni: on\nj: 0x1f\n")
    assert doc["a"] == 0.001 and isinstance(doc["a"], float)
    assert doc["b"] == 250.0
    assert doc["c"] == "no" and doc["d"] == "yes" and doc["i"] == "on"
    assert doc["e"] is True
    assert doc["f"] == 10  # decimal, not octal
    assert math.isinf(doc["g"])
    assert doc["h"] == "1_000"
    assert doc["j"] == 31


def test_lines_are_remembered():
    doc = loads_yaml("a: 1\nb:\n  c: [1, 2]\n  d:\n    - x\n    - y\n")
    assert doc.line_of("a") == 1 and doc.line_of("b") == 2
    assert doc["b"].line_of("d") == 4
    assert doc["b"]["d"].line_of(1) == 6


def test_duplicate_keys_are_an_error():
    with pytest.raises(YamlError, match=re.escape("cfg.yaml: line 3: duplicate key 'a' (first given on line 1)")):
        loads_yaml("a: 1\nb: 2\na: 3\n", source="cfg.yaml")
    with pytest.raises(YamlError, match=re.escape("line 3: duplicate key 'c'")):
        loads_yaml("b:\n  c: 1\n  c: 2\n")


def test_invalid_yaml_names_line(tmp_path):
    p = tmp_path / "x.yaml"
    p.write_text("a: 1\nb: [1, 2\nc: 3\n")
    with pytest.raises(YamlError, match=re.escape(f"{p}: line")):
        load_yaml(p)


def test_missing_and_binary_files(tmp_path):
    with pytest.raises(YamlError, match=re.escape(f"{tmp_path / 'no.yaml'}: file not found")):
        load_yaml(tmp_path / "no.yaml")
    (tmp_path / "b.yaml").write_bytes(b"\xff\xfe\x00bad")
    with pytest.raises(YamlError, match=re.escape(f"{tmp_path / 'b.yaml'}: not a UTF-8 text file")):
        load_yaml(tmp_path / "b.yaml")


def test_unhashable_key():
    with pytest.raises(YamlError, match="a mapping key must be a plain value"):
        loads_yaml("? [1, 2]\n: 3\n")


@pytest.mark.parametrize("text, line", [
    ("[" * 5000 + "]" * 5000, 1),
    ("a:\n" + "".join("  " * i + "-\n" for i in range(1, 3000)), 65),
    ("{a: " * 100 + "1" + "}" * 100, 1),
])
def test_deep_nesting_is_a_clear_error_not_a_recursion_error(text, line):
    with pytest.raises(YamlError, match=re.escape(
            f"deep.yaml: line {line}: nested more than 64 levels deep (lists or mappings inside each other)")):
        loads_yaml(text, source="deep.yaml")


def test_nesting_up_to_the_limit_loads():
    doc = loads_yaml("[" * 63 + "1" + "]" * 63)
    for _ in range(63):
        doc = doc[0]
    assert doc == 1
