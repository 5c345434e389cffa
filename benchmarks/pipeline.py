"""End-to-end timing of ``flatscan flatten`` as a user runs it: ``python benchmarks/pipeline.py [--repeat N]``.

Each case runs the whole CLI process, ``python -m flatscan.cli flatten SCAN
--out OUT [--refine R]``, in a subprocess: interpreter start-up, imports,
loading the cached numba kernels, every output written. First, the same tiny
scan runs twice with an empty numba cache of its own (``NUMBA_CACHE_DIR`` in a
temporary folder): the first process compiles every kernel, the second loads
them, and the difference is printed as the compile seconds of a fresh
machine. Then one run on the tiny scan warms the user's own cache. The best of ``--repeat`` runs is printed with the
process's wall, user and system seconds (``os.wait4``) and peak resident
memory, and the stage seconds of that run read from its ``metrics.json``
(``metrics`` is its own line there). Cases: the 200x200 sin-sin sample
(40,000 vertices, the paper's setting: 25x25 landmarks), the 200x200 face
sample, and a synthetic 640x480 face-like capture; each at ``refine: none``
(the paper's method) and at ``refine: injective`` (the default, fold-free).

Last, the floor of the 40,000-vertex run: a bare interpreter's start-up,
the import of the fixed dependencies alone and numba's one-time
initialisation (each in fresh processes) and the geodesic sweeps of the
sin-sin run, summed against the 2 s target; and the same scan flattened
three times in one process (``process_scan``), the per-scan cost of a
long-lived process (a batch worker) once the per-process costs are paid.

The machine is shared: the load average is printed at the start and the end,
and CPU seconds (user + system) are steadier than wall seconds under load.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
ORDER = ["read", "mesh", "geodesic_setup", "geodesic", "mds", "interpolate", "refine", "metrics", "texture", "outputs", "total"]
TARGET_S = 2.0  # issue 15: a 40,000-vertex scan end to end, the whole process


def flatten_process(scan: Path, out: Path, refine: str = "none", env: dict | None = None) -> dict:
    """Run ``flatscan flatten`` in a fresh process; its wall/CPU seconds, peak RSS and stage seconds."""
    cmd = [sys.executable, "-m", "flatscan.cli", "flatten", str(scan), "--out", str(out), "--refine", refine]
    with tempfile.TemporaryFile() as err:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err, env=env)
        _, status, usage = os.wait4(proc.pid, 0)  # the child's own CPU seconds and peak RSS
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        if proc.returncode != 0:
            err.seek(0)
            raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{err.read().decode(errors='replace')}")
    m = json.loads((out / "metrics.json").read_text())
    return {"wall": wall, "user": usage.ru_utime, "sys": usage.ru_stime, "maxrss_mb": usage.ru_maxrss / 1024.0,
            "seconds": m["seconds"], "vertices": m["summary"]["n_vertices"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per case (fresh process each); the best is printed")
    ap.add_argument("--refine", default="none,injective", help="comma-separated refine settings to run")
    args = ap.parse_args()
    from flatscan import synthetic

    print(f"{os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f} at start; best of {args.repeat} "
          f"`python -m flatscan.cli flatten` processes per case (default settings)")
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        warm = synthetic.write_scan_folder(synthetic.face(40), tmp / "warm")
        cold_env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp / "numba-cache")}
        cold = flatten_process(warm, tmp / "cold-out", "injective", env=cold_env)
        cached = flatten_process(warm, tmp / "cached-out", "injective", env=cold_env)
        print(f"fresh machine (empty numba cache), a 40-row scan at refine injective: first process "
              f"{cold['wall']:.2f} s wall, second {cached['wall']:.2f} s: {cold['wall'] - cached['wall']:.1f} s "
              f"compiling the kernels once")
        w = flatten_process(warm, tmp / "warm-out", "injective")
        print(f"warm-up process on the same scan with the user's cache: {w['wall']:.2f} s wall")
        cases = [("sinsin sample 200x200", REPO / "scans" / "sinsin"),
                 ("face sample 200x200", REPO / "scans" / "face"),
                 ("face 640x480", synthetic.write_scan_folder(synthetic.face(480, 640), tmp / "face640"))]
        print(f"\n{'case':22s} {'refine':>7s} {'vertices':>9s} {'wall s':>7s} {'cpu s':>6s} {'sys s':>6s} "
              f"{'peak MB':>8s} {'start':>6s} | stage seconds of that run: " + " ".join(f"{k[:9]:>9s}" for k in ORDER))
        geodesic_s = None
        for name, scan in cases:
            for refine in args.refine.split(","):
                runs = [flatten_process(scan, tmp / f"out-{k}", refine) for k in range(args.repeat)]
                best = min(runs, key=lambda r: r["wall"])
                s = best["seconds"]
                if "sinsin" in name and refine == "none":
                    geodesic_s = s.get("geodesic")
                print(f"{name:22s} {refine:>7s} {best['vertices']:9d} {best['wall']:7.2f} "
                      f"{best['user'] + best['sys']:6.2f} {best['sys']:6.2f} {best['maxrss_mb']:8.0f} "
                      f"{best['wall'] - s.get('total', float('nan')):6.2f} | "
                      + " ".join(f"{s.get(k, float('nan')):9.3f}" for k in ORDER[:-1])
                      + f" {s.get('total', float('nan')):9.3f}")
                print(f"{'':22s} {'':>7s} {'':>9s} wall of the {len(runs)} runs: "
                      + ", ".join(f"{r['wall']:.2f}" for r in runs)
                      + (f"  (target: under {TARGET_S:.0f} s for the 40,000-vertex scan)" if "sinsin" in name else ""))
        _print_floor(args.repeat, geodesic_s)
    print(f"\nload average {os.getloadavg()[0]:.1f} at the end")


# What every `flatscan flatten` process imports before its first stage: the fixed dependencies.
FIXED_IMPORTS = "import numpy, scipy.sparse.csgraph, numba, cv2, OpenEXR, yaml, matplotlib.figure, matplotlib.backends.backend_agg"


def _process_seconds(code: str) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True)
    return time.perf_counter() - t0


# What the first compiled call of every process does once (loading numba's implementation registries).
NUMBA_INIT = "from numba.core.registry import cpu_target; cpu_target.target_context.refresh()"

# One process flattening the same scan several times: the first run pays the per-process costs.
WARM_RUNS = """
import dataclasses, sys, tempfile, time
from pathlib import Path
from flatscan.cli import process_defaults
from flatscan.config.settings import Settings
from flatscan.run import process_scan
process_defaults()
for k in range(3):
    t = time.perf_counter()
    process_scan(Path(sys.argv[1]), Path(tempfile.mkdtemp()), dataclasses.replace(Settings(), refine="none"))
    print(time.perf_counter() - t)
"""


def _print_floor(repeat: int, geodesic_s: float | None) -> None:
    """The part of the 40,000-vertex run no stage of flatscan can remove: start-up, imports, the sweeps."""
    bare = min(_process_seconds("pass") for _ in range(repeat))
    imports = min(_process_seconds(FIXED_IMPORTS) for _ in range(repeat)) - bare
    init = min(_process_seconds(FIXED_IMPORTS + "; " + NUMBA_INIT) for _ in range(repeat)) - bare - imports
    print(f"\nfloor of the 40,000-vertex run on this machine (best of {repeat} fresh processes):")
    print(f"  interpreter start-up                       {bare:6.2f} s")
    print(f"  imports of the fixed dependencies          {imports:6.2f} s  ({FIXED_IMPORTS[7:]})")
    print(f"  numba's one-time initialisation            {init:6.2f} s  (the first compiled call of a process)")
    if geodesic_s is not None:
        print(f"  625 x 40,000 geodesic sweeps (sinsin run)  {geodesic_s:6.2f} s")
        print(f"  sum                                        {bare + imports + init + geodesic_s:6.2f} s  "
              f"(target: the whole process under {TARGET_S:.0f} s)")
    res = subprocess.run([sys.executable, "-c", WARM_RUNS, str(REPO / "scans" / "sinsin")], check=True,
                         capture_output=True, text=True)
    runs = [float(x) for x in res.stdout.split()]
    print("  one process, the sinsin sample 3 times (process_scan, refine none): "
          + ", ".join(f"{r:.2f}" for r in runs) + " s; from the second on, what a long-lived process "
          "(a batch worker) pays per scan")


if __name__ == "__main__":
    main()
