"""A capture sequence's page: ``OUT/sequence/index.html`` and the same section embeddable in the report.

Here, below both :mod:`flatscan.sequence` (which writes the page with its
outputs) and :mod:`flatscan.report` (which embeds the section), so that
neither imports the other.

:func:`sequence_fragment` gives the section as HTML (contact sheet, mean,
median, coverage count, the video and the alignment table), with every link
relative to a ``prefix`` so the batch report can embed it
(``prefix="sequence/"`` from ``OUT/report.html``); :func:`write_sequence_page`
writes it as a self-contained page inside the sequence folder. No network,
no absolute paths.
"""

from __future__ import annotations

import html
import math
from pathlib import Path
from urllib.parse import quote

__all__ = ["sequence_fragment", "write_sequence_page", "PAGE_NAME", "SEQUENCE_DIR"]

PAGE_NAME = "index.html"
#: The folder of a sequence's own outputs, beside its frames' folders (``OUT/sequence/``).
SEQUENCE_DIR = "sequence"

_CSS = """
body { font-family: system-ui, sans-serif; margin: 1.5em; color: #222; background: #fff; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 2em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.5em 0 1em; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: right; }
th:first-child, td:first-child { text-align: left; }
tr.failed td, tr.align_failed td { background: #fde8e8; } tr.low_ecc td { background: #fff4d6; }
.error { color: #a00; white-space: pre-wrap; text-align: left; }
.figures { display: grid; grid-template-columns: repeat(auto-fill, minmax(260px, 1fr)); gap: 1em; align-items: start; }
figure { margin: 0; } figure.wide { grid-column: 1 / -1; }
figure img { width: 100%; height: auto; image-rendering: pixelated; border: 1px solid #ddd; background: #eee; }
figcaption { font-size: 0.85em; color: #555; }
"""

_COLUMNS = (("frame", "frame"), ("status", "status"), ("in_mean", "in mean"), ("angle_deg", "angle (deg)"),
            ("shift_s_m", "shift s (mm)"), ("shift_t_m", "shift t (mm)"), ("ecc_before", "ECC before"),
            ("ecc_rigid", "ECC rigid"), ("ecc_after", "ECC after"), ("residual_flow_mean_px", "flow mean (px)"),
            ("residual_flow_max_px", "flow max (px)"), ("rot_angle_deg", "3D turn (deg)"),
            ("icp_rms_mm", "ICP RMS (mm)"), ("matched", "matched"), ("grid", "grid"), ("error", "error"))


def _cell(key: str, v) -> str:
    if v is None or v == "":
        return "<td></td>"
    if key == "error":
        return f'<td class="error">{html.escape(str(v))}</td>'
    if isinstance(v, bool):
        return f"<td>{'yes' if v else 'no'}</td>"
    if isinstance(v, float):
        if not math.isfinite(v):
            return "<td></td>"
        v = v * 1e3 if key.startswith("shift") else v
        return f"<td>{v:.3f}</td>"
    return f"<td>{html.escape(str(v))}</td>"


def sequence_fragment(meta: dict, *, prefix: str = "", title: str = "Sequence") -> str:
    """The sequence section as an HTML fragment.

    Parameters
    ----------
    meta : dict
        The content of ``sequence.json`` (:func:`flatscan.sequence.write.write_sequence_dir`).
    prefix : str, keyword-only
        Path from the page to the sequence folder, POSIX style, ending in ``/`` (or empty).
    title : str, keyword-only
        The section's heading.

    Returns
    -------
    str
    """
    q = lambda name: html.escape(quote(prefix + name))  # noqa: E731
    c = meta["canvas"]
    used = meta.get("in_mean", [])
    head = (f"<p>Reference <b>{html.escape(meta['reference'])}</b>; {len(meta['frames'])} frame(s), "
            f"{len(used)} in the mean (ECC correlation after alignment at least {meta['min_ecc']:g}). "
            f"Common canvas {c['size'][1]} x {c['size'][0]} texels of {c['pixel_size_m'] * 1e3:.3f} mm; "
            f"{meta.get('texels_covered_by_all', 0)} texels covered by every frame in the mean. "
            f"Motion: {html.escape(meta.get('rule', ''))}.</p>")
    figs = [("contact_sheet.png", "Aligned flat textures (contact sheet)", True),
            ("mean.png", "Per-texel mean", False), ("median.png", "Per-texel median", False),
            ("count_map.png", "Frames covering each texel", False)]
    if meta.get("registration_scale_mm"):
        figs.append(("registration_sheet.png", "Registration residual of each frame: distance to the reference "
                     f"surface after ICP, black 0 to yellow {meta['registration_scale_mm']:g} mm", True))
    fig_html = "".join(
        f'<figure{" class=wide" if wide else ""}><a href="{q(f)}"><img src="{q(f)}" alt="{html.escape(cap)}"></a>'
        f"<figcaption>{html.escape(cap)}</figcaption></figure>" for f, cap, wide in figs)
    video = f'<p><a href="{q("aligned.mp4")}">aligned.mp4</a> (the aligned textures as a video), ' \
            f'<a href="{q("alignment.csv")}">alignment.csv</a></p>'
    rows = []
    for r in meta.get("rows", []):
        cls = html.escape(str(r.get("status", "")))
        rows.append(f'<tr class="{cls}">' + "".join(_cell(k, r.get(k)) for k, _ in _COLUMNS) + "</tr>")
    table = ("<table><tr>" + "".join(f"<th>{html.escape(t)}</th>" for _, t in _COLUMNS) + "</tr>"
             + "".join(rows) + "</table>")
    return f'<section class="sequence"><h2>{html.escape(title)}</h2>{head}<div class="figures">{fig_html}</div>{video}{table}</section>'


def write_sequence_page(folder: str | Path, meta: dict) -> Path:
    """Write ``folder/index.html``: the sequence section as a self-contained page."""
    from flatscan.outputs import write_text

    path = Path(folder) / PAGE_NAME
    title = f"flatscan sequence: {meta['reference']} and {len(meta['frames']) - 1} more"
    write_text(path, "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
                     f"<title>{html.escape(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
                     f"<h1>{html.escape(title)}</h1>\n{sequence_fragment(meta)}\n</body>\n</html>\n")
    return path
