"""Megapixel captures: seconds per stage, peak memory and accuracy of the multi-resolution path.

``python benchmarks/scale.py [--repeat N] [--sizes 320x240,640x480,1280x1024,2048x1536] [--refine none,injective]``

For each size a synthetic face-like capture (:func:`flatscan.synthetic.face`)
is written as a scan folder, then ``process_scan`` runs it end to end (read
-> every output written, textured OBJs and all images included) with the
default settings, in a *fresh subprocess* per run, so that the peak resident
memory (``resource.getrusage(RUSAGE_SELF).ru_maxrss`` of that process, Python
and imports included) belongs to that run alone. The best of ``--repeat``
runs is printed (other processes share the machine; the peak memory printed
is the largest of the runs), with the peak resident memory of each reported
stage (sampled every 2 ms from ``/proc/self/statm`` in a thread of the run),
the run-to-run spread of the wall time, and the size of every output file.
At 1280x1024 issue 15's targets are printed against the run (under 5 s wall,
under 1 GB peak, full-resolution stages under 1.5 s per megapixel, spread
under 15 %), with the process's CPU seconds (steadier on a shared machine).

Accuracy: at 640x480 the default (multi-resolution) solution is compared with
a full-resolution solution (``geodesic.max_vertices`` disabled; 625 fast
marching sources over all vertices) computed once:

* mean (s, t) displacement per valid pixel (from ``st_map.exr``), as a
  fraction of the flat extent (the larger side of the (s, t) bounding box);
* Stress-1 of both over the same pairs of full-resolution vertices whose
  reference distances are full-resolution geodesics (64 sources), and their
  relative difference.

At 1280x1024 (``refine: none``) the case runs again with the two per-process
costs that fall inside the full-resolution stages paid before the clock
starts -- matplotlib's import (the outputs stage's first figure) and numba's
one-time initialisation (the mesh stage's first compiled call) -- and both
are printed with the stages' seconds per megapixel without them.

The growth of cost with pixels is printed once the geodesic level is fixed
(it holds at most ``max_vertices`` vertices at every size above it): the
seconds of the stages that run at full resolution, per megapixel, and the
log-log slope between successive sizes (1.0 = linear).
"""

from __future__ import annotations

import argparse
import json
import math
import dataclasses
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ORDER = ["read", "mesh", "coarse_mesh", "geodesic_setup", "geodesic", "mds", "interpolate", "refine", "metrics", "texture",
         "outputs", "total"]
# Stages whose cost follows the full-resolution pixels (the rest runs on the geodesic level).
FULL_RES = ["read", "mesh", "coarse_mesh", "interpolate", "refine", "metrics", "texture", "outputs"]
# The stages on the geodesic level. metrics and texture run side by side (their seconds overlap), so
# the full-resolution stages' time is the scan's wall time without these, not a sum of FULL_RES.
GEODESIC_LEVEL = ["geodesic_setup", "geodesic", "mds"]


def full_res_seconds(seconds: dict) -> float:
    """Wall seconds of the full-resolution stages: ``total`` minus the geodesic level's stages."""
    return seconds["total"] - sum(seconds.get(k, 0.0) for k in GEODESIC_LEVEL)
SIZES = "320x240,640x480,1280x1024,2048x1536"


class _RssSampler:
    """Peak resident memory per reported stage, sampled from ``/proc/self/statm`` every ``dt`` seconds.

    The pipeline reports a stage when it starts (``progress``); a stage's peak
    is the largest sample from its start to the next stage's start (stages it
    does not report, e.g. ``coarse_mesh`` inside ``mesh``, count in the one
    before). The numba kernels and numpy release the GIL, so the sampling
    thread runs during them.
    """

    def __init__(self, dt: float = 0.002):
        import threading

        self.dt = dt
        self.page = os.sysconf("SC_PAGE_SIZE")
        self.stage = "start"
        self.peak: dict[str, float] = {}
        self.start_rss: dict[str, float] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def rss_mb(self) -> float:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * self.page / 2**20

    def _sample(self) -> None:
        r = self.rss_mb()
        if r > self.peak.get(self.stage, 0.0):
            self.peak[self.stage] = r

    def _run(self) -> None:
        while not self._stop.wait(self.dt):
            self._sample()

    def progress(self, stage: str) -> None:
        self._sample()  # the previous stage's last sample
        self.stage = stage
        self.start_rss[stage] = self.rss_mb()
        self._sample()

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._sample()
        self._stop.set()
        self._thread.join()


def _prepay() -> dict:
    """Pay the per-process costs that otherwise land inside the full-resolution stages; their seconds."""
    t = time.perf_counter()
    import matplotlib.backends.backend_agg  # noqa: F401 -- imported by the outputs stage's first figure
    import matplotlib.figure  # noqa: F401

    t_mpl = time.perf_counter() - t
    t = time.perf_counter()
    from numba.core.registry import cpu_target

    cpu_target.target_context.refresh()  # what the first compiled call of the mesh stage does once per process
    return {"matplotlib_import": t_mpl, "numba_init": time.perf_counter() - t}


def _child(scan: str, out: str, full: bool, refine: str, prepaid: bool = False) -> None:
    """Run one case in this (fresh) process and print its figures as JSON."""
    import resource

    from flatscan.cli import process_defaults
    from flatscan.config.settings import Settings, settings_from
    from flatscan.run import process_scan

    process_defaults()  # as the flatscan command sets up its process
    paid = _prepay() if prepaid else None

    settings = dataclasses.replace(Settings(), refine=refine)
    if full:
        settings = settings_from({"geodesic": {"max_vertices": None}}, base=settings)
    with _RssSampler() as rss:
        t0 = time.perf_counter()
        process_scan(scan, out, settings, progress=rss.progress)
        wall = time.perf_counter() - t0
    m = json.loads((Path(out) / "metrics.json").read_text())
    sizes = {f.name: f.stat().st_size for f in sorted(Path(out).iterdir()) if f.is_file()}
    print(json.dumps({"seconds": m["seconds"], "wall": wall, "level": (m.get("grid") or {}).get("geodesic_level"),
                      "stage_peak_mb": rss.peak, "stage_start_mb": rss.start_rss, "file_bytes": sizes,
                      "vertices": m["summary"]["n_vertices"], "stress1_pairs": m["summary"]["stress1_pairs"],
                      "stress1_landmarks": m["summary"]["stress1_landmarks"],
                      "texture": m["summary"]["flat_texture_size"], "foldovers": m["summary"]["foldovers"],
                      "refinement": m["mds"].get("refinement"), "prepaid": paid,
                      "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
                      "cpu": (lambda u: u.ru_utime + u.ru_stime)(resource.getrusage(resource.RUSAGE_SELF))}))


def _run(scan: Path, out: Path, full: bool = False, refine: str = "none", prepaid: bool = False) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    cmd = ([sys.executable, __file__, "--child", str(scan), str(out), "--refine", refine]
           + (["--full"] if full else []) + (["--prepaid"] if prepaid else []))
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise SystemExit(f"case {scan.name} failed:\n{res.stderr}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def _compare(scan: Path, out_full: Path, out_multi: Path) -> dict:
    """(s, t) displacement and Stress-1 of the multi-resolution result against the full one."""
    import numpy as np

    from flatscan.core.geodesic import GeodesicSolver
    from flatscan.sources.range import read_capture
    from flatscan.formats.images import read_exr_channels
    from flatscan.core.mesh import triangulate_grid
    from flatscan.core.metrics import pair_sample, stress1_pairs

    def st(out):
        ch = read_exr_channels(out / "st_map.exr")
        return np.stack([ch["S"], ch["T"]], -1).astype(np.float64)

    A, B = st(out_full), st(out_multi)
    ok = np.isfinite(A).all(-1) & np.isfinite(B).all(-1)
    extent = float(np.ptp(A[ok], axis=0).max())
    disp = np.linalg.norm(A[ok] - B[ok], axis=1)
    cap = read_capture(scan)
    mesh = triangulate_grid(cap.points, cap.mask, footprint=cap.footprint)
    r, c = mesh.vertex_pixel.T
    i, j = pair_sample(mesh.n_vertices, count=20000, seed=1, n_sources=64)
    src, row = np.unique(i, return_inverse=True)
    delta = GeodesicSolver(mesh.V, mesh.F).distances(src)[row, j]
    s_full = stress1_pairs(delta, A[r, c], i, j)
    s_multi = stress1_pairs(delta, B[r, c], i, j)
    return {"extent_m": extent, "mean_disp": float(disp.mean()), "max_disp": float(disp.max()),
            "pixels": int(ok.sum()), "stress_full": s_full, "stress_multi": s_multi}


STAGE_ORDER = ["read", "mesh", "geodesic", "metrics", "texture", "outputs"]


def _print_memory_and_files(rows: list) -> None:
    """Per-stage peak RSS (largest over the runs), wall spread, and the size of every output file."""
    print("\npeak resident MB per reported stage (mesh includes coarse_mesh; geodesic includes mds and "
          "interpolate), wall seconds and run-to-run spread (max - min) / min")
    print(f"{'capture':>10s} " + " ".join(f"{k:>9s}" for k in STAGE_ORDER) + f" {'wall s':>8s} {'spread':>7s}")
    for r in rows:
        w, h = r["size"]
        pk = r["stage_peak_mb"]
        print(f"{w:>4d}x{h:<5d} " + " ".join(f"{pk.get(k, 0.0):9.0f}" for k in STAGE_ORDER)
              + f" {r['wall']:8.2f} {100 * r['spread']:6.1f}%")
    names = sorted({k for r in rows for k in r["file_bytes"]})
    print("\noutput files, MB (PNG compression and EXR compression as written by flatscan.formats.images)")
    print(f"{'file':>24s} " + " ".join(f"{'%dx%d' % r['size']:>10s}" for r in rows))
    for name in names:
        print(f"{name:>24s} " + " ".join(f"{r['file_bytes'].get(name, 0) / 1e6:10.2f}" for r in rows))
    print(f"{'total':>24s} " + " ".join(f"{sum(r['file_bytes'].values()) / 1e6:10.2f}" for r in rows))


def _print_targets(rows: list) -> None:
    """Issue 15's targets at 1280x1024 against this run (wall of process_scan, peak RSS of the process)."""
    r = next((r for r in rows if r["size"] == (1280, 1024)), None)
    if r is None:
        return
    fr = full_res_seconds(r["seconds"])
    mp = 1280 * 1024 / 1e6
    print("\ntargets at 1280x1024 (issue 15): measured -> target")
    for what, val, lim, unit in (("wall (best run)", r["wall"], 5.0, "s"), ("peak RSS", r["maxrss_mb"], 1024.0, "MB"),
                                 ("full-res stages per MP", fr / mp, 1.5, "s/MP"),
                                 ("run-to-run spread", 100 * r["spread"], 15.0, "%")):
        print(f"  {what:24s} {val:9.3f} {unit:4s} -> under {lim:g} {unit}: {'met' if val < lim else 'NOT met'}")
    print(f"  process CPU seconds (user + system, imports included) of the best run: {r['cpu']:.2f}")


def _measure_sizes(tmp: Path, sizes: list, refine: str, repeat: int) -> list:
    """The best of ``repeat`` fresh-process runs of every size at ``refine``, with spread and peaks."""
    from flatscan import synthetic

    rows = []
    for w, h in sizes:
        scan = tmp / f"face{w}x{h}"
        if not scan.exists():
            synthetic.write_scan_folder(synthetic.face(h, w), scan)
        runs = [_run(scan, tmp / f"out{w}x{h}-{refine}-{k}", refine=refine) for k in range(repeat)]
        best = min(runs, key=lambda r: r["seconds"]["total"])
        best["maxrss_mb"] = max(r["maxrss_mb"] for r in runs)
        best["spread"] = (max(r["wall"] for r in runs) - min(r["wall"] for r in runs)) / min(r["wall"] for r in runs)
        best["stage_peak_mb"] = {k: max(r["stage_peak_mb"].get(k, 0.0) for r in runs) for k in best["stage_peak_mb"]}
        best["size"] = (w, h)
        best["out"] = tmp / f"out{w}x{h}-{refine}-{runs.index(best)}"
        best["scan"] = scan
        rows.append(best)
    return rows


def _refinement_text(ref: dict | None, seconds: dict | None = None) -> str:
    """One line of the metrics' ``mds.refinement`` section ('' without one; its reason when it did not run)."""
    if not ref:
        return ""
    if ref.get("stress1_before") is None:
        return f"; refine: {ref.get('reason')}"
    s = seconds or {}
    timing = (f", refine {s['refine']:.2f} s beside geodesic {s['geodesic']:.2f} s (x{s['refine'] / s['geodesic']:.2f})"
              if s.get("refine") and s.get("geodesic") else "")
    return (f"; refine on the {ref.get('on', 'mesh')} ({ref.get('vertices')} vertices): {ref['start']} start, "
            f"{ref['iterations']} iterations, converged {ref.get('converged')}, fold-free {ref['fold_free']}, "
            f"folded {ref['folded_triangles']}, boundary overlaps {ref.get('boundary_overlaps')}, "
            f"stress {ref['stress1_before']:.4f} -> {ref['stress1_after']:.4f} ({ref['landmarks']} landmarks)"
            + timing)


def _print_stages(rows: list, refine: str) -> None:
    print(f"\nrefine {refine}:\n{'capture':>10s} {'vertices':>9s} {'level':>12s} "
          + " ".join(f"{k[:9]:>9s}" for k in ORDER) + f" {'peak MB':>8s}")
    for r in rows:
        w, h = r["size"]
        lvl = r["level"]
        lv = f"{lvl['vertices']}/k={lvl['step']}" if lvl else "full"
        s = r["seconds"]
        print(f"{w:>4d}x{h:<5d} {r['vertices']:9d} {lv:>12s} "
              + " ".join(f"{s.get(k, 0.0):9.2f}" for k in ORDER) + f" {r['maxrss_mb']:8.0f}")
        print(f"{'':>10s} foldovers {r['foldovers']}" + _refinement_text(r.get("refinement"), s))


def _print_growth(rows: list) -> None:
    print("\ngrowth with pixels (stages at full resolution: " + ", ".join(FULL_RES)
          + "; wall seconds = total - " + " - ".join(GEODESIC_LEVEL) + ")")
    prev = None
    for r in rows:
        w, h = r["size"]
        mp = w * h / 1e6
        fr = full_res_seconds(r["seconds"])
        line = f"{w:>4d}x{h:<5d} {mp:5.2f} MP  full-res stages {fr:6.2f} s = {fr / mp:5.2f} s/MP"
        if prev is not None:
            slope = math.log(fr / prev[1]) / math.log(mp / prev[0])
            line += f"  slope vs previous {slope:4.2f}"
        print(line)
        prev = (mp, fr)


def _print_fixed_costs(tmp: Path, case: dict, refine: str, repeat: int) -> None:
    """The 1280x1024 case again with matplotlib imported and numba initialised before the clock starts."""
    runs = [_run(case["scan"], tmp / f"out-prepaid-{refine}-{k}", refine=refine, prepaid=True) for k in range(repeat)]
    best = min(runs, key=lambda r: r["seconds"]["total"])
    mp = case["size"][0] * case["size"][1] / 1e6
    fr = full_res_seconds(best["seconds"])
    cold = full_res_seconds(case["seconds"])
    p = best["prepaid"]
    print(f"\nper-process costs inside the full-res stages at 1280x1024 (best of {repeat}): matplotlib's import "
          f"{p['matplotlib_import']:.2f} s (outputs), numba's first-call initialisation {p['numba_init']:.2f} s (mesh)")
    print(f"  full-res stages with both paid before the clock: {fr:.2f} s = {fr / mp:.2f} s/MP "
          f"(as run: {cold:.2f} s = {cold / mp:.2f} s/MP); mesh {best['seconds']['mesh']:.2f} s, "
          f"outputs {best['seconds']['outputs']:.2f} s")


def _print_compare(tmp: Path, case: dict, refine: str) -> None:
    full = _run(case["scan"], tmp / f"out640x480-full-{refine}", full=True, refine=refine)
    cmp = _compare(case["scan"], tmp / f"out640x480-full-{refine}", case["out"])
    rel = abs(cmp["stress_multi"] - cmp["stress_full"]) / cmp["stress_full"]
    print(f"\n640x480 against the full-resolution solution (geodesics from 625 sources over all "
          f"{full['vertices']} vertices: {full['seconds']['total']:.1f} s, peak {full['maxrss_mb']:.0f} MB)")
    print(f"  mean (s,t) displacement {cmp['mean_disp'] * 1e3:.3f} mm = "
          f"{100 * cmp['mean_disp'] / cmp['extent_m']:.3f} % of the flat extent "
          f"({cmp['extent_m'] * 1e3:.1f} mm; max {100 * cmp['max_disp'] / cmp['extent_m']:.3f} %)")
    print(f"  Stress-1 over 20000 full-res vertex pairs (full-res geodesics): full {cmp['stress_full']:.5f}, "
          f"multi-resolution {cmp['stress_multi']:.5f}, relative difference {100 * rel:.2f} %")
    print(f"  landmark Stress-1: full {full['stress1_landmarks']:.5f}, "
          f"multi-resolution {case['stress1_landmarks']:.5f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2, help="runs per case (fresh process each); the best is printed")
    ap.add_argument("--sizes", default=SIZES, help="comma-separated WxH list")
    ap.add_argument("--no-compare", action="store_true", help="skip the full-resolution comparison at 640x480")
    ap.add_argument("--child", nargs=2, metavar=("SCAN", "OUT"), help=argparse.SUPPRESS)
    ap.add_argument("--full", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--prepaid", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--refine", default="none,injective",
                    help="comma-separated refine settings (none: the paper's method, where issue 15's targets "
                         "apply; injective: the default of flatscan run); one table each")
    args = ap.parse_args()
    if args.child:
        _child(args.child[0], args.child[1], args.full, args.refine, args.prepaid)
        return

    from flatscan import synthetic

    sizes = [tuple(int(x) for x in s.split("x")) for s in args.sizes.split(",")]
    print(f"{os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f} at start; best of {args.repeat} "
          f"fresh-process runs per case; default settings (25x25 landmarks, geodesic.max_vertices 60000), "
          f"refine {args.refine}")
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        warm = synthetic.write_scan_folder(synthetic.face(40), tmp / "warm")
        for refine in args.refine.split(","):
            _run(warm, tmp / f"warm-out-{refine}", refine=refine)  # numba kernels compiled / loaded into the cache
            rows = _measure_sizes(tmp, sizes, refine, args.repeat)
            _print_stages(rows, refine)
            _print_memory_and_files(rows)
            _print_targets(rows)
            _print_growth(rows)
            mega = next((r for r in rows if r["size"] == (1280, 1024)), None)
            if mega is not None and refine == "none":
                _print_fixed_costs(tmp, mega, refine, args.repeat)
            case = next((r for r in rows if r["size"] == (640, 480)), None)
            if case is not None and not args.no_compare:
                _print_compare(tmp, case, refine)
    print(f"\nload average {os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()
