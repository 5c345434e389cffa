"""``flatscan report OUT_DIR``: one static report.html over a scan's or a batch's output folder."""

from __future__ import annotations

from pathlib import Path

__all__ = ["register", "run"]


def run(args) -> int:
    from flatscan.report.html import write_report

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
            "one such folder per scan (failed scans are listed from summary.json)."))
    r.add_argument("out_dir", type=Path, help="output folder of flatscan flatten or of a batch")
    r.set_defaults(func=run)
