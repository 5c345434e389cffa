"""The ``flatscan`` command line.

Subcommands are registered in :data:`COMMANDS`; each module that brings a
command adds itself with :func:`command`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

__all__ = ["main", "build_parser"]


def _inspect(args) -> int:
    from flatscan.io import read_capture
    from flatscan.mesh import triangulate_grid

    cap = read_capture(args.scan)
    mesh = triangulate_grid(cap.points, cap.mask, footprint=cap.footprint, jump_factor=args.jump_factor)
    H, W = cap.shape
    z = cap.depth[cap.mask]
    sizes = mesh.component_sizes
    print(f"scan        {cap.name} ({args.scan})")
    print(f"range       {Path(cap.meta['range']).name} [{cap.meta.get('range_kind')}]")
    print(f"texture     {Path(cap.meta['texture']).name if cap.meta.get('texture') else 'none (grey)'}")
    print(f"grid        {H} x {W} (rows x cols)")
    print(f"valid       {cap.mask.sum()} pixels ({100 * cap.mask.mean():.1f} %)")
    print(f"depth       {z.min():.4f} .. {z.max():.4f} m (median {np.median(z):.4f} m)")
    print(f"footprint   {np.nanmedian(cap.footprint) * 1e3:.3f} mm per pixel (median)")
    print(f"mesh        {mesh.n_vertices} vertices, {mesh.n_triangles} triangles "
          f"({mesh.cut_triangles} cut at depth jumps)")
    more = f"; dropped: {', '.join(map(str, sizes[1:6]))}{' ...' if len(sizes) > 6 else ''}" if len(sizes) > 1 else ""
    print(f"components  {len(sizes)} (kept the largest, {sizes[0]} vertices{more})")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="flatscan",
        description="Flat, low-distortion textures from textured range-image scans "
                    "(fast marching geodesics + classical scaling; Zigelman, Kimmel, Kiryati).")
    from flatscan import __version__

    p.add_argument("--version", action="version", version=f"flatscan {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sp = sub.add_parser("inspect", help="read a scan folder and print what it holds",
                        description="Read a scan folder (its scan.yaml) and print grid size, valid "
                                    "fraction, depth range, mesh size and components.")
    sp.add_argument("scan", type=Path, help="scan folder holding scan.yaml")
    sp.add_argument("--jump-factor", type=float, default=5.0,
                    help="cut triangles with an edge longer than this many pixel footprints (default 5)")
    sp.set_defaults(func=_inspect)
    for register in _extra_commands():
        register(sub)
    return p


def _extra_commands():
    """Commands defined beside the stages they run (modules that exist register)."""
    import importlib
    import importlib.util

    out = []
    for name in ("flatscan.pipeline", "flatscan.batch", "flatscan.compare", "flatscan.sequence"):
        if importlib.util.find_spec(name) is not None:
            out.append(importlib.import_module(name).register_cli)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError, OSError) as exc:
        print(f"flatscan {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"flatscan {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
