"""The output catalog: every output of a scan named once, with its files, its writer and its needs.

One row per name of the settings' ``outputs:`` list
(:data:`flatscan.core.settings.OUTPUTS`, the single list of names; this module
checks that it covers exactly them, in the same order). Read by

- :func:`flatscan.outputs.writer.write_outputs` (which writers to run);
- the settings' ``outputs:`` validation (the names, via ``OUTPUTS``);
- resume and listings (:func:`files_for`: the files a scan's outputs may hold);
- the report (:data:`FIGURES`: which images to show, with their captions).

Needs: an entry whose ``needs`` names an :class:`~flatscan.outputs.data.OutputData`
field writes nothing when that field is None (a mesh file without a texture
has no overlay and no st map). ``implies`` names outputs written with it
(``mesh.obj`` refers to ``flat_texture.png``, and ``mesh_chessboard.mtl`` to
``flat_chessboard.png``).

The chessboard mesh shares the geometry of ``mesh.obj``: it is the second
material library ``mesh_chessboard.mtl``, whose material has the same name
as the one of ``mesh.mtl`` but the chessboard as its texture. Viewers read
the library an OBJ names on its ``mtllib`` line, so replacing
``mtllib mesh.mtl`` by ``mtllib mesh_chessboard.mtl`` (or swapping the two
files) shows the chessboard on the surface, with no second copy of the mesh.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from flatscan.core import OUTPUTS
from flatscan.outputs.data import OutputData

__all__ = ["CATALOG", "Entry", "FIGURES", "MATERIAL", "entry", "files_for", "selected"]

#: Material name of ``mesh.mtl`` and ``mesh_chessboard.mtl`` (the same, so the libraries swap).
MATERIAL = "flatscan"


def _to_u8(img: np.ndarray) -> np.ndarray:
    return np.round(np.clip(np.nan_to_num(img), 0, 1) * 255).astype(np.uint8)


def _flat_texture(out: Path, data: OutputData) -> list[str]:
    from flatscan.formats.images import write_png

    write_png(out / "flat_texture.png", data.flat_rgba)
    return ["flat_texture.png"]


def _overlay(out: Path, data: OutputData) -> list[str]:
    from flatscan.formats.images import write_png

    write_png(out / "chessboard_overlay.png", _to_u8(data.overlay))
    return ["chessboard_overlay.png"]


def _flat_chessboard(out: Path, data: OutputData) -> list[str]:
    from flatscan.formats.images import write_png

    write_png(out / "flat_chessboard.png", data.board_rgba)
    return ["flat_chessboard.png"]


def _st_map(out: Path, data: OutputData) -> list[str]:
    from flatscan.formats.images import write_exr

    write_exr(out / "st_map.exr", {"S": data.st_map[..., 0], "T": data.st_map[..., 1]})
    return ["st_map.exr"]


def _mesh(out: Path, data: OutputData) -> list[str]:
    from flatscan.formats.obj import mtl_text, write_textured_obj
    from flatscan.outputs.files import write_text

    write_textured_obj(out / "mesh.obj", data.V, data.F, data.VT, "flat_texture.png", material=MATERIAL)
    write_text(out / "mesh_chessboard.mtl", mtl_text(MATERIAL, "flat_chessboard.png"))
    written = ["mesh.obj", "mesh.mtl", "mesh_chessboard.mtl"]
    if data.ply_properties is not None:
        from flatscan.formats.ply import write_ply

        write_ply(out / "mesh.ply", data.V, data.F, vertex_properties=dict(data.ply_properties),
                  texture="flat_texture.png", comments=(data.ply_comment,) if data.ply_comment else ())
        written.append("mesh.ply")
    return written


def _landmarks(out: Path, data: OutputData) -> list[str]:
    from flatscan.outputs.files import write_json

    write_json(out / "landmarks.json", dict(data.landmarks))
    return ["landmarks.json"]


def _metrics(out: Path, data: OutputData) -> list[str]:
    return []  # written by write_metrics once the outputs are timed (see flatscan.outputs.writer)


def _geodesic_vs_flat(out: Path, data: OutputData) -> list[str]:
    from flatscan.outputs.plots import plot_geodesic_vs_flat

    plot_geodesic_vs_flat(data.fig5_geodesic, data.fig5_flat, out / "geodesic_vs_flat.png")
    return ["geodesic_vs_flat.png"]


def _distortion(out: Path, data: OutputData) -> list[str]:
    from flatscan.outputs.plots import plot_distortion_map

    plot_distortion_map(data.distortion_map, out / "distortion.png", background=data.distortion_background,
                        label=data.distortion_label)
    return ["distortion.png"]


def _chart_ids(out: Path, data: OutputData) -> list[str]:
    from flatscan.formats.images import write_png

    write_png(out / "chart_ids.png", data.chart_ids)
    return ["chart_ids.png"]


def _atlas_seams(out: Path, data: OutputData) -> list[str]:
    from flatscan.formats.images import write_png

    write_png(out / "atlas_seams.png", _to_u8(data.atlas_seams))
    return ["atlas_seams.png"]


@dataclass(frozen=True)
class Entry:
    """One output of a scan.

    Attributes
    ----------
    name : str
        Its name in the settings' ``outputs:`` list.
    files : tuple of str
        Every file it may write, relative to the scan's output folder.
    writer : callable
        ``writer(out_dir, data: OutputData) -> list[str]``: writes the files
        and returns those written.
    needs : tuple of str
        ``OutputData`` fields that must not be None for it to be written.
    implies : tuple of str
        Outputs written whenever this one is.
    caption : str or None
        Caption of its image in the report; None when the report does not
        show it.
    description : str
        One line for the README and ``--help``.
    beside : bool
        Its writer spends its time in code that releases the GIL (numba
        kernels, file writes): :func:`~flatscan.outputs.writer.write_outputs`
        runs it in a thread beside the others (the figures hold the GIL).
    """

    name: str
    files: tuple[str, ...]
    writer: Callable[[Path, OutputData], list[str]]
    needs: tuple[str, ...] = ()
    implies: tuple[str, ...] = ()
    caption: str | None = None
    description: str = ""
    beside: bool = False


#: Every output, in the order of ``OUTPUTS`` (which is also the order they are written in).
CATALOG: tuple[Entry, ...] = (
    Entry("flat_texture", ("flat_texture.png",), _flat_texture, caption="Flat texture",
          description="the capture's colours in the flat (s, t) plane, transparent off the surface"),
    Entry("chessboard_overlay", ("chessboard_overlay.png",), _overlay, needs=("overlay",),
          caption="Chessboard mapped back onto the capture",
          description="a flat chessboard mapped back onto the capture or the mesh's texture (Section V)"),
    Entry("flat_chessboard", ("flat_chessboard.png",), _flat_chessboard,
          description="the chessboard in the flat (s, t) plane"),
    Entry("st_map", ("st_map.exr",), _st_map, needs=("st_map",),
          description="(s, t) metres of every capture / texture pixel (channels S, T; NaN off the surface)"),
    Entry("mesh", ("mesh.obj", "mesh.mtl", "mesh_chessboard.mtl", "mesh.ply"), _mesh,
          implies=("flat_texture", "flat_chessboard"), beside=True,
          description="the kept mesh with UVs into flat_texture.png (mesh_chessboard.mtl: the chessboard "
                      "material; mesh.ply with s, t for mesh files)"),
    Entry("landmarks", ("landmarks.json",), _landmarks,
          description="the landmarks, their vertices and their (s, t)"),
    Entry("metrics", ("metrics.json",), _metrics,
          description="every figure of the run (schema in flatscan.outputs.metrics)"),
    Entry("geodesic_vs_flat", ("geodesic_vs_flat.png",), _geodesic_vs_flat,
          caption="Geodesic vs flat distance (Fig. 5)",
          description="geodesic against flat distance of the landmark pairs (the paper's Fig. 5)"),
    Entry("distortion", ("distortion.png",), _distortion, caption="Area distortion",
          description="|log(flat area / surface area)| per pixel"),
    Entry("chart_ids", ("chart_ids.png",), _chart_ids, needs=("chart_ids",),
          description="an atlas: chart + 1 of every texel of flat_texture.png (16-bit, 0 off the charts)"),
    Entry("atlas_seams", ("atlas_seams.png",), _atlas_seams, needs=("atlas_seams",),
          caption="Atlas seams on the shaded surface (front, back)",
          description="an atlas: the surface seen from the front and the back, its seams in red"),
)

if tuple(e.name for e in CATALOG) != tuple(OUTPUTS):  # one list of names: core.settings.OUTPUTS
    raise ImportError(f"flatscan.outputs.catalog: the catalog names {[e.name for e in CATALOG]} "
                      f"differ from core.settings.OUTPUTS {list(OUTPUTS)}")

_BY_NAME = {e.name: e for e in CATALOG}

#: The report's images of a scan folder, in order: (file, caption).
FIGURES: tuple[tuple[str, str], ...] = tuple((e.files[0], e.caption) for e in CATALOG if e.caption)


def entry(name: str) -> Entry:
    """The catalog entry called ``name`` (ValueError naming the known ones otherwise)."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise ValueError(f"outputs: unknown output {name!r}; expected one of {', '.join(OUTPUTS)}") from None


def selected(names) -> tuple[Entry, ...]:
    """The entries to write for the names of a settings' ``outputs:`` (with the ones they imply), in order."""
    want = set()
    for n in names:
        e = entry(n)
        want.add(e.name)
        want.update(e.implies)
    return tuple(e for e in CATALOG if e.name in want)


def files_for(names) -> tuple[str, ...]:
    """Every file the outputs ``names`` (and those they imply) may write, in catalog order."""
    return tuple(f for e in selected(names) for f in e.files)
