"""The hidden temporary names flatscan writes beside an output, kept within a file name's length."""

from __future__ import annotations

import errno
import hashlib
import os
import tempfile
from pathlib import Path

__all__ = ["TMP_PREFIX", "NAME_MAX", "tmp_stem", "name_too_long", "make_tmp_dir"]

TMP_PREFIX = ".tmp-"
# Longest file name (bytes) of the usual file systems (ext4, xfs, btrfs, tmpfs, APFS, NTFS in UTF-16 units).
NAME_MAX = 255


def tmp_stem(name: str) -> str:
    """The part of ``name`` the hidden temporary names beside it carry (``.tmp-STEM.xxxxxxxx``, ``.old.PID``).

    ``name`` itself when those names fit in :data:`NAME_MAX` bytes; else its
    first 80 characters and a hash of the whole (a 250-character ``--out``
    would otherwise give a temporary name the system refuses).
    """
    if len(os.fsencode(f"{TMP_PREFIX}{name}.old.{2 ** 22}")) <= NAME_MAX:
        return name
    return f"{name[:80]}~{hashlib.sha1(os.fsencode(name)).hexdigest()[:10]}"


def name_too_long(name: str) -> str | None:
    """Why ``name`` cannot be a folder's name (longer than :data:`NAME_MAX` bytes), or None."""
    n = len(os.fsencode(name))
    if n <= NAME_MAX:
        return None
    return f"the folder name {name[:40]}... is {n} bytes long, more than the {NAME_MAX} a file name may have"


def make_tmp_dir(final: Path, refused: type = ValueError) -> Path:
    """A fresh hidden folder beside ``final`` (``.tmp-STEM.xxxxxxxx``); a failure names ``final``, not it.

    A parent that may not be written (permissions, read-only file system) raises ``refused`` (the
    output place is wrong); any other ``OSError`` keeps its type and errno (a full disk stays one).
    """
    try:
        return Path(tempfile.mkdtemp(prefix=f"{TMP_PREFIX}{tmp_stem(final.name)}.", dir=final.parent))
    except OSError as exc:
        msg = f"{final}: cannot be written there ({exc.strerror or exc} in {final.parent})"
        if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
            raise refused(msg) from None
        err = type(exc)(msg)
        err.errno = exc.errno
        raise err from None
