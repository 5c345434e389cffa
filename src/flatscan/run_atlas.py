"""One scan whose surface is no disk, end to end: an atlas (:mod:`flatscan.core.atlas`) instead of one map.

:func:`flatten_scan` (:mod:`flatscan.run`) hands a surface over here when
:func:`flatscan.core.atlas.decide.atlas_reason` (closed, handles, a scene)
or :func:`~flatscan.core.atlas.decide.map_reason` (the one map folds or is
over the bound) gives a reason. The stages are the same as for one map:

* ``geodesic``: :func:`flatscan.core.atlas.build.build_atlas` (charts, each
  flattened by the paper's method, packed);
* ``metrics``: :func:`flatscan.outputs.atlas_sections.atlas_sections` (per
  chart and in total; the quality verdict ``atlas``);
* ``texture``: :func:`flatscan.core.texture.stage.texture_stage` on the
  surface with its vertices split at the seams, in the packed image's frame:
  the colours resampled through the mesh's own UVs (per corner), its vertex
  colours or a shading of the unsplit surface (no seam in it), the gaps
  filled with the nearest chart colour (:func:`~flatscan.core.texture.stage.bleed`:
  the gutters dilated, so filtered lookups do not bleed background), the
  chessboard laid on the atlas;
* ``outputs``: the catalog's files, ``mesh.obj`` with a ``vt`` per atlas
  vertex (vertices split at seams), ``chart_ids.png``, ``atlas_seams.png``,
  then ``metrics.json`` with its ``atlas`` section.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from flatscan.config.settings import settings_to_dict
from flatscan.core import Colors, Settings, Surface, texture_stage
from flatscan.outputs import metrics as M

__all__ = ["flatten_atlas", "split_surface"]


def split_surface(surface: Surface, atlas) -> Surface:
    """The surface with one vertex per atlas vertex (split at seams), its colours carried over.

    Without a texture or vertex colours the shading of the *unsplit*
    surface is carried over as vertex colours, so the seams do not show in
    it.
    """
    from flatscan.core.texture.shading import vertex_shading

    c, v = surface.colors, atlas.vertex
    if c.texture is not None:
        colors = Colors(texture=c.texture, texture_mask=c.texture_mask,
                        vertex_rc=None if c.vertex_rc is None else c.vertex_rc[v], corner_rc=c.corner_rc)
    else:
        rgb = c.vertex_rgb if c.vertex_rgb is not None else vertex_shading(surface.V, surface.F)
        colors = Colors(vertex_rgb=rgb[v])
    return Surface(surface.name, surface.V[v], atlas.F, colors=colors, cleaning=surface.cleaning, info=surface.info,
                   warnings=surface.warnings)


def flatten_atlas(surface: Surface, out_dir, settings: Settings, clock, reason: str, *, board_image=None) -> dict:
    """Stages geodesic to outputs of an atlas scan (module docstring); returns the summary row.

    The ``surface`` and ``cleaning`` sections are the one map's
    (:func:`flatscan.outputs.assemble.surface_sections`); a capture's
    ``grid`` section holds its :class:`~flatscan.core.provenance.CaptureInfo`
    (no geodesic level), a mesh file's ``mesh_file`` its
    :class:`~flatscan.core.provenance.MeshFileInfo`.
    """
    from flatscan.core.atlas.build import build_atlas
    from flatscan.outputs import write_metrics, write_outputs
    from flatscan.outputs.atlas_sections import atlas_sections

    clock.start("geodesic")
    at = build_atlas(surface, settings)
    clock.seconds.update({f"atlas_{k}": v for k, v in at.seconds.items()})
    clock.stop("atlas")
    clock.start("metrics")
    sections = atlas_sections(surface.V, surface.F, at, reason, settings.quality)
    clock.stop()
    clock.start("texture")
    split = split_surface(surface, at)
    tex = texture_stage(split, at.ST, settings, board_image=board_image, frame=(at.bounds, at.size, at.pixel))
    if surface.colors.kind == "shading" or surface.grid is not None and surface.colors.kind == "texture":
        tex = dataclasses.replace(tex, source="shading" if surface.colors.kind == "shading" else "capture")
    clock.stop()
    metrics = _metrics(surface, at, tex, sections, settings, clock.seconds)
    clock.start("outputs")
    write_outputs(out_dir, _output_data(surface, at, tex), settings)
    clock.stop()
    clock.total()
    summary = dataclasses.replace(metrics["summary"], seconds=clock.seconds["total"])
    write_metrics(out_dir, M.Metrics(**{**metrics, "summary": summary}), settings)
    return summary.to_dict()


def _metrics(surface, at, tex, sections, settings, seconds) -> dict:
    from flatscan.outputs.assemble import surface_sections

    grid = surface.grid is not None
    q = sections["quality"]
    n_lm = int(sum(min(settings.atlas.chart_landmarks, len(cm.vertices)) for cm in at.charts if cm.method == "flatten"))
    stress = M.Stress1(landmark_pairs=None, vertex_pairs=None, vertex_pairs_count=0, seed=settings.metrics.seed)
    mds = M.Mds(eigenvalues=(), spectrum_share=None, negative_mass=None, refine=settings.refine)
    summary = M.Summary(scan=surface.name, input="range" if grid else "mesh", n_vertices=surface.n_vertices,
                        n_triangles=surface.n_triangles, n_landmarks=n_lm, stress1_landmarks=None,
                        stress1_pairs=sections["atlas"].stress1, spectrum_share=None, negative_mass=None,
                        foldovers=int(tex.raster.n_foldovers), flat_texture_size=tuple(tex.raster.size),
                        quality=q.verdict, quality_reasons="; ".join(q.reasons),
                        geodesic_step=1 if grid else None)
    texture = M.TextureInfo(source=tex.source, pixel_size_m=tex.pixel, size=tuple(tex.raster.size),
                            bounds_st_m=tuple(tex.bounds), foldover_triangles=int(tex.raster.n_foldovers))
    out = dict(summary=summary, texture=texture, settings=settings_to_dict(settings), seconds=seconds, mds=mds,
               stress1=stress, landmarks=M.LandmarkInfo(count=n_lm, kind="farthest points per chart"),
               **surface_sections(surface, q), **sections)
    if grid:
        out["grid"] = M.GridInfo(capture=surface.info)
    else:
        out["mesh_file"] = dataclasses.replace(
            surface.info,
            method="an atlas: charts grown on the face graph and merged under a curvature budget, each flattened "
                   "by farthest-point landmarks, classical scaling, landmark MDS and the injective refinement, "
                   "packed by xatlas")
    return out


def _fig5(at) -> tuple[np.ndarray, np.ndarray]:
    """Geodesic and flat distance of every pair of landmarks of one chart, all charts (Fig. 5 chart by chart)."""
    from flatscan.outputs import fig5_pairs

    pairs = [fig5_pairs(cm.landmark_D, cm.landmark_X) for cm in at.charts if cm.landmark_D is not None]
    if not pairs:  # planar charts only: their flat distances are their Euclidean ones, exactly
        return np.zeros(1), np.zeros(1)
    return np.concatenate([p[0] for p in pairs]), np.concatenate([p[1] for p in pairs])


def _output_data(surface: Surface, at, tex):
    from flatscan.core import texcoords
    from flatscan.outputs import OutputData
    from flatscan.outputs.atlas_view import chart_id_image, seams_view

    VT = texcoords(at.ST, tex.bounds)
    ids = chart_id_image(tex.raster.triangle, at.chart)
    grid = surface.grid is not None
    V3 = surface.V if grid else surface.V_file
    F = at.F[:, [0, 2, 1]]  # the file winding (counter-clockwise seen from the front)
    # a capture seen as the scanner saw it (camera x right, y down, z ahead: the view's y up, z towards it)
    view = seams_view(V3 * [1.0, -1.0, -1.0] if grid else V3, at.vertex[at.F], at.chart)
    delta, d = _fig5(at)
    return OutputData(
        V=V3[at.vertex], F=F, VT=VT, flat_rgba=tex.flat_rgba, board_rgba=tex.board_rgba,
        landmarks={"frames": "an atlas: landmarks per chart, not written", "landmarks": []},
        fig5_geodesic=delta, fig5_flat=d, distortion_map=tex.area_map, distortion_background=tex.area_background,
        distortion_label="|log(flat area / surface area)| per triangle, in the atlas", overlay=tex.overlay,
        st_map=tex.st_map, chart_ids=ids, atlas_seams=view,
        ply_properties=None if grid else {"s": VT[:, 0], "t": VT[:, 1],
                                          "source_vertex": surface.vertex_file[at.vertex].astype(np.float64)},
        ply_comment="" if grid else "flatscan atlas: s, t = texture coordinates into flat_texture.png (v up); "
                                    "source_vertex = vertex index in the input")
