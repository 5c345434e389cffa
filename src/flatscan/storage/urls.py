"""fsspec URLs: which strings are URLs, the filesystem behind one, and errors that name the URL.

A URL is ``scheme://...`` with a scheme of two or more letters (``s3://``,
``gs://``, ``az://``, ``memory://``); ``file://`` URLs are local paths
(:func:`local_path`). The filesystem comes from fsspec with the scheme's own
configuration (for ``s3://``: the ``AWS_*`` variables including
``AWS_ENDPOINT_URL``, ``~/.aws``, an instance role), plus the batch config's
``storage_options:``. Those options may hold credentials: no message, log line
or output of flatscan ever contains them.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

__all__ = ["StorageError", "is_url", "local_path", "filesystem", "canonical", "join_url", "storage_error", "EXTRAS"]

_URL = re.compile(r"^([A-Za-z][A-Za-z0-9+.-]+)://")
# scheme -> (the fsspec package, flatscan's extra that installs it)
EXTRAS = {"s3": ("s3fs", "s3"), "s3a": ("s3fs", "s3"), "gs": ("gcsfs", "gcs"), "gcs": ("gcsfs", "gcs"),
          "az": ("adlfs", "azure"), "abfs": ("adlfs", "azure"), "abfss": ("adlfs", "azure")}


class StorageError(OSError):
    """Object storage cannot be used as asked; the message names the URL (never a credential)."""


def is_url(s: Any) -> bool:
    """Whether ``s`` is an fsspec URL other than ``file://`` (which is a local path)."""
    if not isinstance(s, str):
        return False
    m = _URL.match(s)
    return m is not None and m.group(1).lower() != "file"


def local_path(s: str) -> str:
    """``file:///a/b`` -> ``/a/b``; any other string unchanged."""
    if isinstance(s, str) and s.lower().startswith("file://"):
        return s[len("file://"):] or "/"
    return s


def canonical(url: str) -> str:
    """``scheme://a/b`` with the scheme in lower case, no empty or ``.`` parts and no trailing slash."""
    return join_url(url.partition("://")[0].lower() + "://" + url.partition("://")[2])


def join_url(url: str, *parts: str) -> str:
    """``url/part/...`` with single slashes; ``..`` and ``.`` parts resolved (never above the bucket)."""
    head, _, rest = url.partition("://")
    segs: list[str] = []
    for p in (rest, *parts):
        for s in str(p).split("/"):
            if s in ("", "."):
                continue
            if s == "..":
                if len(segs) > 1:
                    segs.pop()
                continue
            segs.append(s)
    return f"{head}://" + "/".join(segs)


def filesystem(url: str, options: dict | None = None):
    """``(fs, path)`` of ``url``: the fsspec filesystem and the path it takes (no scheme).

    Raises
    ------
    StorageError
        The scheme's fsspec package is not installed (naming the extra to
        install) or the scheme is unknown.
    """
    import fsspec

    scheme = url.partition("://")[0].lower()
    try:
        return fsspec.core.url_to_fs(url, **(options or {}))
    except ImportError:
        pkg, extra = EXTRAS.get(scheme, (f"the fsspec implementation of {scheme}://", None))
        how = f"pip install 'flatscan[{extra}]'" if extra else f"install {pkg}"
        raise StorageError(f"{url}: reading {scheme}:// URLs needs {pkg}: {how}") from None
    except ValueError as exc:
        if "Protocol not known" in str(exc):
            raise StorageError(f"{url}: unknown storage scheme {scheme}:// (fsspec knows no such protocol)") from None
        raise StorageError(f"{url}: cannot be opened ({_describe(exc)})") from None
    except TypeError as exc:  # a storage option the filesystem does not take
        raise StorageError(f"{url}: storage_options not accepted by the {scheme}:// filesystem "
                           f"({_describe(exc)})") from None


def _bucket(url: str) -> str:
    return url.partition("://")[2].split("/", 1)[0]


def _describe(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    return text if len(text) < 300 else text[:300] + " ..."


def storage_error(exc: BaseException, url: str, doing: str = "reading") -> StorageError:
    """A :class:`StorageError` naming ``url`` for a filesystem's exception.

    A missing bucket, permission denied and an unreachable endpoint get plain
    words; anything else keeps the filesystem's message.
    """
    if isinstance(exc, StorageError):
        return exc
    text = str(exc)
    low = text.lower()
    if isinstance(exc, PermissionError) or "accessdenied" in low.replace(" ", "") or "forbidden" in low \
            or "invalidaccesskeyid" in low or "signaturedoesnotmatch" in low:
        return StorageError(f"{url}: permission denied {doing} it ({_describe(exc)}); check the credentials "
                            "(the AWS_* variables, ~/.aws, the instance role, or `storage_options:`) and the "
                            "bucket's policy")
    if "bucket does not exist" in low or "nosuchbucket" in low:
        return StorageError(f"{url}: the bucket {_bucket(url)!r} does not exist")
    if isinstance(exc, FileNotFoundError):
        return StorageError(f"{url}: not found")
    if any(w in low for w in ("could not connect", "connect timeout", "cannot connect", "connection refused",
                              "endpoint url", "connection reset", "read timeout")):
        return StorageError(f"{url}: cannot reach the storage endpoint {doing} it ({_describe(exc)}); "
                            "check the network and AWS_ENDPOINT_URL")
    return StorageError(f"{url}: {doing} failed ({type(exc).__name__}: {_describe(exc)})")


def staged_root_parts(path: Path, root: Path) -> tuple[str, ...] | None:
    """The parts of ``path`` below ``root``, or None when it is not below it."""
    try:
        return Path(path).relative_to(root).parts
    except ValueError:
        return None
