"""Objects in and out: listings with their sizes and ETags, downloads, and result prefixes whose marker goes last.

A result folder built locally is uploaded to ``URL/`` by :func:`upload_result`
in an order that never lets a half-written prefix pass for a finished one:

1. ``URL/.flatscan-upload.json`` (the *claim*: this prefix is being written by
   flatscan, and the objects it will hold) goes first;
2. a previous ``URL/run.json`` is deleted (the old result stops counting as
   done), then every output is uploaded;
3. ``URL/run.json`` (the marker, listing every output with its size) goes
   last; outputs of the previous result the new one lacks are deleted (only
   those its marker listed), then the claim.

An interrupted upload leaves the claim and no marker: the prefix is
flatscan's (a rerun may replace it) and is not done. A prefix holding objects
without a marker or a claim, or objects neither lists, is someone else's and
is never written (:func:`foreign_objects`).
"""

from __future__ import annotations

import json
import sys
import threading
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable

from flatscan.storage.urls import StorageError, canonical, filesystem, join_url, storage_error

__all__ = ["CLAIM", "MARKER", "LATE_OBJECTS", "etag_of", "slow", "listing", "fetch", "read_bytes", "read_json",
           "foreign_objects", "upload_result", "put_file", "remove"]

CLAIM = ".flatscan-upload.json"
MARKER = "run.json"
# Objects a result prefix holds beside the outputs its marker lists (written after the listing).
LATE_OBJECTS = frozenset({MARKER, CLAIM, "config.yaml", "report.html"})


def etag_of(info: dict) -> str | None:
    """The object's ETag (or the store's content hash) from an fsspec ``info`` mapping, quotes removed."""
    for k in ("ETag", "etag", "md5Hash", "content_md5", "md5"):
        v = info.get(k)
        if v:
            return str(v).strip('"')
    return None


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def slow(what: str, fn: Callable, *, every: float = 2.0, say: Callable[[str], None] | None = None):
    """``fn()``, with a line ``flatscan: WHAT ... N s`` every ``every`` seconds while it runs."""
    say = say or _say
    done = threading.Event()
    t0 = time.perf_counter()

    def beat():
        while not done.wait(every):
            say(f"flatscan: {what} ... {time.perf_counter() - t0:.0f} s")

    th = threading.Thread(target=beat, name="flatscan-progress", daemon=True)
    th.start()
    try:
        return fn()
    finally:
        done.set()
        th.join()


def listing(url: str, options: dict | None = None, *, say: Callable[[str], None] | None = None,
            every: float = 2.0) -> dict[str, dict]:
    """Every object below ``url`` (one flat listing, paged by the store): ``{URL: {"bytes", "etag"}}``.

    A missing prefix lists nothing; a missing bucket or a refused listing
    raises :class:`StorageError` naming ``url``. A listing that takes longer
    than ``every`` seconds reports its progress (``say``, default stderr).
    """
    fs, path = filesystem(url, options)
    t0 = time.perf_counter()
    try:
        found = slow(f"listing {url}", lambda: fs.find(path, detail=True, withdirs=False), every=every, say=say)
    except FileNotFoundError as exc:
        if "bucket" in str(exc).lower():
            raise storage_error(exc, url, "listing") from None
        return {}
    except Exception as exc:  # noqa: BLE001 -- the filesystem's errors, named by URL
        raise storage_error(exc, url, "listing") from None
    out = {}
    for p, info in found.items():
        if info.get("type", "file") == "file":
            out[canonical(fs.unstrip_protocol(p))] = {"bytes": int(info.get("size") or 0), "etag": etag_of(info)}
    if time.perf_counter() - t0 > every:
        (say or _say)(f"flatscan: listed {len(out)} objects below {url} in {time.perf_counter() - t0:.1f} s")
    return out


def fetch(pairs: list[tuple[str, Path]], options: dict | None = None) -> None:
    """Download each ``(URL, local path)`` (the store's concurrent batch where it has one)."""
    if not pairs:
        return
    fs, _ = filesystem(pairs[0][0], options)
    for _, local in pairs:
        Path(local).parent.mkdir(parents=True, exist_ok=True)
    try:
        fs.get([filesystem(u, options)[1] for u, _ in pairs], [str(p) for _, p in pairs])
    except Exception:  # noqa: BLE001 -- one by one: the one that fails is named (a passing retry is fine)
        for u, local in pairs:
            try:
                fs.get_file(filesystem(u, options)[1], str(local))
            except Exception as exc:  # noqa: BLE001
                raise storage_error(exc, u) from None


def read_bytes(url: str, options: dict | None = None, start: int | None = None, end: int | None = None) -> bytes:
    """Bytes ``[start, end)`` of an object (all of it by default); StorageError naming the URL."""
    fs, path = filesystem(url, options)
    try:
        return fs.cat_file(path, start=start, end=end)
    except Exception as exc:  # noqa: BLE001
        raise storage_error(exc, url) from None


def read_json(url: str, options: dict | None = None) -> dict | None:
    """A JSON object stored at ``url``; None when it is absent or not a JSON object."""
    try:
        data = json.loads(read_bytes(url, options))
    except StorageError as exc:
        if str(exc).endswith(": not found"):
            return None
        raise
    except ValueError:
        return None
    return data if isinstance(data, dict) else None


def foreign_objects(names: set[str], marker: dict | None, claim: dict | None) -> list[str] | None:
    """Objects of a result prefix (names relative to it) that flatscan did not write.

    None when the prefix holds objects and neither a flatscan marker nor a
    claim (none of it is flatscan's); else the names neither lists.
    """
    ours = set(LATE_OBJECTS)
    mark = False
    for doc in (marker, claim):
        if isinstance(doc, dict) and "flatscan" in doc:
            mark = True
            ours |= {o.get("path") for o in doc.get("outputs") or () if isinstance(o, dict)}
    if names and not mark:
        return None
    return sorted(n for n in names if n not in ours)


def put_file(local: Path, url: str, options: dict | None = None) -> None:
    """Upload one file to ``url`` (a StorageError naming it on failure)."""
    fs, path = filesystem(url, options)
    try:
        fs.put_file(str(local), path)
    except Exception as exc:  # noqa: BLE001
        raise storage_error(exc, url, "writing") from None


def remove(urls: list[str], options: dict | None = None) -> None:
    """Delete objects (absent ones are fine)."""
    if not urls:
        return
    fs, _ = filesystem(urls[0], options)
    for u in urls:
        try:
            fs.rm_file(filesystem(u, options)[1])
        except FileNotFoundError:
            pass
        except Exception as exc:  # noqa: BLE001
            raise storage_error(exc, u, "deleting") from None


def _describe(names: list[str]) -> str:
    return ", ".join(names[:4]) + (f" and {len(names) - 4} more" if len(names) > 4 else "")


def _check_replaceable(url: str, names: set[str], marker: dict | None, claim: dict | None) -> None:
    extra = foreign_objects(names, marker, claim)
    if extra is None:
        raise StorageError(f"{url}: holds {len(names)} object{'s' if len(names) != 1 else ''} without a flatscan "
                           f"{MARKER} ({_describe(sorted(names))}); flatscan replaces only what it wrote: "
                           "left untouched")
    if extra:
        raise StorageError(f"{url}: is a flatscan output, but holds {len(extra)} object"
                           f"{'s' if len(extra) != 1 else ''} flatscan did not write ({_describe(extra)}); "
                           "left untouched")


def upload_result(local: Path, url: str, options: dict | None = None, *,
                  put: Callable[[list[Path], list[str]], None] | None = None) -> list[dict]:
    """Upload the finished result folder ``local`` (holding its ``run.json``) to the prefix ``url``.

    The order of the module docstring: claim, old marker deleted, outputs,
    marker, stale outputs and claim deleted. ``put(files, urls)`` uploads the
    outputs (default: the store's concurrent batch upload).

    Returns
    -------
    list of dict
        Every uploaded object ``{"path": name below url, "bytes": size}``.

    Raises
    ------
    StorageError
        ``url`` holds objects flatscan did not write (nothing is touched), or
        an upload failed (naming the object; no marker was written).
    """
    from flatscan import __version__

    local = Path(local)
    files = sorted(p for p in local.rglob("*") if p.is_file())
    objects = [{"path": p.relative_to(local).as_posix(), "bytes": p.stat().st_size} for p in files]
    if MARKER not in {o["path"] for o in objects}:
        raise ValueError(f"local: {local} holds no {MARKER}")
    found = {u[len(url.rstrip('/')) + 1:]: v for u, v in listing(url, options).items()}
    marker = read_json(join_url(url, MARKER), options) if MARKER in found else None
    claim = read_json(join_url(url, CLAIM), options) if CLAIM in found else None
    _check_replaceable(url, set(found), marker, claim)
    fs, _ = filesystem(url, options)
    claim_file = local.parent / f"{local.name}{CLAIM}"
    claim_file.write_text(json.dumps({"flatscan": __version__, "kind": "upload", "outputs": objects,
                                      "started": datetime.now(timezone.utc).isoformat(timespec="seconds")}))
    try:
        put_file(claim_file, join_url(url, CLAIM), options)
    finally:
        claim_file.unlink(missing_ok=True)
    if marker is not None or MARKER in found:
        remove([join_url(url, MARKER)], options)
    outs = [p for p in files if p.name != MARKER or p.parent != local]
    targets = [join_url(url, p.relative_to(local).as_posix()) for p in outs]
    try:
        (put or (lambda fl, ul: fs.put([str(f) for f in fl], [filesystem(u, options)[1] for u in ul])))(outs, targets)
    except Exception as exc:  # noqa: BLE001 -- name the prefix; the marker is not written
        raise storage_error(exc, url, "uploading to") from None
    put_file(local / MARKER, join_url(url, MARKER), options)
    new = {o["path"] for o in objects}
    stale = [n for n in found if n not in new and n not in LATE_OBJECTS
             and (foreign_objects({n}, marker, claim) == [])]
    remove([join_url(url, n) for n in stale] + [join_url(url, CLAIM)], options)
    return objects
