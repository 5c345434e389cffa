"""flatscan against baseline parameterisations (the paper's Fig. 13), and the HTML report CLI.

* :mod:`flatscan.compare.baselines` -- Tutte/Floater-style fixed-boundary
  maps, LSCM and ARAP through libigl, fitted to the surface like flatscan's
  flattenings;
* :mod:`flatscan.compare.run` -- every method on one mesh, measured the same
  way (no I/O);
* :mod:`flatscan.compare.figure` -- the side-by-side figure;
* :mod:`flatscan.compare.scan` -- one scan folder in, ``compare.csv``,
  ``compare.json`` and ``compare.png`` out.

Command lines: ``flatscan compare SCAN --out OUT`` and ``flatscan report OUT``
(:func:`flatscan.report.html.write_report`).
"""

from __future__ import annotations

import sys
from pathlib import Path

from flatscan.compare.baselines import BASELINES, fit_to_surface, flatten_arap, flatten_lscm, flatten_tutte
from flatscan.compare.run import (
    COLUMNS, FLATSCAN_METHODS, METHODS, Comparison, MethodResult, compare_methods, comparison_rows, format_table,
)
from flatscan.compare.scan import compare_scan

__all__ = [
    "BASELINES",
    "COLUMNS",
    "FLATSCAN_METHODS",
    "METHODS",
    "Comparison",
    "MethodResult",
    "compare_methods",
    "compare_scan",
    "comparison_rows",
    "fit_to_surface",
    "flatten_arap",
    "flatten_lscm",
    "flatten_tutte",
    "format_table",
    "register_cli",
]


def _compare_cmd(args) -> int:
    from flatscan.config.settings import LandmarkSettings, Settings, load_settings
    from flatscan.outputs.files import atomic_output_dir

    if args.batch is not None:
        if args.config is not None:
            print("flatscan compare: error: --config and --batch: the batch config holds the settings",
                  file=sys.stderr)
            return 2
        from flatscan.batch.config import load_batch_config

        cfg = load_batch_config(args.batch, out=args.out.parent)
        jobs = {j.name: j for j in cfg.scans}
        if str(args.scan) not in jobs:
            print(f"flatscan compare: error: {args.batch}: no scan named {str(args.scan)!r} "
                  f"(the config has {', '.join(jobs)})", file=sys.stderr)
            return 2
        job = jobs[str(args.scan)]
        scan, settings = job.sidecar, job.settings
    else:
        scan = args.scan
        settings = load_settings(args.config) if args.config else Settings()
    if args.landmarks:
        import dataclasses

        settings = dataclasses.replace(settings, landmarks=LandmarkSettings(grid=(args.landmarks, args.landmarks)))
    methods = tuple(args.methods) if args.methods else METHODS
    with atomic_output_dir(args.out) as tmp:
        cmp = compare_scan(scan, tmp, settings, methods=methods)
    print(f"compared {len(cmp.results)} methods on {args.scan} -> {args.out}/compare.csv, compare.png")
    print(format_table(comparison_rows(cmp)))
    return 0


def _report_cmd(args) -> int:
    from flatscan.report.html import write_report

    path = write_report(args.out_dir)
    print(f"wrote {path}")
    return 0


def register_cli(sub) -> None:
    """Add ``flatscan compare`` and ``flatscan report`` to the CLI."""
    p = sub.add_parser(
        "compare", help="flatten one scan by flatscan and by baseline methods; table and figure",
        description=(
            "Flatten one scan (a folder with scan.yaml) by flatscan's classical scaling (bilinear and "
            "landmark interpolation, with and without SMACOF) and by libigl's Tutte/Floater-style "
            "fixed-boundary maps (circle, convex boundary), LSCM and ARAP, on the same mesh and geodesic "
            "distances. Writes compare.csv (every distortion metric, Stress-1 over landmark pairs and over "
            "a fixed sample of vertex pairs, foldovers, seconds), compare.json and compare.png (each "
            "method's (s, t) grid and its chessboard on the capture, as in the paper's Fig. 13) into OUT, "
            "and prints the table. The baselines need libigl (pip install 'flatscan[compare]')."))
    p.add_argument("scan", type=Path, help="scan folder holding scan.yaml (or, with --batch, a scan's name)")
    p.add_argument("--out", type=Path, required=True, help="output folder (replaced atomically)")
    p.add_argument("--config", type=Path, help="settings YAML (as for flatscan flatten)")
    p.add_argument("--batch", type=Path, metavar="CONFIG",
                   help="take the scan (by name) and its settings from a batch config, e.g. configs/real.yaml")
    p.add_argument("--methods", nargs="+", choices=METHODS, metavar="METHOD",
                   help=f"methods to run (default: all): {', '.join(METHODS)}")
    p.add_argument("--landmarks", type=int, help="landmark sub-grid size N (N x N)")
    p.set_defaults(func=_compare_cmd)

    r = sub.add_parser(
        "report", help="write report.html over an output folder (one scan or a batch)",
        description=(
            "Write OUT_DIR/report.html: one static page (no server, relative links) with each scan's flat "
            "texture, chessboard overlay, geodesic-vs-flat scatter, distortion map and metrics, and a "
            "summary table. OUT_DIR is a scan's output folder (with metrics.json) or a batch root with "
            "one such folder per scan (failed scans are listed from summary.json)."))
    r.add_argument("out_dir", type=Path, help="output folder of flatscan flatten or of a batch")
    r.set_defaults(func=_report_cmd)

