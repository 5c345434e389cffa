"""Helpers of the hostile-input tests (issue 25): a tree snapshot that never opens a FIFO."""

from __future__ import annotations

import hashlib
import os
import stat
from pathlib import Path


def snapshot(root: Path) -> dict[str, str]:
    """Every entry below ``root`` -> sha256 of a regular file's bytes, a link's target, or its kind.

    Unlike :func:`tests.cli.conftest.tree`, a FIFO is recorded, not read (reading one blocks).
    """
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in filenames + dirnames:
            p = Path(dirpath) / name
            rel = p.relative_to(root).as_posix()
            st = os.lstat(p)
            if stat.S_ISLNK(st.st_mode):
                out[rel] = "link:" + os.readlink(p)
            elif stat.S_ISREG(st.st_mode):
                out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
            elif not stat.S_ISDIR(st.st_mode):
                out[rel] = "special"
    return out


def changed(before: dict[str, str], after: dict[str, str], own: str | None = None) -> list[str]:
    """Entries of ``before`` lost or changed, and new ones outside ``own`` (flatscan's output folder)."""
    bad = [k for k in before if after.get(k) != before[k]]
    new = [k for k in after if k not in before and not (own and (k == own or k.startswith(own + "/")))]
    return sorted(bad + new)
