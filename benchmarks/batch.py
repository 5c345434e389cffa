"""Batch speed-up: 8 sample scans with `executor: processes` (2 workers) against `serial`.

Run from the repository root::

    python benchmarks/batch.py                 # 8 copies of the sample scans, README defaults
    python benchmarks/batch.py --scans 4 --landmarks 10 --workers 2

The scans are copies of ``scans/{cylinder,face,sinsin}`` (200x200 each) in a temporary
folder, so each batch starts from nothing. Both runs use the same config apart from
the executor, and the script checks that they give the same summary. The timings
include the workers' start-up (imports, Numba cache loading), as a user sees them.

It also prints the CPU time each run used: the pipeline's geodesic stage already runs
threads over all cores, so ``serial`` keeps more than one core busy and a process pool
has correspondingly less to gain on a 2-core machine (the CPU-seconds per wall-second
columns show how much).
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import os
import resource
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


def _cpu() -> float:
    """CPU seconds of this process and its finished children (the workers)."""
    a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime


def timed(config, executor: str, workers: int) -> tuple[float, float, object]:
    """Wall and CPU seconds of one batch run into its own output root."""
    cfg = dataclasses.replace(config, out=config.out / executor,
                              executor=dataclasses.replace(config.executor, type=executor, workers=workers))
    c, t = _cpu(), time.perf_counter()
    res = run_batch(cfg, log_to_stderr=False, progress=False)
    return time.perf_counter() - t, _cpu() - c, res


def same_summary(a, b, rel: float = 1e-9) -> bool:
    """Same scans, statuses, errors and metrics, floats to ``rel`` (the BLAS thread count changes roundoff)."""
    import math

    def close(x, y):
        if isinstance(x, float) and isinstance(y, float):
            return math.isclose(x, y, rel_tol=rel, abs_tol=1e-12)
        return x == y

    for ra, rb in zip(a.rows, b.rows, strict=True):
        if (ra["scan"], ra["status"], ra["error"]) != (rb["scan"], rb["status"], rb["error"]):
            return False
        ma = {k: v for k, v in ra["metrics"].items() if k != "seconds"}
        mb = {k: v for k, v in rb["metrics"].items() if k != "seconds"}
        if ma.keys() != mb.keys() or not all(close(ma[k], mb[k]) for k in ma):
            return False
    return True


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
        t_serial, c_serial, serial = timed(config, "serial", 1)
        print(f"serial                   {t_serial:7.1f} s   ({t_serial / args.scans:.2f} s per scan; "
              f"{c_serial:.1f} CPU s = {c_serial / t_serial:.2f} cores busy)")
        t_proc, c_proc, proc = timed(config, "processes", args.workers)
        print(f"processes ({args.workers} workers)    {t_proc:7.1f} s   ({t_proc / args.scans:.2f} s per scan; "
              f"{c_proc:.1f} CPU s = {c_proc / t_proc:.2f} cores busy)")
        print(f"load average after       {os.getloadavg()[0]:.2f}")
        print(f"speed-up                 {t_serial / t_proc:7.2f} x")
        same = same_summary(serial, proc)
        print(f"same summary             {'yes' if same else 'NO'} (metrics to 1e-9) "
              f"({serial.counts['ok']} ok / {proc.counts['ok']} ok)")


if __name__ == "__main__":
    main()
