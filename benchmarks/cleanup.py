"""Clean-up filters, hand-written against scikit-image, on a real Kinect face (Biwi, frame 0).

Hole filling: the hand-written harmonic (Laplace) fill of
:func:`flatscan.sources.range.cleanup.harmonic_fill` against
``skimage.restoration.inpaint_biharmonic``. Holes are cut where the depth is
known -- disks of radius 2 to 6 pixels in the face, each with a 3-pixel ring
of valid depth (the biharmonic stencil reaches 2 pixels) -- and filled; the
error is measured inside the holes against the depth that was there.
Islands and holes: :func:`~flatscan.sources.range.cleanup.remove_islands` and
:func:`~flatscan.sources.range.cleanup.enclosed_holes` (``ndimage.label``)
against ``skimage.morphology.remove_small_objects`` / ``remove_small_holes``:
same pixels or not, and seconds.

The capture is ``biwi-face-0`` of ``configs/real.yaml`` (its sidecar, with
the clean-up reduced to the median-outlier test so the depth is the sensor's);
the holes are cut once in that depth and once in it after the configured
smoothing (a smooth surface, where the rim of a fill shows). Seconds are the
sum over the three hole sets of the best of ``--repeat`` runs.

    python benchmarks/cleanup.py [--scans ../shared/scans] [--repeat 5]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np
from scipy import ndimage

REPO = Path(__file__).resolve().parents[1]
RADII = (2, 3, 4, 6)
HOLES_PER_RADIUS = 12


def biwi_capture(scans: Path, cleanup):
    """``biwi-face-0`` of configs/real.yaml with ``cleanup`` instead of its own."""
    from flatscan.config.loader import load_yaml
    from flatscan.sources.range import capture_from_sidecar
    from flatscan.sources.range.sidecar import parse_sidecar

    entry = next(e for e in load_yaml(REPO / "configs" / "real.yaml")["scans"] if e.get("name") == "biwi-face-0")
    folder = scans / Path(entry["path"]).name
    sc = parse_sidecar(entry["sidecar"], folder / "scan.yaml")
    return capture_from_sidecar(dataclasses.replace(sc, extra=dataclasses.replace(sc.extra, cleanup=cleanup)))


def cut_holes(mask: np.ndarray, radius: int, k: int, seed: int = 0) -> list[np.ndarray]:
    """``k`` disjoint disks of ``radius`` pixels whose disk plus a 3-pixel ring is all valid."""
    rng = np.random.default_rng(seed)
    r, c = np.mgrid[-radius - 3:radius + 4, -radius - 3:radius + 4]
    ring = r ** 2 + c ** 2 <= (radius + 3) ** 2
    ok = ndimage.binary_erosion(mask, structure=ring)
    taken = np.zeros_like(mask)
    holes = []
    for _ in range(20000):
        if len(holes) == k:
            break
        cand = np.argwhere(ok & ~taken)
        if not len(cand):
            break
        y, x = cand[rng.integers(len(cand))]
        rr, cc = np.mgrid[0:mask.shape[0], 0:mask.shape[1]]
        d2 = (rr - y) ** 2 + (cc - x) ** 2
        holes.append(d2 <= radius ** 2)
        taken |= d2 <= (2 * radius + 7) ** 2
    return holes


def best_of(fn, repeat: int):
    out, best = None, np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return out, best


def fill_table(depth: np.ndarray, mask: np.ndarray, repeat: int, seeds=(0, 1, 2)) -> None:
    """Both fills on the same holes (``HOLES_PER_RADIUS`` per seed and radius, filled in one call)."""
    from skimage.restoration import inpaint_biharmonic

    from flatscan.sources.range.cleanup import harmonic_fill

    print(f"{'radius px':>9s} {'holes':>5s} {'pixels':>6s} | {'harmonic (own)':^29s} | "
          f"{'inpaint_biharmonic (skimage)':^29s}")
    print(f"{'':>9s} {'':>5s} {'':>6s} | {'rms mm':>8s} {'max mm':>8s} {'seconds':>9s} | "
          f"{'rms mm':>8s} {'max mm':>8s} {'seconds':>9s}")
    known = np.where(mask, depth, 0.0)
    for radius in RADII:
        errs, times, n_holes, n_px = {"own": [], "ski": []}, {"own": 0.0, "ski": 0.0}, 0, 0
        for seed in seeds:
            holes = cut_holes(mask, radius, HOLES_PER_RADIUS, seed)
            hole = np.logical_or.reduce(holes)
            cut = np.where(hole, 0.0, known)
            own, t_own = best_of(lambda: harmonic_fill(cut, hole), repeat)
            ski, t_ski = best_of(lambda: inpaint_biharmonic(cut, hole), repeat)
            for key, filled, t in (("own", own, t_own), ("ski", ski, t_ski)):
                errs[key].append((filled[hole] - depth[hole]) * 1e3)
                times[key] += t
            n_holes, n_px = n_holes + len(holes), n_px + int(hole.sum())
        row = [f"{radius:9d} {n_holes:5d} {n_px:6d}"]
        for key in ("own", "ski"):
            err = np.concatenate(errs[key])
            row.append(f"{np.sqrt(np.mean(err ** 2)):8.3f} {np.abs(err).max():8.3f} {times[key]:9.4f}")
        print(" | ".join(row))


def label_table(mask: np.ndarray, repeat: int, min_size: int = 200, max_area: int = 30) -> None:
    from skimage import morphology

    from flatscan.sources.range.cleanup import enclosed_holes, remove_islands

    (own, n), t_own = best_of(lambda: remove_islands(mask, min_size=min_size), repeat)
    ski, t_ski = best_of(lambda: morphology.remove_small_objects(mask, max_size=min_size - 1, connectivity=1),
                         repeat)
    print(f"islands < {min_size} px (4-connected): own removes {int(mask.sum() - own.sum())} px in {n} islands, "
          f"{t_own:.5f} s; remove_small_objects {int(mask.sum() - ski.sum())} px, {t_ski:.5f} s; "
          f"same pixels: {bool(np.array_equal(own, ski))}")
    (fill, n, left), t_own = best_of(lambda: enclosed_holes(mask, max_area=max_area), repeat)
    ski, t_ski = best_of(lambda: morphology.remove_small_holes(mask, max_size=max_area, connectivity=1), repeat)
    print(f"holes <= {max_area} px: own fills {int(fill.sum())} px in {n} enclosed holes ({left} larger left open), "
          f"{t_own:.5f} s; remove_small_holes fills {int((ski & ~mask).sum())} px, {t_ski:.5f} s "
          f"(it also fills invalid regions touching the border: {int((ski & ~mask & ~fill).sum())} px)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scans", type=Path, default=REPO.parent / "shared" / "scans")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    if not (args.scans / "biwi-kinect-face").is_dir():
        print(f"{args.scans / 'biwi-kinect-face'} is not present: nothing to measure")
        return 0
    from flatscan.sources.range.sidecar_keys import Cleanup, MedianOutlier

    cap = biwi_capture(args.scans, Cleanup(median_outlier=MedianOutlier(5, 0.01)))
    print(f"biwi-face-0: {cap.shape[0]}x{cap.shape[1]} grid, {int(cap.mask.sum())} valid pixels, "
          f"depth {np.nanmin(cap.depth):.3f}-{np.nanmax(cap.depth):.3f} m; best of {args.repeat} runs\n")
    print("holes cut in the sensor's depth (millimetre steps and noise):")
    fill_table(cap.depth, cap.mask, args.repeat)
    from flatscan.sources.range.cleanup import smooth_depth

    print("\nholes cut in the depth after the configured smoothing (sigma 1 px, depth_sigma 0.01 m):")
    fill_table(smooth_depth(cap.depth, cap.mask, sigma=1.0, depth_sigma=0.01), cap.mask, args.repeat)
    print()
    label_table(cap.mask, args.repeat)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
