"""compare.atlas: flatscan's atlas against xatlas on a closed mesh, both measured by one function."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.compare.atlas import ATLAS_COLUMNS, TexelMap, atlas_rows, measure_atlas
from flatscan.core import Settings, Surface
from tests.core.atlas import shapes


def _square_map(texels: float = 10.0):
    """A unit square of two triangles (package winding) mapped at ``texels`` per metre into a (h, w) image."""
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]])
    F = np.array([[0, 1, 2], [0, 2, 3]])
    return V, F, V[:, :2] * texels


def test_an_isometric_square_has_one_chart_l2_one_and_its_share_of_the_image():
    V, F, XY = _square_map()
    r = measure_atlas(V, TexelMap(np.arange(4), F, XY, (20, 10), 0.5))
    assert r["charts"] == 1 and r["stretch_l2"] == pytest.approx(1.0)
    assert r["utilization"] == pytest.approx(100 / 200) and (r["width"], r["height"]) == (10, 20)
    assert r["flips"] == 0 and r["texels_twice"] == 0 and r["area_kept"] == 1.0 and r["status"] == "ok"


def test_a_folded_triangle_is_a_flip_and_covers_texels_twice():
    V, F, XY = _square_map()
    XY = XY.copy()
    XY[3] = [12.0, 3.0]  # the second triangle folded over the first
    r = measure_atlas(V, TexelMap(np.arange(4), F, XY, (20, 20), 0.0))
    assert r["flips"] == 1 and r["texels_twice"] > 0 and r["status"] == "flipped"


def test_a_torus_gets_a_fold_free_atlas_row_beside_xatlas():
    V, F = shapes.torus(32, 12)
    rows = atlas_rows(Surface("torus", V, F), Settings())
    assert [r["method"] for r in rows] == ["flatscan", "xatlas"]
    for r in rows:
        assert set(ATLAS_COLUMNS) <= set(r)
        assert r["charts"] >= 2  # genus 1: never one disk
        assert 1.0 <= r["stretch_l2"] < 1.1 and 0 < r["utilization"] <= 1
        assert r["area_kept"] == pytest.approx(1.0)
    fs = rows[0]
    assert fs["flips"] == 0 and fs["texels_twice"] == 0 and fs["status"] == "ok"


def test_an_unknown_method_is_refused_and_a_failing_one_keeps_the_other_row(monkeypatch):
    V, F = shapes.cube(1)
    with pytest.raises(ValueError, match="methods: expected some of flatscan, xatlas"):
        atlas_rows(Surface("cube", V, F), methods=["lscm"])
    import flatscan.compare.atlas as ca

    def boom(surface):
        raise RuntimeError("no xatlas today")

    monkeypatch.setattr(ca, "xatlas_map", boom)
    rows = atlas_rows(Surface("cube", V, F))
    assert rows[0]["status"] == "ok" and rows[0]["charts"] == 6 and rows[0]["stretch_l2"] == pytest.approx(1.0)
    assert rows[1]["status"] == "error: RuntimeError: no xatlas today" and np.isnan(rows[1]["stretch_l2"])
