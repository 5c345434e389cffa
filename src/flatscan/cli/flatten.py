"""``flatscan flatten SCAN --out OUT``: one scan folder or mesh file into a folder of flat textures.

The kind of input is decided once (:func:`_mesh_file` or :func:`_scan_folder`: the
front end, the settings, the files read); the run is then the same for both.

The flags live here: each overrides one setting of the ``--config`` YAML
(or of the defaults), and the mesh-file flags become ``mesh_options``.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from flatscan.cli._common import EXIT_FAILED, EXIT_USAGE, CommandError, checked_out, error, explain, landmark_count

__all__ = ["register", "run", "settings_from_args", "scan_folder_inputs"]

_SUMMARY_KEYS = ("n_vertices", "geodesic_step", "n_landmarks", "stress1_landmarks", "stress1_pairs", "spectrum_share",
                 "negative_mass", "foldovers", "flat_texture_size", "seconds")


def _is_mesh(path: Path) -> bool:
    from flatscan.sources import MESH_SUFFIXES

    return path.is_file() and path.suffix.lower() in MESH_SUFFIXES


def settings_from_args(args, *, mesh: bool):
    """The run's :class:`~flatscan.core.settings.Settings`: ``--config`` (or defaults) with the flags on top.

    ``--landmarks N`` is the N x N landmark grid of a scan folder, the
    farthest-point landmark count (``landmarks.count``) of a mesh file.
    """
    from flatscan.config.settings import Settings, load_settings

    try:
        settings = load_settings(args.config) if args.config else Settings()
    except ValueError as exc:  # a bad --config is a usage error (exit 2), like a bad flag
        raise CommandError(str(exc)) from None
    overrides = {}
    if args.interpolation:
        overrides["interpolation"] = args.interpolation
    if args.refine:
        overrides["refine"] = args.refine
    n = landmark_count(args.landmarks, mesh=mesh)
    if n is not None:
        overrides["landmarks"] = dataclasses.replace(settings.landmarks, **({"count": n} if mesh else {"grid": (n, n)}))
    if args.max_vertices is not None:
        if args.max_vertices < 0:
            raise CommandError("--max-vertices: expected 0 (never decimate) or a positive integer")
        overrides["geodesic"] = dataclasses.replace(settings.geodesic, max_vertices=args.max_vertices or None)
    return dataclasses.replace(settings, **overrides) if overrides else settings


def _mesh_options(args):
    from flatscan.config.mesh_options import parse_mesh_options

    opts = {}
    if args.texture is not None:
        opts["texture"] = str(args.texture)
    if args.units is not None:
        try:
            opts["units"] = float(args.units)
        except ValueError:
            opts["units"] = args.units
    if args.cut_plane is not None:
        opts["cut_plane"] = list(args.cut_plane)
    try:
        return parse_mesh_options(opts, base_dir=Path.cwd())
    except ValueError as exc:
        raise CommandError(str(exc)) from None


def scan_folder_inputs(scan: Path) -> list[Path]:
    """The files a scan folder's run reads: the folder, its scan.yaml, range and texture (when readable)."""
    inputs = [scan]
    try:
        from flatscan.sources import read_sidecar

        sc = read_sidecar(scan)
    except Exception:  # noqa: BLE001 -- an unreadable sidecar is the run's error to report, with its stage
        return inputs
    return inputs + [p for p in (sc.path, sc.range, sc.texture) if p is not None]


@dataclass(frozen=True)
class _Job:
    """What ``flatscan flatten`` runs: the front end, the settings, the files it reads (and their real paths)."""

    source: object  # RangeSource or MeshSource
    settings: object
    inputs: list
    resolved_paths: Callable[[], dict]  # after the run (a scan folder's sidecar is read by then)


def _mesh_file(args) -> _Job:
    """A mesh file: its flags become its ``mesh_options``."""
    from flatscan.sources import MeshSource

    settings = settings_from_args(args, mesh=True)
    tex = {} if args.texture is None else {"texture": os.path.realpath(args.texture)}
    return _Job(MeshSource(args.scan, args.scan.name, _mesh_options(args), args.allow_outside_paths), settings,
                [args.scan] + ([args.texture] if args.texture is not None else []),
                lambda: {"mesh": os.path.realpath(args.scan), **tex})


def _scan_folder(args) -> _Job:
    """A scan folder: its scan.yaml names its files, texture and units."""
    from flatscan.sources import RangeSource, read_sidecar

    if args.texture is not None or args.units is not None or args.cut_plane is not None:
        raise CommandError("--texture, --units and --cut-plane are for mesh files (.obj, .ply, .off, .stl); "
                           "a scan folder's scan.yaml names its texture and units"
                           if args.cut_plane is not None else
                           "--texture and --units are for mesh files (.obj, .ply, .off, .stl); "
                           "a scan folder's scan.yaml names its texture and units")

    def resolved() -> dict:
        sc = read_sidecar(args.scan)  # read once already by the run: it cannot fail here
        return {k: os.path.realpath(p) for k, p in (("range", sc.range), ("texture", sc.texture)) if p is not None}

    return _Job(RangeSource(args.scan), settings_from_args(args, mesh=False), scan_folder_inputs(args.scan), resolved)


def run(args) -> int:
    if any(isinstance(getattr(args, a), str) for a in ("scan", "out", "config")):  # URLs: copies in, OUT uploaded
        from flatscan.cli._remote import run_on_urls

        return run_on_urls(args, "flatten", run)
    job = (_mesh_file if _is_mesh(args.scan) else _scan_folder)(args)
    out = checked_out(args.out, job.inputs, kind="scan")

    from flatscan.cli.progress import Progress
    from flatscan.config.settings import settings_to_dict
    from flatscan.errors import ScanError
    from flatscan.outputs import atomic_output_dir, write_marker
    from flatscan.run import flatten_scan

    t0 = time.perf_counter()
    try:
        with Progress(args.scan) as progress, atomic_output_dir(out) as tmp:
            summary = flatten_scan(job.source, tmp, job.settings, progress=progress)
            progress.close()
            write_marker(tmp, "scan", command="flatten", input=str(args.scan.resolve()),
                         inputs=[str(Path(p).resolve()) for p in job.inputs],
                         resolved_paths=job.resolved_paths(), settings=settings_to_dict(job.settings),
                         seconds=time.perf_counter() - t0, stages=progress.seconds, summary=summary)
    except ScanError as exc:
        error("flatten", explain(exc, out))
        from flatscan.formats.paths import InputRefused

        return EXIT_USAGE if isinstance(exc.cause, InputRefused) else EXIT_FAILED  # refused as given: exit 2
    print(f"flattened {summary['scan']} -> {args.out}")
    if summary.get("quality") == "warning":  # a verdict is never only inside metrics.json
        print(f"flatscan flatten: warning: {summary.get('quality_reasons')}", file=sys.stderr)
    for key in _SUMMARY_KEYS:
        if key in summary:
            v = summary[key]
            print(f"  {key:18s} {v:.4g}" if isinstance(v, float) else f"  {key:18s} {v}")
    return 0


def register(sub) -> None:
    from flatscan.core import Settings

    d = Settings()
    p = sub.add_parser(
        "flatten", help="flatten one scan folder into a flat texture, chessboard overlay and textured mesh",
        description=(
            "Flatten one scan (a folder with scan.yaml) by fast marching geodesics and classical scaling, "
            "and write flat_texture.png, chessboard_overlay.png, flat_chessboard.png, st_map.exr, mesh.obj "
            "(+ .mtl), landmarks.json, metrics.json, geodesic_vs_flat.png, distortion.png and run.json into OUT. "
            f"Defaults: {d.landmarks.grid[0]}x{d.landmarks.grid[1]} landmarks, geodesic {d.geodesic.method}, "
            f"interpolation {d.interpolation}, refine {d.refine}, chessboard square "
            f"{d.chessboard.square * 1000:g} mm, texture pixel auto (one output pixel ~ one input pixel), "
            f"depth-jump cut at {d.mesh.jump_factor:g} pixel footprints; captures with more than "
            f"{d.geodesic.max_vertices} mesh vertices run the geodesics on a decimated grid level. "
            "OUT is replaced only when it is a folder flatscan wrote (its run.json) or empty; it may not be, "
            "lie inside or hold an input. Exit code 0 done, 1 the scan failed, 2 wrong flags or OUT, or an input refused "
            "as given (a name leading out of the mesh's folder, a FIFO or folder where a file belongs, several textures)."))
    from flatscan.cli._remote import path_or_url

    p.add_argument("scan", type=path_or_url,
                   help="scan folder holding scan.yaml, or a mesh file (.obj, .ply, .off, .stl); or its URL (s3://...)")
    p.add_argument("--out", type=path_or_url, required=True,
                   help="output folder (new, empty, or written by flatscan; replaced atomically), or a URL prefix")
    p.add_argument("--texture", type=Path, help="mesh files: texture image to use instead of the one the file names")
    p.add_argument("--units", help="mesh files: units of the coordinates (m, cm, mm, um, in, ft or metres per unit)")
    p.add_argument("--cut-plane", type=float, nargs=4, metavar=("NX", "NY", "NZ", "D"),
                   help="mesh files: remove the triangles whose centroid c has n.c < D (file units), e.g. to "
                        "open a closed surface")
    p.add_argument("--allow-outside-paths", action="store_true",
                   help="mesh files: read the .mtl and texture files the mesh names even when they lie outside "
                        "its folder (../, absolute paths, links leading out; refused by default)")
    p.add_argument("--config", type=path_or_url,
                   help="settings YAML (the keys of configs/reference.yaml's defaults), a path or a URL")
    p.add_argument("--interpolation", choices=["landmark", "bilinear"], help="override (u,v)->(s,t) method")
    p.add_argument("--refine", choices=["injective", "none", "smacof"],
                   help="override the refinement: injective (fold-free, default), none (the paper), smacof")
    p.add_argument("--landmarks", type=int, metavar="N",
                   help="landmark sub-grid size N (N x N, 2..200); for mesh files the number of farthest-point "
                        "landmarks (>= 3)")
    p.add_argument("--max-vertices", type=int, metavar="N",
                   help="run the geodesics on every k-th pixel when the mesh has more than N vertices (0: never)")
    p.set_defaults(func=run)
