"""Memory estimates of the flattening, and the up-front refusal of a landmark set that cannot fit."""

import numpy as np
import pytest

from flatscan.config.settings import settings_from
from flatscan.core.budget import available_bytes, budget_problem, flattening_bytes
from flatscan.errors import ScanError
from flatscan.run import process_scan
from tests.conftest import write_scan


def test_flattening_bytes_counts_the_distance_rows_and_the_landmark_block():
    # 40,000 landmarks x 40,000 vertices: two (k, n) float64 arrays and four (k, k) ones.
    assert flattening_bytes(40_000, 40_000) == 2 * 40_000 * 40_000 * 8 + 4 * 40_000 ** 2 * 8
    assert flattening_bytes(10, 3) == 2 * 3 * 10 * 8 + 4 * 9 * 8
    with pytest.raises(ValueError, match="expected counts >= 0"):
        flattening_bytes(-1, 3)


def test_budget_problem_names_what_needs_the_memory():
    assert budget_problem(10, 20, "x") is None
    assert budget_problem(10, None, "x") is None
    msg = budget_problem(3 * 2**30, 2**30, "landmarks.grid [200, 200]")
    assert msg == ("landmarks.grid [200, 200] needs about 3.0 GiB of memory, more than the 1.0 GiB available "
                   "on this machine")


def test_available_bytes_is_a_positive_count_here():
    got = available_bytes()
    assert got is None or got > 0


def test_a_landmark_grid_that_cannot_fit_is_refused_before_the_geodesics(tmp_path, monkeypatch):
    import flatscan.core.budget as budget

    z = (0.5 + 0.01 * np.sin(np.linspace(0, 3, 30))[None, :] * np.ones((30, 1))).astype(np.float32)
    scan = write_scan(tmp_path / "scan", depth=z, sidecar="range: range.exr\ncamera: {pixel_pitch: [0.002, 0.002]}\n")
    monkeypatch.setattr(budget, "available_bytes", lambda: 2**20)  # a machine with 1 MiB to spare
    out = tmp_path / "out"
    out.mkdir()
    with pytest.raises(ScanError) as exc:
        process_scan(scan, out, settings_from({"landmarks": {"grid": [30, 30]}}))
    assert exc.value.stage == "geodesic"
    assert "landmarks.grid [30, 30] (900 landmarks x 900 vertices of geodesic distances) needs about" in str(exc.value)
    assert "use fewer landmarks" in str(exc.value)
    assert list(out.iterdir()) == []
