"""``flatscan validate CONFIG``: the batch config and every input's header checked, nothing computed.

Exit codes: 0 valid, 1 some input does not open, 2 the config or the output root is invalid.
"""

from __future__ import annotations

import sys
from pathlib import Path

from flatscan.cli._batch import load_config
from flatscan.cli._common import EXIT_FAILED, EXIT_OK, EXIT_USAGE, CommandError, error

__all__ = ["register", "main_validate"]


def _job_line(job, mark: str, width: int) -> str:
    from flatscan.batch.remote import display

    s = job.settings
    src = getattr(job.source, "range", None)
    src = display(src) if src is not None else None
    if src is None:  # a mesh file: farthest-point landmarks
        return (f"  {mark:6s} {job.name:{width}s}  {display(job.source.path)}  mesh, {s.landmarks.count} "
                f"landmarks, {s.geodesic.method}, refine {s.refine}")
    return (f"  {mark:6s} {job.name:{width}s}  {src}  landmarks {s.landmarks.grid[0]}x"
            f"{s.landmarks.grid[1]}, {s.geodesic.method}, {s.interpolation}, refine {s.refine}")


def main_validate(args) -> int:
    try:
        return _main_validate(args)
    except CommandError as exc:
        error("validate", str(exc))
        return exc.code


def _main_validate(args) -> int:
    """``flatscan validate``: exit 0 valid, 1 some input does not open, 2 config error."""
    from flatscan.batch.inputs import check_inputs
    from flatscan.batch.remote import display

    cfg = load_config(args, "validate")
    if cfg is None:
        return EXIT_USAGE
    bad = {name: probs for name, probs in check_inputs(cfg).items() if probs}
    ex = cfg.executor
    where = "" if ex.type == "serial" else (f" at {ex.address}" if ex.address else f", {ex.n_workers} workers")
    print(f"{cfg.path}: {len(cfg.scans)} scan{'s' if len(cfg.scans) != 1 else ''}, executor {ex.type}{where}, "
          f"out {display(cfg.out)}")
    width = max([len(j.name) for j in cfg.scans] + [len(q.name) for q in cfg.sequences], default=4)
    for job in cfg.scans:
        print(_job_line(job, "FAILED" if job.name in bad else "ok", width))
        for p in bad.get(job.name, ()):
            print(f"           {p}")
    for q in cfg.sequences:
        print(f"  ok     {q.name:{width}s}  sequence of {len(q.frames)} frame(s), reference {q.reference!r} "
              f"-> {cfg.out / q.name}")
    if bad:
        print(f"flatscan validate: {len(bad)} scan{'s' if len(bad) != 1 else ''} with inputs that do not open",
              file=sys.stderr)
        return EXIT_FAILED
    print("valid: the config, and every input file exists and its header reads (format, size, channels); "
          "the pixels (which depths are valid, the mesh) are first read by run")
    return EXIT_OK


def register(sub) -> None:
    p = sub.add_parser(
        "validate", help="check a batch config and that every input opens, without computing",
        description="Validate CONFIG like `flatscan run` does (all problems with file and line, and the output "
                    "root), then check that every input file exists and opens, reading headers only. Exit code "
                    "0 valid, 1 some input does not open, 2 config or output root error.")
    from flatscan.cli._remote import path_or_url

    p.add_argument("config", type=path_or_url, help="batch config YAML (a path or a URL)")
    p.add_argument("--out", help="output root, a folder or a URL prefix (overrides `out:` of the config)")
    p.set_defaults(func=main_validate)
