"""General-mesh flattening: the RealSense face through its OBJ against the range-grid path.

Runs ``flatscan.run.process_mesh_file`` on the face mesh in
``<repo>/../shared/scans/realsense-face-mesh`` (its faces as stored, the real
texture ``realsense_face3_sf2_deep.png`` instead of the .mtl's blank map) with
and without SMACOF, and ``flatscan.run.process_scan`` on the
same file read as a range grid (``realsense_face3_sf2_deep_input.obj`` as
``range:``, no clean-up), and prints Stress-1 and distortion of each.
Also a landmark-count sweep on an irregular cylinder patch (exact answer:
Stress-1 = 0).

    python benchmarks/general.py [--landmarks 625] [--quick]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
FACE = REPO.parent / "shared" / "scans" / "realsense-face-mesh"
sys.path.insert(0, str(REPO))


def run_general(settings, landmarks, out):
    from flatscan.run import process_mesh_file

    import dataclasses

    settings = dataclasses.replace(settings, landmarks=dataclasses.replace(settings.landmarks, count=landmarks))
    t = time.perf_counter()
    s = process_mesh_file(FACE / "realsense_face3_sf2_deep_input.obj", out, settings,
                          mesh_options={"texture": "realsense_face3_sf2_deep.png", "units": "mm"})
    m = json.loads((out / "metrics.json").read_text())
    return s, m, time.perf_counter() - t


def run_grid(settings, out):
    from flatscan.run import process_scan
    from flatscan.sources import read_sidecar

    scan = Path(tempfile.mkdtemp(prefix="facegrid-"))
    for name in ("realsense_face3_sf2_deep_input.obj", "realsense_face3_sf2_deep.png"):
        (scan / name).symlink_to(FACE / name)
    (scan / "scan.yaml").write_text("range: realsense_face3_sf2_deep_input.obj\ndepth_scale: 0.001\n"
                                    "texture: realsense_face3_sf2_deep.png\n")
    t = time.perf_counter()
    # the folder links to the capture: allowed here as a batch config's allow_outside_paths would
    s = process_scan(read_sidecar(scan, allow_outside_paths=True), out, settings)
    m = json.loads((out / "metrics.json").read_text())
    return s, m, time.perf_counter() - t


def row(label, s, m, sec):
    d = m["distortion"]
    print(f"  {label:34s} n={s['n_vertices']:6d} k={s['n_landmarks']:4d}  Stress-1 pairs {s['stress1_pairs']:.4f}"
          f"  landmarks {s['stress1_landmarks']:.4f}  share {s['spectrum_share']:.3f}  foldovers {s['foldovers']:3d}"
          f"  area |log| mean {d['area_distortion_mean']:.3f}  angle mean {d['angle_distortion_mean_deg']:.2f} deg"
          f"  {sec:5.1f} s")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--landmarks", type=int, default=625)
    ap.add_argument("--quick", action="store_true", help="skip SMACOF and the cylinder sweep")
    args = ap.parse_args(argv)
    import dataclasses

    from flatscan.config.settings import Settings

    outs = ("metrics", "flat_texture", "mesh")
    base = Settings(outputs=outs)
    if FACE.is_dir():
        print(f"RealSense face ({FACE.name}):")
        for refine in ("none",) if args.quick else ("none", "smacof"):
            st = dataclasses.replace(base, refine=refine)
            with tempfile.TemporaryDirectory() as d:
                row(f"general OBJ path, refine={refine}", *run_general(st, args.landmarks, Path(d)))
            with tempfile.TemporaryDirectory() as d:
                r = run_grid(st, Path(d))
                if r is not None:
                    row(f"range-grid path 25x25, refine={refine}", *r)
    else:
        print("../shared/scans absent: face skipped")
    if args.quick:
        return
    import numpy as np

    from flatscan.core.flatten import flatten
    from flatscan.core.geodesic import GeodesicSolver
    from flatscan.core.surface import Surface
    from flatscan import synthetic
    from flatscan.core.metrics import pair_sample, stress1_pairs

    cyl = synthetic.mesh_cylinder(h=0.002)
    V, F, P = cyl.V, cyl.F, cyl.params
    solver = GeodesicSolver(V, F)
    i, j = pair_sample(len(V), count=50000, seed=0)
    delta = np.linalg.norm(P[i] - P[j], axis=1)
    print(f"irregular cylinder patch R 50 mm, 120 deg x 80 mm, {len(V)} vertices (exact Stress-1 = 0):")
    for k in (25, 100, 400, 625):
        t = time.perf_counter()
        flat = flatten(Surface(name='cylinder', V=V, F=F), solver=solver, n_landmarks=k)
        sec = time.perf_counter() - t
        print(f"  k={k:4d}  Stress-1 vs exact {stress1_pairs(delta, flat.ST, i, j):.2e}  covering radius "
              f"{flat.landmarks.radius[-1] * 1e3:.2f} mm  {sec:.2f} s")


if __name__ == "__main__":
    main()
