"""``flatscan compare SCAN --out OUT``: flatscan against baseline parameterisations on one scan folder, or
against xatlas on one mesh file."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

from flatscan.cli._common import CommandError, checked_out, landmark_count

__all__ = ["ATLAS_METHOD_NAMES", "METHOD_NAMES", "register", "run"]

# flatscan.compare.run.METHODS, spelled out so that `flatscan --help` does not load numba
# (tests/cli/test_compare.py checks that the two agree).
METHOD_NAMES = ("classical+landmark", "classical+landmark+smacof", "classical+bilinear",
                "classical+bilinear+smacof", "classical+landmark+injective", "tutte-circle", "tutte-convex", "lscm",
                "arap", "slim", "uv-grid")
# flatscan.compare.atlas.ATLAS_METHODS: a mesh file's methods (flatscan's default map or atlas against xatlas).
ATLAS_METHOD_NAMES = ("flatscan", "xatlas")


def _need_libigl(methods) -> None:
    """Refuse up front (exit 2) when a baseline is asked for and libigl is missing."""
    from flatscan.compare.run import FLATSCAN_METHODS, INJECTIVE

    baselines = [m for m in methods if m not in FLATSCAN_METHODS and m != INJECTIVE]
    if not baselines:
        return
    try:
        import igl  # noqa: F401
    except ImportError:
        raise CommandError(
            f"the baseline methods ({', '.join(baselines)}) need libigl: install flatscan[compare] "
            f"(pip install 'flatscan[compare]'), or run flatscan's own methods only: --methods "
            f"{' '.join(FLATSCAN_METHODS)}") from None


def _scan_and_settings(args):
    """The scan (folder or a batch's sidecar), its settings and the files it reads."""
    from flatscan.config.settings import Settings, load_settings

    if args.batch is None:
        from flatscan.cli.flatten import scan_folder_inputs

        settings = load_settings(args.config) if args.config else Settings()
        return args.scan, settings, scan_folder_inputs(args.scan)
    if args.config is not None:
        raise CommandError("--config and --batch: the batch config holds the settings")
    from flatscan.batch.config import load_batch_config
    from flatscan.cli._batch import job_inputs
    from flatscan.cli._remote import fetch_config, fetch_inputs

    cfg = load_batch_config(fetch_config(args.batch), out=args.out.parent)
    jobs = {j.name: j for j in cfg.scans}
    if str(args.scan) not in jobs:
        raise CommandError(f"{args.batch}: no scan named {str(args.scan)!r} (the config has {', '.join(jobs)})")
    job = jobs[str(args.scan)]
    fetch_inputs(job)  # a config on object storage: the scan's files, into the mirror its paths name
    return job.source, job.settings, job_inputs(job)


def _run_mesh(args) -> int:
    """A mesh file: flatscan's default (an atlas for a closed surface or handles) against xatlas."""
    from flatscan.compare.atlas import format_atlas_table
    from flatscan.compare.scan import compare_mesh
    from flatscan.config.settings import Settings, load_settings, settings_to_dict
    from flatscan.outputs import atomic_output_dir, write_marker
    from flatscan.sources import MeshSource

    if args.batch is not None:
        raise CommandError("--batch names a scan of a batch config; a mesh file is compared as it is")
    methods = tuple(args.methods) if args.methods else ATLAS_METHOD_NAMES
    bad = [m for m in methods if m not in ATLAS_METHOD_NAMES]
    if bad:
        raise CommandError(f"--methods {' '.join(bad)}: a mesh file is compared by {' and '.join(ATLAS_METHOD_NAMES)} "
                           f"(the one-disk baselines are for scan folders)")
    settings = load_settings(args.config) if args.config else Settings()
    n = landmark_count(args.landmarks, mesh=True)
    if n is not None:
        settings = dataclasses.replace(settings, landmarks=dataclasses.replace(settings.landmarks, count=n))
    source = MeshSource(args.scan, args.scan.name)  # the file's units do not change a comparison's figures
    out = checked_out(args.out, [args.scan], kind="compare")
    t0 = time.perf_counter()
    with atomic_output_dir(out) as tmp:
        rows = compare_mesh(source, tmp, settings, methods=methods)
        write_marker(tmp, "compare", command="compare", input=str(args.scan.resolve()),
                     inputs=[str(args.scan.resolve())], methods=list(methods),
                     settings=settings_to_dict(settings), seconds=time.perf_counter() - t0)
    print(f"compared {len(rows)} methods on {args.scan} -> {args.out}/compare.csv")
    print(format_atlas_table(rows))
    return 0


def run(args) -> int:
    if any(isinstance(getattr(args, a), str) for a in ("scan", "out", "config")):  # URLs: copies in, OUT uploaded
        from flatscan.cli._remote import run_on_urls

        if args.batch is not None and isinstance(args.scan, str):
            raise CommandError(f"--batch: SCAN is a scan's name in the batch config, not a URL ({args.scan})")
        return run_on_urls(args, "compare", run, inputs=() if args.batch is not None else ("scan",),
                           kind="compare")
    from flatscan.cli.flatten import _is_mesh

    if _is_mesh(args.scan):
        return _run_mesh(args)
    from flatscan.compare import METHODS, compare_scan, comparison_rows, format_table
    from flatscan.config.settings import LandmarkSettings, settings_to_dict
    from flatscan.outputs import atomic_output_dir, write_marker

    n = landmark_count(args.landmarks, mesh=False)
    methods = tuple(args.methods) if args.methods else METHODS
    _need_libigl(methods)
    scan, settings, inputs = _scan_and_settings(args)
    if n is not None:
        settings = dataclasses.replace(settings, landmarks=LandmarkSettings(grid=(n, n)))
    out = checked_out(args.out, inputs, kind="compare")
    t0 = time.perf_counter()
    with atomic_output_dir(out) as tmp:
        cmp = compare_scan(scan, tmp, settings, methods=methods)
        write_marker(tmp, "compare", command="compare", input=str(inputs[0].resolve()),
                     inputs=[str(Path(p).resolve()) for p in inputs], methods=list(methods),
                     settings=settings_to_dict(settings), seconds=time.perf_counter() - t0)
    print(f"compared {len(cmp.results)} methods on {args.scan} -> {args.out}/compare.csv, compare.png")
    print(format_table(comparison_rows(cmp)))
    return 0


def register(sub) -> None:
    METHODS = METHOD_NAMES
    p = sub.add_parser(
        "compare", help="flatten one scan by flatscan and by baseline methods; table and figure",
        description=(
            "Flatten one scan (a folder with scan.yaml) by flatscan's classical scaling (bilinear and "
            "landmark interpolation, with and without SMACOF) and by libigl's Tutte/Floater-style "
            "fixed-boundary maps (circle, convex boundary), LSCM and ARAP, on the same mesh and geodesic "
            "distances. Writes compare.csv (every distortion metric, Stress-1 over landmark pairs and over "
            "a fixed sample of vertex pairs, foldovers, seconds), compare.json, compare.png (each "
            "method's (s, t) grid and its chessboard on the capture, as in the paper's Fig. 13) and run.json "
            "into OUT, and prints the table. OUT is replaced only when it is a folder flatscan wrote or empty. "
            "The baselines need libigl (pip install 'flatscan[compare]')."))
    from flatscan.cli._remote import path_or_url

    p.add_argument("scan", type=path_or_url,
                   help="scan folder holding scan.yaml, or its URL (s3://...); with --batch, a scan's name; or a "
                        "mesh file (.obj, .ply, .off, .stl): flatscan's atlas against xatlas")
    p.add_argument("--out", type=path_or_url, required=True,
                   help="output folder (new, empty, or written by flatscan; replaced atomically), or a URL prefix")
    p.add_argument("--config", type=path_or_url, help="settings YAML (as for flatscan flatten), a path or a URL")
    p.add_argument("--batch", type=path_or_url, metavar="CONFIG",
                   help="take the scan (by name) and its settings from a batch config, e.g. configs/real.yaml "
                        "(a path or a URL)")
    p.add_argument("--methods", nargs="+", choices=METHODS + ATLAS_METHOD_NAMES, metavar="METHOD",
                   help=f"methods to run (default: all): {', '.join(METHODS)}; for a mesh file "
                        f"{', '.join(ATLAS_METHOD_NAMES)}")
    p.add_argument("--landmarks", type=int, metavar="N", help="landmark sub-grid size N (N x N, 2..200)")
    p.set_defaults(func=run)
