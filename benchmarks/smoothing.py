"""How much longer are geodesics on raw Kinect depth than on the smoothed surface?

``python benchmarks/smoothing.py`` reads the Biwi face frames of
``configs/real.yaml`` (from ``../shared/scans``; skipped when absent) with the
config's clean-up, once without depth smoothing and once per smoothing sigma,
keeps the pixels valid in every variant, and measures the mean geodesic
distance between a 7x7 grid of landmarks and the surface area. Kinect v1
quantisation steps make the raw surface rougher, hence longer and larger.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

from flatscan.batch.config import load_batch_config
from flatscan.core.geodesic import GeodesicSolver
from flatscan.sources.range import capture_from_sidecar
from flatscan.sources.range.sidecar_keys import Smooth
from flatscan.core.mesh import triangulate_grid

REPO = Path(__file__).resolve().parents[1]


def main() -> int:
    if not (REPO.parent / "shared" / "scans" / "biwi-kinect-face").is_dir():
        print("../shared/scans/biwi-kinect-face is not present: nothing to measure")
        return 0
    jobs = {j.name: j for j in load_batch_config(REPO / "configs" / "real.yaml", out=REPO / "out" / "unused").scans}
    print(f"{'scan':12s} {'smoothing':10s} {'vertices':>8s} {'pairs':>6s} {'mean geodesic mm':>17s} "
          f"{'raw / this':>10s} {'area cm2':>9s} {'raw / this':>10s}")
    for name in ("biwi-face-0", "biwi-face-2"):
        sc = jobs[name].sidecar
        base = sc.extra.cleanup
        variants = {"none (raw)": None, "sigma 1.0": Smooth(1.0, 0.01), "sigma 2.0": Smooth(2.0, 0.01)}
        caps = {k: capture_from_sidecar(dataclasses.replace(
                    sc, extra=dataclasses.replace(sc.extra, cleanup=dataclasses.replace(base, smooth=sm))))
                for k, sm in variants.items()}
        mask = np.logical_and.reduce([c.mask for c in caps.values()])  # one vertex set for all
        H, W = mask.shape
        grid = [(r, c) for r in np.linspace(10, H - 10, 7).astype(int) for c in np.linspace(10, W - 10, 7).astype(int)]
        meshes = {k: triangulate_grid(c.points, mask, footprint=c.footprint) for k, c in caps.items()}
        pix = [p for p in grid if all(m.pixel_vertex[p] >= 0 for m in meshes.values())]
        ref = None
        for label, mesh in meshes.items():
            src = np.array([mesh.pixel_vertex[p] for p in pix])
            d = GeodesicSolver(mesh.V, mesh.F).distances(src)[:, src][np.triu_indices(len(src), 1)]
            e1 = mesh.V[mesh.F[:, 1]] - mesh.V[mesh.F[:, 0]]
            e2 = mesh.V[mesh.F[:, 2]] - mesh.V[mesh.F[:, 0]]
            area = 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1).sum()
            ref = ref or (d.mean(), area)
            print(f"{name:12s} {label:10s} {mesh.n_vertices:8d} {len(d):6d} {d.mean() * 1e3:17.2f} "
                  f"{ref[0] / d.mean():10.4f} {area * 1e4:9.1f} {ref[1] / area:10.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
