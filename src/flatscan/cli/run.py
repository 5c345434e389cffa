"""``flatscan run CONFIG``: every scan of a batch config into ``OUT/<scan>/`` folders.

Exit codes: 0 every scan ok (or up to date), 1 some scan failed (with
``--strict``: or carries a quality warning), 2 the config or the output root
is invalid (or the batch cannot start), 130 interrupted.
"""

from __future__ import annotations

import inspect
from pathlib import Path

from flatscan.cli._batch import load_config
from flatscan.cli._common import EXIT_USAGE, CommandError, error

__all__ = ["register", "main_run"]


def main_run(args) -> int:
    try:
        return _main_run(args)
    except CommandError as exc:
        error("run", str(exc))
        return exc.code


def _main_run(args) -> int:
    """``flatscan run``: exit 0 all ok, 1 some scan failed, 2 config error, 130 interrupted."""
    from flatscan.batch import BatchError, run_batch

    cfg = load_config(args, "run")
    if cfg is None:
        return EXIT_USAGE
    kwargs = {}
    if getattr(args, "strict", False):
        if "strict" not in inspect.signature(run_batch).parameters:
            raise CommandError("--strict: this flatscan's batch runner gives no quality verdicts to be strict about")
        kwargs["strict"] = True
    try:
        result = run_batch(cfg, force=args.force, **kwargs)
    except BatchError as exc:
        error("run", str(exc))
        return EXIT_USAGE
    return result.exit_code


def register(sub) -> None:
    p = sub.add_parser(
        "run", help="process the scans of a batch config into OUT/<scan>/ folders",
        description="Validate CONFIG (a batch YAML: see configs/reference.yaml), then flatten every scan it names "
                    "into OUT/<scan>/ (written atomically, with config.yaml and run.json), skipping scans whose "
                    "results are up to date. Writes OUT/summary.csv, OUT/summary.json, OUT/report.html and OUT/flatscan.log "
                    "(a rerun with nothing to do writes nothing). OUT may be a URL prefix (s3://...; one run at a "
                    "time: OUT/.flatscan.lock). "
                    "OUT must be new, empty or a batch output of flatscan's, and may not be, lie inside or hold "
                    "an input. Exit code 0 all ok, 1 some scan failed (--strict: or has a quality warning), "
                    "2 config or OUT error, 130 interrupted (rerun to finish).")
    from flatscan.cli._remote import path_or_url

    p.add_argument("config", type=path_or_url, help="batch config YAML (a path or a URL)")
    p.add_argument("--out", help="output root, a folder or a URL prefix (overrides `out:` of the config)")
    p.add_argument("--force", action="store_true", help="redo scans whose results are up to date")
    p.add_argument("--strict", action="store_true",
                   help="a scan whose quality verdict is a warning counts as failed (exit 1)")
    p.add_argument("--executor", choices=["processes", "serial", "dask"], help="override `executor.type`")
    p.add_argument("--workers", type=int, help="override `executor.workers`")
    p.set_defaults(func=main_run)
