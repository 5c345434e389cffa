"""Atomic result folders: a scan's outputs appear complete or not at all."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from flatscan.formats.images import atomic_path

__all__ = ["atomic_output_dir", "remove_stale", "write_json", "write_text", "TMP_PREFIX"]

TMP_PREFIX = ".tmp-"


@contextmanager
def atomic_output_dir(final: str | Path, *, replace: bool = True):
    """Yield a fresh temporary folder beside ``final``; move it into place on success.

    On any exception (including ``KeyboardInterrupt``) the temporary folder is
    removed and an existing ``final`` is left untouched. A folder left by a
    killed process keeps the ``.tmp-`` prefix, so it is never mistaken for a
    result and is cleaned by :func:`remove_stale`.
    """
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f"{TMP_PREFIX}{final.name}.", dir=final.parent))
    try:
        yield tmp
        from flatscan.formats.images import _umask

        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0700
        if final.exists():
            if not replace:
                raise FileExistsError(f"{final}: already exists")
            old = final.with_name(f"{TMP_PREFIX}{final.name}.old.{os.getpid()}")
            os.replace(final, old)
            os.replace(tmp, final)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def remove_stale(root: str | Path) -> list[Path]:
    """Remove temporary folders left in ``root`` by killed runs; return them."""
    root = Path(root)
    gone = []
    if root.is_dir():
        for p in root.iterdir():
            if p.name.startswith(TMP_PREFIX) and p.is_dir():
                shutil.rmtree(p, ignore_errors=True)
                gone.append(p)
    return gone


def write_json(path: str | Path, data: Any) -> None:
    """Write JSON atomically (NaN/inf written as null)."""
    text = json.dumps(_clean(data), indent=2, sort_keys=False)
    write_text(path, text + "\n")


def write_text(path: str | Path, text: str) -> None:
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")


def _clean(x):
    import math

    import numpy as np

    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, Path):
        return str(x)
    return x
