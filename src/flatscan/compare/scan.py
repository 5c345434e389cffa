"""``flatscan compare`` on one scan folder (read, mesh, compare, write the table and figure) or one mesh file
(read, clean, flatscan's atlas against xatlas, write the table)."""

from __future__ import annotations

import csv
import io
from pathlib import Path

from flatscan.config.settings import Settings, settings_to_dict
from flatscan.compare.run import COLUMNS, METHODS, Comparison, compare_methods, comparison_rows

__all__ = ["compare_mesh", "compare_scan", "rows_to_csv"]


def rows_to_csv(rows: list[dict], columns=COLUMNS) -> str:
    """CSV text of :func:`flatscan.compare.run.comparison_rows` (header ``method`` + :data:`COLUMNS`), or of
    other rows with their ``columns``."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=["method", *columns], lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def compare_scan(scan, out_dir, settings: Settings = Settings(), *, methods=METHODS, figure: bool = True) -> Comparison:
    """Compare flattening methods on one scan and write the results into ``out_dir``.

    Writes ``compare.csv`` (one row per method, :data:`flatscan.compare.run.COLUMNS`),
    ``compare.json`` (the same rows, the mesh size and the settings) and,
    unless ``figure=False``, ``compare.png``
    (:func:`flatscan.compare.figure.plot_comparison`).

    Parameters
    ----------
    scan : str, Path or Sidecar
        Scan folder holding ``scan.yaml``, or a validated sidecar (a batch
        config's scan).
    out_dir : str or Path
        An existing folder (the CLI makes it atomic with
        :func:`flatscan.outputs.files.atomic_output_dir`).
    settings : Settings
        flatscan's options (see :func:`flatscan.compare.run.compare_methods`).
    methods : sequence of str, keyword-only
    figure : bool, keyword-only

    Returns
    -------
    Comparison
    """
    from flatscan.outputs import write_json, write_text
    from flatscan.sources import Sidecar, capture_from_sidecar, read_sidecar, surface_from_capture

    out_dir = Path(out_dir)
    sc = scan if isinstance(scan, Sidecar) else read_sidecar(scan)
    cap = capture_from_sidecar(sc)
    try:
        mesh = surface_from_capture(cap, jump_factor=settings.mesh.jump_factor)
    except ValueError as exc:
        raise ValueError(f"{scan}: {exc}") from exc
    cmp = compare_methods(mesh, settings, methods=methods)
    mesh = cmp.mesh if cmp.mesh is not None else mesh  # the cleaned manifold surface the methods ran on
    rows = comparison_rows(cmp)
    write_text(out_dir / "compare.csv", rows_to_csv(rows))
    write_json(out_dir / "compare.json", {
        "scan": sc.name,
        "mesh": {"vertices": mesh.n_vertices, "triangles": mesh.n_triangles},
        "landmarks": int(len(cmp.landmark_vertex)),
        "vertex_pairs": int(len(cmp.pair_i)),
        "geodesic_seconds": cmp.geodesic_seconds,
        "notes": ("metrics after the best global scale; stress1_* at the metric scale (the map's own metres), "
                  "stress1_*_best_scale after the least-squares scale of the flat distances; flatscan's seconds include the shared geodesic distances; every method ran on "
                  "the cleaned manifold mesh (largest edge-connected component, pinch fans dropped); only "
                  "rows with status 'ok' may be ranked"),
        "methods": rows,
        "settings": settings_to_dict(settings),
    })
    if figure:
        from flatscan.compare.figure import plot_comparison

        plot_comparison([r for r in cmp.results if r.error is None], F=mesh.F,
                        vertex_pixel=mesh.grid.vertex_pixel, texture=cap.texture,
                        path=out_dir / "compare.png", square=settings.chessboard.square)
    return cmp


def compare_mesh(source, out_dir, settings: Settings = Settings(), *, methods=None) -> list[dict]:
    """flatscan's atlas (or one map, as ``flatscan flatten`` decides) against xatlas on one mesh file.

    Writes ``compare.csv`` (one row per method,
    :data:`flatscan.compare.atlas.ATLAS_COLUMNS`) and ``compare.json`` (the
    same rows, the mesh size, why it is an atlas input, and the settings).

    Parameters
    ----------
    source : MeshSource
        The mesh file, cleaned as ``flatscan flatten`` cleans it (a closed
        surface kept for an atlas).
    out_dir : str or Path
        An existing folder.
    settings : Settings
    methods : sequence of str, optional, keyword-only
        Names from :data:`flatscan.compare.atlas.ATLAS_METHODS` (default: both).

    Returns
    -------
    list of dict
        The rows (:func:`flatscan.compare.atlas.atlas_rows`).
    """
    from flatscan.compare.atlas import ATLAS_COLUMNS, ATLAS_METHODS, atlas_rows
    from flatscan.core.atlas.decide import atlas_reason
    from flatscan.outputs import write_json, write_text

    out_dir = Path(out_dir)
    surface = source.surface(source.read(), settings)
    rows = atlas_rows(surface, settings, methods=ATLAS_METHODS if methods is None else methods)
    write_text(out_dir / "compare.csv", rows_to_csv(rows, ATLAS_COLUMNS))
    write_json(out_dir / "compare.json", {
        "scan": source.name,
        "mesh": {"vertices": surface.n_vertices, "triangles": surface.n_triangles},
        "atlas_reason": atlas_reason(surface, settings),
        "notes": ("each method's map in texels of its own image, measured the same way "
                  "(flatscan.compare.atlas.measure_atlas): charts are connected pieces of the map, stretch_l2 "
                  "Sander's L2 after the best global scale, utilization the flat area over width x height, flips "
                  "the triangles turned against their chart, texels_twice the texels two triangles cover; "
                  "flatscan's seconds include its decision (one map or an atlas), xatlas ran with its defaults"),
        "methods": rows,
        "settings": settings_to_dict(settings),
    })
    return rows
