"""End-to-end timing of the pipeline: ``python benchmarks/pipeline.py``.

Runs ``process_scan`` (read -> outputs written) on the 200x200 face sample,
the 200x200 sin-sin sample (40,000 vertices, the paper's setting: 25x25
landmarks) and on a synthetic 640x480 face-like capture, and prints per-stage seconds. The first run in a
process includes no numba compilation: a warm-up on a tiny scan runs first
(the compiled kernels are cached on disk anyway).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from flatscan import synthetic
from flatscan.config.settings import Settings, settings_from
from flatscan.run import process_scan

REPO = Path(__file__).resolve().parents[1]
ORDER = ["read", "mesh", "geodesic_setup", "geodesic", "mds", "interpolate", "metrics", "texture", "outputs", "total"]


def run(scan_dir: Path, settings: Settings, tmp: Path) -> dict:
    out = Path(tempfile.mkdtemp(dir=tmp))
    import json

    process_scan(scan_dir, out, settings)
    return json.loads((out / "metrics.json").read_text())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per case; the best is printed")
    args = ap.parse_args()
    settings = Settings()
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        warm = synthetic.write_scan_folder(synthetic.face(40), tmp / "warm")
        t0 = time.perf_counter()
        run(warm, settings_from({"landmarks": {"grid": [5, 5]}}), tmp)
        print(f"warm-up (loads cached kernels, compiles on a cold cache): {time.perf_counter() - t0:.2f} s")
        cases = [("face sample 200x200", REPO / "scans" / "face"),
                 ("sinsin sample 200x200", REPO / "scans" / "sinsin"),
                 ("face 640x480", synthetic.write_scan_folder(synthetic.face(480, 640), tmp / "face640"))]
        print(f"{'case':22s} {'vertices':>9s} " + " ".join(f"{k:>10s}" for k in ORDER))
        for name, scan in cases:
            best = None
            for _ in range(args.repeat):
                m = run(scan, settings, tmp)
                if best is None or m["seconds"]["total"] < best["seconds"]["total"]:
                    best = m
            s = best["seconds"]
            print(f"{name:22s} {best['summary']['n_vertices']:9d} "
                  + " ".join(f"{s.get(k, float('nan')):10.3f}" for k in ORDER))


if __name__ == "__main__":
    main()
