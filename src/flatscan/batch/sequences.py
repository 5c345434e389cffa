"""A batch's ``sequence:`` entries: each capture sequence into ``OUT/<name>/``, after the scans.

Each entry runs :func:`flatscan.sequence.run.flatten_sequence` (its frames,
the reference's plane, ``OUT/<name>/sequence/``). A rerun skips an entry
whose ``OUT/<name>/`` holds a complete run of the same frames, inputs and
settings (:func:`flatscan.batch.resume.sequence_key`; ``--force`` redoes it).
One whose reference fails, or whose output place is refused, is logged as
failed and the batch goes on.
"""

from __future__ import annotations

import logging
import time

__all__ = ["run_sequences"]

log = logging.getLogger("flatscan.batch")


def run_sequences(config, *, force: bool = False) -> list[dict]:
    """Run every sequence entry of ``config`` (a :class:`~flatscan.batch.config.BatchConfig`).

    ``force`` redoes entries that are up to date (else they are ``skipped``).

    Returns
    -------
    list of dict
        One per entry: ``name``, ``status`` (``ok``: every frame in the mean;
        ``partial``: some frame failed or left out; ``failed``; ``skipped``:
        up to date from an earlier run), ``error``,
        ``frames`` and ``in_mean`` counts, ``folder``, ``seconds``; the
        batch's ``summary.json`` and ``summary.csv`` list them after the scans.
    """
    from flatscan.batch.resume import sequence_key, sequence_up_to_date
    from flatscan.sequence.run import SequenceError, flatten_sequence

    out = []
    for job in config.sequences:
        folder = config.out / job.name
        t0 = time.perf_counter()
        key = sequence_key(job)
        stored = None if force else sequence_up_to_date(folder, key)
        if stored is not None:
            log.info("sequence %s: skipped, up to date (%d frame(s) in %s)", job.name, len(job.frames), folder)
            out.append({"name": job.name, "status": "skipped", "error": "", "frames": len(job.frames),
                        "in_mean": len(job.frames), "folder": str(folder), "seconds": time.perf_counter() - t0})
            continue
        log.info("sequence %s: %d frame(s) into %s", job.name, len(job.frames), folder)
        try:
            res = flatten_sequence(list(job.frames), folder, job.settings, reference=job.reference,
                                   progress=lambda m, n=job.name: log.info("sequence %s: %s", n, m), key=key,
                                   **job.align)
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
