"""Boundary overlaps of the injective refinement, per real capture: where they come from, and the barrier.

``python benchmarks/boundary.py [--only NAME ...]`` builds every capture of
``configs/real.yaml`` (read from ``../shared/scans``, skipped when absent)
as :mod:`benchmarks.quality` does, flattens it with ``refine: none`` (the
paper's map), then refines it with ``injective.boundary: guard`` (no new
crossing from a clean start only: the behaviour before the barrier) and
``barrier`` (the start's crossings uncurled locally, then the boundary
barrier, :mod:`flatscan.core.refine.boundary`), in this process, one after
the other on the same mesh. A capture over ``injective.max_vertices`` is
flattened with the refinement on its geodesic level (the multi-resolution
path), its figures at full resolution.

Per capture and mode: boundary overlaps (pairs of boundary edges that cross,
:func:`flatscan.core.refine.overlap.boundary_overlaps`) of the paper's map,
of the refinement's fold-free start (after the local repair) and of the
final map; folds; Stress-1 at the map's own metric scale over 20,000
vertex pairs from 64 sources against fast-marching geodesics (``S1_m`` of
:mod:`benchmarks.quality`, the same pairs for both modes)
and Sander's L2 stretch of the final map; converged; the refine seconds and
their ratio barrier / guard (measured in the same run: read the ratio).

Measured on 2 shared cores (guard -> barrier): overlaps biwi-face-2 3 -> 0,
bunny-bun000 11 -> 0, primesense-person-face 28 -> 0 (refine 1.3, 2.9, 3.0
times the seconds; Stress-1 and L2 within 0.0005 of the guard's), biwi-face-0
and realsense-face 0 -> 0 (the same map: their start never crossed); on the
multi-resolution room scenes (refined on the geodesic level, then upsampled
and unfolded locally at full resolution) tum-frame 333 -> 272, openni-frame
32 -> 16, pcl-mug-cloud 40 -> 45, at L2 4.89 -> 6.39, 1.33 -> 1.45,
1.059 -> 1.066: hence ``boundary: guard`` stays the default.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from quality import REPO, build_mesh, reference_pairs  # noqa: E402

from flatscan.core.flatten import flatten  # noqa: E402
from flatscan.core.geometry import folded_triangles  # noqa: E402
from flatscan.core.metrics import distortion_summary, stress1_pairs  # noqa: E402
from flatscan.core.refine import injective as _injective  # noqa: E402
from flatscan.core.refine.overlap import boundary_overlaps  # noqa: E402

MODES = ("guard", "barrier")


def sidecars() -> dict:
    """Every capture of configs/real.yaml, resolved against wherever ``shared/scans`` is."""
    from flatscan.batch.config import parse_batch_config
    from flatscan.config.loader import load_yaml

    base = next((p for p in REPO.parents if (p / "shared" / "scans").is_dir()), None)
    if base is None:
        return {}
    where = base / REPO.name / "configs" / "real.yaml"
    cfg = parse_batch_config(load_yaml(REPO / "configs" / "real.yaml"), where, out=base / "unused")
    return {j.name: (j.source, j.settings) for j in cfg.scans}


def _starts():
    """Record the boundary overlaps of every fold-free start :func:`refine_injective` picks (a wrapper)."""
    seen = []
    real = _injective._start

    def start(V, F, R, ST0, *a, **kw):
        X, *rest = real(V, F, R, ST0, *a, **kw)
        seen.append(None if X is None else boundary_overlaps(X, F))
        return (X, *rest)
    _injective._start = start
    return seen, lambda: setattr(_injective, "_start", real)


def run_scan(name, sidecar, settings) -> list[dict]:
    mesh = build_mesh(sidecar, settings)
    V, F = mesh.V, mesh.F
    paper = flatten(mesh, dataclasses.replace(settings, refine="none"))
    i, j, delta = reference_pairs(V, F)
    rows = []
    for mode in MODES:
        st = dataclasses.replace(settings, refine="injective",
                                 injective=dataclasses.replace(settings.injective, boundary=mode))
        seen, undo = _starts()
        try:
            out = flatten(mesh, st)
        finally:
            undo()
        res = out.refinement
        stress = stress1_pairs(delta, out.ST, i, j)
        rows.append({"scan": name, "n": mesh.n_vertices, "mode": mode, "on": res.on,
                     "paper": boundary_overlaps(paper.ST, F), "start": seen[0] if seen else None,
                     "final": boundary_overlaps(out.ST, F), "folds": len(folded_triangles(out.ST, F)),
                     "S1": stress, "L2": distortion_summary(V, F, out.ST)["stretch_l2"],
                     "converged": res.converged, "sec": out.seconds.get("refine", float("nan"))})
    rows[1]["ratio"] = rows[1]["sec"] / rows[0]["sec"]
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=None)
    args = ap.parse_args(argv)
    jobs = sidecars()
    names = [n for n in jobs if not args.only or n in args.only]
    if not names:
        print("no capture found (../shared/scans)")
        return 1
    print(f"{'scan':24s} {'n':>7s} {'mode':8s} {'paper':>5s} {'start':>5s} {'final':>5s} {'folds':>5s} "
          f"{'Stress-1':>9s} {'L2':>8s} conv {'refine s':>8s} ratio")
    for name in names:
        for r in run_scan(name, *jobs[name]):
            print(f"{r['scan']:24s} {r['n']:7d} {r['mode']:8s} {r['paper']:5d} {str(r['start']):>5s} {r['final']:5d} "
                  f"{r['folds']:5d} {r['S1']:9.5f} {r['L2']:8.5f} {str(r['converged'])[0]:4s} {r['sec']:8.2f} "
                  + (f"{r['ratio']:.2f}" if "ratio" in r else ""), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
