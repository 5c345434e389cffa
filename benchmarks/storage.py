"""Per-scan overhead of a batch on object storage (s3:// in and out) against local disk, in the same run.

Run from the repository root (needs ``pip install '.[test]'`` for s3fs and moto)::

    python benchmarks/storage.py                    # 6 sample scans, serial and 2 Dask workers
    python benchmarks/storage.py --scans 4 --rounds 1

The S3 API is moto's server on 127.0.0.1 (no traffic leaves the machine), so the
figures are flatscan's own overhead -- listing, ETags, the download into the
worker's temporary folder, the upload with the marker last, the summary -- plus
the HTTP round trips on the loopback; a real bucket adds its latency per
request, which the script counts (requests per scan). Each mode runs local
then s3:// in turn, ``--rounds`` times, and the best of each is compared, so a
busy machine slows both alike. The scans are copies of
``scans/{cylinder,face,sinsin}`` (200x200) with the README defaults (25x25
landmarks) and every output but the matplotlib plots.

Printed: seconds per scan for each mode, the overhead ratio (target <= 10 %),
requests and bytes per scan, the peak resident memory of this process (the
serial runs: one worker's share), and the rerun's cost (every scan skipped).
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import logging
import os
import re
import resource
import shutil
import socket
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SAMPLES = ["cylinder", "face", "sinsin"]
OUTPUTS = "[flat_texture, chessboard_overlay, flat_chessboard, st_map, mesh, landmarks, metrics]"


class Requests(logging.Handler):
    """Counts the requests moto's server answers (its werkzeug request log, not printed)."""

    def __init__(self):
        super().__init__(logging.INFO)
        self.n = 0
        self.by_method: dict[str, int] = {}

    def emit(self, record):
        self.n += 1
        parts = re.sub(r"\x1b\[[0-9;]*m", "", str(record.getMessage())).split('"')  # no terminal colours
        method = parts[1].split(" ", 1)[0] if len(parts) > 1 else "?"
        self.by_method[method] = self.by_method.get(method, 0) + 1


def start_server() -> tuple[object, str, Requests]:
    from moto.server import ThreadedMotoServer

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    counter = Requests()
    wz = logging.getLogger("werkzeug")
    wz.handlers[:] = [counter]
    wz.setLevel(logging.INFO)
    wz.propagate = False
    server = ThreadedMotoServer(ip_address="127.0.0.1", port=port, verbose=False)
    server.start()
    endpoint = f"http://127.0.0.1:{port}"
    os.environ.update(AWS_ENDPOINT_URL=endpoint, AWS_ACCESS_KEY_ID="bench", AWS_SECRET_ACCESS_KEY="bench",
                      AWS_DEFAULT_REGION="us-east-1")
    return server, endpoint, counter


def write_config(path: Path, scans: str, out: str, executor: str) -> Path:
    path.write_text(f"scans: ['{scans}']\nout: {out}\nexecutor: {executor}\n"
                    f"defaults:\n  chessboard: {{square: 0.01}}\n  outputs: {OUTPUTS}\n")
    return path


def timed(cfg_path: Path, *, force: bool) -> tuple[float, object]:
    from flatscan.batch import load_batch_config, run_batch

    t = time.perf_counter()
    cfg = load_batch_config(cfg_path)
    res = run_batch(cfg, force=force, log_to_stderr=False, progress=False)
    return time.perf_counter() - t, res


def transfer_only(fs, root: Path, n: int, local_s: float, repeats: int = 5) -> None:
    """The storage steps of one scan alone, timed apart from the pipeline (less exposed to CPU load).

    Per scan: its share of the input listing, the download of its inputs into a
    temporary folder, and the upload of one finished result folder (12 objects)
    with the claim first and the marker last; the median of ``repeats``.
    """
    import statistics

    from flatscan.storage import Mirror
    from flatscan.storage.transfer import fetch, listing, upload_result

    result = next(p for p in (root / "out-0-serial").iterdir() if (p / "run.json").is_file())
    times = []
    for r in range(repeats):
        t = time.perf_counter()
        found = listing("s3://bench/scans")
        t_list = (time.perf_counter() - t) / n
        one = [u for u in found if "/00-cylinder/" in u]
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            fetch([(u, Mirror(Path(tmp)).local(u)) for u in one])
            t_get = time.perf_counter() - t
        t = time.perf_counter()
        upload_result(result, f"s3://bench/transfer-{r}/{result.name}")
        t_put = time.perf_counter() - t
        times.append((t_list, t_get, t_put))
    med = [statistics.median(x[i] for x in times) for i in range(3)]
    total = sum(med)
    print(f"storage steps alone {total:.3f} s/scan (listing {med[0]:.3f}, download {med[1]:.3f}, upload "
          f"{med[2]:.3f}; median of {repeats}) = {100 * total / local_s:.1f} % of the local serial "
          f"{local_s:.2f} s/scan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scans", type=int, default=6, help="number of scans (default 6)")
    ap.add_argument("--rounds", type=int, default=2, help="local/s3 pairs per mode; the best of each is kept")
    args = ap.parse_args()
    import s3fs

    server, endpoint, counter = start_server()
    fs = s3fs.S3FileSystem()
    fs.mkdir("bench")
    methods: dict[str, int] = {}
    with tempfile.TemporaryDirectory(prefix="flatscan-storage-bench-") as tmp:
        root = Path(tmp)
        for i, name in zip(range(args.scans), itertools.cycle(SAMPLES)):
            shutil.copytree(REPO / "scans" / name, root / "scans" / f"{i:02d}-{name}")
        fs.put(str(root / "scans") + "/", "bench/scans/", recursive=True)
        in_bytes = sum(p.stat().st_size for p in (root / "scans").rglob("*") if p.is_file())
        print(f"{args.scans} scans ({', '.join(SAMPLES)} cycled, 200x200, {in_bytes / args.scans / 1e3:.0f} kB "
              f"in per scan), 25x25 landmarks, outputs {OUTPUTS}")
        print(f"S3 API: moto server at {endpoint}; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
        warm = write_config(root / "warm.yaml", str(root / "scans" / "00-cylinder"), str(root / "warm"), "serial")
        timed(warm, force=True)  # numba's kernels compiled or loaded once, outside the clock
        rows = {}
        for executor in ("serial", "{type: dask, workers: 2}"):
            label = "serial" if executor == "serial" else "dask, 2 workers"
            best = {"local": float("inf"), "s3": float("inf")}
            req = 0
            for r in range(args.rounds):
                for kind in ("local", "s3"):
                    scans = str(root / "scans" / "*/") if kind == "local" else "s3://bench/scans/*/"
                    out = str(root / f"out-{r}-{label[:6]}") if kind == "local" else f"s3://bench/out-{r}-{label[:6]}"
                    cfg = write_config(root / f"{kind}.yaml", scans, out, executor)
                    n0, m0 = counter.n, dict(counter.by_method)
                    t, res = timed(cfg, force=True)
                    assert res.exit_code == 0, res.rows
                    if kind == "s3":
                        req = counter.n - n0
                        methods = {k: v - m0.get(k, 0) for k, v in counter.by_method.items() if v - m0.get(k, 0)}
                    best[kind] = min(best[kind], t)
            rows[label] = (best, req)
            ratio = best["s3"] / best["local"] - 1.0
            print(f"{label:18s} local {best['local'] / args.scans:6.2f} s/scan   s3:// {best['s3'] / args.scans:6.2f} "
                  f"s/scan   overhead {100 * ratio:+5.1f} %   {req / args.scans:5.1f} requests/scan ("
                  + ", ".join(f"{k} {v / args.scans:.1f}" for k, v in sorted(methods.items())) + ")")
        out_objs = {p: i for p, i in fs.find("bench/out-0-serial", detail=True).items() if p.count("/") >= 3}
        out_bytes = sum(i["size"] for i in out_objs.values())
        print(f"outputs            {len(out_objs) / args.scans:5.1f} objects, {out_bytes / args.scans / 1e6:.2f} MB "
              "uploaded per scan (the summary and log aside)")
        cfg = write_config(root / "rerun.yaml", "s3://bench/scans/*/", "s3://bench/out-0-serial", "serial")
        fs.invalidate_cache()
        before = {p: i["ETag"] for p, i in fs.find("bench/out-0-serial", detail=True).items()}
        n0, m0 = counter.n, dict(counter.by_method)
        t, res = timed(cfg, force=False)
        assert res.counts["skipped"] == args.scans
        fs.invalidate_cache()
        same = {p: i["ETag"] for p, i in fs.find("bench/out-0-serial", detail=True).items()} == before
        methods = {k: v - m0.get(k, 0) for k, v in counter.by_method.items() if v - m0.get(k, 0)}
        print(f"rerun (all skipped) {t:5.2f} s, {counter.n - n0} requests for {args.scans} scans ("
              + ", ".join(f"{k} {v}" for k, v in sorted(methods.items()))
              + f"; the lock's PUT and DELETE); {len(before)} objects, "
              + ("none written again (same ETags)" if same else "SOME WRITTEN AGAIN"))
        transfer_only(fs, root, args.scans, rows["serial"][0]["local"] / args.scans)
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(f"peak RSS           {peak:.0f} MB (this process: the serial runs, one scan at a time)")
    server.stop()


if __name__ == "__main__":
    main()
