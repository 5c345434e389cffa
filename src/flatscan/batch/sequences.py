"""A batch's ``sequence:`` entries: each capture sequence into ``OUT/<name>/``, after the scans.

Each entry runs :func:`flatscan.sequence.run.flatten_sequence` (its frames,
the reference's plane, ``OUT/<name>/sequence/``); a sequence is redone on
every run (no resume). One whose reference fails, or whose output place is
refused, is logged as failed and the batch goes on.
"""

from __future__ import annotations

import logging
import time

__all__ = ["run_sequences"]

log = logging.getLogger("flatscan.batch")


def run_sequences(config) -> list[dict]:
    """Run every sequence entry of ``config`` (a :class:`~flatscan.batch.config.BatchConfig`).

    Returns
    -------
    list of dict
        One per entry: ``name``, ``status`` (``ok``: every frame in the mean;
        ``partial``: some frame failed or left out; ``failed``), ``error``,
        ``frames`` and ``in_mean`` counts, ``folder``, ``seconds``; the
        batch's ``summary.json`` and ``summary.csv`` list them after the scans.
    """
    from flatscan.sequence.run import SequenceError, flatten_sequence

    out = []
    for job in config.sequences:
        folder = config.out / job.name
        log.info("sequence %s: %d frame(s) into %s", job.name, len(job.frames), folder)
        t0 = time.perf_counter()
        try:
            res = flatten_sequence(list(job.frames), folder, job.settings, reference=job.reference,
                                   progress=lambda m, n=job.name: log.info("sequence %s: %s", n, m), **job.align)
        except (SequenceError, ValueError, OSError) as exc:
            log.error("sequence %s failed: %s", job.name, exc)
            out.append({"name": job.name, "status": "failed", "error": str(exc), "frames": len(job.frames),
                        "in_mean": 0, "folder": "", "seconds": time.perf_counter() - t0})
            continue
        rows = res["rows"]
        n_in = sum(r["in_mean"] for r in rows)
        status = "ok" if n_in == len(rows) else "partial"
        bad = "; ".join(f"{r['frame']} {r['status']}" for r in rows if not r["in_mean"])
        log.info("sequence %s: %s, %d of %d frame(s) in the mean (reference %s)%s", job.name, status, n_in,
                 len(rows), res["reference"], f": {bad}" if bad else "")
        out.append({"name": job.name, "status": status, "error": bad, "frames": len(rows), "in_mean": n_in,
                    "folder": str(folder), "seconds": time.perf_counter() - t0})
    return out
