"""What every command shares: exit codes, the error type commands raise, flag checks and output checks."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Iterable

__all__ = ["EXIT_OK", "EXIT_FAILED", "EXIT_USAGE", "EXIT_INTERRUPTED", "CommandError", "error", "landmark_count",
           "checked_out", "explain"]

# 0 done; 1 the work failed (a scan, an input); 2 the command line, config or output place is wrong
# (nothing was done); 130 interrupted.
EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


class CommandError(Exception):
    """A command stops with a message and an exit code (printed by :func:`flatscan.cli.main`)."""

    def __init__(self, message: str, code: int = EXIT_USAGE):
        super().__init__(message)
        self.code = code


def error(command: str, message: str) -> None:
    """Print ``flatscan COMMAND: error: MESSAGE`` on stderr."""
    print(f"flatscan {command}: error: {message}", file=sys.stderr)


def landmark_count(value: int | None, *, mesh: bool, flag: str = "--landmarks") -> int | None:
    """Check ``--landmarks N``: a sub-grid side (2..200) for scan folders, a count (>= 3) for mesh files."""
    if value is None:
        return None
    if mesh and value < 3:
        raise CommandError(f"{flag}: expected an integer >= 3 (farthest-point landmarks of a mesh file), "
                           f"got {value}")
    if not mesh and not 2 <= value <= 200:
        raise CommandError(f"{flag}: expected an integer from 2 to 200 (an N x N landmark sub-grid), got {value}")
    return value


def checked_out(out: Path, inputs: Iterable[Path], *, kind: str, what: str = "--out") -> Path:
    """``out`` resolved, or a :class:`CommandError` (exit 2) saying why flatscan may not write there."""
    from flatscan.outputs import OutputTargetError, check_output_target

    try:
        return check_output_target(out, inputs, kind=kind, what=what)
    except OutputTargetError as exc:
        raise CommandError(str(exc), EXIT_USAGE) from None


_HINTS = (
    # The core names its Python argument; on the command line it is a flag.
    ("pass cut_plane=(normal, offset) to cut it open",
     "cut it open with --cut-plane NX NY NZ D (triangles whose centroid c has n.c < D are removed, in the file's units; in a batch: "
     "mesh_options: {cut_plane: [nx, ny, nz, d]})"),
    ("(pass texture= to choose one)", "(choose one with --texture FILE; in a batch: mesh_options: {texture: FILE})"),
)


def explain(exc: BaseException, out: Path | None = None) -> str:
    """The message for a failure: a full disk said plainly, library hints in the CLI's words."""
    from flatscan.outputs import disk_full_message

    if out is not None:
        full = disk_full_message(exc, out)
        if full is not None:
            scan = getattr(exc, "scan", None)
            return f"{scan}: {full}" if scan else full
    text = str(exc)
    for old, new in _HINTS:
        text = text.replace(old, new)
    return text
