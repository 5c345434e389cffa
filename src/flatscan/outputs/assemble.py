"""A flattened scan as the writer's two inputs: the ``metrics.json`` document and the :class:`OutputData`.

:func:`metrics_document` fills every section of
:class:`~flatscan.outputs.metrics.Metrics` from the surface (its
:class:`~flatscan.core.surface.Cleaning` and its front end's record,
``surface.info``), the flattening, the images and the measured sections;
:func:`output_data` gives the catalog's arrays. Both read the input's kind
from the surface alone (a pixel grid, or a mesh file's vertex map), so the
pipeline (:func:`flatscan.run.flatten_scan`) never asks it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from flatscan.config.settings import settings_to_dict
from flatscan.core import Surface, TextureImages, texcoords
from flatscan.core.flatten import Flattening
from flatscan.core.settings import Settings
from flatscan.outputs import metrics as M
from flatscan.outputs.data import OutputData, fig5_pairs, grid_landmarks_document, point_landmarks_document
from flatscan.outputs.sections import summary_section

__all__ = ["metrics_document", "output_data", "surface_sections"]


def metrics_document(surface: Surface, flat: Flattening, tex: TextureImages, sections: dict, settings: Settings,
                     seconds: dict) -> M.Metrics:
    """The whole ``metrics.json`` of a flattened scan.

    Parameters
    ----------
    surface : Surface
        As its front end made it: ``cleaning``, ``info`` (a
        :class:`~flatscan.core.provenance.CaptureInfo` with a pixel grid, a
        :class:`~flatscan.core.provenance.MeshFileInfo` without one) and,
        for a mesh file, ``vertex_file``.
    flat : Flattening
    tex : TextureImages
    sections : dict
        The measured sections ``mds``, ``stress1``, ``distortion``, ``quality``.
    settings : Settings
    seconds : dict
        Stage seconds so far (the caller sets ``summary.seconds`` at the end).

    Returns
    -------
    Metrics
    """
    grid = surface.grid is not None
    q = sections["quality"]
    summary = summary_section(surface.name, "range" if grid else "mesh", surface.n_vertices, surface.n_triangles,
                              n_landmarks=flat.landmarks.k, stress=sections["stress1"], mds=sections["mds"],
                              foldovers=tex.raster.n_foldovers, texture_size=tex.raster.size, quality=q,
                              geodesic_step=(1 if flat.level is None else flat.level.step) if grid else None)
    shared = surface_sections(surface, q)
    texture = M.TextureInfo(source=tex.source, pixel_size_m=tex.pixel, size=tuple(tex.raster.size),
                            bounds_st_m=tuple(tex.bounds), foldover_triangles=int(tex.raster.n_foldovers))
    lm = flat.landmarks
    if grid:
        level = flat.level
        landmarks = M.LandmarkInfo(count=lm.k, kind="grid", grid=tuple(lm.grid_shape),
                                   missing_nodes=int((lm.node_vertex < 0).sum()))
        inputs = dict(grid=M.GridInfo(capture=surface.info, geodesic_level=None if level is None else
                                      M.GeodesicLevelInfo(step=level.step, origin_pixel=tuple(level.origin),
                                                          vertices=level.mesh.n_vertices,
                                                          triangles=level.mesh.n_triangles,
                                                          max_vertices=settings.geodesic.max_vertices,
                                                          grid=tuple(level.mesh.shape))))
    else:
        landmarks = M.LandmarkInfo(count=lm.k, kind="farthest points",
                                   start_vertex=int(surface.vertex_file[lm.start]),
                                   covering_radius_m=float(lm.radius[-1]))
        orientation = {"rule": flat.orientation.rule, "mirrored_from_classical": flat.orientation.mirrored,
                       "positive_area_fraction": flat.positive_fraction}
        inputs = dict(mesh_file=dataclasses.replace(surface.info, orientation=orientation))
    return M.Metrics(summary=summary, landmarks=landmarks, texture=texture, settings=settings_to_dict(settings),
                     seconds=seconds, **shared, **sections, **inputs)


def surface_sections(surface: Surface, quality: M.Quality) -> dict:
    """The ``surface`` and ``cleaning`` sections of ``metrics.json``, one map or an atlas alike.

    ``quality`` gives the boundary loops of a capture (a mesh file's
    clean-up counted them itself).
    """
    grid = surface.grid is not None
    q = quality
    cl = surface.cleaning
    details = cl.details if not grid else {}
    surf = M.SurfaceCounts(vertices=surface.n_vertices, triangles=surface.n_triangles,
                           components=1 + len(cl.dropped_component_sizes),
                           dropped_component_sizes=tuple(int(c) for c in cl.dropped_component_sizes[:49]),
                           boundary_loops=details.get("boundary_loops", q.boundary_loops),
                           nonmanifold_vertices=details.get("nonmanifold_vertices", 0))
    cleaning = M.CleaningCounts(
        dropped_components=len(cl.dropped_component_sizes), depth_jump_triangles=cl.depth_jump_triangles,
        filters=cl.details.get("filters") if grid else None, cut_plane_triangles=cl.cut_plane_triangles,
        nonmanifold_edges=details.get("nonmanifold_edges"), nonmanifold_triangles=cl.nonmanifold_triangles,
        degenerate_triangles=cl.degenerate_triangles, duplicate_triangles=cl.duplicate_triangles,
        unreferenced_vertices=cl.unreferenced_vertices, inconsistent_edges=details.get("inconsistent_edges"),
        nonmanifold_vertices=cl.nonmanifold_vertices, hinged_pieces=cl.hinged_pieces,
        hinged_triangles=cl.hinged_triangles, fan_triangles=cl.fan_triangles)
    return dict(surface=surf, cleaning=cleaning)


def output_data(surface: Surface, flat: Flattening, tex: TextureImages) -> OutputData:
    """The :class:`~flatscan.outputs.data.OutputData` of a flattened scan (the writer's one input).

    A capture's meshes are written on its vertices in metres; a mesh file's
    in the file's coordinates, units and winding (``surface.V_file``), with
    each vertex's file index (``surface.vertex_file``) as a PLY property.
    """
    VT = texcoords(flat.ST, tex.bounds)
    lm = flat.landmarks
    delta, d = fig5_pairs(flat.D_landmarks, flat.X)
    common = dict(VT=VT, flat_rgba=tex.flat_rgba, board_rgba=tex.board_rgba, fig5_geodesic=delta, fig5_flat=d,
                  distortion_map=tex.area_map, distortion_background=tex.area_background,
                  overlay=tex.overlay, st_map=tex.st_map)
    if surface.grid is not None:
        # F is counter-clockwise in (u, v) with v down, i.e. its normals point away from the
        # scanner; OBJ viewers expect normals towards the viewer, so the winding is reversed.
        return OutputData(
            V=surface.V, F=surface.F[:, [0, 2, 1]],
            landmarks=grid_landmarks_document(lm.grid_shape, lm.node, lm.vertex, lm.pixel, flat.X, lm.node_vertex),
            distortion_label="|log(flat area / surface area)| (mean of the triangles at each pixel)", **common)
    vf = surface.vertex_file
    return OutputData(
        V=surface.V_file, F=surface.F[:, [0, 2, 1]],  # the file's winding again
        landmarks=point_landmarks_document(vf[lm.vertex], surface.V_file[lm.vertex], flat.X, lm.radius),
        distortion_label="|log(flat area / surface area)| per triangle, in the flat (s, t) image",
        ply_properties={"s": VT[:, 0], "t": VT[:, 1], "flat_s": flat.ST[:, 0], "flat_t": flat.ST[:, 1],
                        "source_vertex": vf.astype(np.float64)},
        ply_comment=("flatscan: s, t = texture coordinates into flat_texture.png (v up); "
                     "flat_s, flat_t = flat position in metres; source_vertex = vertex index in the input"),
        **common)
