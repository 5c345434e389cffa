"""Capture sequences: the 3D registration (``register: 3d``) against the flat-texture alignment (``2d``), same run.

Run from the repository root::

    python benchmarks/sequence.py                  # both cases, both methods, best of 2 timings
    python benchmarks/sequence.py --rows 200 --repeat 1 --case head

Cases:

* ``head``: the deep synthetic head (:func:`flatscan.synthetic.face_sequence` with
  ``head=True``: the colour painted on the surface, so every skin point keeps its colour)
  turning about its vertical axis from -20 to +20 degrees in 5 frames; reference the
  frontal frame (``--reference 0``: the first, at -20 degrees).
* ``biwi``: the two real Kinect frames of ``../shared/scans/biwi-kinect-face`` through
  ``configs/sequence/biwi.yaml``.

Printed per method: every frame's ECC correlation with the reference after alignment,
the fine detail the mean keeps (Laplacian variance of the grey mean over that of the
reference's aligned texture, on the texels every frame covers, eroded by 2), the
biwi test's sharpness ratio (the mean's Laplacian variance over the frames' average),
the 3D motions and ICP RMS, and the wall seconds of the whole sequence (``flatten``:
the frames' own flattening, the same work for both methods; ``align``: the rest).
The two methods run alternately, ``--repeat`` times each, and the best time is kept:
the machine is shared, so only the ratio of two figures measured side by side means much.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from flatscan import synthetic
from flatscan.config.settings import Settings
from flatscan.sequence.config import load_sequence_config
from flatscan.sequence.rewrite import read_rgba
from flatscan.sequence.run import flatten_sequence

REPO = Path(__file__).resolve().parents[1]
OUTPUTS = ("flat_texture", "st_map", "metrics", "mesh")


def laplacian_var(rgba: np.ndarray, mask: np.ndarray) -> float:
    g = cv2.cvtColor(rgba[..., :3], cv2.COLOR_RGB2GRAY).astype(np.float64)
    return float(cv2.Laplacian(g, cv2.CV_64F)[mask].var())


def run_once(frames, out: Path, settings: Settings, reference, register: str) -> dict:
    marks = {}
    t0 = time.perf_counter()

    def progress(msg: str) -> None:
        if not msg.startswith("flatten") and "align" not in marks:
            marks["align"] = time.perf_counter()

    res = flatten_sequence(frames, out, settings, reference=reference, register=register, progress=progress)
    t1 = time.perf_counter()
    seq = out / "sequence"
    rows = res["rows"]
    imgs = [read_rgba(seq / "aligned" / f"{r['frame']}.png") for r in rows]
    ref = next(k for k, r in enumerate(rows) if r["status"] == "reference")
    mean = read_rgba(seq / "mean.png")
    allc = np.all([i[..., 3] > 127 for i in imgs], 0)
    allc = cv2.erode(allc.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    lv = [laplacian_var(i, allc) for i in imgs]
    return dict(rows=rows, seconds=t1 - t0, flatten=marks.get("align", t1) - t0, align=t1 - marks.get("align", t1),
                detail=laplacian_var(mean, allc) / lv[ref], sharp=laplacian_var(mean, allc) / float(np.mean(lv)),
                common=int(allc.sum()))


def report(name: str, register: str, runs: list[dict]) -> None:
    best = min(runs, key=lambda r: r["seconds"])
    r0 = runs[0]
    times = ", ".join(f"{r['seconds']:.2f}" for r in runs)
    print(f"  {register}: {best['seconds']:6.2f} s (flatten {best['flatten']:5.2f} s + align {best['align']:5.2f} s; "
          f"runs {times})")
    others = [r for r in r0["rows"] if r["status"] != "reference"]
    after = " ".join(f"{r['ecc_after']:.3f}" for r in others)
    rigid = " ".join(f"{r['ecc_rigid']:.3f}" for r in others)
    print(f"      ECC after: {after}   (before the 2D residual: {rigid})")
    print(f"      mean keeps {r0['detail']:.3f} of the reference's fine detail; mean / frames' average "
          f"{r0['sharp']:.3f} (on {r0['common']} texels all frames cover)")
    if register == "3d":
        for r in r0["rows"]:
            if r.get("rot_angle_deg") is not None:
                print(f"      {r['frame']}: 3D turn {r['rot_angle_deg']:.3f} deg about ({r['rot_axis_x']:+.3f}, "
                      f"{r['rot_axis_y']:+.3f}, {r['rot_axis_z']:+.3f}), t = ({r['tx_m'] * 1e3:+.2f}, "
                      f"{r['ty_m'] * 1e3:+.2f}, {r['tz_m'] * 1e3:+.2f}) mm, ICP RMS {r['icp_rms_mm']:.3f} mm, "
                      f"matched {r['matched']:.3f}, start {r['coarse']}")


def compare(name: str, frames, settings, reference, root: Path, repeat: int) -> None:
    print(f"{name}:")
    runs = {"2d": [], "3d": []}
    for k in range(repeat):
        for register in ("2d", "3d"):
            runs[register].append(run_once(frames, root / f"{name}-{register}-{k}", settings, reference, register))
    for register in ("2d", "3d"):
        report(name, register, runs[register])
    b2, b3 = (min(r["seconds"] for r in runs[m]) for m in ("2d", "3d"))
    print(f"  wall time 3d / 2d: {b3 / b2:.3f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", choices=("head", "biwi", "all"), default="all")
    ap.add_argument("--rows", type=int, default=270, help="head image rows (270: ~27k vertices per frame)")
    ap.add_argument("--reference", type=int, default=2, help="head: reference frame index (2 = frontal)")
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    settings = dataclasses.replace(Settings(), outputs=OUTPUTS)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        # numba's one-time compilation, before any clock
        warm = synthetic.write_sequence_folder(synthetic.face_sequence([(0, 0, 0, 0, 0, 0)] * 2, rows=40), root / "w")
        flatten_sequence(warm, root / "warm", settings, register="3d")
        if args.case in ("head", "all"):
            poses = [(0, a, 0, 0, 0, 0) for a in (-20, -10, 0, 10, 20)]
            frames = synthetic.face_sequence(poses, rows=args.rows, cols=int(round(0.9 * args.rows)), head=True)
            folders = synthetic.write_sequence_folder(frames, root / "head")
            n = [int((f.scan.depth > 0).sum()) for f in frames]
            compare(f"head turning -20..+20 deg, 5 frames of {args.rows} rows ({min(n)}-{max(n)} valid pixels), "
                    f"reference {args.reference}", folders, settings, args.reference, root, args.repeat)
        if args.case in ("biwi", "all"):
            cfg_path = REPO / "configs" / "sequence" / "biwi.yaml"
            if not (REPO.parent / "shared" / "scans" / "biwi-kinect-face").is_dir():
                print("biwi: ../shared/scans/biwi-kinect-face is not present; skipped")
                return
            cfg = load_sequence_config(cfg_path)
            s = dataclasses.replace(cfg.settings, outputs=OUTPUTS)
            compare("biwi Kinect frames 0 and 2", cfg.frames, s, cfg.reference, root, args.repeat)


if __name__ == "__main__":
    main()
