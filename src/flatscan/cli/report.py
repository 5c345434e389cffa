"""``flatscan report OUT_DIR``: one static report.html over a scan's or a batch's output folder."""

from __future__ import annotations

import os
from pathlib import Path

from flatscan.cli._common import CommandError

__all__ = ["register", "run"]


def _holds_results(folder: Path) -> bool:
    """A flatscan output: its run.json, a summary.json or metrics.json, or scan folders with metrics.json."""
    from flatscan.outputs.files import read_marker

    if read_marker(folder) is not None or (folder / "metrics.json").is_file() or (folder / "summary.json").is_file():
        return True
    return any((p / "metrics.json").is_file() for p in folder.iterdir() if p.is_dir())


def run(args) -> int:
    from flatscan.report.html import write_report

    if isinstance(args.out_dir, str):  # a prefix on object storage: a local copy, report.html uploaded
        from flatscan.cli._remote import report_on_url

        return report_on_url(args, run)
    folder = Path(args.out_dir)
    page = folder / "report.html"
    if not folder.is_dir():
        raise CommandError(f"{folder}: {'not a folder' if os.path.lexists(folder) else 'folder not found'}; "
                           "name the output folder of flatscan flatten or of a batch")
    if os.path.lexists(page) and not _holds_results(folder):
        raise CommandError(f"{page}: exists in a folder that holds no flatscan results (no run.json, "
                           f"metrics.json or summary.json); it is left as it is: name a flatscan output folder")
    if not _holds_results(folder):  # a capture folder, an empty one: nothing to report, nothing written
        what = "a scan folder (its scan.yaml), not an output" if (folder / "scan.yaml").is_file() else \
            "no flatscan results"
        raise CommandError(f"{folder}: holds {what} (no run.json, metrics.json, summary.json or scan folders "
                           "with metrics.json); name the output folder of flatscan flatten or of a batch; "
                           "nothing was written")
    path = write_report(args.out_dir)
    print(f"wrote {path}")
    return 0


def register(sub) -> None:
    r = sub.add_parser(
        "report", help="write report.html over an output folder (one scan or a batch)",
        description=(
            "Write OUT_DIR/report.html: one static page (no server, relative links) with each scan's flat "
            "texture, chessboard overlay, geodesic-vs-flat scatter, distortion map and metrics, and a "
            "summary table. OUT_DIR is a scan's output folder (with metrics.json) or a batch root with "
            "one such folder per scan (failed scans are listed from summary.json). A report.html is "
            "replaced only in a folder flatscan wrote."))
    from flatscan.cli._remote import path_or_url

    r.add_argument("out_dir", type=path_or_url, help="output folder of flatscan flatten or of a batch, or its URL")
    r.set_defaults(func=run)
