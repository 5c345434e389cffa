"""The report's tables: which figures of a :class:`~flatscan.outputs.metrics.Metrics` it shows, and how.

Every row names a path into the schema (attribute names of the dataclass
tree). A row whose value is null for an input is left out, so one list serves
both inputs: a range capture shows its depth-jump cuts and clean-up filters,
a mesh file its cut-plane, non-manifold and dropped-component removals.
"""

from __future__ import annotations

import html
import math

__all__ = ["METRIC_ROWS", "SUMMARY_COLUMNS", "fmt", "get", "metric_rows", "summary_cells"]

#: Columns of the summary table: (label, path into the schema, format).
SUMMARY_COLUMNS = (
    ("input", ("summary", "input"), "s"),
    ("quality", ("quality", "verdict"), "s"),
    ("vertices", ("summary", "n_vertices"), "d"),
    ("landmarks", ("summary", "n_landmarks"), "d"),
    ("Stress-1 landmarks", ("stress1", "landmark_pairs"), ".4f"),
    ("Stress-1 pairs", ("stress1", "vertex_pairs"), ".4f"),
    ("L2 stretch", ("distortion", "stretch_l2"), ".4f"),
    ("area distortion", ("distortion", "area_distortion_mean"), ".4f"),
    ("angle distortion [deg]", ("distortion", "angle_distortion_mean_deg"), ".2f"),
    ("foldovers", ("summary", "foldovers"), "d"),
    ("seconds", ("seconds", "total"), ".2f"),
)

_SURFACE = (
    ("vertices", ("surface", "vertices"), "d"),
    ("triangles", ("surface", "triangles"), "d"),
    ("connected components", ("surface", "components"), "d"),
    ("boundary loops", ("surface", "boundary_loops"), "d"),
)

# Clean-up rows: each input fills its own (the other's are null and left out).
_CLEANING = (
    ("input vertices (as stored in the file)", ("mesh_file", "vertices"), "d"),
    ("input triangles (as stored in the file)", ("mesh_file", "triangles"), "d"),
    ("cut triangles (depth jumps)", ("cleaning", "depth_jump_triangles"), "d"),
    ("triangles removed by the cut plane", ("cleaning", "cut_plane_triangles"), "d"),
    ("non-manifold edges", ("cleaning", "nonmanifold_edges"), "d"),
    ("triangles removed on non-manifold edges", ("cleaning", "nonmanifold_triangles"), "d"),
    ("non-manifold vertices resolved", ("cleaning", "nonmanifold_vertices"), "d"),
    ("hinged pieces dropped", ("cleaning", "hinged_pieces"), "d"),
    ("triangles of hinged pieces dropped", ("cleaning", "hinged_triangles"), "d"),
    ("triangles of smaller fans dropped", ("cleaning", "fan_triangles"), "d"),
    ("non-manifold vertices kept", ("surface", "nonmanifold_vertices"), "d"),
    ("degenerate triangles dropped", ("cleaning", "degenerate_triangles"), "d"),
    ("duplicate triangles dropped", ("cleaning", "duplicate_triangles"), "d"),
    ("unreferenced vertices dropped", ("cleaning", "unreferenced_vertices"), "d"),
    ("inconsistently wound edges", ("cleaning", "inconsistent_edges"), "d"),
    ("dropped components", ("cleaning", "dropped_components"), "d"),
)

_FLATTENING = (
    ("landmarks", ("landmarks", "count"), "d"),
    ("missing landmark nodes", ("landmarks", "missing_nodes"), "d"),
    ("spectrum share (2 of all eigenvalues)", ("mds", "spectrum_share"), ".4f"),
    ("negative mass", ("mds", "negative_mass"), ".4f"),
    ("refinement", ("mds", "refine"), "s"),
    ("Stress-1, landmark pairs", ("stress1", "landmark_pairs"), ".5f"),
    ("Stress-1, sampled vertex pairs", ("stress1", "vertex_pairs"), ".5f"),
    ("Sander L2 stretch", ("distortion", "stretch_l2"), "stretch"),
    ("Sander L-inf stretch", ("distortion", "stretch_linf"), "stretch"),
    ("Sander L2 stretch without collapsed triangles", ("distortion", "stretch_l2_uncollapsed"), ".4f"),
    ("collapsed triangles", ("distortion", "collapsed_triangles"), "d"),
    ("area distortion mean |log ratio|", ("distortion", "area_distortion_mean"), ".4f"),
    ("area distortion 95th percentile", ("distortion", "area_distortion_p95"), ".4f"),
    ("angle distortion mean [deg]", ("distortion", "angle_distortion_mean_deg"), ".3f"),
    ("angle distortion 95th percentile [deg]", ("distortion", "angle_distortion_p95_deg"), ".3f"),
    ("conformal factor mean", ("distortion", "conformal_mean"), "stretch"),
    ("foldovers (flipped triangles)", ("distortion", "foldovers"), "d"),
    ("flat texture pixel [mm]", ("texture", "pixel_size_m"), "mm"),
    ("flat texture size (rows, cols)", ("texture", "size"), "s"),
    ("seconds, total", ("seconds", "total"), ".2f"),
)

# A frame of `flatscan sequence` only: its motion into the reference's plane (null otherwise, left out).
_SEQUENCE = (
    ("sequence reference", ("sequence", "reference"), "s"),
    ("sequence status", ("sequence", "status"), "s"),
    ("sequence: turn into the reference [deg]", ("sequence", "angle_deg"), ".3f"),
    ("sequence: shift into the reference [mm]", ("sequence", "shift_st_m"), "mm"),
    ("sequence: ECC after alignment", ("sequence", "ecc_after"), ".4f"),
)

#: Rows of a scan's metrics table, in order: (label, path into the schema, format).
METRIC_ROWS = _SURFACE + _CLEANING + _FLATTENING + _SEQUENCE


def get(obj, path):
    """Follow ``path`` through dataclass attributes and dict keys; None where it ends early."""
    for k in path:
        if obj is None:
            return None
        obj = obj.get(k) if isinstance(obj, dict) else getattr(obj, k, None)
    return obj


def fmt(v, spec: str) -> str:
    """``v`` as HTML text in format ``spec`` (``s``, ``d``, ``mm`` or a float spec); an en dash for None.

    ``mm`` shows metres as millimetres (a tuple comma-separated)."""
    if v is None:
        return "&ndash;"
    if isinstance(v, float) and not math.isfinite(v):
        return "inf" if v > 0 else ("&minus;inf" if v < 0 else "nan")
    try:
        if spec == "s":
            return html.escape(" x ".join(map(str, v)) if isinstance(v, (list, tuple)) else str(v))
        if spec == "d":
            return f"{int(v):d}"
        if spec == "mm":
            return ", ".join(f"{float(x) * 1e3:.3f}" for x in v) if isinstance(v, (list, tuple)) else f"{float(v) * 1e3:.3f}"
        if spec == "stretch":
            return f"{float(v):.4f}"
        return format(float(v), spec)
    except (TypeError, ValueError):
        return html.escape(str(v))


def _stretch_cell(m, path, spec) -> str | None:
    """A stretch figure, or its flag ("not finite (12 collapsed triangles)") when the schema nulled it."""
    v = get(m, path)
    if v is not None:
        return fmt(v, spec)
    note = get(m, ("distortion", "stretch_note"))
    return html.escape(note) if note else None


def _filter_rows(m) -> list[tuple[str, str]]:
    """One row per count of each clean-up filter of a range capture (``cleaning.filters``)."""
    rows = []
    for name, counts in (get(m, ("cleaning", "filters")) or {}).items():
        if isinstance(counts, dict):
            for k, v in counts.items():
                if isinstance(v, (int, float)) and not isinstance(v, bool):
                    rows.append((f"clean-up {name}: {k.replace('_', ' ')}", fmt(v, "d" if isinstance(v, int) else ".4g")))
        else:
            rows.append((f"clean-up {name}", fmt(counts, "s")))
    return rows


def _rows(m, table) -> list[tuple[str, str]]:
    rows = []
    for label, path, spec in table:
        v = get(m, path)
        cell = _stretch_cell(m, path, spec) if spec == "stretch" else (None if v is None else fmt(v, spec))
        if cell is not None:
            rows.append((label, cell))
    return rows


def _quality_rows(m) -> list[tuple[str, str]]:
    verdict = get(m, ("quality", "verdict"))
    if verdict is None:
        return []
    return [("quality", html.escape(verdict))] + [("quality warning", html.escape(r))
                                                  for r in get(m, ("quality", "reasons")) or ()]


def metric_rows(m) -> list[tuple[str, str]]:
    """(label, HTML value) rows of one scan's table: surface, its own clean-up, quality, flattening."""
    return (_rows(m, _SURFACE) + _rows(m, _CLEANING) + _filter_rows(m) + _quality_rows(m)
            + _rows(m, _FLATTENING) + _rows(m, _SEQUENCE))


def summary_cells(m) -> list[str]:
    """The HTML cells of one scan's row in the summary table."""
    cells = []
    for _, path, spec in SUMMARY_COLUMNS:
        v = get(m, path)
        if v is None and path == ("distortion", "stretch_l2") and get(m, ("distortion", "stretch_note")):
            cells.append("flagged")
        else:
            cells.append(fmt(v, spec))
    return cells
