"""Shared by ``flatscan run`` and ``flatscan validate``: load a batch config with the flags on top."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from flatscan.cli._common import CommandError, checked_out

__all__ = ["load_config", "job_inputs"]


def job_inputs(job) -> list[Path]:
    """What one batch entry reads: its scan folder, sidecar, range and texture, or its mesh file and texture."""
    from flatscan.batch.sources import is_mesh

    src = job.source
    folder = None if is_mesh(src) else getattr(job, "folder", None)  # a mesh file is the file, not its folder
    found = [folder, getattr(src, "path", None), getattr(src, "range", None),
             getattr(src, "texture", None), getattr(getattr(src, "options", None), "texture", None)]
    return [Path(p) for p in found if p is not None]


def load_config(args, command: str):
    """The validated :class:`~flatscan.batch.BatchConfig`, or None after printing its problems.

    Also refuses an output root that flatscan must not write into (exit 2 via
    :class:`~flatscan.cli._common.CommandError`): an existing file, a folder of
    other things, or one that is, lies inside or holds an input.
    """
    from flatscan.batch import BatchConfigError, load_batch_config
    from flatscan.config.loader import YamlError

    from flatscan.cli._remote import fetch_config

    try:
        cfg = load_batch_config(fetch_config(args.config), out=args.out)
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
            raise CommandError(f"--workers: expected an integer >= 1, got {args.workers}")
        overrides["workers"] = args.workers
    if overrides:
        cfg = dataclasses.replace(cfg, executor=dataclasses.replace(cfg.executor, **overrides))
    from flatscan.storage import url_of

    if url_of(cfg.out) is not None:  # a prefix on object storage: listed once, refused with exit 2
        from flatscan.outputs import OutputTargetError

        try:
            cfg.check_out()
        except OutputTargetError as exc:
            raise CommandError(str(exc)) from None
        return cfg
    inputs = [p for job in cfg.scans for p in job_inputs(job)]
    checked_out(cfg.out, inputs, kind="batch", what="cannot use the output root")
    return cfg
