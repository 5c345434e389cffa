"""``flatscan compare`` on one scan folder: read, mesh, compare, write the table and figure."""

from __future__ import annotations

import csv
import io
from pathlib import Path

from flatscan.config.settings import Settings, settings_to_dict
from flatscan.compare.run import COLUMNS, METHODS, Comparison, compare_methods, comparison_rows

__all__ = ["compare_scan", "rows_to_csv"]


def rows_to_csv(rows: list[dict]) -> str:
    """CSV text of :func:`flatscan.compare.run.comparison_rows` (header ``method`` + :data:`COLUMNS`)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=["method", *COLUMNS], lineterminator="\n")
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
