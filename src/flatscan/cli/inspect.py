"""``flatscan inspect SCAN``: what a scan folder or mesh file holds (grid or mesh, clean-up, components)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["register", "run"]


def _inspect_mesh(path: Path) -> int:
    """A mesh file: what the file holds and what the clean-up would keep (as ``flatten`` reads it)."""
    from flatscan.core import clean_mesh
    from flatscan.sources.mesh.meshfile import read_mesh

    mf = read_mesh(path)
    print(f"mesh file   {path} [{path.suffix.lower().lstrip('.')}]")
    print(f"stored      {mf.n_vertices} vertices, {mf.n_polygons} polygons -> {mf.n_triangles} triangles")
    tex = mf.texture_path.name if mf.texture_path is not None else "none"
    print(f"texture     {tex}; texture coordinates {'yes' if mf.UV is not None else 'no'}; "
          f"vertex colours {'yes' if mf.colors is not None else 'no'}")
    for note in mf.notes:
        print(f"note        {note}")
    for gone in mf.missing:
        print(f"missing     {gone}")
    rep = clean_mesh(mf.V, mf.F, nonmanifold="remove").report
    sizes = rep.component_sizes
    print(f"kept        {rep.kept_vertices} vertices, {rep.kept_triangles} triangles, {rep.boundary_loops} boundary "
          f"loop{'s' if rep.boundary_loops != 1 else ''}, Euler characteristic {rep.euler_characteristic}")
    more = f"; dropped: {', '.join(map(str, sizes[1:6]))}{' ...' if len(sizes) > 6 else ''}" if len(sizes) > 1 else ""
    print(f"components  {len(sizes)} (kept the largest with a boundary{more})")
    for m in rep.messages:
        print(f"clean-up    {m}")
    return 0


def run(args) -> int:
    import numpy as np

    from flatscan.sources import MESH_SUFFIXES

    if args.scan.is_file() and args.scan.suffix.lower() in MESH_SUFFIXES:
        return _inspect_mesh(args.scan)

    from flatscan.core import triangulate_grid
    from flatscan.sources import read_capture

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


def register(sub) -> None:
    sp = sub.add_parser("inspect", help="read a scan folder or mesh file and print what it holds",
                        description="Read a scan folder (its scan.yaml) and print grid size, valid "
                                    "fraction, depth range, mesh size and components; or a mesh file (.obj, "
                                    ".ply): its vertices, polygons, texture and what the clean-up keeps.")
    sp.add_argument("scan", type=Path, help="scan folder holding scan.yaml, or a mesh file (.obj, .ply, .off, .stl)")
    sp.add_argument("--jump-factor", type=float, default=5.0,
                    help="cut triangles with an edge longer than this many pixel footprints (default 5)")
    sp.set_defaults(func=run)
