"""One writer per result prefix: ``OUT/.flatscan.lock``, created by a conditional write, kept alive by a heartbeat.

Two ``flatscan run`` on the same ``out:`` prefix would interleave their
uploads, and the later summary would hide the earlier run's scans. On disk a
``flock`` prevents it; on object storage nothing is locked, so the run takes
this lock after checking the prefix and before deciding anything:

1. **Create.** ``PUT OUT/.flatscan.lock`` with ``If-None-Match: *`` (S3's
   conditional write; fsspec's ``mode="create"``): exactly one of two runs
   succeeds, the other is refused (exit 2), naming the holder (host, pid,
   when it started and last beat).
2. **Heartbeat.** Every ``beat`` seconds the holder rewrites the lock with
   ``If-Match`` on its own ETag (its "alive" time changes).
3. **Stale.** A lock whose last write is older than ``stale`` seconds, or
   whose process on this host has ended, belongs to a run that was killed
   or lost the network: it is replaced with ``If-Match`` on the stale ETag,
   so that of two runs taking it over only one wins.
4. **Release.** The lock is deleted at the end of the run (only while it is
   still this run's).

S3, and stores that implement its conditional writes, make steps 1-3 atomic.
Elsewhere (``memory://``, a store without conditional writes) the create is
checked by a read first: a guard against mistakes, not against a race.
"""

from __future__ import annotations

import json
import os
import socket
import threading
import time
from datetime import datetime, timezone

from flatscan.storage.urls import StorageError, filesystem, join_url, storage_error

__all__ = ["LOCK", "STALE", "BEAT", "PrefixLock", "acquire"]

LOCK = ".flatscan.lock"
STALE = 600.0  # seconds without a heartbeat: the run holding the lock is gone
BEAT = 60.0


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _age(info: dict) -> float:
    """Seconds since the object's last write (its ``LastModified``); 0 when the store does not say."""
    t = info.get("LastModified") or info.get("mtime") or info.get("created")
    if isinstance(t, datetime):
        return max(0.0, (datetime.now(timezone.utc) - t.astimezone(timezone.utc)).total_seconds())
    if isinstance(t, (int, float)):
        return max(0.0, time.time() - float(t))
    return 0.0


class PrefixLock:
    """The lock of one result prefix while this process holds it (:func:`acquire`; :meth:`release`)."""

    def __init__(self, url: str, options: dict | None, body: dict, etag: str | None, beat: float):
        self.url = join_url(url, LOCK)
        self.options = options
        self.body = body
        self.etag = etag
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._beat, args=(beat,), name="flatscan-lock", daemon=True)
        self._thread.start()
        _HELD.add(self.url)

    def _beat(self, every: float) -> None:
        while not self._stop.wait(every):
            try:
                self.etag = _put(self.url, self.options, {**self.body, "alive": _now()}, match=self.etag)
            except (StorageError, FileExistsError):
                return  # taken over (this run was silent longer than `stale`): the next release leaves it

    def release(self) -> None:
        """Stop the heartbeat and delete the lock, if it is still this run's."""
        self._stop.set()
        self._thread.join()
        _HELD.discard(self.url)
        fs, path = filesystem(self.url, self.options)
        try:
            held = _etag(fs.info(path))
            if self.etag is None or held == self.etag:
                fs.rm_file(path)
        except FileNotFoundError:
            pass
        except Exception as exc:  # noqa: BLE001
            raise storage_error(exc, self.url, "deleting") from None


def _etag(info: dict) -> str | None:
    from flatscan.storage.transfer import etag_of

    return etag_of(info)


def _conditional(fs) -> bool:
    """Whether the filesystem sends S3's conditional-write headers (``If-None-Match``, ``If-Match``)."""
    protocol = fs.protocol if isinstance(fs.protocol, (tuple, list)) else (fs.protocol,)
    return "s3" in protocol


def _refused(exc: BaseException) -> bool:
    """Whether a write failed on its condition (HTTP 412), not for another reason."""
    text = str(exc).lower()
    return isinstance(exc, FileExistsError) or "pre-condition" in text or "precondition" in text


def _put(url: str, options: dict | None, body: dict, *, create: bool = False, match: str | None = None) -> str | None:
    """Write the lock: only if absent (``create``), or only if its ETag is ``match``; its new ETag.

    A store that rejects the conditional headers (an S3 API without
    conditional writes) gets the write checked by a read instead. Raises
    FileExistsError when the condition does not hold.
    """
    fs, path = filesystem(url, options)
    data = json.dumps(body, indent=2).encode() + b"\n"
    out = None
    if _conditional(fs):
        try:
            out = fs.pipe_file(path, data, **({"mode": "create"} if create else {"IfMatch": f'"{match}"'}
                                              if match is not None else {}))
        except Exception as exc:  # noqa: BLE001
            if _refused(exc):
                raise FileExistsError(url) from None
            if create or match is not None:  # perhaps the headers: once more, checked by a read
                out = _checked_put(fs, path, url, data, create, match)
            else:
                raise storage_error(exc, url, "writing") from None
    else:
        out = _checked_put(fs, path, url, data, create, match)
    etag = out.get("ETag") if isinstance(out, dict) else None
    if etag:
        return str(etag).strip('"')
    try:
        return _etag(fs.info(path))
    except Exception:  # noqa: BLE001
        return None


def _checked_put(fs, path: str, url: str, data: bytes, create: bool, match: str | None):
    """The write of :func:`_put` on a store without conditional writes: the condition read first."""
    try:
        info = fs.info(path)
    except FileNotFoundError:
        info = None
    except Exception as exc:  # noqa: BLE001
        raise storage_error(exc, url) from None
    if (create and info is not None) or (match is not None and (info is None or _etag(info) != match)):
        raise FileExistsError(url)
    try:
        return fs.pipe_file(path, data)
    except Exception as exc:  # noqa: BLE001
        raise storage_error(exc, url, "writing") from None


_HELD: set[str] = set()  # the locks this process holds now


def _gone(held: dict, lock_url: str) -> bool:
    """Whether the lock's run was on this host and is over (its process has ended, or it is this process's
    own and no longer held: a run whose release could not reach the store)."""
    if not isinstance(held, dict) or held.get("host") != socket.gethostname() or not isinstance(held.get("pid"), int):
        return False
    if held["pid"] == os.getpid():
        return lock_url not in _HELD
    try:
        os.kill(held["pid"], 0)
    except ProcessLookupError:
        return True
    except OSError:  # alive, another user's
        return False
    return False


def acquire(url: str, options: dict | None = None, *, stale: float = STALE, beat: float = BEAT) -> PrefixLock:
    """Take the lock of the result prefix ``url`` (see the module docstring).

    Raises
    ------
    StorageError
        Another run holds the lock (naming it, its host and process, and when
        it last beat), or the lock cannot be written (naming the URL).
    """
    from flatscan import __version__

    lock_url = join_url(url, LOCK)
    body = {"flatscan": __version__, "kind": "lock", "host": socket.gethostname(), "pid": os.getpid(),
            "started": _now()}
    body["alive"] = body["started"]
    try:
        return PrefixLock(url, options, body, _put(lock_url, options, body, create=True), beat)
    except FileExistsError:
        pass
    fs, path = filesystem(lock_url, options)
    try:
        info = fs.info(path)
        held = json.loads(fs.cat_file(path))
    except FileNotFoundError:  # released meanwhile: one more try
        try:
            return PrefixLock(url, options, body, _put(lock_url, options, body, create=True), beat)
        except FileExistsError:
            info, held = {}, {}
    except ValueError:
        info, held = fs.info(path), {}
    except Exception as exc:  # noqa: BLE001
        raise storage_error(exc, lock_url) from None
    age = _age(info)
    if info and (age > stale or _gone(held, lock_url)):  # its run is gone: take it over, if nobody did first
        try:
            return PrefixLock(url, options, body, _put(lock_url, options, body, match=_etag(info)), beat)
        except FileExistsError:
            pass
    who = (f"pid {held.get('pid', '?')} on {held.get('host', '?')}, started {held.get('started', '?')}"
           if isinstance(held, dict) and held else "unknown process")
    raise StorageError(f"{url}: another flatscan run is writing here ({who}; last seen {age:.0f} s ago): "
                       f"wait for it to finish; a run that was stopped leaves {lock_url}, taken over once it is "
                       f"{stale:.0f} s old")
