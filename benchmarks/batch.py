"""Batch speed-up: 8 sample scans with `executor: processes` (2 workers) against `serial`.

Run from the repository root::

    python benchmarks/batch.py                 # 8 copies of the sample scans, README defaults
    python benchmarks/batch.py --scans 4 --landmarks 10 --workers 2

The scans are copies of ``scans/{cylinder,face,sinsin}`` (200x200 each) in a temporary
folder, so each batch starts from nothing. Both runs use the same config apart from
the executor, and the script checks that they give the same summary. The timings
include the workers' start-up (imports, Numba cache loading), as a user sees them.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import os
import shutil
import tempfile
import time
from pathlib import Path

from flatscan.batch import load_batch_config, run_batch

REPO = Path(__file__).resolve().parents[1]
SAMPLES = ["cylinder", "face", "sinsin"]


def make_scans(root: Path, n: int) -> None:
    for i, name in zip(range(n), itertools.cycle(SAMPLES)):
        shutil.copytree(REPO / "scans" / name, root / "scans" / f"{i:02d}-{name}")


def timed(config, executor: str, workers: int) -> tuple[float, object]:
    cfg = dataclasses.replace(config, out=config.out / executor,
                              executor=dataclasses.replace(config.executor, type=executor, workers=workers))
    t = time.perf_counter()
    res = run_batch(cfg, log_to_stderr=False, progress=False)
    return time.perf_counter() - t, res


def comparable(res) -> list:
    return [(r["scan"], r["status"], r["error"], {k: v for k, v in r["metrics"].items() if k != "seconds"})
            for r in res.rows]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scans", type=int, default=8, help="number of scans (default 8)")
    ap.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--landmarks", type=int, default=25, help="landmark grid side (default 25)")
    ap.add_argument("--plots", action="store_true", help="also write the matplotlib plots (all outputs)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="flatscan-batch-bench-") as tmp:
        root = Path(tmp)
        make_scans(root, args.scans)
        outputs = "[all]" if args.plots else \
            "[flat_texture, chessboard_overlay, flat_chessboard, st_map, mesh, landmarks, metrics]"
        (root / "batch.yaml").write_text(
            f"scans: [scans/*/]\nout: out\ndefaults:\n  landmarks: {{grid: {args.landmarks}}}\n"
            f"  outputs: {outputs}\n")
        config = load_batch_config(root / "batch.yaml")
        print(f"{args.scans} scans ({', '.join(SAMPLES)} cycled, 200x200), {args.landmarks}x{args.landmarks} "
              f"landmarks, outputs {outputs}")
        print(f"load average before      {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores "
              "(other work on the machine shrinks the speed-up)")
        t_serial, serial = timed(config, "serial", 1)
        print(f"serial                   {t_serial:7.1f} s   ({t_serial / args.scans:.2f} s per scan)")
        t_proc, proc = timed(config, "processes", args.workers)
        print(f"processes ({args.workers} workers)    {t_proc:7.1f} s   ({t_proc / args.scans:.2f} s per scan)")
        print(f"load average after       {os.getloadavg()[0]:.2f}")
        print(f"speed-up                 {t_serial / t_proc:7.2f} x")
        same = comparable(serial) == comparable(proc)
        print(f"same summary             {'yes' if same else 'NO'} "
              f"({serial.counts['ok']} ok / {proc.counts['ok']} ok)")


if __name__ == "__main__":
    main()
