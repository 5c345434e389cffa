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
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Callable

from flatscan.cli._common import CommandError
from flatscan.storage import Mirror, StorageError, canonical, is_url, local_path

__all__ = ["path_or_url", "run_on_urls", "report_on_url", "fetch_config"]


def path_or_url(s: str):
    """argparse type: a URL stays a string (``file://`` becomes a path); anything else a Path."""
    return canonical(s) if is_url(s) else Path(local_path(s))


def _fetch_scan(url: str, work: Mirror) -> Path:
    from flatscan.sources import MESH_SUFFIXES
    from flatscan.storage.transfer import fetch, listing

    if url.lower().endswith(tuple(MESH_SUFFIXES)):
        fetch([(url, work.local(url))])
        return work.local(url)
    found = listing(url)
    if not found:
        raise CommandError(f"{url}: not found (no objects below it)")
    fetch([(u, work.local(u)) for u in found])
    return work.local(url)


def _check_out(url: str, scan: str | None) -> None:
    from flatscan.storage.transfer import CLAIM, MARKER, foreign_objects, listing, read_json

    if scan is not None and (url == scan or url.startswith(scan + "/") or scan.startswith(url + "/")):
        raise CommandError(f"--out {url}: is, lies inside or holds the input {scan}; nothing was written")
    base = url + "/"
    names = {u[len(base):] for u in listing(url) if u.startswith(base)}
    marker = read_json(url + "/" + MARKER) if MARKER in names else None
    claim = read_json(url + "/" + CLAIM) if CLAIM in names else None
    extra = foreign_objects(names, marker, claim)
    if extra is None or extra or (marker is not None and marker.get("kind", "scan") != "scan"):
        shown = sorted(names if extra is None else extra) or [MARKER]
        raise CommandError(f"--out {url}: holds objects flatscan did not write ({', '.join(shown[:4])}); "
                           "name a new prefix; nothing was written")


def _urls(x, table: dict[str, str]):
    if isinstance(x, str):
        for local, url in table.items():
            x = x.replace(local, url)
        return x
    if isinstance(x, dict):
        return {k: _urls(v, table) for k, v in x.items()}
    if isinstance(x, list):
        return [_urls(v, table) for v in x]
    return x


def run_on_urls(args, command: str, run: Callable) -> int:
    """Run ``run(args)`` with ``args.scan`` and ``args.out`` URLs replaced by local copies, then upload."""
    from flatscan.storage.transfer import MARKER, upload_result

    tmp = Path(tempfile.mkdtemp(prefix=f"flatscan-{command}-"))
    try:
        work = Mirror(tmp / "in")
        scan_url = args.scan if isinstance(args.scan, str) else None
        out_url = args.out if isinstance(args.out, str) else None
        table = {str(tmp / "out" / "result"): out_url or "", str(work.root) + "/": ""}
        try:
            if out_url is not None:
                _check_out(out_url, scan_url)
            if scan_url is not None:
                args.scan = _fetch_scan(scan_url, work)
                table = {str(args.scan): scan_url, **table}
        except StorageError as exc:
            raise CommandError(str(exc)) from None
        if out_url is not None:
            args.out = tmp / "out" / "result"
        table = {k: v for k, v in table.items() if v}
        buf_out, buf_err = io.StringIO(), io.StringIO()
        try:
            with contextlib.redirect_stdout(buf_out), contextlib.redirect_stderr(buf_err):
                code = run(args)
        finally:
            sys.stdout.write(_urls(buf_out.getvalue(), table))
            sys.stderr.write(_urls(buf_err.getvalue(), table))
        if code != 0 or out_url is None:
            return code
        marker = args.out / MARKER  # the marker names the URLs the run read, not the copies
        marker.write_text(json.dumps(_urls(json.loads(marker.read_text()), table), indent=2) + "\n")
        try:
            upload_result(args.out, out_url)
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
