"""Compatibility module: the range pipeline now lives in :mod:`flatscan.run` (one path for both inputs).

``process_scan`` and ``STAGES`` are re-exported from there; the ``flatscan
flatten`` command (:func:`register_cli`) stays here until it moves to the
``cli`` package, which then imports :mod:`flatscan.run` directly and this
module goes.
"""

from __future__ import annotations

import sys
from pathlib import Path

from flatscan.config.settings import Settings
from flatscan.errors import ScanError
from flatscan.run import STAGES, process_scan

__all__ = ["STAGES", "process_scan", "register_cli"]


# --- CLI -----------------------------------------------------------------------------------------

def _flatten_cmd(args) -> int:
    import dataclasses

    from flatscan.config.settings import LandmarkSettings, load_settings
    from flatscan.outputs.files import atomic_output_dir

    settings = load_settings(args.config) if args.config else Settings()
    overrides = {}
    if args.interpolation:
        overrides["interpolation"] = args.interpolation
    if args.refine:
        overrides["refine"] = args.refine
    if args.landmarks:
        overrides["landmarks"] = LandmarkSettings(grid=(args.landmarks, args.landmarks))
    if args.max_vertices is not None:
        if args.max_vertices < 0:
            print("flatscan flatten: error: --max-vertices: expected 0 (never decimate) or a positive integer",
                  file=sys.stderr)
            return 2
        overrides["geodesic"] = dataclasses.replace(settings.geodesic, max_vertices=args.max_vertices or None)
    if overrides:
        settings = dataclasses.replace(settings, **overrides)
    bar = None
    if sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(STAGES), desc=str(args.scan), unit="stage", leave=False)
    def progress(stage):
        if bar is not None:
            bar.set_postfix_str(stage)
            bar.update(1)
    from flatscan.sources.mesh.meshfile import MESH_SUFFIXES

    is_mesh = args.scan.is_file() and args.scan.suffix.lower() in MESH_SUFFIXES
    try:
        with atomic_output_dir(args.out) as tmp:
            if is_mesh:
                from flatscan.general import process_mesh_file

                opts = {}
                if args.texture is not None:
                    opts["texture"] = str(args.texture)
                if args.landmarks:
                    opts["landmarks"] = args.landmarks
                if args.units is not None:
                    try:
                        opts["units"] = float(args.units)
                    except ValueError:
                        opts["units"] = args.units
                from flatscan.config.mesh_options import parse_mesh_options

                summary = process_mesh_file(args.scan, tmp, settings, progress=progress,
                                            mesh_options=parse_mesh_options(opts, base_dir=Path.cwd()))
            else:
                if args.texture is not None or args.units is not None:
                    print("flatscan flatten: error: --texture and --units are for mesh files (.obj, .ply); "
                          "a scan folder's scan.yaml names its texture and units", file=sys.stderr)
                    return 2
                summary = process_scan(args.scan, tmp, settings, progress=progress)
    except ScanError as exc:
        if bar is not None:
            bar.close()
        print(f"flatscan flatten: error: {exc}", file=sys.stderr)
        return 1
    if bar is not None:
        bar.close()
    print(f"flattened {summary['scan']} -> {args.out}")
    for key in ("n_vertices", "geodesic_step", "n_landmarks", "stress1_landmarks", "stress1_pairs", "spectrum_share",
                "negative_mass", "foldovers", "flat_texture_size", "seconds"):
        if key not in summary:
            continue
        v = summary[key]
        print(f"  {key:18s} {v:.4g}" if isinstance(v, float) else f"  {key:18s} {v}")
    return 0


def register_cli(sub) -> None:
    """Add ``flatscan flatten`` to the CLI."""
    d = Settings()
    p = sub.add_parser(
        "flatten", help="flatten one scan folder into a flat texture, chessboard overlay and textured mesh",
        description=(
            "Flatten one scan (a folder with scan.yaml) by fast marching geodesics and classical scaling, "
            "and write flat_texture.png, chessboard_overlay.png, flat_chessboard.png, st_map.exr, mesh.obj "
            "(+ .mtl), landmarks.json, metrics.json, geodesic_vs_flat.png and distortion.png into OUT. "
            f"Defaults: {d.landmarks.grid[0]}x{d.landmarks.grid[1]} landmarks, geodesic {d.geodesic.method}, "
            f"interpolation {d.interpolation}, refine {d.refine}, chessboard square "
            f"{d.chessboard.square * 1000:g} mm, texture pixel auto (one output pixel ~ one input pixel), "
            f"depth-jump cut at {d.mesh.jump_factor:g} pixel footprints; captures with more than "
            f"{d.geodesic.max_vertices} mesh vertices run the geodesics on a decimated grid level."))
    p.add_argument("scan", type=Path, help="scan folder holding scan.yaml, or a mesh file (.obj, .ply)")
    p.add_argument("--out", type=Path, required=True, help="output folder (replaced atomically)")
    p.add_argument("--texture", type=Path, help="mesh files: texture image to use instead of the one the file names")
    p.add_argument("--units", help="mesh files: units of the coordinates (m, cm, mm, um, in, ft or metres per unit)")
    p.add_argument("--config", type=Path, help="settings YAML (the keys of configs/reference.yaml's defaults)")
    p.add_argument("--interpolation", choices=["landmark", "bilinear"], help="override (u,v)->(s,t) method")
    p.add_argument("--refine", choices=["none", "smacof"], help="override stress refinement")
    p.add_argument("--landmarks", type=int,
                   help="landmark sub-grid size N (N x N); for mesh files the number of farthest-point landmarks")
    p.add_argument("--max-vertices", type=int, metavar="N",
                   help="run the geodesics on every k-th pixel when the mesh has more than N vertices (0: never)")
    p.set_defaults(func=_flatten_cmd)
