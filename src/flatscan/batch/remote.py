"""Batches on object storage: scans read from URLs, results uploaded to an ``out:`` prefix.

The local pipeline runs unchanged; this module moves bytes around it.

* **Config.** A URL entry of ``scans:`` (folder, glob, sidecar or mesh file) is
  listed once (:func:`stage_entry`: one flat listing, which also gives every
  object's size and ETag); each matched scan folder's ``scan.yaml`` is fetched
  into this process's mirror (:mod:`flatscan.storage.mirror`), where the code
  that validates a scan on disk validates it. A URL ``out:`` is a mirror path
  too (:meth:`~flatscan.batch.config.BatchConfig.check_out` calls
  :func:`check_out`).
* **Resume.** A scan's inputs are identified by their ETags (or SHA-256 where the
  store has none, :func:`input_hashes`); a scan is done when its prefix's
  ``run.json`` holds the same key and every output it lists is there with its
  size (:func:`up_to_date`), all from one listing of the out prefix and its
  markers (:class:`OutSnapshot`).
* **Workers.** :func:`run_remote` runs in the worker: it downloads the scan's
  inputs into its own temporary folder, runs the local task there and uploads
  the result with the marker last (:func:`flatscan.storage.transfer.upload_result`).
  Only the summary record goes back to the client.
* **The batch's own files.** ``summary.json``, ``summary.csv`` and
  ``report.html`` (:func:`report_rows` fetches each scan's ``metrics.json`` for
  it) are uploaded when the scans are done, ``flatscan.log`` last
  (:func:`publish`: not when the prefix holds the same bytes); a rerun with
  nothing to do uploads none of them (:func:`previous_summary`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import re
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from flatscan.batch.sources import ScanJob, scan_inputs
from flatscan.storage import Mirror, StorageError, canonical, default_mirror, filesystem, join_url, storage_error, url_of
from flatscan.storage.lock import LOCK
from flatscan.storage.transfer import CLAIM, MARKER, fetch, foreign_objects, listing, read_bytes, upload_result

__all__ = ["RemoteSpec", "OutSnapshot", "stage_entry", "is_remote", "remote_input_hashes", "remote_up_to_date", "check_out",
           "run_remote", "to_urls", "display", "pull_log", "publish", "previous_summary", "report_rows",
           "check_remote_inputs"]

_GLOB = re.compile(r"[*?\[]")
_INFO: dict[str, dict] = {}  # URL -> {"bytes", "etag"}, from this process's listings
_SNAPSHOTS: dict[str, "OutSnapshot"] = {}
REUSE = 30.0  # seconds a listing of the out prefix may be reused by the check before the lock
ROOT_OBJECTS = frozenset({"summary.csv", "summary.json", "flatscan.log", "report.html", MARKER, LOCK})


@dataclass(frozen=True)
class RemoteSpec:
    """What a worker needs to read a scan from URLs and upload its result (picklable).

    ``root`` is the client's mirror root (the task's paths below it stand for
    URLs); ``options`` the batch's ``storage_options:`` (never shown).
    """

    root: str
    inputs: tuple = ()  # URLs of the scan's input files
    options: dict = field(default_factory=dict, repr=False, compare=False)


def display(p: Any) -> str:
    """A path as the user named it: the URL for a mirror path, else the path."""
    return url_of(p) or str(p)


def to_urls(x: Any) -> Any:
    """``x`` with every mirror path (str or Path, in dicts and lists) replaced by its URL."""
    if isinstance(x, (str, Path)):
        u = url_of(x) if (isinstance(x, Path) or x.startswith("/")) else None
        return u if u is not None else x
    if isinstance(x, dict):
        return {k: to_urls(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [to_urls(v) for v in x]
    return x


# --- config: URL entries ---------------------------------------------------------------------------

def stage_entry(pattern: str, options: dict, out_root: Path, mesh_suffixes) -> tuple[list[Path], list[str]]:
    """Mirror paths of what a URL entry of ``scans:`` names, and the URLs it names inside ``out_root`` (left out).

    A folder (any prefix with objects below it; its ``scan.yaml`` fetched),
    a ``.yaml`` sidecar (fetched) or a mesh file (an empty stand-in: the worker
    reads the mesh). Raises :class:`StorageError` naming the URL (missing bucket,
    permission denied, unreachable endpoint).
    """
    url = canonical(pattern)
    g = _GLOB.search(url)
    root = url if g is None else url[:g.start()].rsplit("/", 1)[0]
    found = listing(root, options)
    _INFO.update(found)
    dirs, files = _matches(url, root, found, g is not None)
    mirror = default_mirror()
    keep = lambda u: g is None or not _inside(mirror.local(u), out_root)  # noqa: E731 -- a glob's, as on disk
    in_out = [u for u in (*dirs, *files) if not keep(u)]
    dirs, files = [d for d in dirs if keep(d)], [f for f in files if keep(f)]
    files = [f for f in files if f.lower().endswith((".yaml", ".yml", *mesh_suffixes)) or g is None]
    pairs = [(join_url(d, "scan.yaml"), mirror.local(join_url(d, "scan.yaml"))) for d in dirs if join_url(d, "scan.yaml") in found]
    pairs += [(f, mirror.local(f)) for f in files if f.lower().endswith((".yaml", ".yml"))]
    for d in dirs:
        mirror.local(d).mkdir(parents=True, exist_ok=True)
    fetch(pairs, options)
    for f in files:
        if not f.lower().endswith((".yaml", ".yml")):
            mirror.local(f).parent.mkdir(parents=True, exist_ok=True)
            mirror.local(f).touch()
    return sorted(mirror.local(u) for u in (*dirs, *files)), in_out


def _matches(url: str, root: str, found: dict, glob: bool) -> tuple[list[str], list[str]]:
    """The folders and objects of a listing that ``url`` (a glob or not) names."""
    if not glob:
        if url in found:
            return [], [url]
        return ([url] if any(u.startswith(url + "/") for u in found) else []), []
    from fsspec.utils import glob_translate

    rx = re.compile(glob_translate(url.partition("://")[2]))
    dirs, files = set(), set()
    for u in found:
        rest = u.partition("://")[2]
        if rx.match(rest):
            files.add(u)
        parts = rest.split("/")
        for i in range(1, len(parts)):
            d = "/".join(parts[:i])
            if rx.match(d):
                dirs.add(u.partition("://")[0] + "://" + d)
    return sorted(dirs), sorted(files)


def _inside(a: Path, b: Path) -> bool:
    return a == b or b in a.parents


# --- inputs -----------------------------------------------------------------------------------------

def is_remote(job: ScanJob) -> bool:
    """Whether a scan reads any file from object storage."""
    return url_of(job.folder) is not None or any(url_of(p) for p in scan_inputs(job).values())


def _info(url: str, options: dict) -> dict:
    if url in _INFO:
        return _INFO[url]
    fs, path = filesystem(url, options)
    try:
        info = fs.info(path)
    except Exception as exc:  # noqa: BLE001
        raise storage_error(exc, url) from None
    from flatscan.storage.transfer import etag_of

    if info.get("type", "file") != "file":
        raise StorageError(f"{url}: is a folder, not a file")
    return {"bytes": int(info.get("size") or 0), "etag": etag_of(info)}  # not kept: asked again next run


def remote_input_hashes(job: ScanJob, options: dict) -> dict[str, dict]:
    """``{role: {path, etag | sha256, bytes}}``: URLs by their ETag (SHA-256 where the store has none)."""
    from flatscan.batch.resume import file_sha256

    inputs = {}
    for role, p in scan_inputs(job).items():
        u = url_of(p)
        if u is None:
            inputs[role] = {"path": str(p), "sha256": file_sha256(p), "bytes": Path(p).stat().st_size}
            continue
        info = _info(u, options)
        if info["etag"]:
            inputs[role] = {"path": u, "etag": info["etag"], "bytes": info["bytes"]}
        else:
            inputs[role] = {"path": u, "sha256": hashlib.sha256(read_bytes(u, options)).hexdigest(),
                            "bytes": info["bytes"]}
    return inputs


_MAGIC = {".exr": (b"\x76\x2f\x31\x01",), ".png": (b"\x89PNG",), ".tif": (b"II*\x00", b"MM\x00*"),
          ".tiff": (b"II*\x00", b"MM\x00*"), ".ply": (b"ply",), ".jpg": (b"\xff\xd8",), ".jpeg": (b"\xff\xd8",)}


def check_remote_inputs(job: ScanJob, options: dict) -> list[str]:
    """``flatscan validate`` for a scan on object storage: every URL exists and its first bytes read.

    Nothing else is downloaded: the size comes from the listing, then one
    ranged read of 16 bytes checks that the object is readable and starts
    like its format (EXR, PNG, TIFF, PLY, JPEG).
    """
    problems = []
    for role, p in scan_inputs(job).items():
        u = url_of(p)
        if u is None:
            if not Path(p).is_file():
                problems.append(f"{p}: file not found ({role})")
            continue
        try:
            _info(u, options)
            head = read_bytes(u, options, 0, 16)
        except StorageError as exc:
            problems.append(f"{exc} ({role})")
            continue
        magic = _MAGIC.get(Path(u).suffix.lower())
        if magic and not head.startswith(magic):
            problems.append(f"{u}: does not start like a {Path(u).suffix.lower()} file ({role})")
    return problems


# --- the out prefix --------------------------------------------------------------------------------

@dataclass(frozen=True)
class OutSnapshot:
    """The out prefix as one listing saw it: objects by scan folder, with their markers and claims."""

    url: str
    groups: dict  # scan folder name -> {object name below it: {"bytes", "etag"}}
    top: dict  # objects directly in the prefix
    markers: dict  # scan folder name -> its run.json (a flatscan marker)
    claims: dict  # scan folder name -> its upload claim
    taken: float = 0.0  # time.monotonic() of the listing


def snapshot(url: str, options: dict) -> OutSnapshot:
    """List ``url`` once and read every sub-prefix's marker and claim (batched, concurrent reads)."""
    base = url.rstrip("/") + "/"
    groups: dict[str, dict] = {}
    top = {}
    for u, info in listing(url, options).items():
        rel = u[len(base):] if u.startswith(base) else ""
        head, _, rest = rel.partition("/")
        if not rest:
            top[rel] = info
        else:
            groups.setdefault(head, {})[rest] = info
    docs = _read_docs([join_url(url, g, n) for g, objs in groups.items() for n in (MARKER, CLAIM) if n in objs], options)
    markers = {g: docs[join_url(url, g, MARKER)] for g in groups if join_url(url, g, MARKER) in docs}
    claims = {g: docs[join_url(url, g, CLAIM)] for g in groups if join_url(url, g, CLAIM) in docs}
    snap = OutSnapshot(url=url, groups=groups, top=top, markers=markers, claims=claims, taken=time.monotonic())
    _SNAPSHOTS[url] = snap
    return snap


def _read_docs(urls: list[str], options: dict, chunk: int = 1000) -> dict[str, dict]:
    import json

    out = {}
    if not urls:
        return out
    fs, _ = filesystem(urls[0], options)
    for i in range(0, len(urls), chunk):
        part = urls[i:i + chunk]
        paths = [fs._strip_protocol(u) for u in part]
        try:
            got = fs.cat(paths, on_error="return")
        except Exception as exc:  # noqa: BLE001
            raise storage_error(exc, part[0]) from None
        for u, p in zip(part, paths):
            raw = got.get(p) if isinstance(got, dict) else None
            try:
                doc = json.loads(raw) if isinstance(raw, (bytes, str)) else None
            except ValueError:
                doc = None
            if isinstance(doc, dict) and "flatscan" in doc:
                out[u] = doc
    return out


def _shown(names) -> str:
    names = sorted(names)
    return ", ".join(names[:4]) + (f" and {len(names) - 4} more" if len(names) > 4 else "")


def check_out(out: Path, inputs: list[Path], options: dict, label: str, *, fresh: bool = True) -> str:
    """Refuse an out prefix flatscan must not write (the rules of a folder on disk); its URL otherwise.

    Refused, with nothing touched: a prefix that is, lies inside or holds an
    input; an object at the prefix itself; objects in it that are not a
    batch's (its summary and log, and scan folders each holding flatscan's
    marker or upload claim and nothing either does not list). A missing
    bucket or a refused listing is an error naming the URL. ``fresh=False``
    checks this process's listing of the prefix when it is at most ``REUSE``
    seconds old (``flatscan run``'s check before it takes the prefix's lock).
    """
    from flatscan.outputs import OutputTargetError

    url = url_of(out)
    for p in inputs:
        u = url_of(p)
        if u is None:
            continue
        if u == url:
            raise OutputTargetError(f"{label} {url}: is the input {u}; nothing was written")
        if u.startswith(url + "/"):
            raise OutputTargetError(f"{label} {url}: holds the input {u}; nothing was written")
        if url.startswith(u + "/"):
            raise OutputTargetError(f"{label} {url}: lies inside the input {u}; nothing was written")
    try:
        snap = _SNAPSHOTS.get(url) if not fresh else None
        if snap is None or time.monotonic() - snap.taken > REUSE:
            snap = snapshot(url, options)
    except StorageError as exc:
        raise OutputTargetError(f"{label} {exc}; nothing was written") from None
    if "" in snap.top:
        raise OutputTargetError(f"{label} {url}: is an existing object; flatscan writes a prefix of results there; "
                                "nothing was written")
    stray = [n for n in snap.top if n not in ROOT_OBJECTS]
    for g, objs in snap.groups.items():
        extra = foreign_objects(set(objs), snap.markers.get(g), snap.claims.get(g))
        stray += [f"{g}/{n}" for n in (sorted(objs) if extra is None else extra)]
    if stray:
        raise OutputTargetError(
            f"{label} {url}: holds {len(stray)} object{'s' if len(stray) != 1 else ''} flatscan did not write "
            f"({_shown(stray)}); flatscan writes only into a prefix that is new or holds its own results: name "
            "another prefix; nothing was written")
    return url


def remote_up_to_date(final: Path, key: str, options: dict) -> dict | None:
    """The stored run.json when the prefix of ``final`` holds complete results for ``key`` (no request made
    when :func:`check_out` listed the out prefix)."""
    url = url_of(final.parent)
    snap = _SNAPSHOTS.get(url) or snapshot(url, options)
    run, objs = snap.markers.get(final.name), snap.groups.get(final.name, {})
    if not isinstance(run, dict) or run.get("status") != "ok" or run.get("key") != key or "config.yaml" not in objs:
        return None
    for o in run.get("outputs") or []:
        if not isinstance(o, dict) or objs.get(o.get("path"), {}).get("bytes") != o.get("bytes"):
            return None
    return run


def pull_log(out: Path, options: dict) -> None:
    """Fetch the out prefix's ``flatscan.log`` into the mirror, so this run's lines are appended to it."""
    url = join_url(url_of(out), "flatscan.log")
    snap = _SNAPSHOTS.get(url_of(out))
    if snap is not None and "flatscan.log" not in snap.top:
        return
    try:
        fetch([(url, out / "flatscan.log")], options)
    except StorageError:
        pass  # a first run: no log yet


def previous_summary(out: Path, names: tuple[str, ...], options: dict) -> dict | None:
    """The out prefix's ``summary.json`` when the listing of :func:`check_out` holds every one of ``names``."""
    from flatscan.storage.transfer import read_json

    url = url_of(out)
    snap = _SNAPSHOTS.get(url) or snapshot(url, options)
    if not all(n in snap.top for n in names):
        return None
    return read_json(join_url(url, "summary.json"), options)


def _unchanged(local: Path, info: dict | None) -> bool:
    """Whether the stored object (its listing ``info``) already holds ``local``'s bytes: a single-part ETag
    is the MD5 of the bytes (a multipart one, ``md5-N``, or none: not known, uploaded again)."""
    etag = (info or {}).get("etag") or ""
    if info is None or info.get("bytes") != local.stat().st_size or not re.fullmatch(r"[0-9a-f]{32}", etag):
        return False
    return hashlib.md5(local.read_bytes()).hexdigest() == etag  # noqa: S324 -- the store's own checksum


def publish(out: Path, names: tuple[str, ...], options: dict) -> list[str]:
    """Upload the batch's own files (summary, log, report) from the mirror to the out prefix.

    A file whose bytes the prefix already holds (the same MD5 as its ETag in
    the run's first listing) is not uploaded again. Returns the names uploaded.
    """
    from flatscan.storage.transfer import put_file

    url = url_of(out)
    snap = _SNAPSHOTS.get(url)
    sent = []
    for n in names:
        if (out / n).is_file() and not _unchanged(out / n, snap.top.get(n) if snap is not None else None):
            put_file(out / n, join_url(url, n), options)
            sent.append(n)
    return sent


def report_rows(out: Path, rows: list[dict], options: dict) -> list[dict]:
    """The summary rows with each scan's result fetched into the mirror for ``report.html``.

    One listing of the out prefix, then the ``metrics.json`` of every scan
    that has a result (one batched download); the figures the page links to
    are empty stand-ins (the page only links them, relative to itself).
    Rows keep their order; ``folder`` becomes the scan's mirror path.
    """
    from flatscan.report.html import IMAGES

    url = url_of(out)
    base = url.rstrip("/") + "/"
    found = {u[len(base):] for u in listing(url, options) if u.startswith(base)}
    mirror = default_mirror()
    pairs, shown = [], []
    for r in rows:
        folder = url_of(r.get("folder") or "") or (r.get("folder") or "")
        name = folder[len(base):] if folder.startswith(base) else None
        if name is None or "/" in name or f"{name}/metrics.json" not in found:
            shown.append({k: v for k, v in r.items() if k != "folder"})
            continue
        local = mirror.local(join_url(url, name))
        pairs.append((join_url(url, name, "metrics.json"), local / "metrics.json"))
        for img, _ in IMAGES:
            if f"{name}/{img}" in found:
                local.mkdir(parents=True, exist_ok=True)
                (local / img).touch()
        shown.append({**r, "folder": str(local)})
    fetch(pairs, options)
    return shown


# --- the worker ------------------------------------------------------------------------------------

def rebase(x: Any, old: Path, new: Path) -> Any:
    """``x`` (dataclasses, dicts, lists of paths) with every path below ``old`` moved below ``new``."""
    if isinstance(x, Path):
        try:  # normalised: a sidecar's ../ may pass through folders the worker's copy does not have
            return new / Path(os.path.normpath(x)).relative_to(old)
        except ValueError:
            return x
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return dataclasses.replace(x, **{f.name: rebase(getattr(x, f.name), old, new)
                                         for f in dataclasses.fields(x) if f.init})
    if isinstance(x, dict):
        return {k: rebase(v, old, new) for k, v in x.items()}
    if isinstance(x, list):
        return [rebase(v, old, new) for v in x]
    if isinstance(x, tuple) and not hasattr(x, "_fields"):
        return tuple(rebase(v, old, new) for v in x)
    return x


def _named(rec: dict, work: Mirror) -> dict:
    """A record whose messages name the URLs, not the worker's temporary copies."""
    rx = re.compile(re.escape(str(work.root)) + r"/([a-z0-9+.-]+)/")
    fix = lambda s: rx.sub(lambda m: m.group(1) + "://", s) if isinstance(s, str) else s  # noqa: E731
    return {**rec, "error": fix(rec.get("error", "")), "warnings": [fix(w) for w in rec.get("warnings") or ()],
            **({"traceback": fix(rec["traceback"])} if rec.get("traceback") else {})}


def run_remote(task, run_local: Callable) -> dict:
    """Run one scan whose inputs or outputs are URLs, in this worker's own temporary folder.

    Downloads the inputs (same layout as the URLs), runs ``run_local`` (the
    local task, unchanged) into the temporary folder and uploads the result
    to ``OUT/<name>/`` with the marker last. A download or upload failure is
    the scan's failure (stage ``read`` or ``upload``), named by URL; an upload
    cut short leaves no marker. The temporary folder is removed in every case.
    """
    from flatscan.batch.task import record

    spec: RemoteSpec = task.storage
    client = Mirror(Path(spec.root))
    tmp = Path(tempfile.mkdtemp(prefix="flatscan-scan-"))
    t0 = time.perf_counter()
    try:
        work = Mirror(tmp / "in")
        try:
            fetch([(u, work.local(u)) for u in spec.inputs], spec.options)
        except StorageError as exc:
            return record(task.name, "failed", stage="read", error=str(exc), key=task.key,
                          seconds=time.perf_counter() - t0)
        out_url = client.url(Path(task.out) / task.name)
        local = dataclasses.replace(task, source=rebase(task.source, client.root, work.root), storage=None,
                                    out=str(tmp / "out") if out_url else task.out)
        rec = _named(run_local(local), work)
        if out_url is None:
            return rec
        if rec["status"] != "ok":
            return {**rec, "folder": ""}
        try:
            upload_result(tmp / "out" / task.name, out_url, spec.options)
        except StorageError as exc:
            return record(task.name, "failed", stage="upload", key=task.key, seconds=time.perf_counter() - t0,
                          error=f"{exc}; the result was not marked done (no {MARKER}): rerun to upload it again")
        return {**rec, "folder": out_url, "seconds": time.perf_counter() - t0}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
