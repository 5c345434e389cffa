"""Commands on URLs: a scan (or config) on object storage fetched into a temporary folder, outputs uploaded.

``flatscan flatten s3://bucket/scans/face --out s3://bucket/flat/face`` runs the
local command unchanged on a local copy: the scan's prefix is downloaded (a
mesh file: that object), the outputs are built in a temporary folder and
uploaded with their ``run.json`` last (:func:`flatscan.storage.transfer.upload_result`).
The out prefix is checked first, like a folder: new, or flatscan's own scan
output with nothing else in it; never the input or inside it. Messages name
the URLs, not the temporary copies.
"""

from __future__ import annotations

import contextlib
import io
import json
import re
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Callable

from flatscan.cli._common import CommandError
from flatscan.storage import Mirror, StorageError, canonical, is_url, local_path, urls_in_text

__all__ = ["path_or_url", "run_on_urls", "report_on_url", "fetch_config", "fetch_inputs"]


def path_or_url(s: str):
    """argparse type: a URL stays a string (``file://`` becomes a path); anything else a Path."""
    return canonical(s) if is_url(s) else Path(local_path(s))


def _fetch_tree(url: str, work: Mirror) -> Path:
    """The object ``url`` (a mesh file, a YAML) or everything below the prefix ``url``, into ``work``."""
    from flatscan.storage.transfer import fetch, listing

    found = listing(url)
    if url in found:
        found = {url: found[url]}
    if not found:
        raise CommandError(f"{url}: not found (no objects below it)")
    fetch([(u, work.local(u)) for u in found])
    return work.local(url)


def _fetch_sequence_yaml(url: str, work: Mirror) -> Path:
    """A sequence YAML on object storage and the frames it names (relative to its URL) into ``work``."""
    from flatscan.config.loader import YamlError, load_yaml
    from flatscan.storage import join_url

    local = _fetch_tree(url, work)
    try:
        raw = load_yaml(local)
    except YamlError as exc:
        raise CommandError(_named(str(exc), work)) from None
    if isinstance(raw, dict) and "scans" in raw:
        raise CommandError(f"{url}: a batch config; its sequence entries run from object storage with "
                           "`flatscan run` (as scans), or from a folder on disk with `flatscan sequence`")
    seq = raw.get("sequence") if isinstance(raw, dict) else None
    items = [seq] if isinstance(seq, str) else list(seq) if isinstance(seq, list) else []
    parent = url.rsplit("/", 1)[0]
    for it in items:
        rel = it.get("path") if isinstance(it, dict) else it
        if not isinstance(rel, str):
            continue  # the config's own check names it
        if is_url(rel) or rel.startswith("/"):
            raise CommandError(f"{url}: sequence: {rel!r}: the frames of a sequence YAML on object storage are "
                               "named relative to it")
        target = join_url(parent, rel)
        cut = re.search(r"[*?\[]", target)
        _fetch_tree(target if cut is None else target[:cut.start()].rsplit("/", 1)[0], work)
    return local


def _check_out(url: str, inputs: list[str], kind: str) -> None:
    from flatscan.storage.transfer import CLAIM, MARKER, foreign_objects, listing, read_json

    for scan in inputs:
        if url == scan or url.startswith(scan + "/") or scan.startswith(url + "/"):
            raise CommandError(f"--out {url}: is, lies inside or holds the input {scan}; nothing was written")
    base = url + "/"
    names = {u[len(base):] for u in listing(url) if u.startswith(base)}
    marker = read_json(url + "/" + MARKER) if MARKER in names else None
    claim = read_json(url + "/" + CLAIM) if CLAIM in names else None
    extra = foreign_objects(names, marker, claim)
    if extra is None or extra or (marker is not None and marker.get("kind", "scan") != kind):
        shown = sorted(names if extra is None else extra) or [MARKER]
        raise CommandError(f"--out {url}: holds objects flatscan did not write ({', '.join(shown[:4])}); "
                           "name a new prefix; nothing was written")


def _named(x, work: Mirror, out: tuple[str, str] | None = None):
    """``x`` (text, or JSON-like data) with the local copies written as the URLs they stand for."""
    if isinstance(x, str):
        if out is not None and out[1]:
            x = x.replace(out[0], out[1])
        x = re.sub(re.escape(str(work.root)) + r"/([a-z0-9+.-]+)/", lambda m: m.group(1) + "://", x)
        return urls_in_text(x)  # and this process's mirror (a batch config fetched from a URL)
    if isinstance(x, dict):
        return {k: _named(v, work, out) for k, v in x.items()}
    if isinstance(x, list):
        return [_named(v, work, out) for v in x]
    return x


def run_on_urls(args, command: str, run: Callable, *, inputs: tuple[str, ...] = ("scan",),
                files: tuple[str, ...] = ("config",), kind: str = "scan") -> int:
    """Run ``run(args)`` with the URLs among its arguments replaced by local copies, then upload ``--out``.

    ``inputs`` name the arguments that are scans (a prefix: everything below
    it; a sequence YAML: it and the frames it names), ``files`` those that are
    single small files (a settings YAML). A URL ``args.out`` is checked first
    (new, or flatscan's own ``kind`` output with nothing else in it; never an
    input or inside one), built in a temporary folder and uploaded with its
    ``run.json`` last when the command wrote one (exit 0, or 1 with a result).
    """
    from flatscan.storage.transfer import MARKER, upload_result

    tmp = Path(tempfile.mkdtemp(prefix=f"flatscan-{command}-"))
    try:
        work = Mirror(tmp / "in")
        urls = {a: getattr(args, a) for a in (*inputs, *files) if isinstance(getattr(args, a, None), str)}
        out_url = args.out if isinstance(getattr(args, "out", None), str) else None
        local_out = tmp / "out" / "result"
        try:
            if out_url is not None:
                _check_out(out_url, [u for a, u in urls.items() if a in inputs], kind)
            for a, u in urls.items():
                if a in files:
                    setattr(args, a, _fetch_tree(u, work))
                elif u.lower().endswith((".yaml", ".yml")) and command == "sequence":
                    setattr(args, a, _fetch_sequence_yaml(u, work))
                else:
                    setattr(args, a, _fetch_tree(u, work))
        except StorageError as exc:
            raise CommandError(str(exc)) from None
        if out_url is not None:
            args.out, args.remote_out = local_out, out_url
        shown = (str(local_out), out_url or "")
        buf_out, buf_err = io.StringIO(), io.StringIO()
        try:
            with contextlib.redirect_stdout(buf_out), contextlib.redirect_stderr(buf_err):
                try:
                    code = run(args)
                except CommandError as exc:
                    raise CommandError(_named(str(exc), work, shown), exc.code) from None
        finally:
            sys.stdout.write(_named(buf_out.getvalue(), work, shown))
            sys.stderr.write(_named(buf_err.getvalue(), work, shown))
        if out_url is None or code not in (0, 1) or not (local_out / MARKER).is_file():
            return code
        for marker in local_out.rglob(MARKER):  # the markers name the URLs the run read, not the copies
            marker.write_text(json.dumps(_named(json.loads(marker.read_text()), work, shown), indent=2) + "\n")
        try:
            upload_result(local_out, out_url)
        except StorageError as exc:
            raise CommandError(f"{exc}; the result was not marked done (no {MARKER})", 1) from None
        return code
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def report_on_url(args, run: Callable) -> int:
    """``flatscan report URL``: the prefix fetched (markers, metrics, images), ``report.html`` written and uploaded."""
    from flatscan.storage.transfer import fetch, listing, put_file

    url = args.out_dir
    tmp = Path(tempfile.mkdtemp(prefix="flatscan-report-"))
    try:
        work = Mirror(tmp)
        try:
            found = listing(url)
            if not found:
                raise CommandError(f"{url}: not found (no objects below it)")
            fetch([(u, work.local(u)) for u in found])
            args.out_dir = work.local(url)
            buf = io.StringIO()
            with contextlib.redirect_stdout(buf):
                code = run(args)
            if code == 0:
                put_file(args.out_dir / "report.html", url + "/report.html")
                print(f"wrote {url}/report.html")
        except StorageError as exc:
            raise CommandError(str(exc)) from None
        return code
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def fetch_config(arg):
    """A config given as a URL: fetched into this process's mirror (relative paths in it stay relative to
    its URL); a path unchanged."""
    if not isinstance(arg, str):
        return arg
    from flatscan.storage import default_mirror
    from flatscan.storage.transfer import fetch

    local = default_mirror().local(arg)
    try:
        fetch([(arg, local)])
    except StorageError as exc:
        raise CommandError(str(exc)) from None
    return local


def fetch_inputs(job) -> None:
    """The files of a batch entry read from a URL config (paths of this process's mirror), downloaded there."""
    from flatscan.batch.sources import scan_inputs
    from flatscan.storage import url_of
    from flatscan.storage.transfer import fetch

    pairs = [(url_of(p), Path(p)) for p in scan_inputs(job).values() if url_of(p) is not None]
    try:
        fetch(pairs)
    except StorageError as exc:
        raise CommandError(str(exc)) from None
