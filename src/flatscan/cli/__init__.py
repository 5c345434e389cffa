"""The ``flatscan`` command line: one module per command.

* :mod:`flatscan.cli.inspect` -- ``flatscan inspect SCAN``;
* :mod:`flatscan.cli.flatten` -- ``flatscan flatten SCAN --out OUT`` (a scan folder or a mesh file);
* :mod:`flatscan.cli.run` / :mod:`flatscan.cli.validate` -- batch configs;
* :mod:`flatscan.cli.compare` -- flatscan against baseline parameterisations;
* :mod:`flatscan.cli.sequence` -- ``flatscan sequence CONFIG_OR_FOLDER --out OUT`` (capture sequences);
* :mod:`flatscan.cli.report` -- ``report.html`` over an output folder;
* :mod:`flatscan.cli._common` -- exit codes, errors, flag and output-place checks;
* :mod:`flatscan.cli.progress` -- the progress object a run reports its stages to.

Exit codes: 0 done; 1 the work failed (a scan, an input); 2 the command line,
a config or the output place is wrong, and nothing was written; 130 interrupted.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from flatscan.cli._common import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_USAGE, CommandError, error, explain

__all__ = ["main", "build_parser", "process_defaults", "COMMANDS"]

#: The commands, in the order ``flatscan --help`` lists them: module names under :mod:`flatscan.cli`.
COMMANDS = ("inspect", "flatten", "run", "validate", "compare", "sequence", "report")


def build_parser() -> argparse.ArgumentParser:
    from flatscan import __version__

    p = argparse.ArgumentParser(
        prog="flatscan",
        description="Flat, low-distortion textures from textured range-image scans "
                    "(fast marching geodesics + classical scaling; Zigelman, Kimmel, Kiryati).")
    p.add_argument("--version", action="version", version=f"flatscan {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"flatscan.cli.{name}").register(sub)
    return p


def process_defaults() -> None:
    """Settings of a flatscan process (the CLI's and the workers it spawns), not of a library caller.

    numpy's transparent-huge-page hint on large arrays (``madvise``) is
    turned off unless ``NUMPY_MADVISE_HUGEPAGE`` is set: a scan allocates
    and frees many short-lived full-resolution arrays, and with the kernel's
    ``defrag`` on ``madvise`` each fault on them may wait for the kernel to
    compact memory. On a 1280x1024 capture this cost about 0.9 s of the 4-5 s
    and most of the system time (``benchmarks/scale.py``). The variable is
    set in ``os.environ`` so that spawned batch workers inherit the choice;
    ``NUMPY_MADVISE_HUGEPAGE=1`` keeps numpy's hint.
    """
    if "NUMPY_MADVISE_HUGEPAGE" in os.environ:
        return
    os.environ["NUMPY_MADVISE_HUGEPAGE"] = "0"
    try:  # numpy is already imported here: its import-time reading of the variable has passed
        from numpy._core.multiarray import _set_madvise_hugepage
    except ImportError:  # another numpy layout: the variable still reaches the workers
        return
    _set_madvise_hugepage(False)


def main(argv: list[str] | None = None) -> int:
    """Run ``flatscan ARGV``; return the exit code."""
    from flatscan.outputs import OutputTargetError

    process_defaults()

    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USAGE
    try:
        return int(args.func(args) or 0)
    except CommandError as exc:
        error(args.command, str(exc))
        return exc.code
    except OutputTargetError as exc:  # found at the moment of replacement: nothing was replaced
        error(args.command, str(exc))
        return EXIT_USAGE
    except (ValueError, OSError) as exc:
        error(args.command, explain(exc, getattr(args, "out", None)))
        return EXIT_FAILED
    except KeyboardInterrupt:
        print(f"flatscan {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
