"""Batch runs from a YAML config: ``flatscan run CONFIG.yaml`` and ``flatscan validate CONFIG.yaml``.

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

import dataclasses
import sys
from pathlib import Path

from flatscan.batch.config import (
    BatchConfig, BatchConfigError, BatchError, ExecutorConfig, load_batch_config, parse_batch_config,
)
from flatscan.batch.runner import BatchResult, run_batch, run_task
from flatscan.batch.sources import MeshFile, RangeScan, ScanJob, ScanSource, is_mesh

__all__ = ["BatchConfig", "BatchConfigError", "BatchError", "BatchResult", "ExecutorConfig", "ScanJob",
           "ScanSource", "RangeScan", "MeshFile", "is_mesh",
           "load_batch_config", "parse_batch_config", "run_batch", "run_task", "register_cli", "main_run",
           "main_validate"]

EXIT_OK, EXIT_FAILED, EXIT_CONFIG, EXIT_INTERRUPTED = 0, 1, 2, 130


def _load(args, command: str) -> BatchConfig | None:
    from flatscan.config.loader import YamlError

    try:
        cfg = load_batch_config(args.config, out=args.out)
        cfg.check_out()  # never write where an input is
    except BatchConfigError as exc:
        n = len(exc.items)
        print(f"flatscan {command}: {args.config}: {n} problem{'s' if n != 1 else ''}:", file=sys.stderr)
        print(str(exc), file=sys.stderr)
        return None
    except YamlError as exc:
        print(f"flatscan {command}: {exc}", file=sys.stderr)
        return None
    overrides = {}
    if getattr(args, "executor", None):
        overrides["type"] = args.executor
        if args.executor != "dask":
            overrides["address"] = None
    if getattr(args, "workers", None) is not None:
        if args.workers < 1:
            print(f"flatscan {command}: --workers: expected an integer >= 1, got {args.workers}", file=sys.stderr)
            return None
        overrides["workers"] = args.workers
    if overrides:
        cfg = dataclasses.replace(cfg, executor=dataclasses.replace(cfg.executor, **overrides))
    return cfg


def main_run(args) -> int:
    """``flatscan run``: exit 0 all ok, 1 some scan failed, 2 config error, 130 interrupted."""
    cfg = _load(args, "run")
    if cfg is None:
        return EXIT_CONFIG
    try:
        result = run_batch(cfg, force=args.force, strict=getattr(args, "strict", False))
    except BatchError as exc:
        print(f"flatscan run: error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    return result.exit_code


def main_validate(args) -> int:
    """``flatscan validate``: exit 0 valid, 1 some input does not open, 2 config error."""
    from flatscan.batch.inputs import check_inputs

    cfg = _load(args, "validate")
    if cfg is None:
        return EXIT_CONFIG
    bad = {name: probs for name, probs in check_inputs(cfg).items() if probs}
    ex = cfg.executor
    where = "" if ex.type == "serial" else (f" at {ex.address}" if ex.address else f", {ex.n_workers} workers")
    print(f"{cfg.path}: {len(cfg.scans)} scan{'s' if len(cfg.scans) != 1 else ''}, executor {ex.type}{where}, "
          f"out {cfg.out}")
    width = max((len(j.name) for j in cfg.scans), default=4)
    for job in cfg.scans:
        s = job.settings
        mark = "FAILED" if job.name in bad else "ok"
        if is_mesh(job.source):  # farthest-point landmarks
            print(f"  {mark:6s} {job.name:{width}s}  {job.source.path}  mesh, {job.source.options.landmarks} "
                  f"landmarks, {s.geodesic.method}, refine {s.refine}")
        else:
            print(f"  {mark:6s} {job.name:{width}s}  {job.source.range}  landmarks {s.landmarks.grid[0]}x"
                  f"{s.landmarks.grid[1]}, {s.geodesic.method}, {s.interpolation}, refine {s.refine}")
        for p in bad.get(job.name, ()):
            print(f"           {p}")
    if bad:
        print(f"flatscan validate: {len(bad)} scan{'s' if len(bad) != 1 else ''} with inputs that do not open",
              file=sys.stderr)
        return EXIT_FAILED
    print("valid: every input exists and opens (headers only; nothing computed)")
    return EXIT_OK


def register_cli(sub) -> None:
    """Add ``flatscan run`` and ``flatscan validate`` to the CLI."""
    p = sub.add_parser(
        "run", help="process the scans of a batch config into OUT/<scan>/ folders",
        description="Validate CONFIG (a batch YAML: see configs/reference.yaml), then flatten every scan it names "
                    "into OUT/<scan>/ (written atomically, with config.yaml and run.json), skipping scans whose "
                    "results are up to date. Writes OUT/summary.csv, OUT/summary.json and OUT/flatscan.log. "
                    "Exit code 0 all ok, 1 some scan failed, 2 config error, 130 interrupted (rerun to finish).")
    p.add_argument("config", type=Path, help="batch config YAML")
    p.add_argument("--out", type=Path, help="output root (overrides `out:` of the config)")
    p.add_argument("--force", action="store_true", help="redo scans whose results are up to date")
    p.add_argument("--executor", choices=["processes", "serial", "dask"], help="override `executor.type`")
    p.add_argument("--workers", type=int, help="override `executor.workers`")
    p.add_argument("--strict", action="store_true",
                   help="count a scan whose quality verdict is `warning` as failed (its reasons in summary.csv)")
    p.set_defaults(func=main_run)
    p = sub.add_parser(
        "validate", help="check a batch config and that every input opens, without computing",
        description="Validate CONFIG like `flatscan run` does (all problems with file and line), then check that "
                    "every input file exists and opens, reading headers only. Exit code 0 valid, 1 some input "
                    "does not open, 2 config error.")
    p.add_argument("config", type=Path, help="batch config YAML")
    p.add_argument("--out", type=Path, help="output root (overrides `out:` of the config)")
    p.set_defaults(func=main_validate)
