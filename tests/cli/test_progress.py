"""The progress object of ``flatscan flatten``: a bar on a terminal, one line per stage elsewhere."""

from __future__ import annotations

import io

from flatscan.cli.progress import Progress


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_off_a_terminal_each_stage_is_one_line_with_its_seconds():
    s = io.StringIO()
    with Progress("face", stream=s) as p:
        p("read")  # the plain-callable form: a stage starts
        p.stage("geodesic")
        p.advance(3, 10)  # silent off a terminal
        p.done("geodesic", 1.5)  # reported by the run: not measured again
        p.stage("texture")
    lines = s.getvalue().splitlines()
    assert lines[0].startswith("flatscan flatten: face: read ") and lines[0].endswith(" s")
    assert lines[1] == "flatscan flatten: face: geodesic 1.50 s"
    assert lines[2].startswith("flatscan flatten: face: texture ")
    assert len(lines) == 3 and list(p.seconds) == ["read", "geodesic", "texture"]


def test_on_a_terminal_the_geodesic_stage_counts_its_sources():
    s = Terminal()
    p = Progress("face", stream=s)
    with p:
        p.stage("geodesic")
        p.advance(3, 10)
        assert p._bar.total == 10 and p._bar.n == 3
        p.advance(10, 10)
        assert p._bar.n == 10
        p.stage("texture")
        assert p._bar.total is None
    shown = s.getvalue()
    assert "face: geodesic" in shown and "0/10" in shown and "10/10" in shown and "None" not in shown
    assert "flatscan flatten:" not in shown  # no log lines on a terminal
    assert p._bar is None and set(p.seconds) == {"geodesic", "texture"}
