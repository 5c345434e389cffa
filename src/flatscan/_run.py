"""Bookkeeping shared by the range-image and the general-mesh pipelines."""

from __future__ import annotations

import time
from typing import Callable

__all__ = ["StageClock", "mds_metrics", "pair_stress", "flat_summary"]


class StageClock:
    """Times the stages of one scan and remembers which one is running (for ``ScanError``).

    ``start(name)`` begins a stage (reporting it to ``progress``); ``stop()``
    records its seconds under its name (or ``key``).
    """

    def __init__(self, progress: Callable[[str], None] | None = None):
        self.progress = progress
        self.stage = "read"
        self.seconds: dict[str, float] = {}
        self._t0 = self._t = time.perf_counter()

    def start(self, stage: str, *, report: bool = True) -> None:
        self.stage = stage
        if report and self.progress:
            self.progress(stage)
        self._t = time.perf_counter()

    def stop(self, key: str | None = None) -> float:
        dt = time.perf_counter() - self._t
        self.seconds[key or self.stage] = dt
        return dt

    def total(self) -> float:
        self.seconds["total"] = time.perf_counter() - self._t0
        return self.seconds["total"]


def mds_metrics(scaling, refined, refine: str) -> dict:
    """The ``mds`` section of ``metrics.json``: spectrum and the SMACOF refinement."""
    return {"eigenvalues": scaling.eigenvalues, "spectrum_share": scaling.share,
            "negative_mass": scaling.negative_mass, "refine": refine,
            "smacof": None if refined is None else {
                "stress1_before": refined.stress_before, "stress1_after": refined.stress_after,
                "iterations": refined.iterations, "converged": refined.converged}}


def pair_stress(distances_from, ST, settings, n_vertices: int):
    """Stress-1 over the settings' fixed random sample of vertex pairs (at most 64 sources)."""
    from flatscan.core.metrics import sample_pairs_stress

    return sample_pairs_stress(distances_from, ST, count=settings.metrics.pair_samples,
                               n_sources=int(min(n_vertices - 1, 64)), seed=settings.metrics.seed)


def flat_summary(name: str, n_vertices: int, n_triangles: int, flat, s_land: float, s_pairs: float,
                 raster) -> dict:
    """The key metrics of a flattening (``summary`` of ``metrics.json``, a batch's summary row)."""
    return {
        "scan": name,
        "n_vertices": int(n_vertices),
        "n_triangles": int(n_triangles),
        "n_landmarks": flat.landmarks.k,
        "stress1_landmarks": s_land,
        "stress1_pairs": s_pairs,
        "spectrum_share": flat.scaling.share,
        "negative_mass": flat.scaling.negative_mass,
        "foldovers": int(raster.n_foldovers),
        "flat_texture_size": list(raster.size),
    }
