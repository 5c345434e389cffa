"""Fold-free flattening quality: landmark MDS, + injective refinement, ARAP and SLIM on the same meshes.

``python benchmarks/quality.py [--only NAME ...]`` builds each disk-like real
capture of ``configs/real.yaml`` (Biwi frames 0 and 2, the RealSense face,
the Stanford bunny range grid, the PrimeSense face; read from
``../shared/scans``, skipped when absent) and the three synthetic samples in
``scans/`` through their sidecars, cleans the mesh to its manifold part
(:func:`flatscan.compare.run.manifold_surface`) and runs, in this process
on that mesh:

* ``landmark``: flatscan's landmark-MDS flattening (``refine: none``; its
  seconds are the geodesics + classical scaling + landmark MDS);
* ``landmark+injective``: the same, then the core's ``refine: injective``
  stage (:func:`flatscan.core.flatten.refine_map`, the default of
  ``flatscan flatten`` / ``run``; seconds: the refinement alone, with the
  full-resolution distances on the multi-resolution path);
* ``arap`` and ``slim``: libigl, from :mod:`flatscan.compare.baselines`;
* ``injective from tutte``: the refinement of the same map from a Tutte start
  (``init="tutte"``; issue 22 item 3: it must end as good as the default's
  start), on a mesh refined at full resolution.

Measures: Stress-1 against fast-marching geodesics over one fixed sample of
20,000 vertex pairs from 64 sources (the same pairs for every method; after
the least-squares scale of the flat distances, as in ``compare.csv``;
``S1_m`` is the injective map's at its own metric scale), Sander's L2
stretch after the best global scale, flipped and collapsed triangles (area
below 1e-9 of the median), seconds, and the injective / SLIM time ratio.

The injective row's note has the refinement's start, iterations, whether
it converged, its boundary overlaps and the refine / geodesic seconds (the
geodesics' seconds are in the landmark row's note); the targets add
"converged", "no boundary overlap" and "refine<=geodesic" (issue 22).

Then the analytic checks: the cylinder sample (Stress-1 of the refined map
must stay <= 1e-6) and a cylinder patch triangulated by scipy's Delaunay
from 6,000 random points, rim included, then without the rim (issue 22:
the hull carries slivers) and the same plane without the rim (general-mesh
path: 625 farthest-point landmarks; four seeds each), with the largest and
the mean distance from the exact unrolling after the best rigid motion, as
a fraction of the patch's extent.

Timings on a shared machine are noisy: read the ratio, measured in the same
run, rather than the seconds.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

from flatscan.compare.baselines import flatten_arap, flatten_slim
from flatscan.compare.run import _collapsed, manifold_surface
from flatscan.core.flatten import flatten, refine_map
from flatscan.core.geodesic import make_solver
from flatscan.core.refine import refine_injective
from flatscan.core.metrics import distortion_summary, pair_sample, stress1_pairs
from flatscan.core.settings import LandmarkSettings, Settings
from flatscan.core.surface import Surface
from flatscan.sources.range import read_sidecar
from flatscan.sources.range.surface import RangeSource

REPO = Path(__file__).resolve().parents[1]
REAL = ("biwi-face-0", "biwi-face-2", "realsense-face", "bunny-bun000", "primesense-person-face")
SYNTHETIC = ("cylinder", "face", "sinsin")


def real_sidecars() -> dict:
    """Sidecars of configs/real.yaml, resolved against wherever ``shared/scans`` is (None when absent)."""
    from flatscan.batch.config import parse_batch_config
    from flatscan.config.loader import load_yaml

    base = next((p for p in REPO.parents if (p / "shared" / "scans").is_dir()), None)
    if base is None:
        return {}
    # The config names ../../shared/scans/... relative to configs/: parse it as if it sat beside shared/.
    where = base / REPO.name / "configs" / "real.yaml"
    cfg = parse_batch_config(load_yaml(REPO / "configs" / "real.yaml"), where, out=base / "unused")
    return {j.name: (j.source, j.settings) for j in cfg.scans if j.name in REAL}


def build_mesh(sidecar, settings: Settings) -> Surface:
    source = RangeSource(sidecar)
    surface = source.surface(source.read(), settings)
    return manifold_surface(surface)


def measure(V, F, ST, pairs) -> dict:
    i, j, delta = pairs
    d = distortion_summary(V, F, ST)
    return {"S1": stress1_pairs(delta, ST, i, j, scale="best"), "S1_m": stress1_pairs(delta, ST, i, j),
            "L2": d["stretch_l2"], "flipped": d["foldovers"], "collapsed": _collapsed(ST, F)}


def reference_pairs(V, F, seed: int = 0):
    i, j = pair_sample(len(V), count=20000, seed=seed, n_sources=64)
    src, row = np.unique(i, return_inverse=True)
    delta = make_solver("fmm", V, F).distances(src, allow_unreachable=True)[row, j]
    ok = np.isfinite(delta)
    return i[ok], j[ok], delta[ok]


def timed(f, *a, **kw):
    t = time.perf_counter()
    out = f(*a, **kw)
    return out, time.perf_counter() - t


def landmark_and_injective(surface: Surface, settings: Settings):
    """flatscan's landmark map (``refine: none``), its seconds, then the core's injective refinement of it."""
    none = dataclasses.replace(settings, refine="none")
    flat, t_land = timed(flatten, surface, none)
    ref, t_inj = timed(refine_map, surface, flat, dataclasses.replace(settings, refine="injective"))
    return flat, t_land, ref.refinement, t_inj


def run_scan(name, sidecar, settings) -> list[dict]:
    mesh = build_mesh(sidecar, settings)
    V, F = mesh.V, mesh.F
    pairs = reference_pairs(V, F)
    flat, t_land, res, t_inj = landmark_and_injective(mesh, settings)
    arap, t_arap = timed(flatten_arap, V, F)
    slim, t_slim = timed(flatten_slim, V, F)
    rows = []
    geo = flat.seconds.get("geodesic", float("nan"))
    cases = [
        ("landmark", flat.ST, t_land, f"geodesics {geo:.2f} s"),
        ("landmark+injective", res.ST, t_inj, f"{res.start}, {res.iterations} it, converged {res.converged}, "
                                                f"boundary overlaps {res.boundary_overlaps}, "
                                                f"refine/geodesic {t_inj / geo:.2f}"
                                                + ("" if flat.level is None else ", multi-resolution")
                                                + ("" if res.fold_free else f", NOT fold-free: {res.reason}")),
        ("arap", arap, t_arap, ""), ("slim", slim, t_slim, "")]
    if flat.level is None:  # issue 22 item 3: the same refinement from a Tutte start
        inj = settings.injective
        tut, t_tut = timed(refine_injective, V, F, flat.ST, flat.D, flat.landmark_vertex, init="tutte", mu=inj.mu,
                           max_iter=inj.max_iter, tol=inj.tol, max_landmarks=inj.max_landmarks, seed=inj.seed)
        cases.append(("injective from tutte", tut.ST, t_tut, f"{tut.start}, {tut.iterations} it, converged "
                                                             f"{tut.converged}, boundary overlaps {tut.boundary_overlaps}"))
    for method, ST, sec, note in cases:
        rows.append({"scan": name, "n": mesh.n_vertices, "method": method, **measure(V, F, ST, pairs),
                     "sec": sec, "note": note})
    rows[1]["ratio"] = t_inj / t_slim
    rows[1].update(geodesic=geo, converged=bool(res.converged), overlaps=int(res.boundary_overlaps))
    return rows


def print_rows(rows):
    for r in rows:
        ratio = f"{r['ratio']:.2f}" if "ratio" in r else ""
        # a folded or collapsed triangle's stretch is unbounded: its L2 (3e10 for the bunny's paper map) is no figure
        l2 = f"{r['L2']:10.4f}" if r["flipped"] == 0 and r["collapsed"] == 0 else f"{'folded':>10s}"
        print(f"{r['scan']:24s} {r['n']:6d} {r['method']:20s} {r['S1']:8.4f} {r['S1_m']:8.4f} {l2} "
              f"{r['flipped']:5d} {r['collapsed']:5d} {r['sec']:7.2f} {ratio:>6s}  {r['note']}", flush=True)


def verdict(rows):
    """Targets of issues 14 and 22 for one scan's rows: fold-free, converged, no boundary overlap, Stress-1 < ARAP
    and SLIM, L2 <= SLIM, faster than SLIM, the refinement no longer than the geodesics."""
    m = {r["method"]: r for r in rows}
    inj, arap, slim = m["landmark+injective"], m["arap"], m["slim"]
    checks = {"fold-free": inj["flipped"] == 0 and inj["collapsed"] == 0, "converged": inj["converged"],
              "no boundary overlap": inj["overlaps"] == 0,
              "S1<arap,slim": inj["S1"] < min(arap["S1"], slim["S1"]), "L2<=slim": inj["L2"] <= slim["L2"],
              "faster than slim": inj["sec"] < slim["sec"], "refine<=geodesic": inj["sec"] <= inj["geodesic"]}
    return "  ".join(f"{k}: {'yes' if v else 'NO'}" for k, v in checks.items())


def cylinder_patch(n_points=6000, R=0.1, angle_deg=120.0, height=0.15, seed=0, rim=True, plane=False):
    """Random points on the unrolled rectangle, Delaunay, rolled onto the cylinder.

    The rim is sampled too (uniform random positions along each side, at the
    interior's mean spacing; the corners included), so no triangle spans the
    whole patch as a chord; the random interior points still make slivers
    along the rim.
    """
    from scipy.spatial import Delaunay

    rng = np.random.default_rng(seed)
    w = R * np.radians(angle_deg)
    h = np.sqrt(w * height / n_points)
    sides = []
    for a, b in (((-w / 2, 0), (w / 2, 0)), ((w / 2, 0), (w / 2, height)), ((w / 2, height), (-w / 2, height)),
                 ((-w / 2, height), (-w / 2, 0))):
        a, b = np.asarray(a), np.asarray(b)
        f = np.sort(rng.uniform(0, 1, int(np.linalg.norm(b - a) / h)))
        sides.append(a + f[:, None] * (b - a))
    corners = np.array([[-w / 2, 0], [w / 2, 0], [w / 2, height], [-w / 2, height]])
    edge = np.vstack([corners] + sides) if rim else np.zeros((0, 2))
    P = np.vstack([edge, rng.uniform([-w / 2, 0], [w / 2, height], (n_points - len(edge), 2))])
    F = Delaunay(P).simplices.astype(np.int64)
    a, b, c = P[F[:, 0]], P[F[:, 1]], P[F[:, 2]]
    cross = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
    F[cross < 0] = F[cross < 0][:, [0, 2, 1]]
    F = F[np.abs(cross) > 1e-14 * w * height]
    V = np.stack([R * np.sin(P[:, 0] / R), P[:, 1], R * np.cos(P[:, 0] / R)], axis=1)
    if plane:
        V = np.stack([P[:, 0], P[:, 1], np.zeros(len(P))], axis=1)
    return V, F, P


def rigid_error(ST, P) -> tuple[float, float]:
    """Largest and mean distance of ``ST`` from ``P`` after the best rotation + translation, over P's extent."""
    a, b = ST - ST.mean(0), P - P.mean(0)
    U, _, Wt = np.linalg.svd(a.T @ b)
    Rm = U @ np.diag([1.0, np.sign(np.linalg.det(U @ Wt))]) @ Wt
    d = np.linalg.norm(a @ Rm - b, axis=1) / np.ptp(P, axis=0).max()
    return float(d.max()), float(d.mean())


def run_delaunay_cylinder(seeds=(0, 1, 2, 3)):
    """The Delaunay patches: the cylinder with its rim sampled, then without (issue 22), and a plane without."""
    for name, kw in (("delaunay cylinder", {}), ("delaunay cylinder, no rim", {"rim": False}),
                     ("delaunay plane, no rim", {"rim": False, "plane": True})):
        for seed in seeds:
            V, F, P = cylinder_patch(seed=seed, **kw)
            flat, t_land, res, t_inj = landmark_and_injective(Surface(name, V, F), Settings())
            for label, ST, sec in (("landmark", flat.ST, t_land), ("landmark+injective", res.ST, t_inj)):
                d = distortion_summary(V, F, ST)
                emax, emean = rigid_error(ST, P)
                print(f"{name} seed {seed} {len(V):6d} {label:20s} flipped {d['foldovers']:3d}  collapsed "
                      f"{_collapsed(ST, F):3d}  off the exact unrolling: max {100 * emax:.3f} %, mean "
                      f"{100 * emean:.4f} % of the extent  {sec:.2f} s"
                      + ("" if label == "landmark" else f"  ({res.start}, {res.iterations} it)"), flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", help="scan names to run (default: all)")
    args = ap.parse_args(argv)
    jobs = {n: (read_sidecar(REPO / "scans" / n), Settings()) for n in SYNTHETIC}
    jobs.update(real_sidecars())
    if len(jobs) == len(SYNTHETIC):
        print("../shared/scans is not present: synthetic samples only")
    names = [n for n in (*REAL, *SYNTHETIC) if n in jobs and (not args.only or n in args.only)]
    # Compile the numba kernels outside the timings.
    warm = build_mesh(*jobs["cylinder"])
    flatten(warm, Settings(landmarks=LandmarkSettings(grid=(5, 5))))
    print(f"{'scan':24s} {'n':>6s} {'method':20s} {'S1':>8s} {'S1_m':>8s} {'L2':>10s} {'flip':>5s} {'coll':>5s} "
          f"{'sec':>7s} {'inj/slim':>6s}  (landmark sec: geodesics + MDS + interpolation; injective: the refine "
          "stage; arap/slim: libigl)")
    verdicts = []
    for name in names:
        rows = run_scan(name, *jobs[name])
        print_rows(rows)
        verdicts.append(f"{name:24s} {verdict(rows)}")
        if name == "cylinder":
            print(f"cylinder: Stress-1 of the refined map {rows[1]['S1']:.2e} (wanted <= 1e-6)")
    print("\n".join(["", "targets:"] + verdicts))
    if not args.only or "delaunay" in args.only:
        print()
        run_delaunay_cylinder()
    return 0


if __name__ == "__main__":
    sys.exit(main())
