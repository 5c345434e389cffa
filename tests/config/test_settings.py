"""Settings: geodesic.max_vertices (the multi-resolution path) parsed, validated and saved."""

from __future__ import annotations

import re

import pytest

from flatscan.config.schema import ConfigError
from flatscan.config.settings import MIN_LEVEL_VERTICES, Settings, load_settings, parse_settings, settings_to_dict


def parse(text, tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text(text)
    return load_settings(p)


def test_default_max_vertices():
    assert Settings().geodesic.max_vertices == 60000
    assert settings_to_dict(Settings())["geodesic"] == {"method": "fmm", "max_vertices": 60000}


@pytest.mark.parametrize("text, want", [
    ("geodesic: {max_vertices: 5000}\n", 5000),
    (f"geodesic: {{max_vertices: {MIN_LEVEL_VERTICES}}}\n", MIN_LEVEL_VERTICES),
    ("geodesic: {max_vertices: 0}\n", None),
    ("geodesic: {max_vertices: null}\n", None),
    ("geodesic: {method: dijkstra}\n", 60000),
])
def test_max_vertices_parsed(tmp_path, text, want):
    s = parse(text, tmp_path)
    assert s.geodesic.max_vertices == want
    # the saved form reads back to the same settings
    problems_free = parse_settings(settings_to_dict(s), _Collector())
    assert problems_free.geodesic.max_vertices == want


@pytest.mark.parametrize("value, msg", [
    ("50", "expected an integer >= 100, got 50"),
    ("-1", "expected an integer >= 100, got -1"),
    ("2.5", "expected an integer, got 2.5"),
    ("true", "expected an integer, got true"),
    ("lots", "expected an integer, got 'lots'"),
])
def test_max_vertices_validated(tmp_path, value, msg):
    with pytest.raises(ConfigError, match=re.escape(f"s.yaml:2: geodesic.max_vertices: {msg}")):
        parse(f"geodesic:\n  max_vertices: {value}\n", tmp_path)


def test_unknown_geodesic_key_is_an_error(tmp_path):
    msg = "geodesic.max_vertice: unknown key (did you mean `max_vertices`?)"
    with pytest.raises(ConfigError, match=re.escape(msg)):
        parse("geodesic: {max_vertice: 10}\n", tmp_path)


class _Collector(list):
    def add(self, path, message, line=0):  # noqa: ARG002
        raise AssertionError(f"unexpected problem {path}: {message}")


def test_a_spectrum_share_above_one_does_not_validate():
    """Issue 25 item 10: a share is at most 1 (2 would make every scan warn)."""
    import re

    import pytest

    from flatscan.config.schema import ConfigError
    from flatscan.config.settings import settings_from

    with pytest.raises(ConfigError, match=re.escape("quality.min_spectrum_share: expected a number <= 1, got 2")):
        settings_from({"quality": {"min_spectrum_share": 2}})
    assert settings_from({"quality": {"min_spectrum_share": 1}}).quality.min_spectrum_share == 1.0
    with pytest.raises(ConfigError, match=re.escape("quality.max_dropped_fraction: expected a number")):
        settings_from({"quality": {"max_dropped_fraction": 1.5}})
