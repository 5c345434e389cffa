"""One static HTML page over the results of one scan or of a batch.

``OUT/report.html`` shows, for every scan, the flat texture, the chessboard
mapped back onto the capture (Section V), the geodesic against flat
distance scatter (the paper's Fig. 5), the distortion map and the metrics
table read from the scan's ``metrics.json`` (and, when ``flatscan compare``
wrote one into the folder, its ``compare.png`` and ``compare.csv``), plus
a summary table across scans that links to each scan's section and folder,
and for every capture sequence (``OUT/sequence/`` of ``flatscan sequence``,
``OUT/<name>/sequence/`` of a batch's sequence entry) its contact sheet, mean,
median, coverage and alignment table (:func:`flatscan.outputs.sequence_page.sequence_fragment`).
Failed scans are listed with their error.

The page is self-contained: no server, no network, no absolute paths --
every link and image is relative to ``report.html``, so the folder can be
moved, zipped or opened straight from disk. A small inline script sets
``data-images-loaded="loaded/total"`` on ``<body>`` once the page has
loaded (used by the browser test).
"""

from __future__ import annotations

import csv
import html
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import quote

from flatscan.outputs import FIGURES
from flatscan.outputs import Metrics, MetricsSchemaError
from flatscan.report.rows import metric_rows, summary_cells, SUMMARY_COLUMNS

__all__ = ["REPORT_NAME", "ScanEntry", "collect_scans", "render_report", "write_report"]

REPORT_NAME = "report.html"

#: The images of a scan folder shown in its section, in order: (file, caption) -- the catalog's
#: figures, then the comparison ``flatscan compare`` may add.
IMAGES = FIGURES + (("compare.png", "Comparison with the baselines (Fig. 13)"),)


@dataclass(frozen=True)
class ScanEntry:
    """One scan of the report.

    Attributes
    ----------
    name : str
        Scan name.
    folder : str or None
        Its output folder relative to the report's folder, POSIX style
        (``"."`` for a single-scan report), or None when it has none.
    status : str
        ``"ok"`` or what the batch summary said (``"failed"`` ...).
    error : str or None
        Why it failed.
    metrics : Metrics or None
        Its ``metrics.json``, read through the schema
        (:meth:`flatscan.outputs.metrics.Metrics.from_dict`).
    """

    name: str
    folder: str | None
    status: str = "ok"
    error: str | None = None
    metrics: Metrics | None = field(default=None, compare=False)


def _read_json(path: Path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def _relative(root: Path, folder: Path) -> str | None:
    """``folder`` relative to ``root`` as a POSIX path, or None when it is not inside ``root``."""
    try:
        rel = folder.resolve().relative_to(root.resolve())
    except ValueError:
        return None
    return rel.as_posix() or "."


def _entry_from_folder(root: Path, folder: Path, name: str | None = None, status: str | None = None,
                       error: str | None = None) -> ScanEntry:
    rel = _relative(root, folder) if folder.is_dir() else None
    metrics = None
    if folder.is_dir() and (folder / "metrics.json").is_file():
        try:
            metrics = Metrics.from_dict(_read_json(folder / "metrics.json"))
        except (OSError, ValueError, MetricsSchemaError) as exc:
            metrics, status, error = None, "failed", error or f"metrics.json: {exc}"
    if name is None:
        name = str(metrics.summary.scan if metrics is not None else folder.name)
    if status is None:
        status = "ok" if metrics is not None else "failed"
        if metrics is None and error is None:
            error = "no metrics.json in the output folder"
    return ScanEntry(name=name, folder=rel, status=status, error=error, metrics=metrics)


def _summary_rows(root: Path) -> list[dict]:
    """The per-scan rows of a batch's ``summary.json`` (a list, or ``{"scans": [...]}``); [] if absent."""
    path = root / "summary.json"
    if not path.is_file():
        return []
    try:
        data = _read_json(path)
    except (OSError, ValueError):
        return []
    if isinstance(data, dict):
        data = data.get("scans", data.get("results", []))
    return [r for r in data if isinstance(r, dict) and r.get("scan") is not None] if isinstance(data, list) else []


def _from_row(root: Path, row: dict) -> ScanEntry:
    name = str(row["scan"])
    folder = None
    for key in ("out", "out_dir", "output", "folder", "path"):
        if row.get(key):
            p = Path(str(row[key]))
            folder = p if p.is_absolute() else root / p
            break
    if folder is None:
        folder = root / name
    status = str(row.get("status") or "ok")
    error = row.get("error")
    error = None if error in (None, "") else str(error)
    ok = status.lower() in ("ok", "done", "success", "succeeded", "skipped")
    entry = _entry_from_folder(root, folder, name=name, status=None if ok else status, error=error)
    if not ok and entry.metrics is not None:  # a stale folder of a failed scan: show it as failed
        entry = ScanEntry(name, entry.folder, status, error, None)
    return entry


def collect_scans(out_root: str | Path, scans=None) -> list[ScanEntry]:
    """Find the scans an output folder holds.

    Parameters
    ----------
    out_root : str or Path
        A single scan's output folder (with ``metrics.json``) or a batch root
        (with ``<scan>/metrics.json`` folders and perhaps ``summary.json``).
    scans : sequence, optional
        The scans to show, in order, instead of discovering them: folder
        names (or paths) under ``out_root``, or mappings like the rows of a
        batch summary (``scan``, ``status``, ``error``, optional ``out``).

    Returns
    -------
    list of ScanEntry
        For a batch root: the rows of ``summary.json`` in its order (failed
        scans with their error), then any other folder with a
        ``metrics.json``, by name.
    """
    root = Path(out_root)
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: output folder not found")
    if scans is not None:
        out = []
        for s in scans:
            if isinstance(s, dict):
                if s.get("scan") is None:
                    raise ValueError(f"scans: a mapping needs a 'scan' key, got {sorted(s)}")
                out.append(_from_row(root, s))
            elif isinstance(s, (str, Path)):
                p = Path(s)
                out.append(_entry_from_folder(root, p if p.is_absolute() else root / p))
            else:
                raise ValueError(f"scans: expected folder names or mappings, got {type(s).__name__}")
        return out
    if (root / "metrics.json").is_file():
        return [_entry_from_folder(root, root)]
    out = [_from_row(root, r) for r in _summary_rows(root)]
    seen = {e.folder for e in out if e.folder is not None}
    for d in sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".")):
        if (d / "metrics.json").is_file() and _relative(root, d) not in seen:
            out.append(_entry_from_folder(root, d))
    return out


# --- rendering -----------------------------------------------------------------------------------

def _href(*parts: str) -> str:
    """A relative URL from POSIX path parts (each segment percent-encoded)."""
    segs = []
    for p in parts:
        if p in (None, "", "."):
            continue
        segs += [s for s in p.split("/") if s not in ("", ".")]
    return "/".join(quote(s) for s in segs) or "."


def _anchor(name: str, k: int) -> str:
    return f"scan-{k}-" + (re.sub(r"[^A-Za-z0-9_-]+", "-", name).strip("-") or "x")


_CSS = """
body { font-family: system-ui, sans-serif; margin: 1.5em; color: #222; background: #fff; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 2em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.5em 0 1em; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: right; }
th:first-child, td:first-child { text-align: left; }
tr.failed td { background: #fde8e8; } tr.warning td { background: #fff4d6; }
.error { color: #a00; white-space: pre-wrap; text-align: left; }
tr.align_failed td { background: #fde8e8; } tr.low_ecc td { background: #fff4d6; }
.figures { display: grid; grid-template-columns: repeat(auto-fill, minmax(300px, 1fr)); gap: 1em;
           align-items: start; }
figure { margin: 0; } figure.wide { grid-column: 1 / -1; }
figure img { width: 100%; height: auto; image-rendering: auto; border: 1px solid #ddd; background: #eee; }
figcaption { font-size: 0.85em; color: #555; }
"""

_SCRIPT = """
window.addEventListener("load", function () {
  var imgs = document.images, ok = 0;
  for (var i = 0; i < imgs.length; i++) { if (imgs[i].complete && imgs[i].naturalWidth > 0) ok++; }
  document.body.setAttribute("data-images-loaded", ok + "/" + imgs.length);
});
"""


def _compare_table(root: Path, e: ScanEntry) -> str:
    path = root / e.folder / "compare.csv"
    if not path.is_file():
        return ""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except (OSError, csv.Error):
        return ""
    if not rows:
        return ""
    cols = [c for c in rows[0] if c not in ("n_triangles", "n_degenerate", "scale")]
    head = "".join(f"<th>{html.escape(c)}</th>" for c in cols)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(r.get(c) or '')}</td>" for c in cols) + "</tr>"
                   for r in rows)
    return (f"<h3>Comparison with the baselines (<a href=\"{_href(e.folder, 'compare.csv')}\">compare.csv</a>)"
            f"</h3>\n<table><tr>{head}</tr>{body}</table>\n")


def _section(root: Path, e: ScanEntry, anchor: str) -> str:
    out = [f'<section id="{anchor}">\n<h2>{html.escape(e.name)}</h2>\n']
    if e.folder is not None:
        out.append(f'<p>Folder: <a href="{_href(e.folder)}/">{html.escape(e.folder)}</a>'
                   + (f' &middot; <a href="{_href(e.folder, "metrics.json")}">metrics.json</a>'
                      if e.metrics is not None else "") + "</p>\n")
    if e.error:
        out.append(f'<p class="error">{html.escape(e.status)}: {html.escape(e.error)}</p>\n')
    if e.metrics is not None:
        rows = "".join(f"<tr><td>{html.escape(label)}</td><td>{cell}</td></tr>" for label, cell in metric_rows(e.metrics))
        out.append(f"<table><tr><th>metric</th><th>value</th></tr>{rows}</table>\n")
    if e.folder is not None:
        figs = []
        for name, caption in IMAGES:
            if (root / e.folder / name).is_file():
                cls = ' class="wide"' if name == "compare.png" else ""
                src = _href(e.folder, name)
                figs.append(f'<figure{cls}><a href="{src}"><img src="{src}" alt="{html.escape(caption)}"></a>'
                            f"<figcaption>{html.escape(caption)}</figcaption></figure>")
        if figs:
            out.append('<div class="figures">\n' + "\n".join(figs) + "\n</div>\n")
        out.append(_compare_table(root, e))
    out.append("</section>\n")
    return "".join(out)


def sequence_sections(root: Path) -> str:
    """The sequence sections: ``root/sequence/`` of ``flatscan sequence``, ``root/<name>/sequence/`` of a batch."""
    from flatscan.outputs.sequence_page import SEQUENCE_DIR, sequence_fragment

    found = [root / SEQUENCE_DIR] + sorted(p / SEQUENCE_DIR for p in root.iterdir()
                                           if p.is_dir() and not p.name.startswith("."))
    out = []
    for folder in found:
        try:
            meta = _read_json(folder / "sequence.json")
        except (OSError, ValueError):
            continue
        if not isinstance(meta, dict) or "canvas" not in meta:
            continue
        rel = _relative(root, folder)
        name = "Sequence" if folder.parent == root else f"Sequence {folder.parent.name}"
        out.append(sequence_fragment(meta, prefix=f"{rel}/", title=name) + "\n")
    return "".join(out)


def render_report(out_root: str | Path, entries: list[ScanEntry], *, title: str | None = None) -> str:
    """The HTML text of the report over ``entries`` (links relative to ``out_root``)."""
    root = Path(out_root)
    title = title or f"flatscan report: {root.resolve().name}"
    anchors = [_anchor(e.name, k) for k, e in enumerate(entries)]
    n_ok = sum(e.status == "ok" and e.metrics is not None for e in entries)
    head = "".join(f"<th>{html.escape(c[0])}</th>" for c in SUMMARY_COLUMNS)
    rows = []
    for e, a in zip(entries, anchors):
        ok = e.metrics is not None
        link = f'<a href="#{a}">{html.escape(e.name)}</a>'
        if e.folder is not None:
            link += f' (<a href="{_href(e.folder)}/">folder</a>)'
        cells = "".join(f"<td>{c}</td>" for c in (summary_cells(e.metrics) if ok else ["&ndash;"] * len(SUMMARY_COLUMNS)))
        err = f'<td class="error">{html.escape(e.error)}</td>' if e.error else "<td></td>"
        cls = "failed" if not ok else ("warning" if e.metrics.quality.verdict == "warning" else "ok")
        rows.append(f'<tr class="{cls}"><td>{link}</td><td>{html.escape(e.status)}</td>'
                    f"{cells}{err}</tr>")
    summary = (f"<table><tr><th>scan</th><th>status</th>{head}<th>error</th></tr>\n" + "\n".join(rows)
               + "</table>\n") if entries else "<p>No scans found.</p>\n"
    sections = "".join(_section(root, e, a) for e, a in zip(entries, anchors)) + sequence_sections(root)
    return (
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        f"<title>{html.escape(title)}</title>\n<style>{_CSS}</style>\n<script>{_SCRIPT}</script>\n</head>\n"
        f"<body>\n<h1>{html.escape(title)}</h1>\n"
        f"<p>{n_ok} of {len(entries)} scan(s) flattened. Metrics after the best global scale; Stress-1 of "
        "geodesic against flat distances (Kruskal); area distortion is |log(flat area / surface area)|.</p>\n"
        f"<h2>Summary</h2>\n{summary}{sections}</body>\n</html>\n"
    )


def write_report(out_root: str | Path, scans=None, *, title: str | None = None) -> Path:
    """Write ``report.html`` into an output folder (one scan or a batch).

    Parameters
    ----------
    out_root : str or Path
        A scan's output folder (``metrics.json`` inside) or a batch root
        (``<scan>/metrics.json`` folders, ``summary.json`` for failures).
    scans : sequence, optional
        Which scans, in order (see :func:`collect_scans`); discovered by
        default.
    title : str, optional
        Page title (default: ``flatscan report: <folder name>``).

    Returns
    -------
    Path
        ``out_root / "report.html"``, written atomically.

    Raises
    ------
    FileNotFoundError
        When ``out_root`` is not a folder.
    """
    from flatscan.outputs import write_text

    root = Path(out_root)
    entries = collect_scans(root, scans)
    path = root / REPORT_NAME
    write_text(path, render_report(root, entries, title=title))
    return path
