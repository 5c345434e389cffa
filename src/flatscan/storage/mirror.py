"""A local mirror of URLs: ``s3://bucket/a/b`` <-> ``ROOT/s3/bucket/a/b``, one path for one URL.

The batch validates a scan on object storage with the code that validates one
on disk: its ``scan.yaml`` is fetched into the mirror, the sidecar's relative
paths resolve there (``../`` included), and every path below the mirror's root
maps back to its URL (:meth:`Mirror.url`). Nothing but the small files the
config names (sidecars) is ever fetched into it; captures are read by the
worker that flattens them, into its own temporary folder.
"""

from __future__ import annotations

import atexit
import os
import re
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Mirror", "default_mirror", "url_of", "urls_in_text"]


@dataclass(frozen=True)
class Mirror:
    """The mapping between URLs and the paths below ``root`` (absolute)."""

    root: Path

    def local(self, url: str) -> Path:
        """The mirror path of ``url`` (``scheme://rest`` -> ``root/scheme/rest``)."""
        scheme, _, rest = url.partition("://")
        parts = [p for p in rest.split("/") if p not in ("", ".")]
        if ".." in parts:
            raise ValueError(f"url: '..' in {url!r}")
        return self.root.joinpath(scheme.lower(), *parts)

    def url(self, path: str | Path) -> str | None:
        """The URL that ``path`` (below the root) mirrors; None for any other path."""
        try:
            parts = Path(os.path.normpath(path)).relative_to(self.root).parts  # a sidecar's ../ resolved
        except ValueError:
            return None
        if not parts:
            return None
        return f"{parts[0]}://" + "/".join(parts[1:])


_DEFAULT: list[Mirror] = []


def _remove(root: Path) -> None:
    shutil.rmtree(root, ignore_errors=True)


def default_mirror() -> Mirror:
    """This process's mirror, in a temporary folder removed at exit."""
    if not _DEFAULT:
        root = Path(tempfile.mkdtemp(prefix="flatscan-mirror-")).resolve()
        atexit.register(_remove, root)
        _DEFAULT.append(Mirror(root))
    return _DEFAULT[0]


def urls_in_text(text: str) -> str:
    """``text`` with every path of this process's mirror written as its URL (for messages)."""
    if not _DEFAULT or not isinstance(text, str):
        return text
    root = re.escape(str(_DEFAULT[0].root))
    return re.sub(root + r"/([a-z0-9+.-]+)/", lambda m: m.group(1) + "://", text)


def url_of(path: str | Path | None) -> str | None:
    """The URL a path of this process's mirror stands for; None for a local path (or before any URL)."""
    if path is None or not _DEFAULT:
        return None
    return _DEFAULT[0].url(path)
