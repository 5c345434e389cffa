"""Batch runs from a YAML config (command lines: :mod:`flatscan.cli.run`, :mod:`flatscan.cli.validate`).

The config (:mod:`flatscan.batch.config`, every key in ``configs/reference.yaml``)
is validated completely before anything runs; the runner
(:mod:`flatscan.batch.runner`) processes each scan into an atomic
``OUT/<name>/`` folder, skips up-to-date scans, keeps failures local and writes
``OUT/summary.csv``, ``OUT/summary.json`` and ``OUT/flatscan.log``.

Exit codes: 0 every scan ok (or up to date), 1 some scan failed (``validate``:
some input does not open), 2 the config is invalid (or the batch cannot start),
130 interrupted.
"""

from __future__ import annotations

from flatscan.batch.config import (
    BatchConfig, BatchConfigError, BatchError, ExecutorConfig, load_batch_config, parse_batch_config,
)
from flatscan.batch.runner import BatchResult, run_batch, run_task
from flatscan.batch.sources import ScanJob, ScanSource, is_mesh

__all__ = ["BatchConfig", "BatchConfigError", "BatchError", "BatchResult", "ExecutorConfig", "ScanJob",
           "ScanSource", "is_mesh", "load_batch_config", "parse_batch_config", "run_batch",
           "run_task"]
